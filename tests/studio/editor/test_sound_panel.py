"""The sound folder in process: its handles follow the motion and the analysis; the actions."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import viser

from engine.motion import Motion
from studio.editor.handles import Inbox
from studio.editor.sound_panel import (
    SoundPanel,
    audio_html,
    estimate,
    import_sound,
    set_tempo,
    snap_motion,
    waveform_data,
    with_soundtrack,
    with_tempo,
    write_sound,
)
from studio.service import Studio
from studio.soundtrack import analyse
from tests.studio.api.conftest import library_copy
from tests.support.servers import free_port
from tests.support.sound import click_track, pcm_wav


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    started = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield started
    started.stop()


def test_the_panel_shows_the_sound_and_posts_its_inputs(
    server: viser.ViserServer, tmp_path: Path
) -> None:
    studio = Studio(library_copy(tmp_path / "library"))
    data = pcm_wav(click_track(100.0, 0.3, duration_s=6.0, rate_hz=8000), 8000)
    done = import_sound(studio, "nod-yes", "beat.wav", data)
    inbox = Inbox("sound-test")
    calls: list[str] = []
    panel = SoundPanel(server.gui, inbox, lambda f, b: calls.append(f), lambda bpm: None,
                       lambda: calls.append("estimate"), lambda: calls.append("snap"))  # fmt: skip
    motion = done.stored.motion
    panel.show(motion, analyse(studio, "nod-yes", 200), api_url="http://127.0.0.1:8000")
    assert not panel.snap.disabled and panel.plot.visible
    assert panel.tempo.value == pytest.approx(100.0, abs=0.2)
    assert "/api/motions/nod-yes/soundtrack" in panel.player.content
    assert "BPM" in panel.status.content
    inbox.close()

    assert set_tempo(studio, "nod-yes", 96.0).motion.soundtrack is not None
    assert studio.store.get("nod-yes").motion.soundtrack.tempo_bpm == 96.0  # type: ignore[union-attr]
    found = estimate(studio, "nod-yes")
    assert found is not None and found.tempo_bpm == pytest.approx(100.0, abs=0.2)


def test_snap_motion_moves_keys_onto_beats(tmp_path: Path) -> None:
    motion = Motion.create("m", [0.0, 0.55, 1.3, 2.0], np.zeros((4, 6)), ["linear"] * 4)
    snapped = snap_motion(motion, 100.0, 0.0)
    assert list(snapped.times_s) == pytest.approx([0.0, 0.6, 1.2, 2.0])
    assert snap_motion(snapped, 100.0, 0.0) is snapped


def test_waveform_data_and_the_player_text(tmp_path: Path) -> None:
    studio = Studio(library_copy(tmp_path / "library"))
    import_sound(studio, "nod-yes", "b.wav", pcm_wav(click_track(120.0, 0.1, 4.0, 8000), 8000))
    x, low, high, ticks = waveform_data(analyse(studio, "nod-yes", 50))
    assert (np.diff(x) >= 0).all() and len(x) == len(low) == len(high) == len(ticks)
    assert np.isfinite(ticks).sum() == pytest.approx(8, abs=1)
    assert "No soundtrack" in audio_html(None, "x", None)


def test_write_sound_and_the_session_edits(tmp_path: Path) -> None:
    studio = Studio(library_copy(tmp_path / "library"))
    data = pcm_wav(click_track(120.0, 0.1, 4.0, 8000), 8000)
    soundtrack = write_sound(studio, "nod-yes", "b.wav", data)
    assert (studio.store.folder / "nod-yes.wav").read_bytes() == data
    assert soundtrack.tempo_bpm == pytest.approx(120.0, abs=0.2)
    motion = with_soundtrack(soundtrack)(studio.store.get("nod-yes").motion)
    assert motion.oldest_format == "ixi-motion/2"
    assert with_tempo(90.0)(motion).soundtrack.tempo_bpm == 90.0  # type: ignore[union-attr]


def test_a_tab_takes_a_soundtrack_shows_its_tempo_and_snaps_keys_to_beats(
    studio: Studio,
) -> None:
    """Through a real editor tab: the upload makes the motion's soundtrack (one undo step), the
    analysis finds the click track's 120 BPM, and the snap puts keyframes on its beats."""
    from studio.editor import Editor
    from tests.studio.editor.conftest import connected
    from tests.studio.patience import until

    editor = Editor(studio, port=free_port(), motion="nod-yes")
    editor.start()
    try:
        client = connected(editor)
        (tab,) = editor.tabs()
        data = pcm_wav(click_track(120.0, 0.0, duration_s=6.0), 22_050)
        tab.inbox.post(lambda: tab.sound.upload("beat.wav", data))
        until(lambda: tab.session.snapshot().motion.soundtrack is not None)
        panel = tab.sound.panel
        assert panel is not None
        until(lambda: bool(panel.plot.visible))  # drawn: the analysis is there
        analysis = tab.sound.analysis
        assert analysis is not None and abs(analysis.tempo_bpm - 120.0) < 1.0
        before = tab.session.snapshot().motion.times_s
        tab.inbox.post(tab.sound.snap)
        until(lambda: not np.array_equal(tab.session.snapshot().motion.times_s, before))
        after = tab.session.snapshot().motion.times_s
        period = 60.0 / analysis.tempo_bpm

        def on_beat(times: np.ndarray) -> int:
            phase = (times - analysis.beat_offset_s) / period
            return int(np.isclose(phase, np.round(phase), atol=1e-6).sum())

        assert on_beat(after) > on_beat(before)
        client.close()
    finally:
        editor.stop()
