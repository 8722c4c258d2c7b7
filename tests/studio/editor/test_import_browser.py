"""ixi-motion/1 files imported through the editor's Library folder in chromium, saved as /2."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import Browser, Page

from engine.motion import CONTROL_RATE_HZ, Motion
from studio.editor import Editor
from studio.editor.path import segments
from studio.service import Studio
from tests.studio.editor.test_browser import browser as browser  # the module's fixture
from tests.studio.editor.test_browser import open_page, tab_of
from tests.studio.patience import until
from tests.support.chromium import BROWSER_TESTS

pytestmark = BROWSER_TESTS

VERSION_1 = Path(__file__).resolve().parents[1] / "library_v1"
"""The library's motions as they were approved under ``ixi-motion/1``."""

PATH_IS_JS = """(expected) => { const n = window.__viserSceneTree.getState()['/path'];
  if (!n || !n.message) return false;
  const points = n.message.props.points;
  if (points.length !== expected.length) return false;
  return points.every((v, i) => Math.abs(v - expected[i]) < 1e-4); }"""
"""Whether the path the browser holds is ``expected`` (`drawn_path`), to float32's precision."""


@pytest.fixture
def page(browser: Browser, editor: Editor) -> Iterator[Page]:
    opened = open_page(browser, editor)
    yield opened
    opened.close()


def upload(page: Page, file: Path) -> None:
    """Choose ``file`` for the Library folder's Import button, as its file dialog would."""
    button = page.get_by_role("button", name="Import", exact=True)
    if not button.is_visible():
        page.get_by_text("Library", exact=True).click()  # the folder opens
    button.wait_for()
    page.locator(f'[id="file_upload_{button.get_attribute("id")}"]').set_input_files(file)


def drawn_path(motion: Motion) -> list[float]:
    """The points of ``motion``'s path as the editor hands them to the browser, flat."""
    _, poses = motion.sample(CONTROL_RATE_HZ)
    return [float(v) for v in segments(poses).reshape(-1)]


def samples(document: dict[str, Any]) -> np.ndarray[Any, np.dtype[np.float64]]:
    """The motion's poses at 500 Hz, as the engine reads the file's object."""
    _, poses = Motion.from_dict(document).sample(CONTROL_RATE_HZ)
    return poses


def test_ixi_motion_1_files_open_and_are_saved_as_2_with_the_same_samples(
    page: Page, editor: Editor, studio: Studio
) -> None:
    kept = studio.store.get("nod-yes").sha256
    imported(page, editor, studio, "curious-tilt.json", "curious-tilt")
    imported(page, editor, studio, "nod-yes.json", "nod-yes-2")  # the name is taken
    assert studio.store.get("nod-yes").sha256 == kept  # and the motion there kept


def imported(page: Page, editor: Editor, studio: Studio, file: str, name: str) -> None:
    """Import the /1 file ``file``; check that the tab shows it as ``name`` and the library
    holds it as /2 with the same samples."""
    old = json.loads((VERSION_1 / file).read_text("utf-8"))
    assert old["format"] == "ixi-motion/1"
    upload(page, VERSION_1 / file)
    tab = tab_of(editor)
    until(lambda: tab.session.name == name)
    page.get_by_text(name, exact=True).first.wait_for()  # the header's name
    page.wait_for_function(PATH_IS_JS, arg=drawn_path(Motion.from_dict(old)))  # its path
    expected = samples(old)
    saved = json.loads(studio.store.path(name).read_text("utf-8"))
    assert saved["format"] == "ixi-motion/2"
    assert saved["name"] == name
    np.testing.assert_allclose(samples(saved), expected, rtol=0, atol=1e-9)
    _, stored = studio.store.get(name).motion.sample(CONTROL_RATE_HZ)
    np.testing.assert_allclose(stored, expected, rtol=0, atol=1e-9)
