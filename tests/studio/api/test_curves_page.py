"""The curve editor's page and its samples endpoint: served, the engine's figures, same-site."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from engine.review import LOW_MARGIN_MM, feasibility
from studio.api import create_app
from studio.api.curves_page import CHANNELS, classes_of, thinned
from studio.service import Studio
from tests.studio import http
from tests.studio.api.conftest import LIBRARY, Served
from tests.support.servers import serve

EVIL = "http://evil.example"
MOTIONS = ("nod-yes", "xy-circle")


@pytest.fixture
def served(tmp_path: Path) -> Iterator[Served]:
    folder = tmp_path / "library"
    folder.mkdir()
    for name in MOTIONS:
        shutil.copy(LIBRARY / f"{name}.json", folder / f"{name}.json")
    studio = Studio(folder)
    app = create_app(studio)
    with serve(app) as url:
        yield Served(url, studio, app)


def engine_classes(studio: Studio, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, poses in file units and classes, straight from the engine."""
    t, poses, result = feasibility(studio.store.get(name).motion, studio.geometry)
    classes = np.where(~result.feasible, 2, np.where(result.margin < LOW_MARGIN_MM, 1, 0))
    values = poses.copy()
    values[:, 3:] = np.degrees(values[:, 3:])
    return t, values, classes


def test_the_page_and_its_assets_are_served(served: Served) -> None:
    page = http.get(f"{served.url}/curves?motion=nod-yes")
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    assert 'src="/curves.js"' in page.text
    script = http.get(f"{served.url}/curves.js")
    assert script.status_code == 200
    assert "javascript" in script.headers["content-type"]
    assert "window.__curves" in script.text
    style = http.get(f"{served.url}/curves.css")
    assert style.headers["content-type"].startswith("text/css")


@pytest.mark.parametrize("name", MOTIONS)
def test_the_samples_are_the_engines(served: Served, name: str) -> None:
    answer = http.get(f"{served.url}/api/motions/{name}/samples?max_points=100000")
    assert answer.status_code == 200
    body = answer.json()
    sha = served.studio.store.get(name).sha256
    assert body["sha256"] == sha
    assert answer.headers["etag"] == f'"{sha}"'
    t, values, classes = engine_classes(served.studio, name)
    assert body["step"] == 1
    assert body["samples"] == len(t)
    np.testing.assert_array_equal(body["t_s"], t)
    np.testing.assert_array_equal(body["classes"], classes)
    for i, channel in enumerate(CHANNELS):
        np.testing.assert_allclose(body["channels"][channel], values[:, i], atol=1e-12)
    assert body["counts"] == {"feasible": len(t), "caution": 0, "infeasible": 0}  # approved


def test_a_motion_out_of_the_workspace_has_red_samples(served: Served) -> None:
    doc = http.get(f"{served.url}/api/motions/nod-yes").json()
    doc["keyframes"][2]["z_mm"] += 15.0
    assert http.put(f"{served.url}/api/motions/nod-yes", json=doc).status_code == 200
    body = http.get(f"{served.url}/api/motions/nod-yes/samples?max_points=100000").json()
    _, _, classes = engine_classes(served.studio, "nod-yes")
    assert (classes == 2).any()
    np.testing.assert_array_equal(body["classes"], classes)
    assert body["counts"]["infeasible"] == int((classes == 2).sum())


def test_thinning_keeps_the_worst_class_of_each_stretch(served: Served) -> None:
    motion = served.studio.store.get("xy-circle").motion
    sampled = classes_of(motion, served.studio.geometry)
    marked = np.zeros_like(sampled.classes)
    marked[7] = 2  # a lone red sample between two kept ones
    shown, step = thinned(type(sampled)(sampled.t_s, sampled.values, marked), 100)
    assert step > 7
    assert len(shown.t_s) <= 100
    assert shown.t_s[-1] == sampled.t_s[-1]
    assert shown.classes[0] == 2
    assert shown.classes[1:].max() == 0
    body = http.get(f"{served.url}/api/motions/xy-circle/samples?max_points=100").json()
    assert len(body["t_s"]) <= 100
    assert body["step"] == step


def test_review_classes_come_from_the_review(served: Served) -> None:
    body = http.get(f"{served.url}/api/motions/nod-yes/samples?review=true").json()
    review = served.studio.review(served.studio.store.get("nod-yes").motion)
    assert body["source"] == "review"
    assert body["samples"] == review.samples
    assert body["counts"]["infeasible"] == int((~review.feasible).sum())


def test_unknown_motions_and_bad_queries(served: Served) -> None:
    assert http.get(f"{served.url}/api/motions/nope/samples").status_code == 404
    assert http.get(f"{served.url}/api/motions/nod-yes/samples?max_points=1").status_code == 422
    assert http.get(f"{served.url}/api/motions/..%2Fx/samples").status_code in (404, 422)


def test_a_cross_site_page_can_neither_save_nor_read(served: Served) -> None:
    before = served.studio.store.get("nod-yes").sha256
    doc = http.get(f"{served.url}/api/motions/nod-yes").json()
    doc["keyframes"][2]["z_mm"] += 1.0
    foreign = {"origin": EVIL}
    answer = http.put(f"{served.url}/api/motions/nod-yes", json=doc, headers=foreign)
    assert answer.status_code == 403
    assert http.get(f"{served.url}/api/motions/nod-yes/samples", headers=foreign).status_code == 403
    assert http.get(f"{served.url}/curves?motion=nod-yes", headers=foreign).status_code == 403
    assert served.studio.store.get("nod-yes").sha256 == before
    own = {"origin": served.url, "if-match": f'"{before}"'}  # the page's own save
    assert http.put(f"{served.url}/api/motions/nod-yes", json=doc, headers=own).status_code == 200
    assert served.studio.store.get("nod-yes").sha256 != before
