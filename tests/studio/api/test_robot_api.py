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
from studio.motion_file import save_motion
from studio.service import Studio
from tests.studio.api.conftest import LIBRARY, Served, library_copy
from tests.studio.patience import HANG_S, nodding, patient_robot
from tests.support.servers import serve

LONG = "nodding"
"""A 30 s motion for the tests that stop one while it plays: a late check cannot outrun it."""


@pytest.fixture
def robot_served(tmp_path: Path) -> Iterator[Served]:
    """The API on the embedded twin; neither its link timeout nor its watchdog is tested here."""
    library = library_copy(tmp_path / "library")
    save_motion(nodding(name=LONG), library / f"{LONG}.json")
    studio = Studio(library)
    robot = patient_robot(studio)
    app = create_app(studio, robot=robot)
    with serve(app) as url:
        yield Served(url, studio, app)


def _get(served: Served, path: str) -> httpx.Response:
    return httpx.get(f"{served.url}{path}", timeout=HANG_S)


def _post(served: Served, path: str, body: Any = None) -> httpx.Response:
    return httpx.post(f"{served.url}{path}", json=body, timeout=HANG_S)


def _sha(served: Served, name: str) -> str:
    return str(_get(served, f"/api/motions/{name}").headers["etag"].strip('"'))


def _play(served: Served, name: str) -> httpx.Response:
    return _post(served, "/api/robot/play", {"name": name, "sha256": _sha(served, name)})


def _until(served: Served, done: Any) -> dict[str, Any]:
    """The robot's state once ``done(state)``; after `HANG_S` (a hang), the state as it is, for
    the caller's checks to report."""
    deadline = time.monotonic() + HANG_S
    while True:
        state: dict[str, Any] = _get(served, "/api/robot").json()
        if done(state) or time.monotonic() > deadline:
            return state
        time.sleep(0.05)


def _outcome(state: dict[str, Any]) -> str | None:
    return None if state["run"] is None else state["run"]["outcome"]


def _executing(state: dict[str, Any]) -> bool:
    """Whether the robot runs the motion itself: past the approach, setpoints executed."""
    run = state["run"]
    return (
        state["state"] == "running"
        and run is not None
        and run["executed"] > run["approach_setpoints"] + 100
    )


def test_the_embedded_twin_is_connected(robot_served: Served) -> None:
    # "idle" comes from fresh telemetry (under 0.5 s old): wait for it, as a page does.
    state = _until(robot_served, lambda s: s["state"] == "idle")
    assert state["connected"] is True and state["url"] == "twin" and state["state"] == "idle"
    assert state["twin_firmware"] == "c"  # the C core: the twin's default firmware
    assert state["port"].startswith("socket://127.0.0.1:")
    assert _get(robot_served, "/api/info").json()["robot"]["connected"] is True


def test_a_library_motion_plays_to_the_end(robot_served: Served) -> None:
    started = _play(robot_served, "nod-yes")
    assert started.status_code == 200, started.text
    assert started.json()["run"]["motion"] == "nod-yes"
    state = _until(robot_served, lambda s: _outcome(s) is not None)
    assert _outcome(state) == "completed", state
    assert state["run"]["executed"] == state["run"]["total"] > 1280  # 2.56 s at 500 Hz + approach
    # Its underruns are how a loaded machine scheduled the link, not a property of the route:
    # test_link_transports checks the count against what the robot logged.
    assert isinstance(state["run"]["underruns"], int)  # reported, whatever it is


def test_stop_mid_motion_brings_the_robot_to_rest(robot_served: Served) -> None:
    assert _play(robot_served, LONG).status_code == 200
    state = _until(robot_served, lambda s: _executing(s) or _outcome(s) is not None)
    assert _executing(state), state
    assert _post(robot_served, "/api/robot/stop").status_code == 200
    state = _until(robot_served, lambda s: _outcome(s) is not None)
    assert _outcome(state) == "stopped", state
    assert state["run"]["executed"] < state["run"]["total"]
    rest = _until(robot_served, lambda s: s["state"] == "idle")
    assert rest["state"] == "idle", rest


def test_estop_holds_at_once(robot_served: Served) -> None:
    assert _play(robot_served, LONG).status_code == 200
    state = _until(robot_served, lambda s: _executing(s) or _outcome(s) is not None)
    assert _executing(state), state
    assert _post(robot_served, "/api/robot/estop").status_code == 200
    state = _until(robot_served, lambda s: _outcome(s) is not None)
    assert _outcome(state) == "estopped", state
    assert state["run"]["executed"] < state["run"]["total"]


def test_play_refuses_what_was_not_approved_or_changed(robot_served: Served) -> None:
    stale = _post(robot_served, "/api/robot/play", {"name": "nod-yes", "sha256": "0" * 64})
    assert stale.status_code == 409 and "changed since version" in stale.json()["detail"]
    doc = json.loads((LIBRARY / "nod-yes.json").read_text())
    doc["keyframes"][1]["x_mm"] = 12.0
    httpx.put(f"{robot_served.url}/api/motions/too-far", json=doc, timeout=HANG_S)
    refused = _play(robot_served, "too-far")
    assert refused.status_code == 409
    assert "not approved: t = " in refused.json()["detail"]
    missing = _post(robot_served, "/api/robot/play", {"name": "nope", "sha256": "0" * 64})
    assert missing.status_code == 404
    assert _outcome(_get(robot_served, "/api/robot").json()) is None  # nothing was played


def test_telemetry_streams_at_the_asked_rate(robot_served: Served) -> None:
    events = 0
    start = time.monotonic()
    with httpx.stream("GET", f"{robot_served.url}/api/robot/telemetry",
                      params={"rate_hz": 50}, timeout=HANG_S) as stream:  # fmt: skip
        for line in stream.iter_lines():
            if line.startswith("data: "):
                assert json.loads(line[6:])["connected"] is True
                events += 1
                if events == 25:
                    break
    # The stream waits a period (20 ms at 50 Hz) after each event, so 25 events take 24
    # periods at least, on any machine. How close to 0.48 s they come depends on the machine's
    # speed: a figure for a benchmark (DESIGN.md), not a bound for a test.
    assert time.monotonic() - start >= 24 / 50


def test_without_a_robot_the_robot_routes_answer_503(served: Served) -> None:
    answer = _get(served, "/api/robot")
    assert answer.status_code == 503 and "no robot link" in answer.json()["detail"]


def test_a_port_that_cannot_be_opened_is_the_requests_fault(robot_served: Served) -> None:
    answer = _post(robot_served, "/api/robot/connect", {"url": "/dev/ixi-no-such-port"})
    assert answer.status_code == 422
    assert "'/dev/ixi-no-such-port' cannot be opened" in answer.json()["detail"]
    state = _get(robot_served, "/api/robot").json()
    assert state["connected"] is False and state["state"] == "disconnected"
    assert "cannot be opened" in state["error"]
