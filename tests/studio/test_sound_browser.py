"""A soundtrack in a real browser (Debian's chromium): its waveform and beats, snapping, playback.

A 120 BPM click track is imported through the real service; then the curve editor's page shows
its waveform under the curves and snaps a dragged key onto a beat, plays the sound in step with
the playhead (or says the browser refused it), and the 3D editor's Sound folder draws the
waveform and snaps the keys. The tests wait on the state the pages and the library report,
never on the clock.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import numpy.typing as npt
import pytest
from playwright.sync_api import Browser, Locator, Page
from scipy.io import wavfile

from studio.api import create_app
from studio.editor import Editor
from studio.service import Studio
from studio.wiring import build_studio
from tests.studio import http
from tests.studio.api.conftest import library_copy
from tests.studio.editor.test_browser import open_page
from tests.studio.patience import HANG_S, until
from tests.support.chromium import BROWSER_TESTS, launched
from tests.support.servers import free_port, serve
from tests.support.sound import click_track

TIMEOUT_MS = round(1000 * HANG_S)
"""Every wait's bound: a hang, not a pace (chromium renders in software)."""
TEMPO_BPM, FIRST_BEAT_S, RATE_HZ = 120.0, 0.25, 8000
"""The click track: beats at 0.25, 0.75, 1.25 ... s of the sound."""
OFFSET_S = 0.02
"""nod-yes starts this far into the sound: its beats are at 0.23, 0.73 ... s of the motion, and
its key 1 (0.3 s) is 0.07 s after the first, within a quarter beat."""
AUTOPLAY = "--autoplay-policy=document-user-activation-required"
"""Chrome's own policy, pinned: a page may start a sound only after the user did something."""
WAVEFORM_EDITOR_RGB = (0x7C, 0x8D, 0xA6)
"""The Sound folder's waveform stroke (`studio.editor.sound_panel`)."""

pytestmark = BROWSER_TESTS

SOUND_JS = "() => { const s = window.__curves && window.__curves.state();"
SOUND_JS += " return s && s.settled && s.sound.loaded && s.sound.columns > 0; }"
SETTLED_JS = "() => window.__curves.state().settled"


@dataclass
class Served:
    url: str
    studio: Studio
    analysis: dict[str, Any]
    """The service's analysis of the imported sound."""


def click_wav(seconds: float = 4.0) -> bytes:
    """The click track as a 16-bit PCM WAV file (64 kB for 4 s)."""
    samples = click_track(TEMPO_BPM, FIRST_BEAT_S, duration_s=seconds, rate_hz=RATE_HZ, noise=0.02)
    buffer = io.BytesIO()
    wavfile.write(buffer, RATE_HZ, np.round(samples * 32767).astype(np.int16))
    return buffer.getvalue()


@pytest.fixture
def served(tmp_path: Path) -> Iterator[Served]:
    """The service on a copy of the library, nod-yes with the click track imported over HTTP
    at `OFFSET_S` (its tempo estimated)."""
    studio = build_studio(library_copy(tmp_path / "library"), table="none").studio
    with serve(create_app(studio)) as url:
        sound = f"{url}/api/motions/nod-yes/soundtrack"
        answer = http.post(sound, content=click_wav(), headers={"content-type": "audio/wav"},
                           params={"offset_s": OFFSET_S})  # fmt: skip
        assert answer.status_code == 200, answer.text
        assert answer.json()["soundtrack"]["tempo_bpm"] == pytest.approx(TEMPO_BPM, abs=0.5)
        yield Served(url, studio, http.get(f"{sound}/analysis").json())


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with launched(AUTOPLAY) as browser:
        yield browser


def open_curves(browser: Browser, url: str) -> Page:
    """The curve editor on nod-yes, once its samples and its sound's waveform are drawn."""
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(f"{url}/curves?motion=nod-yes")
    page.wait_for_function(SOUND_JS)
    return page


