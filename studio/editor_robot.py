"""The editor's robot panel on the service's robot: `RobotControl` as the `RobotBackend` it needs.

The editor defines the small interface it needs (`studio.editor.robot_panel.RobotBackend`) and
never imports the link; this adapter gives it the service's `studio.robot.control.RobotControl`,
so that the landing page, the API and every editor tab drive one robot.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from studio.editor.robot_panel import Activity, Connection, RobotEvent, RobotState, Telemetry
from studio.listeners import Listeners
from studio.robot.control import TWIN, RobotControl
from studio.robot.link import TelemetrySample
from studio.robot.messages import State
from studio.robot.protocol import CONTROL_RATE_HZ

TELEMETRY_EVERY = 2
"""Forward one telemetry sample in this many (the link's 100 Hz becomes the editor's 50 Hz)."""


class EditorRobot:
    """`studio.editor.robot_panel.RobotBackend` over the service's robot."""

    def __init__(self, robot: RobotControl) -> None:
        self.robot = robot
        self._lock = threading.Lock()
        self._listeners: Listeners[RobotEvent] = Listeners()
        self._last: RobotState | None = None
        self._count = 0
        robot.subscribe(self._telemetry)

    def state(self) -> RobotState:
        return _state_of(self.robot.summary())

    def ports(self) -> list[str]:
        return [TWIN, *(p["device"] for p in RobotControl.ports())]

    def connect(self, port: str) -> None:
        self.robot.connect(port)
        self._announce()

    def disconnect(self) -> None:
        self.robot.disconnect()
        self._announce()

    def play(self, name: str, sha256: str) -> None:
        self.robot.play(name, sha256)
        self._announce()

    def stop(self) -> None:
        self.robot.stop()

    def estop(self) -> None:
        self.robot.estop()

    def subscribe(self, listener: Callable[[RobotEvent], None]) -> Callable[[], None]:
        return self._listeners.subscribe(listener)

    def _telemetry(self, sample: TelemetrySample) -> None:
        """From `RobotControl`'s reader thread (not the link's: that runs in the robot's
        process): the state when it changed, and every other sample while a motion plays, with
        its time within the motion. One summary a sample serves both."""
        self._count += 1
        summary = self.robot.summary()
        self._announce(summary)
        if sample.state is not State.RUNNING or self._count % TELEMETRY_EVERY:
            return
        run = summary["run"]
        if run is None or sample.executed_seq is None:
            return
        approach = int(run.get("approach_setpoints", 0))
        t_s = max(0, sample.executed_seq - approach) / CONTROL_RATE_HZ
        self._emit(Telemetry(motion=run["motion"], t_s=t_s, angles_rad=sample.measured_rad))

    def _announce(self, summary: dict[str, Any] | None = None) -> None:
        state = _state_of(self.robot.summary() if summary is None else summary)
        with self._lock:
            changed, self._last = state != self._last, state
        if changed:
            self._emit(state)

    def _emit(self, event: RobotEvent) -> None:
        self._listeners.emit(event)


def _state_of(summary: dict[str, Any]) -> RobotState:
    """The panel's state from `RobotControl.summary`."""
    connection: Connection = "connected" if summary["connected"] else "disconnected"
    if not summary["connected"] and summary["error"]:
        connection = "lost"
    run = summary["run"] or {}
    state = summary["state"]
    activity: Activity = "idle"
    if state in ("loading", "running"):
        activity = "playing"
    elif run.get("outcome") in ("stopped", "estopped", "fault"):
        activity = run["outcome"]
    elif state == "estopped":
        activity = "estopped"
    return RobotState(
        connection=connection,
        port=summary["url"] or "",
        activity=activity,
        motion=run.get("motion", "") or "",
        message=summary["error"] or run.get("error") or "",
    )
