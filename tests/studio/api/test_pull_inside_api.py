"""Pull inside over a real uvicorn server: poses and a saved motion's keyframes come back
inside the workspace, in mm and degrees, and nothing is saved."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from engine.workspace import check
from tests.studio import http
from tests.studio.api.conftest import Served

JSON = {"content-type": "application/json"}
EVIL = "http://evil.example"
FIELDS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")


def _pose(**values: float) -> dict[str, float]:
    return {field: float(values.get(field, 0.0)) for field in FIELDS}


def _rows(poses: list[dict[str, Any]]) -> np.ndarray:
    rows = np.array([[pose[field] for field in FIELDS] for pose in poses])
    rows[:, 3:] = np.radians(rows[:, 3:])
    return rows


def test_poses_are_pulled_inside_in_mm_and_degrees(served: Served) -> None:
    body = {"poses": [_pose(z_mm=24.5), _pose(roll_deg=35.0), _pose(x_mm=1.0, yaw_deg=10.0)]}
    answer = http.post(f"{served.url}/api/workspace/pull-inside", json=body)
    assert answer.status_code == 200, answer.text
    found = answer.json()
    assert found["margin_mm"] == 0.3 and found["moved"] == 2 and found["failed"] == 0
    assert math.isclose(found["mm_per_deg"], math.radians(found["mm_per_rad"]))
    high, roll, inside = found["poses"]
    assert high["moved"] and high["succeeded"]
    assert math.isclose(high["pose"]["z_mm"], 9.2, abs_tol=1e-4)
    assert math.isclose(high["distance_mm"], 15.3, abs_tol=1e-4)
    assert high["part"].endswith("_top_mm") and high["test"] == "support"
    assert roll["moved"] and 24.0 < roll["pose"]["roll_deg"] < 30.0
    assert inside == {"pose": body["poses"][2], "moved": False, "succeeded": True,
                      "distance_mm": 0.0, "margin_mm": inside["margin_mm"], "part": None,
                      "test": None}  # fmt: skip
    margins = check(served.studio.geometry, _rows([p["pose"] for p in found["poses"]])).margin
    assert (margins >= 0.3).all()
    assert np.allclose(margins, [p["margin_mm"] for p in found["poses"]])


def test_an_impossible_margin_says_what_blocks(served: Served) -> None:
    pose = _pose(z_mm=15.0)
    body = {"poses": [pose], "margin_mm": 15.0}
    found = http.post(f"{served.url}/api/workspace/pull-inside", json=body).json()
    pulled = found["poses"][0]
    assert found["failed"] == 1 and not pulled["succeeded"] and not pulled["moved"]
    assert pulled["pose"] == pose and pulled["distance_mm"] is None
    assert pulled["part"] is not None and pulled["test"] is not None


def test_bad_poses_get_422_naming_the_field(served: Served) -> None:
    url = f"{served.url}/api/workspace/pull-inside"
    for body, field in (
        ({"poses": [_pose() | {"z_mm": 5000.0}]}, "z_mm"),
        ({"poses": [_pose() | {"roll_deg": "1"}]}, "roll_deg"),
        ({"poses": []}, "poses"),
        ({"poses": [_pose()], "margin_mm": -1.0}, "margin_mm"),
        ({"poses": [{"x_mm": 0.0}]}, "y_mm"),
    ):
        answer = http.post(url, json=body)
        assert answer.status_code == 422, body
        assert field in answer.json()["detail"], answer.json()
    nan = '{"poses": [{"x_mm": NaN, "y_mm": 0, "z_mm": 0, "roll_deg": 0, "pitch_deg": 0, ' \
        '"yaw_deg": 0}]}'  # fmt: skip
    assert http.post(url, content=nan, headers=JSON).status_code == 422


def test_a_motions_keyframes_are_previewed_not_saved(served: Served) -> None:
    url = f"{served.url}/api/motions"
    doc = http.get(f"{url}/nod-yes").json()
    doc["keyframes"][2]["z_mm"] += 15.0  # a keyframe far too high
    saved = http.put(f"{url}/too-high", json=doc)
    assert saved.status_code == 201, saved.text
    before = served.studio.store.get("too-high").sha256
    answer = http.post(f"{url}/too-high/pull-inside")
    assert answer.status_code == 200, answer.text
    found = answer.json()
    assert found["name"] == "too-high" and found["sha256"] == before
    assert found["times_s"] == [k["t_s"] for k in doc["keyframes"]]
    assert found["moved"] == 1 and found["failed"] == 0
    moved = [i for i, p in enumerate(found["poses"]) if p["moved"]]
    assert moved == [2] and found["poses"][2]["pose"]["z_mm"] < doc["keyframes"][2]["z_mm"]
    for keyframe, pulled in zip(doc["keyframes"], found["poses"], strict=True):
        if not pulled["moved"]:
            assert all(math.isclose(pulled["pose"][f], keyframe[f], abs_tol=1e-9) for f in FIELDS)
    assert served.studio.store.get("too-high").sha256 == before
    assert http.post(f"{url}/no-such-motion/pull-inside").status_code == 404
    wider = http.post(f"{url}/too-high/pull-inside", params={"margin_mm": 1.0}).json()
    assert wider["margin_mm"] == 1.0 and all(p["margin_mm"] >= 1.0 for p in wider["poses"])


def test_another_sites_page_cannot_use_it(served: Served) -> None:
    body = {"poses": [_pose(z_mm=24.5)]}
    answer = http.post(
        f"{served.url}/api/workspace/pull-inside", json=body, headers={"origin": EVIL}
    )
    assert answer.status_code == 403 and EVIL in answer.json()["detail"]
    form = {"content-type": "application/x-www-form-urlencoded"}
    answer = http.post(f"{served.url}/api/workspace/pull-inside", content=b"poses=1", headers=form)
    assert answer.status_code == 415  # a form is no JSON: no page posts it without a preflight
    answer = http.post(f"{served.url}/api/motions/nod-yes/pull-inside", headers={"origin": EVIL})
    assert answer.status_code == 403