def state(page: Page) -> dict[str, Any]:
    found: dict[str, Any] = page.evaluate("() => window.__curves.state()")
    return found


def pixels(png: bytes) -> npt.NDArray[np.int64]:
    """A screenshot's pixels, (H, W, 3) in 0..255."""
    image = matplotlib.image.imread(io.BytesIO(png), format="png")[..., :3]
    return np.round(np.asarray(image) * 255).astype(np.int64)


def near(png: bytes, rgb: tuple[int, int, int], tolerance: int = 24) -> npt.NDArray[np.bool_]:
    """Which pixels of the screenshot are within ``tolerance`` of ``rgb`` in every channel."""
    found: npt.NDArray[np.bool_] = np.abs(pixels(png) - np.array(rgb)).max(axis=-1) <= tolerance
    return found


def coloured(png: bytes, rgb: tuple[int, int, int], tolerance: int = 24) -> int:
    """How many pixels of the screenshot are near ``rgb``."""
    return int(near(png, rgb, tolerance).sum())


def column_heights(png: bytes, rgb: tuple[int, int, int]) -> npt.NDArray[np.int64]:
    """How many pixels of each column of the screenshot are near ``rgb``."""
    return np.asarray(near(png, rgb).sum(axis=0), dtype=np.int64)


def hex_rgb(colour: str) -> tuple[int, int, int]:
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16)


def nearest_beat(times: list[float], t: float) -> float:
    return min(times, key=lambda beat: abs(beat - t))


def test_the_curves_page_shows_the_waveform_and_the_beat_grid(
    browser: Browser, served: Served
) -> None:
    page = open_curves(browser, served.url)
    try:
        shown = state(page)
        assert shown["sound"]["tempo"] == pytest.approx(served.analysis["tempo_bpm"])
        box = page.evaluate("() => window.__curves.waveformBox()")
        strip = page.screenshot(clip=box)
        assert coloured(strip, hex_rgb(shown["sound"]["colour"])) > 200
        beats = page.evaluate("() => window.__curves.beats()")
        expected = [t for t in served.analysis["beats_s"] if t <= 2.56]
        assert beats == pytest.approx(expected, abs=1e-5)
        assert beats[0] == pytest.approx(FIRST_BEAT_S - OFFSET_S, abs=0.01)
        # The clicks stand out of the noise where the beats are: the sound in the motion's time.
        height = column_heights(strip, hex_rgb(shown["sound"]["colour"]))
        spikes = np.flatnonzero(height > 0.6 * height.max())
        beat_x = [page.evaluate(f"() => window.__curves.screenPosition({t}, null, 0).x") - box["x"]
                  for t in beats]  # fmt: skip
        assert len(spikes) > 0
        assert all(min(abs(x - b) for b in beat_x) < 4 for x in spikes), (spikes, beat_x)
    finally:
        page.close()


def test_a_key_dragged_near_a_beat_snaps_onto_it(browser: Browser, served: Served) -> None:
    page = open_curves(browser, served.url)
    try:
        beat = nearest_beat(served.analysis["beats_s"], 0.3)
        start = page.evaluate("() => window.__curves.keyScreenPosition(1, null)")
        near = page.evaluate(f"() => window.__curves.screenPosition({beat + 0.012}, null, 0)")
        page.mouse.move(start["x"], start["y"])
        page.mouse.down()
        for i in range(1, 9):  # in steps, as a hand would
            page.mouse.move(start["x"] + (near["x"] - start["x"]) * i / 8, start["y"])
        page.mouse.up()
        page.wait_for_function(SETTLED_JS)
        saved = http.get(f"{served.url}/api/motions/nod-yes").json()["keyframes"]
        assert saved[1]["t_s"] == pytest.approx(beat, abs=1e-4)
        assert saved[1]["t_s"] != pytest.approx(0.3, abs=0.01)  # it moved
    finally:
        page.close()


