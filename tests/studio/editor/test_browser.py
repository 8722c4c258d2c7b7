"""The editor in a real browser: Debian's headless chromium (software WebGL) with Playwright.

Few and robust: each test waits on the page's DOM or on the scene state the browser holds
(``window.__viserSceneTree``, ``window.__viserMutable``), never on fixed sleeps, and renders at
half resolution (``?fixedDpr=0.5``) so that a loaded two-core machine keeps up.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterator

import matplotlib.image
import numpy as np
import numpy.typing as npt
import pytest
import viser.transforms as tf
from playwright.sync_api import Browser, Page

from studio.editor import Editor
from studio.editor.path import PALETTE
from studio.editor.session import Session
from studio.editor.tab import GIZMO_SCALE_MM, Tab
from studio.service import Studio
from tests.studio.patience import HANG_S, nodding, patient_robot, until
from tests.support.chromium import (
    BROWSER_TESTS,
    launched,
    without_environment_map,
)
from tests.support.servers import free_port

TIMEOUT_MS = round(1000 * HANG_S)
"""Every wait's bound: a hang, not a pace (software WebGL on a loaded two-core machine)."""

pytestmark = BROWSER_TESTS

RED_NEAR_JS = """([lo, hi, r, g, b]) => {
  const node = window.__viserSceneTree.getState()['/path'];
  if (!node || !node.message) return false;
  const c = node.message.props.colors;
  for (let i = lo * 6; i < Math.min(hi * 6, c.length); i += 3)
    if (c[i] === r && c[i + 1] === g && c[i + 2] === b) return true;
  return false;
}"""
"""Whether the path the browser holds has a red sample among segments [lo, hi)."""


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with launched() as browser:
        yield browser


def open_page(browser: Browser, editor: Editor) -> Page:
    """A tab of the editor, once its panel and its path are there (its scene lit without the
    environment map, which software WebGL takes seconds to prepare)."""
    without_environment_map(editor)
    page = browser.new_page(viewport={"width": 1280, "height": 720})
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(editor.url + "/?fixedDpr=0.5")
    page.get_by_role("button", name="Play", exact=True).wait_for()
    page.wait_for_function(
        "() => { const n = window.__viserSceneTree?.getState()['/path'];"
        " return n && n.message && n.message.props.colors.length > 6; }"
    )
    return page


@pytest.fixture
def page(browser: Browser, editor: Editor) -> Iterator[Page]:
    opened = open_page(browser, editor)
    yield opened
    opened.close()


def tab_of(editor: Editor) -> Tab:
    (tab,) = editor.tabs()
    return tab


def seek(page: Page, t_s: float) -> None:
    """Type a time into the timeline's box, as a person would."""
    label = page.locator("label", has_text="Time (s)").first
    slider = page.locator(f'[id="{label.get_attribute("for")}"]')
    box = slider.locator("xpath=../..").locator("input.mantine-NumberInput-input")
    box.fill(f"{t_s}")
    box.press("Enter")


def newer_than(session: Session, version: int) -> Callable[[], bool]:
    return lambda: session.snapshot().version != version


def project(tab: Tab, page: Page, point_mm: npt.ArrayLike) -> tuple[float, float]:
    """The page pixel of a scene point, from the camera the browser reports to the server
    (OpenCV convention: +z forward, +x right, +y down; ``fov`` is vertical)."""
    camera = tab.client.camera
    box = page.locator("canvas").first.bounding_box()
    assert box is not None
    R = tf.SO3(np.asarray(camera.wxyz)).as_matrix()
    q = R.T @ (np.asarray(point_mm, dtype=np.float64) - np.asarray(camera.position))
    focal = (box["height"] / 2) / np.tan(camera.fov / 2)
    return (
        box["x"] + box["width"] / 2 + focal * q[0] / q[2],
        box["y"] + box["height"] / 2 + focal * q[1] / q[2],
    )


def test_the_page_loads_and_the_robot_renders(page: Page) -> None:
    canvas = page.locator("canvas").first
    pixels = matplotlib.image.imread(io.BytesIO(canvas.screenshot()), format="png")[..., :3]
    background = np.median(pixels.reshape(-1, 3), axis=0)
    drawn = np.abs(pixels - background).sum(axis=-1) > 0.1
    # The two robots and the floor cover a good part of the view; a blank canvas has nothing.
    assert drawn.mean() > 0.05
    assert len(np.unique((pixels * 15).astype(int).reshape(-1, 3), axis=0)) > 20


