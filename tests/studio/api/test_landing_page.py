"""The landing page in a real browser (Debian's chromium): the library, play, the robot's state."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from studio.api import create_app
from studio.chromium import CHROMIUM, CHROMIUM_ARGS
from studio.robot_control import RobotControl
from studio.service import Studio
from tests.studio.api.conftest import library_copy, serve

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed"),
]


@pytest.fixture
def page_url(tmp_path: Path) -> Iterator[str]:
    studio = Studio(library_copy(tmp_path / "library"))
    # Not a lost-link test: a patient link survives chromium rendering on the other core.
    robot = RobotControl(studio, "twin", link_timeout_s=2.0)
    with serve(create_app(studio, robot=robot)) as url:
        yield url


def test_the_page_lists_the_library_and_plays_a_motion(page_url: str) -> None:
    from playwright.sync_api import expect, sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page()
            page.goto(page_url + "/")
            rows = page.locator("#motions tr[data-name]")
            expect(rows).to_have_count(3, timeout=20_000)
            nod = page.locator('#motions tr[data-name="nod-yes"]')
            expect(nod.locator(".verdict")).to_have_text("approved")
            # Idle, or holding if a starved host let the twin's 100 ms watchdog fire: both play.
            expect(page.locator("#robot-state")).to_have_text(
                re.compile("idle|holding"), timeout=10_000
            )
            play = page.get_by_role("button", name="Play nod-yes")
            expect(play).to_be_enabled(timeout=10_000)
            play.click()
            expect(page.locator("#robot-message")).to_have_text("Playing nod-yes.")
            # The state follows the twin: it loads the approach, then runs the motion.
            expect(page.locator("#robot-state")).to_have_text("running", timeout=10_000)
            expect(page.locator("#robot-motion")).to_have_text("nod-yes")
            page.get_by_role("button", name="Stop", exact=True).click()
            expect(page.locator("#robot-state")).to_have_text(
                re.compile("idle|holding"), timeout=10_000
            )
        finally:
            browser.close()
