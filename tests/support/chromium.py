"""Debian's chromium as Playwright drives it here: its path and the flags of a headless run.

Used by the browser tests, the editor's benchmark and the screenshot script. Never
`playwright install`: the browser comes from Debian's package (`make test` installs it).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from studio.editor import Editor

if TYPE_CHECKING:
    from playwright.sync_api import Browser

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
"""Headless with software WebGL, and nothing that would reach the network."""

BROWSER_TESTS = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not CHROMIUM.exists(),
        reason="needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium); "
        "never `playwright install`",
    ),
]
"""A browser test module's ``pytestmark``: marked, and skipped where chromium is missing."""


def without_environment_map(editor: Editor) -> None:
    """Light a started editor's scene without viser's environment map: chromium's software
    WebGL spends 15-20 s of a page's main thread preparing it on two cores (three editor tests
    took 82-88 s with it, 49-50 s without), and what the browser tests read is not lit."""
    editor.server.scene.configure_environment_map(None)


@contextlib.contextmanager
def launched(*extra_args: str) -> Iterator[Browser]:
    """Debian's chromium under Playwright, with `CHROMIUM_ARGS` and ``extra_args``; closed on
    the way out."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=str(CHROMIUM), args=[*CHROMIUM_ARGS, *extra_args]
        )
        try:
            yield browser
        finally:
            browser.close()