def test_an_added_keyframe_dragged_out_turns_red_then_green_and_undo_restores(
    page: Page, editor: Editor, studio: Studio
) -> None:
    before = studio.store.get("nod-yes")
    tab = tab_of(editor)
    seek(page, 1.0)
    page.get_by_role("button", name="Add at playhead").click()
    page.get_by_text("8 keyframes").wait_for()
    position = np.asarray(tab.gizmo.position, dtype=np.float64)
    page.wait_for_function(
        "(z) => Math.abs(window.__viserMutable.nodePoseData['/gizmo'].position[2] - z) < 1e-6",
        arg=float(position[2]),
    )
    # The gizmo's z arrow, three quarters up; 15 mm higher is far past the top stop.
    up = tf.SO3(np.asarray(tab.gizmo.wxyz)).apply(np.array([0.0, 0.0, 1.0]))  # its own z
    grab = project(tab, page, position + 0.75 * GIZMO_SCALE_MM * up)
    high = project(tab, page, position + (0.75 * GIZMO_SCALE_MM + 15.0) * up)
    red, k = [int(v) for v in PALETTE[2]], 500  # the new keyframe's sample, at 1.0 s
    near = [k - 60, k + 60, *red]
    page.mouse.move(*grab)
    page.mouse.down()
    for i in range(1, 11):
        page.mouse.move(
            grab[0] + (high[0] - grab[0]) * i / 10, grab[1] + (high[1] - grab[1]) * i / 10
        )
        page.wait_for_timeout(50)  # pointer pacing for the gizmo, not a wait for state
    page.wait_for_function(RED_NEAR_JS, arg=near)
    for i in range(1, 11):
        page.mouse.move(
            high[0] + (grab[0] - high[0]) * i / 10, high[1] + (grab[1] - high[1]) * i / 10
        )
        page.wait_for_timeout(50)
    page.mouse.up()
    page.wait_for_function(f"(a) => !({RED_NEAR_JS})(a)", arg=near)
    session, undo = tab.session, page.get_by_role("button", name="Undo")
    while len(session.snapshot().motion.times_s) != 7:  # the move (if any), then the add
        changed = newer_than(session, session.snapshot().version)
        undo.click()
        until(changed)
    page.get_by_text("7 keyframes").wait_for()
    page.get_by_text("saved in the library").wait_for()
    assert studio.store.get("nod-yes").sha256 == before.sha256


def test_play_animates_the_robot(page: Page, editor: Editor) -> None:
    ring = "() => JSON.stringify(window.__viserMutable.nodePoseData['/robot/ring'].position)"
    # Looping, playback never reaches the end, however far a slow renderer lags behind it.
    page.get_by_label("Loop").check()
    until(lambda: tab_of(editor).loop)
    start = page.evaluate(ring)
    page.get_by_role("button", name="Play", exact=True).click()
    page.get_by_role("button", name="Pause").wait_for()
    page.wait_for_function(f"(s) => ({ring})() !== s", arg=start)
    moved = page.evaluate(ring)
    page.wait_for_function(f"(s) => ({ring})() !== s", arg=moved)


def test_a_second_tab_sees_an_edit_made_in_the_first(
    browser: Browser, editor: Editor, page: Page
) -> None:
    second = open_page(browser, editor)
    try:
        seek(page, 1.5)
        page.get_by_role("button", name="Add at playhead").click()
        second.get_by_text("8 keyframes").wait_for()
    finally:
        second.close()


def test_a_motion_pushed_to_the_twin_shows_it_playing(browser: Browser, studio: Studio) -> None:
    from studio.editor_robot import EditorRobot

    # Not a lost-link test nor a watchdog test: a patient link and twin survive chromium
    # rendering on the other core.
    robot = patient_robot(studio)
    robot.start()
    # 15 s of nods: still playing when a page that renders slowly shows what plays.
    studio.save("nodding", nodding(10), origin="test")
    editor = Editor(studio, port=free_port(), robot=EditorRobot(robot), motion="nodding")
    editor.start()
    try:
        page = open_page(browser, editor)
        page.get_by_text("Connected to twin").wait_for()
        page.get_by_role("button", name="Play on robot").click()
        page.get_by_text("playing nodding").wait_for()
        page.close()
    finally:
        editor.stop()
        robot.close()
