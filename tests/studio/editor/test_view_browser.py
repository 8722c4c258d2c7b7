"""The motion at the robot's scale in a real browser (Debian's chromium, Playwright): the first
view shows the path's colours without zooming, and the magnified gizmo moves a keyframe by the
unscaled amount."""

from __future__ import annotations

import io
from collections.abc import Iterator

import matplotlib.image
import numpy as np
import numpy.typing as npt
import pytest
from playwright.sync_api import Browser, Page

from studio.editor import Editor
from studio.editor.magnified import CENTRE_MM
from studio.editor.path import PALETTE
from studio.service import Studio
from tests.studio.editor.test_browser import TIMEOUT_MS, open_page, tab_of
from tests.studio.editor.test_browser import browser as browser  # the module's fixture
from tests.studio.patience import until
from tests.support.chromium import BROWSER_TESTS
from tests.support.servers import free_port

pytestmark = BROWSER_TESTS

MAGNIFIED_DRAWN_JS = """() => {
  const n = window.__viserSceneTree.getState()['/magnified/path'];
  return n && n.message && n.message.props.colors.length > 6;
}"""

LABEL_JS = """(text) => {
  const n = window.__viserSceneTree.getState()['/magnified/label'];
  return n && n.message && n.message.props.text === text;
}"""
"""Whether the magnified path's label, as the browser holds it, reads ``text``."""


def green_share(page: Page) -> float:
    """The share of the scene's pixels that are the path's green (lit and blended: green well
    above red and blue), from a screenshot of the canvas."""
    shot = page.locator("canvas").first.screenshot()
    pixels = (255 * matplotlib.image.imread(io.BytesIO(shot), format="png")[..., :3]).astype(int)
    greenness: npt.NDArray[np.int_] = pixels[..., 1] - np.maximum(pixels[..., 0], pixels[..., 2])
    return float((greenness > 40).mean())


@pytest.fixture
def circle(browser: Browser, studio: Studio) -> Iterator[tuple[Editor, Page]]:
    editor = Editor(studio, port=free_port(), motion="xy-circle")
    editor.start()
    try:
        page = open_page(browser, editor)
        page.wait_for_function(MAGNIFIED_DRAWN_JS)
        yield editor, page
        page.close()
    finally:
        editor.stop()


def test_the_first_view_of_xy_circle_shows_its_green_path_without_zooming(
    circle: tuple[Editor, Page],
) -> None:
    editor, page = circle
    tab = tab_of(editor)
    assert tab.magnified.factor > 1.0  # chosen from the motion's extent, and shown
    page.wait_for_function(LABEL_JS, arg=f"path ×{tab.magnified.factor:g} (auto)")
    # The magnified path is a ring around the head, over 0.4 % of the view (at half
    # resolution); at true scale the paths and the gaze's trace are under 0.2 %.
    until(lambda: green_share(page) > 0.004)
    magnified = green_share(page)
    at = page.locator("label", has_text="Magnify path").first
    page.locator(f'[id="{at.get_attribute("for")}"]').click()
    page.get_by_role("option", name="×1", exact=True).click()
    page.wait_for_function(LABEL_JS, arg="path ×1")
    until(lambda: green_share(page) < magnified / 2)


def test_the_magnified_gizmo_moves_the_keyframe_by_the_unscaled_amount(
    circle: tuple[Editor, Page],
) -> None:
    """A drag of the magnified path's gizmo by ``d`` moves the keyframe by ``d / factor``."""
    editor, page = circle
    tab = tab_of(editor)
    k = 10
    tab.inbox.post(lambda: tab.pick(k))
    tab.inbox.drain()
    before = tab.session.snapshot().motion.poses[k].copy()
    factor = tab.magnified.factor
    start = CENTRE_MM + factor * before[:3]
    page.wait_for_function(
        "(z) => Math.abs(window.__viserMutable.nodePoseData['/magnified/gizmo'].position[2]"
        " - z) < 1e-3",
        arg=float(start[2]),
        timeout=TIMEOUT_MS,
    )
    moved = start + np.array([0.0, 0.0, 4.0])
    for phase, at in (("start", start), ("update", moved), ("end", moved)):
        tab.drag(phase, (at - CENTRE_MM) / factor, None)
    until(lambda: not np.array_equal(tab.session.snapshot().motion.poses[k], before))
    until(lambda: not tab.session.snapshot().dragging)
    after = tab.session.snapshot().motion.poses[k]
    np.testing.assert_allclose(after[:3] - before[:3], [0.0, 0.0, 4.0 / factor], atol=1e-9)
    np.testing.assert_allclose(after[3:], before[3:], atol=1e-12)  # orientation kept


def test_pull_inside_brings_a_keyframe_dragged_out_back_green_with_the_margin(
    browser: Browser, editor: Editor, studio: Studio
) -> None:
    from engine.workspace import check
    from tests.studio.editor.test_browser import RED_NEAR_JS
    from tests.studio.editor.test_panel_browser import number_field, pick_keyframe

    page = open_page(browser, editor)
    try:
        tab = tab_of(editor)
        k = 3
        pick_keyframe(page, k)
        until(lambda: tab.selected == k)
        sample = round(float(tab.session.snapshot().motion.times_s[k]) * 500)
        red = [int(v) for v in PALETTE[2]]
        near = [sample - 40, sample + 40, *red]
        z = number_field(page, "z: up")
        z.fill("15")  # 15 mm up: far past the top stop
        z.press("Tab")
        page.wait_for_function(RED_NEAR_JS, arg=near)
        # the Keyframe folder's (the review's pulls every keyframe, once the review is done)
        page.get_by_role("button", name="Pull inside").last.click()
        page.get_by_role("button", name="Apply").click()
        # The preview shows the pulled path (green) while the dialog is open: wait for the
        # motion itself, then for its path.
        until(lambda: check(studio.geometry, tab.session.snapshot().motion.poses[k : k + 1])
              .margin[0] >= 0.3)  # fmt: skip
        page.wait_for_function(f"(a) => !({RED_NEAR_JS})(a)", arg=near)
        assert tab.session.snapshot().motion.poses[k, 2] < 15.0
    finally:
        page.close()