SEND_BACK_JS = """() => {
  const s = window.__curves.state();
  if (!(s.playing && s.audio === 'playing' && s.playhead > 0.5)) return false;
  document.getElementById('sound').currentTime = 0.1;
  return true;
}"""
"""Once the sound plays and the playhead is past 0.5 s, move the sound back to 0.1 s."""


def test_play_runs_the_playhead_with_the_sound(browser: Browser, served: Served) -> None:
    page = open_curves(browser, served.url)
    try:
        page.get_by_role("button", name="Play").click()  # a click: the browser lets it sound
        # The sound sent back to 0.1 s (the motion's 0.08 s): a clock would never go back.
        page.wait_for_function(SEND_BACK_JS)
        page.wait_for_function(
            "() => { const s = window.__curves.state(); return s.playing && s.playhead < 0.45; }"
        )
        page.keyboard.press("Space")
        page.wait_for_function("() => !window.__curves.state().playing")
        assert state(page)["audio"] == "paused"
    finally:
        page.close()


REFUSED_PLAY_JS = """
const tryPlay = setInterval(() => {
  const hook = window.__curves, s = hook && hook.state();
  if (!s || !s.keyframes) return;
  clearInterval(tryPlay);
  hook.play();
  const watch = setInterval(() => {
    const now = hook.state();
    if (now.audio === "starting") return;
    clearInterval(watch);
    console.log(`audio ${now.audio}, playing ${now.playing}: ${now.status}`);
  }, 20);
}, 10);
"""
"""Play as soon as the motion is there, before any click, and log what became of the sound.
Nothing may evaluate in the page before: Playwright's evaluations count as a user's gesture."""


def test_a_refused_autoplay_is_said_and_the_playhead_still_runs(
    browser: Browser, served: Served
) -> None:
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(TIMEOUT_MS)
    page.add_init_script(REFUSED_PLAY_JS)
    try:
        with page.expect_console_message(lambda m: m.text.startswith("audio ")) as message:
            page.goto(f"{served.url}/curves?motion=nod-yes")
        said = message.value.text
        assert said.startswith("audio refused, playing true: ") and "autoplay" in said
        assert "autoplay" in page.locator("#status").inner_text()
        page.wait_for_function("() => window.__curves.state().playhead > 0.3")  # on the clock
    finally:
        page.close()


def sound_folder(page: Page) -> Locator:
    """The innermost element holding both the Upload WAV button and a plot: the Sound folder
    (the review's charts are plots too)."""
    upload = page.get_by_role("button", name="Upload WAV")
    return page.locator("div").filter(has=upload).filter(has=page.locator(".uplot")).last


def _times(studio: Studio) -> npt.NDArray[np.float64]:
    return np.asarray(studio.store.get("nod-yes").motion.times_s, dtype=np.float64)


def test_the_editors_sound_folder_draws_the_waveform_and_snaps_keys(
    browser: Browser, served: Served
) -> None:
    editor = Editor(served.studio, port=free_port(), motion="nod-yes", api_url=served.url)
    editor.start()
    try:
        page = open_page(browser, editor)
        page.get_by_text("Sound", exact=True).click()
        plot = sound_folder(page).locator(".uplot canvas").first
        plot.wait_for()
        until(lambda: coloured(plot.screenshot(), WAVEFORM_EDITOR_RGB, 16) > 100)
        before = _times(served.studio)
        page.get_by_role("button", name="Snap keys to beats").click()
        until(lambda: not np.array_equal(_times(served.studio), before))
        beats = served.analysis["beats_s"]
        after = _times(served.studio)
        on_beat = [abs(t - nearest_beat(beats, t)) < 1e-4 for t in after]
        assert on_beat[1]  # 0.3 s: 0.07 s from the beat at 0.23 s, within a quarter beat
        assert all(on or t == t0 for on, t, t0 in zip(on_beat, after, before, strict=True))
        page.close()
    finally:
        editor.stop()
