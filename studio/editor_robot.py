"""The editor's robot panel on the service's robot: `RobotControl` as the `RobotBackend` it needs.

The editor defines the small interface it needs (`studio.editor.robot_panel.RobotBackend`) and
never imports the link; this adapter gives it the service's `studio.robot.control.RobotControl`,
so that the landing page, the API and every editor tab drive one robot.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from studio.editor.robot_panel import Activity, Connection, RobotEvent, RobotState, Telemetry
from studio.listeners import Listeners
from studio.robot.control import TWIN, RobotControl, RobotStatus
from studio.robot.link import TelemetrySample
from studio.robot.messages import State
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.stream import Outcome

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
        return _state_of(self.robot.status())

    def ports(self) -> list[str]:
        return [TWIN, *(p["device"] for p in RobotControl.ports())]

    # After a command the state is announced even if it equals the last one announced: a link
    # lost without an event (its telemetry just stopped) left that one stale.

    def connect(self, port: str) -> None:
        try:
            self.robot.connect(port)
        finally:
            self._announce(always=True)

    def disconnect(self) -> None:
        try:
            self.robot.disconnect()
        finally:
            self._announce(always=True)

    def play(self, name: str, sha256: str) -> None:
        try:
            self.robot.play(name, sha256)
        finally:
            self._announce(always=True)

    def stop(self) -> None:
        self.robot.stop()

    def estop(self) -> None:
        self.robot.estop()

    def subscribe(self, listener: Callable[[RobotEvent], None]) -> Callable[[], None]:
        return self._listeners.subscribe(listener)

    def _telemetry(self, sample: TelemetrySample) -> None:
        """From `RobotControl`'s reader thread (not the link's: that runs in the robot's
        process): the state when it changed, and every other sample while a motion plays, with
        its time within the motion. One status a sample serves both."""
        self._count += 1
        status = self.robot.status()
        self._announce(status)
        if sample.state is not State.RUNNING or self._count % TELEMETRY_EVERY:
            return
        run = status.run
        if run is None or sample.executed_seq is None:
            return
        t_s = max(0, sample.executed_seq - run.approach_setpoints) / CONTROL_RATE_HZ
        self._emit(Telemetry(motion=run.motion, t_s=t_s, angles_rad=sample.measured_rad))

    def _announce(self, status: RobotStatus | None = None, always: bool = False) -> None:
        state = _state_of(self.robot.status() if status is None else status)
        with self._lock:
            changed, self._last = state != self._last, state
        if changed or always:
            self._emit(state)

    def _emit(self, event: RobotEvent) -> None:
        self._listeners.emit(event)


def _state_of(status: RobotStatus) -> RobotState:
    """The panel's state from the robot's `RobotStatus`."""
    connection: Connection = "connected" if status.connected else "disconnected"
    if not status.connected and status.error:
        connection = "lost"
    run = status.run
    outcome = None if run is None else run.outcome
    activity: Activity = "idle"
    if status.state in (State.LOADING, State.RUNNING):
        activity = "playing"
    elif outcome in _ENDINGS:
        activity = _ENDINGS[outcome]
    elif status.state is State.ESTOPPED:
        activity = "estopped"
    return RobotState(
        connection=connection,
        port=status.url or "",
        activity=activity,
        motion="" if run is None else run.motion,
        message=status.error or (run.error if run is not None else None) or "",
        calibration=status.calibration or "",
    )


_ENDINGS: dict[Outcome | None, Activity] = {
    Outcome.STOPPED: "stopped",
    Outcome.ESTOPPED: "estopped",
    Outcome.FAULT: "fault",
}
"""The runs' endings the panel shows as its activity."""
