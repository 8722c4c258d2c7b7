"""The review panel's words in a real browser (Debian's headless chromium, Playwright): "Approved
with N warnings" for a motion with warnings, and the keyframe an infeasible motion is worst at,
with "Make feasible" offering no Accept where the retime does not help."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from playwright.sync_api import Browser, Page

from engine.motion import Motion
from studio.editor import Editor
from studio.service import Studio
from tests.studio.patience import HANG_S
from tests.support.chromium import (
    BROWSER_TESTS,
    launched,
    without_environment_map,
)
from tests.support.servers import free_port

TIMEOUT_MS = round(1000 * HANG_S)
"""Every wait's bound: a hang, not a pace (software WebGL on a loaded two-core machine)."""

pytestmark = BROWSER_TESTS


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with launched() as browser:
        yield browser


@pytest.fixture
def open_motion(browser: Browser, studio: Studio) -> Iterator[Callable[[str, Motion], Page]]:
    """Save a motion under a name and open a tab of an editor started on it."""
    editors: list[Editor] = []
    pages: list[Page] = []

    def opened(name: str, motion: Motion) -> Page:
        studio.save(name, motion, base_sha256="", origin="test")
        editor = Editor(studio, port=free_port(), motion=name)
        editor.start()
        without_environment_map(editor)
        editors.append(editor)
        page = browser.new_page(viewport={"width": 1280, "height": 720})
        pages.append(page)
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(editor.url + "/?fixedDpr=0.5")
        page.get_by_role("button", name="Play", exact=True).wait_for()
        return page

    yield opened
    for page in pages:
        page.close()
    for editor in editors:
        editor.stop()


def test_a_motion_with_warnings_shows_approved_with_their_count(
    open_motion: Callable[[str, Motion], Page], studio: Studio
) -> None:
    quick = studio.store.get("nod-yes").motion.stretched(0.4)  # approved; wheel 1 saturates
    page = open_motion("quick-nod", quick)
    page.get_by_text("⚠️ Approved with 1 warning").wait_for()
    page.get_by_text("saturates in").first.wait_for()
    assert page.get_by_text("✓ Approved").count() == 0


def test_an_infeasible_keyframe_is_named_and_a_useless_retime_not_offered(
    open_motion: Callable[[str, Motion], Page], studio: Studio
) -> None:
    nod = studio.store.get("nod-yes").motion
    poses = nod.poses.copy()
    poses[2, 2] += 15.0  # keyframe 2, 15 mm too high
    high = Motion.create("high-nod", nod.times_s, poses, nod.interpolations)
    page = open_motion("high-nod", high)
    page.get_by_text("keyframe 2 (t = 0.86 s):").first.wait_for()
    page.get_by_text("at worst; infeasible from 0.61 s to 1.07 s").first.wait_for()
    page.get_by_role("button", name="Make feasible").click()
    page.get_by_text("Retiming does not help").wait_for()
    page.get_by_text("Move keyframe 2 (t = 0.86 s) back inside the workspace").wait_for()
    assert page.get_by_role("button", name="Accept").count() == 0
    page.get_by_role("button", name="Close", exact=True).last.click()
    page.get_by_text("Retiming does not help").wait_for(state="detached")
