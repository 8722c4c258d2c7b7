"""studio.soundtrack: WAV formats round trip, the limits, import beside a motion, the analysis."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from studio.service import Studio
from studio.soundtrack import (
    MIN_CONFIDENCE,
    NoSoundError,
    SoundError,
    SoundFormatError,
    SoundTooLargeError,
    analyse,
    import_sound,
    read_sound,
)
from studio.store import StoreConflictError
from tests.studio.api.conftest import library_copy
from tests.support.sound import click_track, float_wav, pcm_wav

RATE = 8000
SINE = 0.6 * np.sin(np.linspace(0.0, 40.0 * np.pi, 2000))


@pytest.mark.parametrize(("width", "tolerance"), [(1, 1 / 100), (2, 1e-4), (3, 1e-6), (4, 1e-8)])
@pytest.mark.parametrize("channels", [1, 2])
def test_pcm_wav_files_read_back_as_mono_floats(
    width: int, tolerance: float, channels: int
) -> None:
    sound = read_sound(pcm_wav(SINE, RATE, width, channels))
    assert sound.rate_hz == RATE and sound.channels == channels
    assert sound.encoding == f"PCM {8 * width}-bit"
    assert np.abs(sound.samples - SINE).max() < tolerance
    assert sound.duration_s == pytest.approx(0.25)


def test_float_wav_files_read_back() -> None:
    sound = read_sound(float_wav(SINE, RATE, channels=2))
    assert sound.encoding == "float 32-bit" and sound.channels == 2
    assert np.abs(sound.samples - SINE).max() < 1e-6


@pytest.mark.parametrize(
    ("data", "named"),
    [(b"fLaC\0\0\0\x22", "FLAC"), (b"OggS\0\2", "Ogg"), (b"ID3\3\0", "MP3"),
     (b"\xff\xfb\x90\x00", "MP3"), (b"hello", "not a WAV file")],
)  # fmt: skip
def test_other_formats_are_named_and_refused(data: bytes, named: str) -> None:
    with pytest.raises(SoundFormatError, match=named) as refused:
        read_sound(data, "song")
    assert "only WAV is supported" in str(refused.value)


def test_limits_name_the_field_and_the_limit() -> None:
    with pytest.raises(SoundError, match="channels = 3: only mono or stereo"):
        read_sound(pcm_wav(SINE, RATE, 2, channels=3))
    with pytest.raises(SoundError, match="rate_hz = 1000"):
        read_sound(pcm_wav(SINE, 1000))
    long = pcm_wav(np.zeros(4000 * 601), 4000, 1)
    with pytest.raises(SoundTooLargeError, match=r"duration_s = 601.0: a sound lasts at most 600"):
        read_sound(long)
    with pytest.raises(SoundError, match="cannot be read"):
        read_sound(pcm_wav(SINE, RATE)[:60])


@pytest.fixture
def studio(tmp_path: Path) -> Studio:
    return Studio(library_copy(tmp_path / "library"))


def test_import_writes_the_sound_and_a_v2_motion_with_the_estimated_tempo(studio: Studio) -> None:
    track = click_track(100.0, 0.3, duration_s=8.0, rate_hz=RATE, noise=0.02)
    data = pcm_wav(track, RATE)
    done = import_sound(studio, "nod-yes", "beat.wav", data)
    assert done.estimate is not None and done.estimate.confidence >= MIN_CONFIDENCE
    assert done.soundtrack.file == "nod-yes.wav" and done.soundtrack.offset_s == 0.0
    assert done.soundtrack.tempo_bpm == pytest.approx(100.0, abs=0.2)
    assert (studio.store.folder / "nod-yes.wav").read_bytes() == data
    saved = json.loads(studio.store.path("nod-yes").read_text())
    assert saved["format"] == "ixi-motion/2"
    assert saved["soundtrack"]["file"] == "nod-yes.wav"
    assert studio.store.sound_path("nod-yes") == studio.store.folder / "nod-yes.wav"

    found = analyse(studio, "nod-yes", bins=200)
    assert found.tempo_source == "soundtrack" and len(found.waveform.times_s) == 200
    assert abs(found.beat.offset_s - 0.3) < 0.01
    assert found.beats_s[0] == pytest.approx(0.3, abs=0.01)
    assert np.diff(found.beats_s) == pytest.approx(0.6, abs=1e-3)


def test_a_given_tempo_and_offset_are_kept(studio: Studio) -> None:
    data = pcm_wav(click_track(100.0, 0.3, duration_s=4.0, rate_hz=RATE), RATE)
    done = import_sound(studio, "shake-no", "x.wav", data, tempo_bpm=100.0, offset_s=0.1)
    assert done.estimate is None
    assert done.soundtrack.to_dict() == {
        "file": "shake-no.wav",
        "offset_s": 0.1,
        "tempo_bpm": 100.0,
    }
    found = analyse(studio, "shake-no")
    # Beats in the motion's time: the sound's beat at 0.3 s is 0.2 s into the motion.
    assert found.beat_offset_s == pytest.approx(0.2, abs=0.01)


def test_noise_gets_no_tempo_and_a_failed_save_leaves_the_old_sound(studio: Studio) -> None:
    noise = np.random.default_rng(0).standard_normal(RATE * 4) * 0.1
    first = import_sound(studio, "nod-yes", "n.wav", pcm_wav(noise, RATE))
    assert first.soundtrack.tempo_bpm is None
    old = (studio.store.folder / "nod-yes.wav").read_bytes()
    with pytest.raises(StoreConflictError):
        import_sound(studio, "nod-yes", "b.wav", pcm_wav(SINE, RATE), base_sha256="0" * 64)
    assert (studio.store.folder / "nod-yes.wav").read_bytes() == old
    assert studio.store.get("nod-yes").sha256 == first.stored.sha256


def test_no_soundtrack_is_a_clear_error(studio: Studio) -> None:
    with pytest.raises(NoSoundError, match="has no soundtrack"):
        analyse(studio, "breathing-idle")
    with pytest.raises(SoundFormatError):
        import_sound(studio, "breathing-idle", "song.mp3", b"ID3\3\0\0")
    assert studio.store.get("breathing-idle").motion.soundtrack is None
    assert not list(studio.store.folder.glob("*.wav"))
