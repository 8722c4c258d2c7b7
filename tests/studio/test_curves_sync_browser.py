"""Two curves tabs and the 3D editor on one motion in chromium: drags, red samples, Pull inside."""

from __future__ import annotations

import functools
import io
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import matplotlib.image
import numpy as np
import numpy.typing as npt
import pytest
from playwright.sync_api import Browser, FloatRect, Page

from engine.motion import CONTROL_RATE_HZ, Motion
from engine.workspace import check
from engine.workspace_pull import LIBRARY_MARGIN_MM
from studio.api import create_app
from studio.editor import Editor
from studio.editor.path import PALETTE
from studio.editor.tab import Tab
from studio.service import Studio
from tests.studio import http
from tests.studio.api.conftest import studio_on_copy
from tests.studio.editor.test_browser import RED_NEAR_JS, open_page, tab_of
from tests.studio.editor.test_import_browser import (
    PATH_IS_JS,
    drawn_path,
)
from tests.studio.editor.test_panel_browser import pick_keyframe
from tests.studio.patience import until
from tests.studio.test_curves_browser import COUNT_JS, drag_value, open_curves
from tests.studio.test_curves_browser import browser as browser  # the module's fixture
from tests.support.chromium import BROWSER_TESTS
from tests.support.servers import free_port, serve

pytestmark = BROWSER_TESTS

NAME, KEY = "nod-yes", 2
"""The motion and the key dragged: key 2 (t = 0.86 s), the deep nod's bottom."""
RED, GREEN = (220, 30, 30), (34, 160, 70)
"""The curves' colours of an infeasible and a feasible sample (static/curves.js)."""
BOX_PX = 40
"""Half the side of the square around a key whose pixels are read."""

SHOWS_JS = """([k, z, sha]) => { const s = window.__curves.state();
  return s.settled && s.sha === sha && Math.abs(s.keyframes[k].z_mm - z) < 1e-9; }"""
"""Whether a curves tab shows version ``sha``, its samples included, with key k at z mm."""


@dataclass
class Rig:
    """The service at ``url`` and the editor, on one studio."""

    url: str
    studio: Studio
    editor: Editor


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    # One for the module: the editor's tab takes a while to open in software rendering, and
    # each test starts from the library as it finds it, whichever ran before.
    studio = studio_on_copy(tmp_path_factory.mktemp("sync"))
    editor = Editor(studio, port=free_port(), motion=NAME)
    editor.start()
    try:
        with serve(create_app(studio)) as url:
            yield Rig(url, studio, editor)
    finally:
        editor.stop()


@dataclass
class Pages:
    editor: Page
    a: Page
    b: Page


@pytest.fixture(scope="module")
def editor_page(browser: Browser, rig: Rig) -> Iterator[Page]:
    opened = open_page(browser, rig.editor)
    yield opened
    opened.close()


@pytest.fixture
def pages(browser: Browser, rig: Rig, editor_page: Page) -> Iterator[Pages]:
    """The editor's tab, and two curves tabs opened afresh (a second or two each)."""
    opened = [open_curves(browser, rig.url, NAME) for _ in range(2)]
    yield Pages(editor_page, *opened)
    for page in opened:
        page.close()


def library_doc(rig: Rig) -> tuple[dict[str, Any], str]:
    """The motion as the service answers it, and its version."""
    answer = http.get(f"{rig.url}/api/motions/{NAME}")
    doc: dict[str, Any] = answer.json()
    return doc, answer.headers["ETag"].strip('"')


def key_sample(doc: dict[str, Any]) -> int:
    """The 500 Hz sample at key `KEY`: the path passes through its pose there."""
    return round(float(doc["keyframes"][KEY]["t_s"]) * CONTROL_RATE_HZ)


def pixels_near_key(page: Page, channel: str) -> npt.NDArray[np.int_]:
    """(H, W, 3) the curves page's pixels in a square around key `KEY` on ``channel``'s lane."""
    at = page.evaluate(f"() => window.__curves.keyScreenPosition({KEY}, '{channel}')")
    clip: FloatRect = {"x": at["x"] - BOX_PX, "y": at["y"] - BOX_PX, "width": 2 * BOX_PX,
            "height": 2 * BOX_PX}  # fmt: skip
    shot = page.screenshot(clip=clip)
    rgb = matplotlib.image.imread(io.BytesIO(shot), format="png")[..., :3]
    return (255 * rgb).round().astype(int)


def coloured(pixels: npt.NDArray[np.int_], colour: tuple[int, int, int]) -> int:
    """How many pixels are ``colour`` (within the curve's antialiasing)."""
    return int((np.abs(pixels - np.array(colour)).max(axis=-1) <= 24).sum())


