"""The pictures of docs/editor.md: the magnified path, the Sound folder, the Pull inside dialog."""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from PIL import Image, ImageChops
from playwright.sync_api import Browser, FloatRect, Locator, Page, sync_playwright

from studio import soundtrack
from studio.editor import Editor
from studio.editor.edits import set_component
from studio.editor.tab import Tab
from studio.service import Studio
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS
from tests.support.sound import click_track, pcm_wav

EPILOG = """Like scripts/editor_screenshot.py: the editor runs on a temporary copy of the library
(nothing writes trajectories/), Debian's headless chromium renders it (software WebGL), and each
picture is written as a palette PNG of at most 150 KB. The curve editor's picture,
docs/images/curves.png, is retaken by its browser test (IXI_CURVES_SCREENSHOT=1)."""
MAX_BYTES = 150_000
"""The largest picture written: a docs page should stay light."""
SETTLE_S = 3.0
"""A few frames of software rendering after the last change, before the picture is taken."""
TIMEOUT_MS = 120_000
"""Every wait's bound: a hang, not a pace."""
PATH_DRAWN_JS = """() => { const n = window.__viserSceneTree?.getState()['/path'];
  return n && n.message && n.message.props.colors.length > 6; }"""
LABEL_JS = """(text) => { const n = window.__viserSceneTree.getState()['/magnified/label'];
  return n && n.message && n.message.props.text === text; }"""
"""Whether the magnified path's label over the head, as the browser holds it, reads ``text``."""

Shot = Callable[[Browser, Path, Path], None]
"""Draws one picture: the browser, a library copy to edit, the file to write."""


@contextlib.contextmanager
def editor_on(library: Path, motion: str) -> Iterator[Editor]:
    """An editor on ``library`` showing ``motion``, stopped afterwards."""
    editor = Editor(Studio(library), port=0, motion=motion)
    editor.start()
    try:
        yield editor
    finally:
        editor.stop()


def open_tab(browser: Browser, editor: Editor, width: int, height: int) -> tuple[Page, Tab]:
    """A tab of ``editor`` once its panel and path are drawn, and the server's side of it."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(editor.url)
    page.get_by_role("button", name="Play", exact=True).wait_for()
    page.wait_for_function(PATH_DRAWN_JS)
    # The software-rendering notice would cover the scene's top-left corner.
    notice = page.get_by_text("Software WebGL rendering detected")
    if notice.count():
        notice.locator("xpath=ancestor::div[@role='alert']").first.locator("button").first.click()
    (tab,) = editor.tabs()
    return page, tab


def folder(page: Page, label: str) -> None:
    """Open the right panel's folder ``label`` (it starts closed)."""
    page.get_by_text(label, exact=True).first.click()


