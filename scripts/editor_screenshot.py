"""Take the editor's screenshot for the README: a library motion open, a keyframe selected, in
the first view (the magnified path shows its colours without zooming).

The editor runs on a temporary copy of the library (the screenshot never writes trajectories/),
Debian's headless chromium renders it (software WebGL), and the picture goes to
docs/img/editor.png. Run from the repository root:
``.venv/bin/python scripts/editor_screenshot.py [--motion dance] [--out docs/img/editor.png]``.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

from studio.editor import Editor
from studio.service import Studio
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--library", type=Path, default=Path("trajectories"))
    parser.add_argument("--motion", default="dance", help="the library motion to show")
    parser.add_argument("--keyframe", type=int, default=5, help="the keyframe to select")
    parser.add_argument("--out", type=Path, default=Path("docs/img/editor.png"))
    parser.add_argument("--size", default="1600x900", help="the window, in CSS pixels")
    args = parser.parse_args()
    width, height = (int(v) for v in str(args.size).split("x"))
    with tempfile.TemporaryDirectory() as folder:
        library = Path(folder) / "library"
        shutil.copytree(args.library, library)
        editor = Editor(Studio(library), port=0, motion=args.motion)
        editor.start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
                page = browser.new_page(viewport={"width": width, "height": height})
                page.set_default_timeout(60_000)
                page.goto(editor.url)
                page.get_by_role("button", name="Play", exact=True).wait_for()
                (tab,) = editor.tabs()
                tab.inbox.post(lambda: tab.pick(args.keyframe))
                page.get_by_text("Approved").first.wait_for()
                # The software-rendering notice would cover the scene's top-left corner.
                notice = page.get_by_text("Software WebGL rendering detected")
                if notice.count():
                    notice.locator("xpath=ancestor::div[@role='alert']").first.locator(
                        "button"
                    ).first.click()
                time.sleep(3.0)  # a few frames of software rendering after the last change
                args.out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out))
                browser.close()
        finally:
            editor.stop()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
