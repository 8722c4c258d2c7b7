"""The service's robot: a link (and the embedded twin) in a process of its own, driven from here.

`RobotControl` is what the REST API and the editor call. It plays motions by name and hash
from the library, with the review the studio holds for that exact version, so that a motion
edited since its review, or never approved, never reaches the robot; it keeps the link's state
in one summary that both the landing page and the editor show.

The link's IO thread and the twin's 500 Hz loop run in a spawned child process
(`studio.robot.process`), so that web clients busy on this process's GIL cannot starve them
into an aborted motion. Commands go to the child over a pipe; a reader thread here keeps the
latest `Snapshot` it sends after each telemetry frame and hands the frames to subscribers, so
`summary` only formats what is cached, and subscribers (the editor) run here, not beside the
real-time loops.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

from engine.geometry import Geometry
from studio.listeners import Listeners
from studio.robot.calibration_choice import CalibrationChoice
from studio.robot.errors import (
    HandshakeError,
    LinkLostError,
    NoRobotError,
    PortError,
    ProtocolError,
    RefusedError,
    RobotError,
    RobotFaultError,
)
from studio.robot.link import LINK_TIMEOUT_S, TelemetrySample, available_ports
from studio.robot.process import NO_ROBOT, STOP_WAIT_S, TWIN, ChildConfig, Snapshot, run_child
from studio.robot.spawn import start_quietly
from studio.robot.status import RobotStatus, status_of
from studio.robot.stream import Outcome, Phase
from studio.robot.twin import Twin, TwinConfig
from studio.service import Studio

__all__ = ["STOP_WAIT_S", "TWIN", "PlayRefusedError", "RobotControl", "RobotStatus"]

_log = logging.getLogger(__name__)

COMMAND_TIMEOUT_S = 30.0
"""The longest a command waits for the robot's process (a connect takes about 1.5 s; a
starved two-core machine has stalled processes for 3 s): past it the process is ended."""
CLOSE_WAIT_S = STOP_WAIT_S + 10.0
"""How long `close` waits for the process to stop the robot and end, before terminating it."""

_ERRORS: dict[str, type[RobotError]] = {
    cls.__name__: cls
    for cls in (RobotError, HandshakeError, NoRobotError, RefusedError, LinkLostError,
                RobotFaultError, ProtocolError, PortError)
}  # fmt: skip
"""The errors the robot's process may answer with, by name: they come back as themselves, so
that the API maps them to the same statuses as when the link lived in this process."""


class PlayRefusedError(RefusedError):
    """A play request names a motion version that is not the saved one, or is not approved."""


@dataclasses.dataclass
class _Child:
    """One robot process and this side's ends of its pipes."""

    process: BaseProcess
    commands: Connection
    snapshots: Connection
    generation: int
    reader: threading.Thread | None = None
    ending: bool = False
    """Set when this side ends it: its death is then no error."""


