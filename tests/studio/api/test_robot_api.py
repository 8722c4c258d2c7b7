"""Robot routes on a real uvicorn server with the twin: play to the end, stop, e-stop, refuse."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from studio.api import create_app
from studio.robot_control import RobotControl
from studio.service import Studio
from tests.studio.api.conftest import LIBRARY, Served, library_copy, serve


@pytest.fixture
def robot_served(tmp_path: Path) -> Iterator[Served]:
    studio = Studio(library_copy(tmp_path / "library"))
    app = create_app(studio, robot=RobotControl(studio, "twin", link_timeout_s=2.0))
    with serve(app) as url:
        yield Served(url, studio, app)


def _sha(served: Served, name: str) -> str:
    return str(httpx.get(f"{served.url}/api/motions/{name}").headers["etag"].strip('"'))


def _play(served: Served, name: str) -> httpx.Response:
    return httpx.post(f"{served.url}/api/robot/play",
                      json={"name": name, "sha256": _sha(served, name)}, timeout=10)  # fmt: skip


def _until(served: Served, done: Any, timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        state: dict[str, Any] = httpx.get(f"{served.url}/api/robot").json()
        if done(state) or time.monotonic() > deadline:
            return state
        time.sleep(0.05)


def _outcome(state: dict[str, Any]) -> str | None:
    return None if state["run"] is None else state["run"]["outcome"]


def test_the_embedded_twin_is_connected(robot_served: Served) -> None:
    state = httpx.get(f"{robot_served.url}/api/robot").json()
    assert state["connected"] is True and state["url"] == "twin" and state["state"] == "idle"
    assert state["port"].startswith("socket://127.0.0.1:")
    assert httpx.get(f"{robot_served.url}/api/info").json()["robot"]["connected"] is True


def test_a_library_motion_plays_to_the_end(robot_served: Served) -> None:
    started = _play(robot_served, "nod-yes")
    assert started.status_code == 200, started.text
    assert started.json()["run"]["motion"] == "nod-yes"
    state = _until(robot_served, lambda s: _outcome(s) is not None, 20)
    assert _outcome(state) == "completed", state
    assert state["run"]["executed"] == state["run"]["total"] > 1280  # 2.56 s at 500 Hz + approach
    assert state["run"]["underruns"] == 0


def test_stop_mid_motion_brings_the_robot_to_rest(robot_served: Served) -> None:
    assert _play(robot_served, "shake-no").status_code == 200
    _until(robot_served, lambda s: s["state"] == "running", 5)
    time.sleep(0.5)
    assert httpx.post(f"{robot_served.url}/api/robot/stop").status_code == 200
    state = _until(robot_served, lambda s: _outcome(s) is not None, 5)
    assert _outcome(state) == "stopped"
    assert state["run"]["executed"] < state["run"]["total"]


def test_estop_holds_at_once(robot_served: Served) -> None:
    assert _play(robot_served, "shake-no").status_code == 200
    _until(robot_served, lambda s: s["state"] == "running", 5)
    assert httpx.post(f"{robot_served.url}/api/robot/estop").status_code == 200
    state = _until(robot_served, lambda s: _outcome(s) is not None, 5)
    assert _outcome(state) == "estopped"


def test_play_refuses_what_was_not_approved_or_changed(robot_served: Served) -> None:
    url = robot_served.url
    stale = httpx.post(f"{url}/api/robot/play", json={"name": "nod-yes", "sha256": "0" * 64})
    assert stale.status_code == 409 and "changed since version" in stale.json()["detail"]
    doc = json.loads((LIBRARY / "nod-yes.json").read_text())
    doc["keyframes"][1]["x_mm"] = 12.0
    httpx.put(f"{url}/api/motions/too-far", json=doc)
    refused = _play(robot_served, "too-far")
    assert refused.status_code == 409
    assert "not approved: t = " in refused.json()["detail"]
    missing = httpx.post(f"{url}/api/robot/play", json={"name": "nope", "sha256": "0" * 64})
    assert missing.status_code == 404
    assert _outcome(httpx.get(f"{url}/api/robot").json()) is None  # nothing was played


def test_telemetry_streams_at_the_asked_rate(robot_served: Served) -> None:
    events = 0
    start = time.monotonic()
    with httpx.stream("GET", f"{robot_served.url}/api/robot/telemetry",
                      params={"rate_hz": 50}, timeout=10) as stream:  # fmt: skip
        for line in stream.iter_lines():
            if line.startswith("data: "):
                assert json.loads(line[6:])["connected"] is True
                events += 1
                if events == 25:
                    break
    elapsed = time.monotonic() - start
    assert 0.3 < elapsed < 5.0  # 25 events at 50 Hz: 0.5 s, give or take a loaded machine


def test_without_a_robot_the_robot_routes_answer_503(served: Served) -> None:
    answer = httpx.get(f"{served.url}/api/robot")
    assert answer.status_code == 503 and "no robot link" in answer.json()["detail"]