def trimmed(png: bytes, margin_px: int = 16) -> bytes:
    """``png`` cut to what is drawn on its background (its top-left pixel's colour), with a
    margin: the first view leaves empty sky over the head."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    background = Image.new("RGB", image.size, image.getpixel((0, 0)))
    box = ImageChops.difference(image, background).point(lambda v: 255 if v > 12 else 0).getbbox()
    if box is None:
        return png
    left, top, right, bottom = box
    cut = (max(0, left - margin_px), max(0, top - margin_px),
           min(image.width, right + margin_px), min(image.height, bottom + margin_px))  # fmt: skip
    buffer = io.BytesIO()
    image.crop(cut).save(buffer, format="PNG")
    return buffer.getvalue()


def save_small(png: bytes, out: Path) -> None:
    """``png`` as a palette PNG of at most `MAX_BYTES`: fewer colours until it fits, then a
    smaller picture (text stays sharp longer with fewer colours than with fewer pixels)."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    for colours in (256, 128, 64, 32):
        data = _palette_png(image, colours)
        if len(data) <= MAX_BYTES:
            break
    while len(data) > MAX_BYTES:
        smaller = (image.width * 4 // 5, image.height * 4 // 5)
        image = image.resize(smaller, Image.Resampling.LANCZOS)
        data = _palette_png(image, 64)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    print(f"wrote {out} ({image.width}x{image.height}, {len(data) // 1000} KB)")


def _palette_png(image: Image.Image, colours: int) -> bytes:
    buffer = io.BytesIO()
    image.quantize(colors=colours, method=Image.Quantize.MEDIANCUT).save(
        buffer, format="PNG", optimize=True
    )
    return buffer.getvalue()


def shoot_magnified(browser: Browser, library: Path, out: Path) -> None:
    """xy-circle in the first view: its 7.6 mm circle, magnified ×4, rings the head in green."""
    with editor_on(library, "xy-circle") as editor:
        page, tab = open_tab(browser, editor, 1600, 760)
        page.wait_for_function(LABEL_JS, arg=f"path ×{tab.magnified.factor:g} (auto)")
        time.sleep(SETTLE_S)
        save_small(trimmed(page.locator("canvas").first.screenshot()), out)
        page.close()


def shoot_sound(browser: Browser, library: Path, out: Path) -> None:
    """happy-bounce with a 100 BPM click track: the Sound folder's tempo, waveform and beats."""
    studio = Studio(library)
    clicks = click_track(100.0, 0.2, duration_s=3.0, accents=(1.0, 0.5, 0.7, 0.5))
    wav = pcm_wav(clicks, 22050)
    soundtrack.import_sound(studio, "happy-bounce", "beat.wav", wav, tempo_bpm=100.0, offset_s=0.2)
    with editor_on(library, "happy-bounce") as editor:
        page, _ = open_tab(browser, editor, 1280, 900)
        folder(page, "Sound")
        page.get_by_text("BPM (from the motion").first.wait_for()
        snap = page.get_by_role("button", name="Snap keys to beats")
        # The line under the button in view, so that the whole folder is.
        page.get_by_text("no player").first.scroll_into_view_if_needed()
        time.sleep(SETTLE_S)
        save_small(page.screenshot(clip=between(page.get_by_text("Sound", exact=True), snap)), out)
        page.close()


def between(top: Locator, bottom: Locator, margin_px: float = 6.0) -> FloatRect:
    """The page's rectangle from ``top``'s top to ``bottom``'s foot, as wide as both."""
    a, b = top.first.bounding_box(), bottom.first.bounding_box()
    assert a is not None and b is not None
    left, right = min(a["x"], b["x"]) - margin_px, max(a["x"] + a["width"], b["x"] + b["width"])
    return {"x": left, "y": a["y"] - margin_px, "width": right + margin_px - left,
            "height": b["y"] + b["height"] + 2 * margin_px - a["y"]}  # fmt: skip


def shoot_pull_inside(browser: Browser, library: Path, out: Path) -> None:
    """nod-yes with keyframe 3 raised 15 mm: the dialog of its pull, the pulled path behind."""
    with editor_on(library, "nod-yes") as editor:
        page, tab = open_tab(browser, editor, 1280, 720)
        tab.session.apply(lambda m: set_component(m, 3, 2, 15.0), "set pose of keyframe 3")
        tab.inbox.post(lambda: tab.pick(3))
        tab.inbox.drain()
        page.get_by_text("✗ Not approved").first.wait_for()
        page.get_by_role("button", name="Pull inside").last.click()  # the Keyframe folder's
        page.get_by_role("dialog").get_by_text("moves").first.wait_for()
        time.sleep(SETTLE_S)
        save_small(page.screenshot(), out)
        page.close()


SHOTS: dict[str, tuple[Shot, str]] = {
    "magnified": (shoot_magnified, "editor-magnified.png"),
    "sound": (shoot_sound, "editor-sound.png"),
    "pull-inside": (shoot_pull_inside, "editor-pull-inside.png"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, epilog=EPILOG)
    parser.add_argument("--library", type=Path, default=Path("trajectories"))
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--only", choices=sorted(SHOTS), action="append", help="repeatable")
    args = parser.parse_args()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        for name in args.only or SHOTS:
            shoot, file = SHOTS[name]
            with tempfile.TemporaryDirectory() as temporary:
                library = Path(temporary) / "library"
                shutil.copytree(args.library, library)
                shoot(browser, library, args.out / file)
        browser.close()


if __name__ == "__main__":
    main()