class RobotControl:
    """The robot of an ``ixi-studio serve`` process: at most one link at a time."""

    def __init__(
        self,
        studio: Studio,
        url: str | None = TWIN,
        link_timeout_s: float = LINK_TIMEOUT_S,
        twin_config: TwinConfig | None = None,
        warning: str | None = None,
        calibrations: Path | None = None,
    ) -> None:
        """``link_timeout_s``: no frame from the robot for this long and the link is lost. Only
        tests that are not about a lost link lengthen it, so that a host starved by a loaded
        machine (a software-rendering browser beside it) does not fail them. ``twin_config``:
        the embedded twin's (its firmware, watchdog, faults); None: the default twin (the C
        core). ``warning``: what the status says the service settled for (`build_studio`'s).
        ``calibrations``: the folder of robot calibrations (`studio.robot_file`); the studio's
        reviews run on the connected robot's own calibration from there when it has one, on
        the nominal model otherwise (None: no folder, always nominal)."""
        self.studio = studio
        self.initial_url = url
        self.link_timeout_s = link_timeout_s
        self.twin_config = twin_config
        self.warning = warning
        self._lock = threading.Lock()
        """Guards the cached state below; never held across a command."""
        self._request_lock = threading.Lock()
        """One command at a time, starting the process included."""
        self._child: _Child | None = None
        self._generation = 0
        self._request_id = 0
        self._snapshot: Snapshot | None = None
        self._error: str | None = None
        self._subscribers: Listeners[TelemetrySample] = Listeners()
        self.calibration = CalibrationChoice(
            studio, calibrations, lambda robot: self._command("install", robot)
        )
        """Which calibration the studio's reviews run on: the connected robot's."""

    # --- the app's lifespan ----------------------------------------------------------------

    def start(self) -> None:
        """Start the robot's process and connect to the initial URL (the embedded twin by
        default); a robot that does not answer leaves the service running, disconnected, with
        the error in `summary`."""
        if self.initial_url is None:
            return
        try:
            self.connect(self.initial_url)
        except RobotError as exc:
            self._error = str(exc)

    def close(self) -> None:
        """Stop the robot (smoothly, waiting up to `STOP_WAIT_S`), close the link and the twin,
        and end the robot's process."""
        with self._request_lock:
            child = self._child
            if child is None:
                return
            child.ending = True
            if child.process.is_alive():
                with contextlib.suppress(RobotError):
                    self._request(child, "close", timeout_s=CLOSE_WAIT_S)
            self._end(child, CLOSE_WAIT_S)

    # --- connection ------------------------------------------------------------------------

    def connect(self, url: str) -> dict[str, Any]:
        """Connect to ``url`` (a device path, ``socket://host:port``, or ``twin``); starts the
        robot's process if it is not running (the first time, or after it died)."""
        with self._request_lock:
            try:
                self._request(self._running_child(), "connect", url)
            except RobotError as exc:
                with self._lock:
                    self._error = str(exc)
                raise
            with self._lock:
                self._error = None
        return self.summary()

    def disconnect(self) -> None:
        with self._request_lock:
            child = self._child
            if child is not None and child.process.is_alive():
                # A process that dies or hangs meanwhile is disconnected all the same.
                with contextlib.suppress(RobotError):
                    self._request(child, "disconnect")
            else:
                with self._lock:
                    self._snapshot = None

    @staticmethod
    def ports() -> list[dict[str, str]]:
        return [{"device": p.device, "description": p.description, "hwid": p.hwid}
                for p in available_ports()]  # fmt: skip

    # --- playing ---------------------------------------------------------------------------

    def play(self, name: str, sha256: str) -> dict[str, Any]:
        """Play library motion ``name`` if its saved version is ``sha256`` and approved."""
        stored = self.studio.store.get(name)  # MotionNotFoundError: the API's 404
        if stored.sha256 != sha256:
            raise PlayRefusedError(
                f"motion {name!r} changed since version {sha256[:12]}…: it is now "
                f"{stored.sha256[:12]}…; review and play the saved version"
            )
        review = self.studio.review(stored.motion)
        if not review.approved:
            raise PlayRefusedError(f"motion {name!r} is not approved: {review.reason}")
        # The motion and its whole review travel pickled (dance, 9 s: 2.3 MB, a few ms): the
        # link checks the review against the motion and keeps it for the run's recording.
        self._command("play", stored.motion, review)
        return self.summary()

    def stop(self) -> None:
        self._command("stop")

    def estop(self) -> None:
        self._command("estop")

    def _command(self, name: str, *args: Any) -> None:
        with self._request_lock:
            child = self._child
            if child is None or not child.process.is_alive():
                raise RobotError(NO_ROBOT)
            self._request(child, name, *args)

    # --- state -----------------------------------------------------------------------------

    def status(self) -> RobotStatus:
        """Connection, state, the run in progress and the latest telemetry, typed."""
        with self._lock:
            snapshot, error = self._snapshot, self._error
        return status_of(snapshot, error, time.monotonic(), self.warning, self.calibration.words())

    def summary(self) -> dict[str, Any]:
        """`status` as JSON values: what the API answers."""
        return self.status().to_json()

    def subscribe(self, callback: Callable[[TelemetrySample], None]) -> Callable[[], None]:
        """Call ``callback`` with each telemetry frame (on this side's reader thread)."""
        return self._subscribers.subscribe(callback)

    @property
    def pid(self) -> int | None:
        """The robot process's id while it runs."""
        child = self._child
        return child.process.pid if child is not None and child.process.is_alive() else None

    def modules(self) -> list[str]:
        """The top-level packages the robot's process imported (it must stay light)."""
        with self._request_lock:
            modules: list[str] = self._request(self._running_child(), "modules")
            return modules

    # --- the robot's process ---------------------------------------------------------------

    def _running_child(self) -> _Child:
        """The robot's process, started now if it is not running; under the request lock."""
        child = self._child
        if child is not None and child.process.is_alive():
            return child
        if child is not None:
            self._end(child)
        return self._spawn()

    def _spawn(self) -> _Child:
        context = multiprocessing.get_context("spawn")
        commands, child_commands = context.Pipe(duplex=True)
        snapshots, child_snapshots = context.Pipe(duplex=False)
        config = ChildConfig(self.studio.geometry, self.link_timeout_s, self._twin_factory())
        process = context.Process(
            target=run_child,
            args=(child_commands, child_snapshots, config),
            name="ixi-robot",
            daemon=True,  # a parent that dies without `close` takes it along
        )
        start_quietly(process)
        # This side's copies of the child's ends: closed, so that its death reads as EOF.
        child_commands.close()
        child_snapshots.close()
        with self._lock:
            self._generation += 1
            self._snapshot = None
            child = _Child(process, commands, snapshots, self._generation)
            self._child = child
        child.reader = threading.Thread(
            target=self._read, args=(child,), name="ixi-robot-reader", daemon=True
        )
        child.reader.start()
        return child

    def _twin_factory(self) -> Callable[[Geometry], Twin]:
        # The module's `Twin`, looked up now, so that a test's replacement of it (a partial
        # with a patient watchdog) reaches the child: it travels pickled.
        if self.twin_config is not None:
            return functools.partial(Twin, config=self.twin_config)
        return Twin

    def _end(self, child: _Child, wait_s: float = 0.0) -> None:
        """End the process, after ``wait_s`` for it to end by itself, and close this side's
        pipes."""
        child.ending = True
        child.process.join(wait_s)
        for ender in (child.process.terminate, child.process.kill):
            if child.process.is_alive():
                ender()
                child.process.join(5.0)
        child.commands.close()
        if child.reader is not None and child.reader is not threading.current_thread():
            child.reader.join(5.0)
        child.snapshots.close()
        with self._lock:
            if self._child is child:
                self._child = None

    def _request(
        self, child: _Child, name: str, *args: Any, timeout_s: float = COMMAND_TIMEOUT_S
    ) -> Any:
        """Send command ``name`` and wait for its answer; under the request lock."""
        self._request_id += 1
        request_id = self._request_id
        deadline = time.monotonic() + timeout_s
        try:
            child.commands.send((request_id, name, args))
            while True:
                left = deadline - time.monotonic()
                if left <= 0 or not child.commands.poll(left):
                    self._end(child)
                    raise RobotError(
                        f"the robot process did not answer {name} in {timeout_s:g} s: it was "
                        "ended; connect again to restart it"
                    )
                answer_id, ok, payload = child.commands.recv()
                if answer_id == request_id:  # an earlier, timed-out command's answer: skip
                    break
        except (EOFError, OSError):
            raise LinkLostError(f"{_ended(child)} during {name}") from None
        if not ok:
            kind, message = payload
            raise _ERRORS.get(kind, RobotError)(message)
        if isinstance(payload, Snapshot):
            self._keep(child, payload)
        return payload

    def _keep(self, child: _Child, snapshot: Snapshot) -> None:
        with self._lock:
            current = self._snapshot
            if child.generation == self._generation and (
                current is None or snapshot.seq > current.seq
            ):
                self._snapshot = snapshot
        self.calibration.robot_connected(snapshot.firmware if snapshot.connected else None)

    def _read(self, child: _Child) -> None:
        """The reader thread: keep each snapshot, hand its telemetry frame to subscribers."""
        while True:
            try:
                snapshot: Snapshot = child.snapshots.recv()
            except (EOFError, OSError):
                break
            self._keep(child, snapshot)
            if snapshot.fresh and snapshot.sample is not None:
                for callback in self._subscribers.current():
                    try:
                        callback(snapshot.sample)
                    except Exception:
                        _log.exception("a telemetry subscriber failed")
        self._died(child)

    def _died(self, child: _Child) -> None:
        """The process is gone: nothing is connected, and unless this side ended it, say why."""
        if not child.ending:
            child.process.join(1.0)  # reaped, so that its exit code is known
        with self._lock:
            if child.generation != self._generation:
                return
            snapshot = self._snapshot
            reason = None if child.ending else _ended(child)
            if snapshot is not None:
                self._snapshot = _disconnected(snapshot, reason)
            if reason is not None:
                self._error = f"{reason}: connect again to restart it"
        if reason is not None:
            _log.warning("%s", reason)


def _ended(child: _Child) -> str:
    code = child.process.exitcode
    how = "" if code is None else f" (exit code {code})"
    if code is not None and code < 0:
        with contextlib.suppress(ValueError):
            how = f" (killed by {signal.Signals(-code).name})"
    return f"the robot process (pid {child.process.pid}) ended unexpectedly{how}"


def _disconnected(snapshot: Snapshot, reason: str | None) -> Snapshot:
    """``snapshot`` as it stands once its process is gone: a run in progress was cut off."""
    run = snapshot.run
    if run is not None and run.outcome is None:
        error = reason or "the robot process was ended"
        run = dataclasses.replace(run, phase=Phase.DONE, outcome=Outcome.LINK_LOST, error=error)
    return dataclasses.replace(
        snapshot, connected=False, firmware=None, lost=reason or snapshot.lost, run=run
    )