def green_near_key(page: Page) -> bool:
    """Whether the curves near key `KEY` on the z lane are drawn green, with no red."""
    pixels = pixels_near_key(page, "z_mm")
    return coloured(pixels, RED) == 0 and coloured(pixels, GREEN) > 20


def shown_everywhere(pages: Pages, rig: Rig, doc: dict[str, Any], sha: str) -> None:
    """Wait until both curves tabs show version ``sha`` (the document ``doc``), the editor's
    session holds it and the editor's page draws its path."""
    z = float(doc["keyframes"][KEY]["z_mm"])
    for page in (pages.a, pages.b):
        page.wait_for_function(SHOWS_JS, arg=[KEY, z, sha])
    tab = tab_of(rig.editor)
    until(lambda: tab.session.snapshot().motion.sha256() == sha)
    pages.editor.wait_for_function(PATH_IS_JS, arg=drawn_path(Motion.from_dict(doc)))


def test_a_key_dragged_in_one_curves_tab_moves_the_other_tab_and_the_3d_path(
    pages: Pages, rig: Rig
) -> None:
    before, _ = library_doc(rig)
    z0 = float(before["keyframes"][KEY]["z_mm"])
    pages.editor.wait_for_function(PATH_IS_JS, arg=drawn_path(Motion.from_dict(before)))
    drag_value(pages.a, KEY, "z_mm", 1.0)  # 1 mm up: the nod's bottom stays inside
    after, sha = library_doc(rig)
    z1 = float(after["keyframes"][KEY]["z_mm"])
    assert z1 - z0 == pytest.approx(1.0, abs=0.1)
    assert after["keyframes"][KEY]["t_s"] == before["keyframes"][KEY]["t_s"]  # value only
    shown_everywhere(pages, rig, after, sha)
    motion = tab_of(rig.editor).session.snapshot().motion
    assert float(motion.poses[KEY, 2]) == pytest.approx(z1, abs=1e-9)


def test_a_key_dragged_out_turns_red_everywhere_and_pull_inside_brings_it_back_green(
    pages: Pages, rig: Rig
) -> None:
    doc, _ = library_doc(rig)
    sample = key_sample(doc)
    near = [sample - 40, sample + 40, *(int(v) for v in PALETTE[2])]
    drag_value(pages.a, KEY, "z_mm", 15.0)  # far past the top stop
    out, sha = library_doc(rig)
    raised = float(out["keyframes"][KEY]["z_mm"]) - float(doc["keyframes"][KEY]["z_mm"])
    assert raised == pytest.approx(15.0, abs=0.5)
    pages.a.wait_for_function(COUNT_JS, arg=["infeasible", True])
    until(lambda: coloured(pixels_near_key(pages.a, "z_mm"), RED) > 20)  # red at the key
    pages.editor.wait_for_function(RED_NEAR_JS, arg=near)
    shown_everywhere(pages, rig, out, sha)

    tab = tab_of(rig.editor)
    pull_inside(pages.editor, tab)
    until(lambda: _library_margin_mm(rig) >= LIBRARY_MARGIN_MM)  # applied, then autosaved
    pulled, sha = library_doc(rig)
    shown_everywhere(pages, rig, pulled, sha)
    for page in (pages.a, pages.b):
        page.wait_for_function(COUNT_JS, arg=["infeasible", False])
        until(functools.partial(green_near_key, page))
    pages.editor.wait_for_function(f"(a) => !({RED_NEAR_JS})(a)", arg=near)
    assert_margin_met(rig)


def pull_inside(page: Page, tab: Tab) -> None:
    """The Keyframe folder's Pull inside for key `KEY`, applied, as a person would."""
    pick_keyframe(page, KEY)
    until(lambda: tab.selected == KEY)
    page.get_by_role("button", name="Pull inside").last.click()  # the Keyframe folder's
    page.get_by_role("button", name="Apply").click()


def _library_margin_mm(rig: Rig) -> float:
    motion = rig.studio.store.get(NAME).motion
    return float(check(rig.studio.geometry, motion.poses[KEY : KEY + 1]).margin[0])


def assert_margin_met(rig: Rig) -> None:
    """Through the API: every keyframe keeps the library's margin (the pull's preview moves
    none) and the review finds every sample feasible."""
    preview = http.post(f"{rig.url}/api/motions/{NAME}/pull-inside").json()
    assert preview["moved"] == 0 and preview["failed"] == 0
    margins = [pose["margin_mm"] for pose in preview["poses"]]
    assert min(margins) >= LIBRARY_MARGIN_MM - 1e-9
    assert margins[KEY] == pytest.approx(LIBRARY_MARGIN_MM, abs=0.05)  # pulled just inside
    review = http.post(f"{rig.url}/api/motions/{NAME}/review").json()
    assert review["approved"], review["reason"]
