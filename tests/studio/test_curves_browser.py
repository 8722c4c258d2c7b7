"""The curve editor in a real browser (Debian's chromium): drag a key, see it saved and coloured.

The test finds keys through the page's hook (``window.__curves``), never by guessing pixels,
and waits on the state the page reports, never on the clock.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page

from studio.api import create_app
from studio.service import Studio
from tests.studio import http
from tests.studio.api.conftest import library_copy
from tests.studio.patience import HANG_S
from tests.support.chromium import BROWSER_TESTS, launched
from tests.support.servers import serve

TIMEOUT_MS = round(1000 * HANG_S)
"""Every wait's bound: a hang, not a pace (chromium renders in software)."""
SCREENSHOT = Path(__file__).parents[2] / "docs" / "images" / "curves.png"
"""Written when ``IXI_CURVES_SCREENSHOT=1``: the picture in docs/curves.md."""

pytestmark = BROWSER_TESTS

SETTLED_JS = (
    "() => { const s = window.__curves && window.__curves.state(); return s && s.settled; }"
)
COUNT_JS = "([kind, more]) => { const s = window.__curves.state();"
COUNT_JS += " return s.settled && (more ? s.counts[kind] > 0 : s.counts[kind] === 0); }"


@pytest.fixture
def url(tmp_path: Path) -> Iterator[str]:
    studio = Studio(library_copy(tmp_path / "library"))
    with serve(create_app(studio)) as served:
        yield served


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with launched() as browser:
        yield browser


def open_curves(browser: Browser, url: str, name: str) -> Page:
    """The page on ``name``, once its motion and samples are there."""
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(f"{url}/curves?motion={name}")
    page.wait_for_function(SETTLED_JS)
    return page


def drag_value(page: Page, k: int, channel: str, by: float) -> None:
    """Drag key ``k`` on ``channel``'s curve by ``by`` (mm or degrees) with the mouse."""
    start = page.evaluate(f"() => window.__curves.keyScreenPosition({k}, '{channel}')")
    per_px = page.evaluate(f"() => window.__curves.unitsPerPixel('{channel}')")
    page.mouse.move(start["x"], start["y"])
    page.mouse.down()
    end_y = start["y"] - by / per_px
    for i in range(1, 11):  # in steps, as a hand would: the page saves while dragging
        page.mouse.move(start["x"], start["y"] + (end_y - start["y"]) * i / 10)
    page.mouse.up()
    page.wait_for_function(SETTLED_JS)


def saved_z(url: str, k: int) -> float:
    value: float = http.get(f"{url}/api/motions/nod-yes").json()["keyframes"][k]["z_mm"]
    return value


def test_dragging_a_key_saves_it_colours_it_and_undo_restores_it(
    browser: Browser, url: str
) -> None:
    before = http.get(f"{url}/api/motions/nod-yes").json()
    page = open_curves(browser, url, "nod-yes")
    try:
        page.wait_for_function(COUNT_JS, arg=["infeasible", False])
        z0 = saved_z(url, 2)
        drag_value(page, 2, "z_mm", 15.0)
        per_px = page.evaluate("() => window.__curves.unitsPerPixel('z_mm')")
        assert saved_z(url, 2) - z0 == pytest.approx(15.0, abs=2 * per_px + 1e-3)
        page.wait_for_function(COUNT_JS, arg=["infeasible", True])  # far outside: red
        if os.environ.get("IXI_CURVES_SCREENSHOT"):
            page.screenshot(path=str(SCREENSHOT))

        drag_value(page, 2, "z_mm", z0 - saved_z(url, 2))
        assert saved_z(url, 2) == pytest.approx(z0, abs=2 * per_px + 1e-3)
        page.wait_for_function(COUNT_JS, arg=["infeasible", False])  # back inside: green

        page.keyboard.press("Control+z")
        page.wait_for_function(SETTLED_JS)
        assert saved_z(url, 2) - z0 == pytest.approx(15.0, abs=2 * per_px + 1e-3)
        page.keyboard.press("Control+z")
        page.wait_for_function(SETTLED_JS)
        page.wait_for_function("(sha) => window.__curves.state().sha === sha", arg=_sha(url))
        assert http.get(f"{url}/api/motions/nod-yes").json() == before
    finally:
        page.close()


def _sha(url: str) -> str:
    return http.get(f"{url}/api/motions/nod-yes").headers["ETag"].strip('"')


def test_an_edit_elsewhere_reaches_the_page(browser: Browser, url: str) -> None:
    page = open_curves(browser, url, "nod-yes")
    try:
        doc = http.get(f"{url}/api/motions/nod-yes").json()
        doc["keyframes"][1]["roll_deg"] = 3.5
        assert http.put(f"{url}/api/motions/nod-yes", json=doc).status_code == 200
        page.wait_for_function(
            "() => { const s = window.__curves.state();"
            " return s.settled && s.keyframes[1].roll_deg === 3.5; }"
        )
    finally:
        page.close()


def test_a_bezier_handle_drags_and_is_saved_in_the_files_units(browser: Browser, url: str) -> None:
    page = open_curves(browser, url, "nod-yes")
    try:
        page.evaluate("() => window.__curves.select([1, 2])")
        page.select_option("#interpolation", "bezier")
        page.wait_for_function(SETTLED_JS)
        page.evaluate("() => window.__curves.select([2])")
        auto = page.evaluate("() => window.__curves.handle(2, 'roll_deg', 'out')")
        assert not auto["given"]
        start = page.evaluate("() => window.__curves.handleScreenPosition(2, 'roll_deg', 'out')")
        per_px = page.evaluate("() => window.__curves.unitsPerPixel('roll_deg')")
        page.mouse.move(start["x"], start["y"])
        page.mouse.down()
        page.mouse.move(start["x"], start["y"] - 10)
        page.mouse.move(start["x"], start["y"] - 20)
        page.mouse.up()
        page.wait_for_function(SETTLED_JS)
        frames = http.get(f"{url}/api/motions/nod-yes").json()["keyframes"]
        assert [f["interpolation"] for f in frames[1:3]] == ["bezier", "bezier"]
        handle = frames[2]["handles"]["roll_deg"]["out"]
        assert handle["dt_s"] == pytest.approx(auto["dt_s"], abs=0.01)
        raised = 20 * per_px / start["shown"]
        assert handle["dvalue"] - auto["dvalue"] == pytest.approx(raised, rel=0.1, abs=0.05)
    finally:
        page.close()


def test_a_long_status_does_not_move_the_curves(browser: Browser, url: str) -> None:
    # A status that wrapped the toolbar onto a second line moved the canvas under a dragging
    # pointer, and the key jumped by the toolbar's change of height.
    page = open_curves(browser, url, "nod-yes")
    try:
        top = "() => document.getElementById('curves').getBoundingClientRect().top"
        before = page.evaluate(top)
        page.evaluate(
            "() => { document.getElementById('status').textContent ="
            " 'Changed in the library by another writer: reloaded. '.repeat(8); }"
        )
        assert page.evaluate(top) == before
    finally:
        page.close()
