"""The editor's panels in a real browser (Debian's chromium, Playwright): the keyframe fields
always show the motion, and the robot panel follows the link however it changed."""

from __future__ import annotations

import functools
import math
import os
import signal
from collections.abc import Iterator

import pytest
from playwright.sync_api import Browser, Locator, Page

from studio.editor import Editor
from studio.editor.tab import Tab
from studio.robot.control import RobotControl
from studio.service import Studio
from tests.studio.editor.test_browser import TIMEOUT_MS, open_page, tab_of
from tests.studio.editor.test_browser import browser as browser  # the module's fixture
from tests.studio.patience import patient_robot, until
from tests.support.chromium import BROWSER_TESTS
from tests.support.servers import free_port

pytestmark = BROWSER_TESTS


@pytest.fixture
def page(browser: Browser, editor: Editor) -> Iterator[Page]:
    opened = open_page(browser, editor)
    yield opened
    opened.close()


def number_field(page: Page, label: str) -> Locator:
    """The input of the number field labelled ``label`` (viser labels it with ``for``)."""
    at = page.locator("label", has_text=label).first
    return page.locator(f'[id="{at.get_attribute("for")}"]')


def pick_keyframe(page: Page, k: int) -> None:
    """Choose keyframe ``k`` in the Keyframe folder's list, as a person would."""
    page.locator("label", has_text="Keyframe").first.wait_for()
    box = number_field(page, "Keyframe")
    box.click()
    page.get_by_role("option", name=f"{k} · ", exact=False).first.click()


def test_a_value_typed_right_after_picking_a_keyframe_stays_shown(
    page: Page, editor: Editor
) -> None:
    """Typed before the pick's values reach the page, an edit used to reach the motion while
    the field snapped back to the old value, and retyping that value did nothing. Whatever the
    race gives (the typed value, or the picked keyframe's if the page replaced the text before
    sending it), the field must come to show what the motion holds; then a value typed at
    leisure must reach both."""
    tab = tab_of(editor)
    yaw = number_field(page, "yaw: turn left")
    shows = "([id, v]) => Math.abs(parseFloat(document.getElementById(id).value) - v) < 1e-6"
    for k, typed in ((2, 13.0), (4, -9.0), (1, 7.5), (5, 3.0)):
        pick_keyframe(page, k)
        yaw.fill(f"{typed}")  # at once: the pick's update is still on its way
        yaw.press("Tab")
        until(functools.partial(_selected, tab, k))
        tab.inbox.drain()
        page.wait_for_function(shows, arg=[yaw.get_attribute("id"), _yaw_deg(tab, k)])
        again = typed + 1.0
        yaw.fill(f"{again}")
        yaw.press("Tab")
        until(functools.partial(_yaw_is, tab, k, again))
        page.wait_for_function(shows, arg=[yaw.get_attribute("id"), again])


def _yaw_deg(tab: Tab, k: int) -> float:
    return math.degrees(float(tab.session.snapshot().motion.poses[k, 5]))


def _yaw_is(tab: Tab, k: int, value_deg: float) -> bool:
    return abs(_yaw_deg(tab, k) - value_deg) < 1e-6


def _selected(tab: Tab, k: int) -> bool:
    return tab.selected == k


def _played(robot: RobotControl) -> bool:
    run = robot.status().run
    return run is not None and run.outcome is not None


def test_the_robot_panel_follows_a_reconnect_after_the_link_was_lost(
    browser: Browser, studio: Studio
) -> None:
    """The robot process dies (no event says so: its telemetry just stops); a page opened then
    says the link is lost, and Connect must bring the panel back to connected, with Play on
    robot enabled for an approved, saved motion, without a reload."""
    from studio.editor_robot import EditorRobot

    robot = patient_robot(studio)
    robot.start()
    editor = Editor(studio, port=free_port(), robot=EditorRobot(robot), motion="nod-yes")
    editor.start()
    try:
        page = open_page(browser, editor)
        page.get_by_text("Connected to twin").wait_for()
        pid = robot.pid
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        until(lambda: not robot.status().connected)
        page.get_by_text("Lost").first.wait_for()
        page.get_by_role("button", name="Connect").click()
        page.get_by_text("Connected to twin").wait_for()
        page.wait_for_function(
            "() => { const b = [...document.querySelectorAll('button')]"
            ".find((e) => e.textContent.includes('Play on robot'));"
            " return b && !b.disabled; }",
            timeout=TIMEOUT_MS,
        )
        page.close()
    finally:
        editor.stop()
        robot.close()


def test_export_downloads_the_file_on_one_click(page: Page) -> None:
    page.get_by_text("Library", exact=True).click()
    with page.expect_download(timeout=TIMEOUT_MS) as download:
        page.get_by_role("button", name="Export").click()
    assert download.value.suggested_filename == "nod-yes.json"


def test_the_timeline_is_marked_in_seconds(page: Page) -> None:
    """nod-yes lasts 2.56 s: ticks every half second, labelled in seconds, not keyframe
    indices under a slider that says "Time (s)"."""
    for label in ("0 s", "1 s", "2 s", "2.5 s"):
        page.get_by_text(label, exact=True).first.wait_for()


def test_the_keyboard_plays_undoes_deletes_and_steps(page: Page, editor: Editor) -> None:
    tab = tab_of(editor)
    session = tab.session
    count = len(session.snapshot().motion.times_s)
    page.locator("body").focus()  # the keys go to the page, not to a field
    page.keyboard.press("ArrowRight")
    until(functools.partial(_selected, tab, 1))
    page.keyboard.press("Delete")
    until(lambda: len(session.snapshot().motion.times_s) == count - 1)
    page.keyboard.press("Control+z")
    until(lambda: len(session.snapshot().motion.times_s) == count)
    page.keyboard.press("Control+Shift+z")
    until(lambda: len(session.snapshot().motion.times_s) == count - 1)
    page.keyboard.press("Space")
    until(lambda: tab.playing)
    page.keyboard.press("Space")
    until(lambda: not tab.playing)


def test_a_play_on_the_robot_moves_the_editors_robot_and_leaves_no_measured_robot_after(
    browser: Browser, studio: Studio
) -> None:
    from studio.editor_robot import EditorRobot

    robot = patient_robot(studio)
    robot.start()
    editor = Editor(studio, port=free_port(), robot=EditorRobot(robot), motion="nod-yes")
    editor.start()
    visible = "() => window.__viserSceneTree.getState()['/measured']?.visibility"
    try:
        page = open_page(browser, editor)
        page.get_by_text("Connected to twin").wait_for()
        tab = tab_of(editor)
        page.get_by_role("button", name="Play on robot").click()
        until(lambda: tab.playhead_s > 0.2)  # the editor's robot follows the robot's play
        page.wait_for_function(f"() => ({visible})() === true")
        until(functools.partial(_played, robot))
        page.wait_for_function(f"() => ({visible})() === false")
        page.close()
    finally:
        editor.stop()
        robot.close()
