"""A run in progress as the caller holds it: status, a blocking wait, stop and e-stop."""

from __future__ import annotations

import threading
import time
from typing import Protocol

from studio.robot.recording import Recording
from studio.robot.stream import PlayResult, PlayStatus, Stream


class _Link(Protocol):
    """What a playback needs of its `RobotLink`."""

    @property
    def lock(self) -> threading.RLock: ...
    @property
    def fingerprint(self) -> str: ...
    @property
    def firmware_id(self) -> str: ...
    def stop(self) -> None: ...
    def estop(self) -> None: ...


class Playback:
    """A run in progress: its status now, a blocking `wait`, and `stop`/`estop`."""

    def __init__(self, link: _Link, stream: Stream) -> None:
        self._link = link
        self._stream = stream
        self._done = threading.Event()

    def status(self) -> PlayStatus:
        with self._link.lock:
            return self._stream.status(time.monotonic())

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout_s: float | None = None) -> PlayResult:
        """Block until the run ends; `TimeoutError` if it has not after `timeout_s`."""
        if not self._done.wait(timeout_s):
            raise TimeoutError(f"the run of {self._stream.plan.motion.name!r} is still going")
        with self._link.lock:
            return self._stream.result(self._link.fingerprint, self._link.firmware_id)

    def stop(self) -> None:
        """Stop smoothly (the robot is at rest within 200 ms); returns at once."""
        self._link.stop()

    def estop(self) -> None:
        """Hold now: the robot's drive goes off; returns at once."""
        self._link.estop()

    def recording(self) -> Recording:
        """The run's telemetry so far (all of it once `done`)."""
        with self._link.lock:
            return self._stream.recording(self._link.fingerprint, self._link.firmware_id)

    @property
    def plan_total(self) -> int:
        return self._stream.total

    def _finished(self) -> None:
        self._done.set()
