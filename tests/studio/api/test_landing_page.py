"""The landing page in a real browser (Debian's chromium): the library, play, the robot's state."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from studio.api import create_app
from studio.motion_file import save_motion
from studio.service import Studio
from tests.studio.api.conftest import library_copy
from tests.studio.patience import HANG_S, nodding, patient_robot
from tests.support.chromium import BROWSER_TESTS, launched
from tests.support.servers import serve

TIMEOUT_MS = round(1000 * HANG_S)
"""Every wait's bound: a hang, not a pace (chromium renders in software)."""

pytestmark = BROWSER_TESTS


@pytest.fixture
def page_url(tmp_path: Path) -> Iterator[str]:
    library = library_copy(tmp_path / "library")
    # 30 s of nods: still running when a page that renders slowly shows it running.
    save_motion(nodding(), library / "nodding.json")
    studio = Studio(library)
    # Not a lost-link test nor a watchdog test: a patient link and twin survive chromium
    # rendering on the other core.
    robot = patient_robot(studio)
    with serve(create_app(studio, robot=robot)) as url:
        yield url


def test_the_page_lists_the_library_and_plays_a_motion(page_url: str) -> None:
    from playwright.sync_api import expect

    with launched() as browser:
        page = browser.new_page()
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(page_url + "/")
        rows = page.locator("#motions tr[data-name]")
        expect(rows).to_have_count(4, timeout=TIMEOUT_MS)
        nod = page.locator('#motions tr[data-name="nod-yes"]')
        expect(nod.locator(".verdict")).to_have_text("approved", timeout=TIMEOUT_MS)
        expect(page.locator("#robot-state")).to_have_text("idle", timeout=TIMEOUT_MS)
        play = page.get_by_role("button", name="Play nodding")
        expect(play).to_be_enabled(timeout=TIMEOUT_MS)
        play.click()
        expect(page.locator("#robot-message")).to_have_text("Playing nodding.", timeout=TIMEOUT_MS)
        # The state follows the twin: it loads the approach, then runs the motion.
        expect(page.locator("#robot-state")).to_have_text("running", timeout=TIMEOUT_MS)
        expect(page.locator("#robot-motion")).to_have_text("nodding", timeout=TIMEOUT_MS)
        page.get_by_role("button", name="Stop", exact=True).click()
        expect(page.locator("#robot-state")).to_have_text("idle", timeout=TIMEOUT_MS)
