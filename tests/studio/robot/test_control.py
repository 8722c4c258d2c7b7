"""`RobotControl` and its robot process: play, stop, e-stop, a kill, a lost link, a busy API.

The link and the embedded twin run in a spawned process: these tests drive it as the service
does, kill it as an operating system might, and hold a hundred telemetry streams and a burst
of API clients on the server while motions play, which must all complete.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import selectors
import shutil
import signal
import socket
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from studio.api import create_app
from studio.api.robot import MAX_TELEMETRY_STREAMS
from studio.motion_file import save_motion
from studio.robot.control import TWIN, RobotControl
from studio.robot.errors import RobotError
from studio.robot.firmware import FirmwareConfig
from studio.robot.messages import ErrorCode, State
from studio.robot.process import Snapshot
from studio.robot.status import status_of
from studio.robot.telemetry import TelemetrySample
from studio.robot.twin import Twin, TwinConfig
from studio.service import Studio
from tests.studio.api.conftest import LIBRARY
from tests.studio.patience import (
    HANG_S,
    PATIENT_LINK_TIMEOUT_S,
    PATIENT_WATCHDOG_TICKS,
    nodding,
    until,
)
from tests.support.servers import serve

SHORT = "surprised"
"""A 2.5 s library motion: the plays that must complete."""
LONG = "nodding"
"""30 s of nods, for the runs that are stopped: no late check outruns it."""
PATIENT = TwinConfig(
    firmware=FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS),
    initial_angles_rad=(0.05,) * 6,  # where the wheels start says the config reached the twin
)


@pytest.fixture
def studio(tmp_path: Path) -> Studio:
    library = tmp_path / "library"
    library.mkdir()
    shutil.copy(LIBRARY / f"{SHORT}.json", library)
    save_motion(nodding(name=LONG), library / f"{LONG}.json")
    return Studio(library)


@pytest.fixture
def robot(studio: Studio) -> Iterator[RobotControl]:
    """The embedded twin in its process; neither the link's timeout nor the watchdog is tested
    here, so both are patient."""
    control = RobotControl(studio, TWIN, link_timeout_s=PATIENT_LINK_TIMEOUT_S,
                           twin_config=PATIENT)  # fmt: skip
    control.start()
    yield control
    control.close()


def _play(robot: RobotControl, name: str) -> None:
    robot.play(name, robot.studio.store.get(name).sha256)


def _outcome(robot: RobotControl) -> str | None:
    run = robot.summary()["run"]
    return None if run is None else str(run["outcome"]) if run["outcome"] else None


def _executing(summary: dict[str, Any]) -> bool:
    run = summary["run"]
    return (
        summary["state"] == "running"
        and run is not None
        and run["executed"] > run["approach_setpoints"] + 100
    )


def _play_and_end(robot: RobotControl, how: Callable[[], None]) -> str | None:
    """Play the long motion; once the robot runs it, ``how`` ends it; the outcome."""
    until(lambda: robot.summary()["state"] == "idle")
    _play(robot, LONG)
    until(lambda: _executing(robot.summary()) or _outcome(robot) is not None)
    how()
    until(lambda: _outcome(robot) is not None)
    return _outcome(robot)


@contextlib.contextmanager
def _watched(robot: RobotControl) -> Iterator[list[dict[str, Any]]]:
    """Every summary a tight loop reads meanwhile: item 7 is about the moments in between."""
    seen: list[dict[str, Any]] = []
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.append(robot.summary())

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield seen
    finally:
        done.set()
        thread.join(HANG_S)


def _consistent(summaries: list[dict[str, Any]]) -> None:
    for s in summaries:
        assert s["connected"] or (s["state"] == "disconnected" and s["buffer_ms"] is None), s


def test_the_robot_process_plays_stops_estops_and_survives_a_kill(robot: RobotControl) -> None:
    summary = robot.summary()
    assert summary["connected"] and summary["url"] == TWIN, summary
    assert summary["twin_firmware"] == "c" and summary["warning"] is None  # the default twin
    first_pid = robot.pid
    assert first_pid is not None and first_pid != os.getpid()
    # Light: none of the web server's packages, nor this process's main module (pytest).
    assert not {"fastapi", "starlette", "uvicorn", "viser", "pytest"} & set(robot.modules())
    assert summary["measured_rad"] == pytest.approx([0.05] * 6, abs=0.01)  # PATIENT's start

    samples: list[TelemetrySample] = []
    unsubscribe = robot.subscribe(samples.append)  # frames reach subscribers on this side
    _play(robot, SHORT)
    until(lambda: _outcome(robot) is not None)
    unsubscribe()
    assert _outcome(robot) == "completed", robot.summary()
    assert any(s.state is State.RUNNING for s in samples)
    assert _play_and_end(robot, robot.stop) == "stopped"
    assert _play_and_end(robot, robot.estop) == "estopped"

    with _watched(robot) as seen:
        os.kill(first_pid, signal.SIGKILL)
        until(lambda: not robot.summary()["connected"])
    _consistent(seen)
    summary = robot.summary()
    assert summary["state"] == "disconnected", summary
    assert "robot process" in summary["error"] and "SIGKILL" in summary["error"], summary
    with pytest.raises(RobotError, match="no robot connected"):
        robot.stop()

    robot.connect(TWIN)  # a new process
    assert robot.summary()["connected"] and robot.pid not in (None, first_pid)
    robot.close()
    assert robot.pid is None and not robot.summary()["connected"]
    assert not [p for p in multiprocessing.active_children() if p.name == "ixi-robot"]


def test_a_lost_link_never_shows_a_telemetry_state(studio: Studio) -> None:
    twin = Twin(studio.geometry, TwinConfig(firmware=PATIENT.firmware))
    url = twin.start_tcp()
    robot = RobotControl(studio, url, link_timeout_s=PATIENT_LINK_TIMEOUT_S)
    try:
        robot.start()
        _play(robot, LONG)
        until(lambda: robot.summary()["state"] == "running")
        with _watched(robot) as seen:
            twin.stop()  # the twin goes: its socket closes under the link
            until(lambda: not robot.summary()["connected"])
        _consistent(seen)
        summary = robot.summary()
        assert summary["state"] == "disconnected" and summary["error"], summary
        assert summary["run"]["outcome"] == "link-lost", summary
    finally:
        robot.close()
        twin.stop()


def test_the_summary_formats_a_stale_snapshot_as_disconnected() -> None:
    sample = _sample()
    snapshot = Snapshot(7, True, TWIN, "socket://127.0.0.1:1", "fw", None, sample, None,
                        twin_firmware="c")  # fmt: skip
    assert status_of(snapshot, None, sample.received_s).to_json()["state"] == "running"
    assert status_of(snapshot, None, sample.received_s + 5).to_json()["state"] == "unknown"
    assert status_of(snapshot, None, sample.received_s).to_json()["twin_firmware"] == "c"
    lost = Snapshot(8, False, TWIN, "socket://127.0.0.1:1", None, "gone", sample, None,
                    twin_firmware="c")  # fmt: skip
    summary = status_of(lost, None, sample.received_s, "settled").to_json()
    assert summary["state"] == "disconnected" and summary["error"] == "gone"
    assert summary["firmware"] is None and summary["buffer_ms"] is None
    assert summary["twin_firmware"] is None and summary["warning"] == "settled"


def _sample() -> TelemetrySample:
    return TelemetrySample(
        received_s=100.0, tick=1, run_id=1, state=State.RUNNING, error=ErrorCode.NONE,
        executed_seq=1, next_seq=2, buffer_level=10, underruns=0, crc_errors=0,
        measured_rad=np.zeros(6), reference_rad=np.zeros(6), duty_pct=np.zeros(6),
        saturated=np.zeros(6, dtype=bool),
    )  # fmt: skip


# --- a busy API ----------------------------------------------------------------------------


class _Streams:
    """Telemetry streams held open on raw sockets, read by one thread as fast as they come."""

    def __init__(self, base: str, count: int) -> None:
        host, port = base.removeprefix("http://").split(":")
        self.address = (host, int(port))
        self.events = 0
        self.sockets = [self.open() for _ in range(count)]
        self.answered: set[socket.socket] = set()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def open(self) -> socket.socket:
        sock = socket.create_connection(self.address, timeout=HANG_S)
        host, port = self.address
        request = f"GET /api/robot/telemetry?rate_hz=50 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n"
        sock.sendall(request.encode())
        return sock

    def _read(self) -> None:
        selector = selectors.DefaultSelector()
        for each in self.sockets:
            selector.register(each, selectors.EVENT_READ, each)
        while not self._done.is_set():
            for key, _ in selector.select(timeout=0.1):
                sock: socket.socket = key.data
                data = sock.recv(65536)
                if not data:
                    selector.unregister(sock)
                if data.startswith(b"HTTP/1.1 200 "):
                    self.answered.add(sock)
                self.events += data.count(b"event: robot")
        selector.close()

    def close(self) -> None:
        self._done.set()
        self._thread.join(HANG_S)
        for sock in self.sockets:
            sock.close()


def _hammer(base: str, stop: threading.Event, failures: list[str]) -> None:
    with httpx.Client(base_url=base, timeout=HANG_S) as client:
        while not stop.is_set():
            for path in ("/api/motions", "/api/robot"):
                answer = client.get(path)
                if answer.status_code != 200:
                    failures.append(f"{path}: {answer.status_code}")


@pytest.mark.solo
def test_a_busy_api_does_not_abort_a_motion(studio: Studio) -> None:
    # The link's and the watchdog's real timeouts: what is tested is that web clients cannot
    # starve the robot's process into them.
    app = create_app(studio, robot=RobotControl(studio, TWIN))
    with serve(app) as base:
        streams = _Streams(base, MAX_TELEMETRY_STREAMS)
        stop, failures = threading.Event(), list[str]()
        clients = [threading.Thread(target=_hammer, args=(base, stop, failures), daemon=True)
                   for _ in range(20)]  # fmt: skip
        try:
            until(lambda: len(streams.answered) == MAX_TELEMETRY_STREAMS)
            with httpx.stream("GET", f"{base}/api/robot/telemetry", timeout=HANG_S) as extra:
                assert extra.status_code == 503
                assert str(MAX_TELEMETRY_STREAMS) in extra.read().decode()
            for client in clients:
                client.start()
            outcomes = [_play_over_http(base) for _ in range(3)]
        finally:
            stop.set()
            for client in clients:
                if client.ident is not None:  # started
                    client.join(HANG_S)
            streams.close()
    assert outcomes == ["completed"] * 3
    assert not failures, failures[:5]
    assert streams.events > MAX_TELEMETRY_STREAMS  # the streams did stream


def _play_over_http(base: str) -> str:
    with httpx.Client(base_url=base, timeout=HANG_S) as client:
        sha = client.get(f"/api/motions/{SHORT}").headers["etag"].strip('"')
        until(lambda: client.get("/api/robot").json()["state"] == "idle")
        answer = client.post("/api/robot/play", json={"name": SHORT, "sha256": sha})
        assert answer.status_code == 200, answer.text
        run: dict[str, Any] = {}

        def ended() -> bool:
            run.update(client.get("/api/robot").json()["run"] or {})
            return run.get("outcome") is not None

        until(ended)
        return json.dumps(run) if run["outcome"] != "completed" else "completed"
