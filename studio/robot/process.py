"""The robot's own process: the link and the embedded twin, apart from the web server's GIL.

`studio.robot.control.RobotControl` spawns `run_child` once and talks to it over two pipes:
commands go in on one (request, reply: a `Snapshot`, or an error as its class name and
message), and a `Snapshot` after each telemetry frame comes back on the other. The link's IO
thread and the twin's 500 Hz loop then share their interpreter with nothing but this module's
two small threads, so a web server busy with clients cannot starve them (DESIGN.md: "a busy API
must not abort a motion").

This module is what the spawned interpreter imports: it must stay light (no FastAPI, no
viser, no `studio.service`).
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import logging
import signal
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from engine.control import RobotModel
from engine.geometry import Geometry
from engine.motion import Motion
from engine.review import Review
from studio.robot.errors import RobotError
from studio.robot.link import Playback, RobotLink, TelemetrySample
from studio.robot.stream import PlayStatus
from studio.robot.twin import Twin

_log = logging.getLogger(__name__)

TWIN = "twin"
"""The robot URL that means: start a twin in the robot's process and connect to it."""
STOP_WAIT_S = 0.5
"""On shutdown, how long to wait for the robot to come to rest before closing the link."""
SNAPSHOTS_QUEUED = 8
"""Telemetry frames kept for a parent that reads slowly; older ones are dropped, so that the
link's IO thread never waits for the parent."""
IDLE_SNAPSHOT_S = 0.05
"""With no telemetry (no robot, a lost link), a snapshot this often all the same: the parent
learns of a loss, and that this process is alive."""

NO_ROBOT = "no robot connected: connect to the twin or a serial port first"


@dataclass(frozen=True)
class ChildConfig:
    """What the robot's process is started with (pickled to it)."""

    geometry: Geometry
    link_timeout_s: float
    twin_factory: Callable[[Geometry], Twin]
    """Builds the embedded twin: `Twin`, or a `functools.partial` of it with a `TwinConfig`."""


@dataclass(frozen=True)
class Snapshot:
    """The link as the parent shows it: built in the robot's process, formatted in the parent."""

    seq: int
    """Increases with each snapshot of one process: replies and the stream interleave."""
    connected: bool
    url: str | None
    """What was connected to, as asked ("twin" or the port's URL); None with no link."""
    port: str | None
    """The link's pyserial URL (the twin's socket:// for "twin")."""
    firmware: str | None
    lost: str | None
    """Why the link was lost; None while it is up."""
    sample: TelemetrySample | None
    run: PlayStatus | None
    """The latest run's status, done or not; None before the first."""
    fresh: bool = False
    """Whether ``sample`` is a new telemetry frame (the parent hands those to subscribers)."""
    twin_firmware: str | None = None
    """The firmware the embedded twin runs ("c" or "python"); None when the link is not on it."""


class RobotChild:
    """The robot process's state: at most one link (and twin), one command at a time."""

    def __init__(self, config: ChildConfig, snapshots: Connection) -> None:
        self.config = config
        self._snapshots = snapshots
        self._lock = threading.Lock()
        """Guards the link, twin and playback references (the sender thread reads them)."""
        self._link: RobotLink | None = None
        self._twin: Twin | None = None
        self._url: str | None = None
        self._playback: Playback | None = None
        self._unsubscribe: Callable[[], None] | None = None
        self._seq = itertools.count(1)
        self._queue: collections.deque[TelemetrySample] = collections.deque(maxlen=SNAPSHOTS_QUEUED)
        self._wake = threading.Event()
        self._closing = threading.Event()
        self._sender = threading.Thread(target=self._send_loop, name="ixi-snapshots", daemon=True)
        self._handlers: dict[str, Callable[..., Any]] = {
            "connect": self.connect,
            "disconnect": self.disconnect,
            "play": self.play,
            "stop": self.stop,
            "estop": self.estop,
            "install": self.install,
            "close": self.close,
            "modules": _modules,
        }

    # --- the command loop -------------------------------------------------------------------

    def serve(self, commands: Connection) -> None:
        """Answer the parent's commands until it says close or goes away."""
        self._sender.start()
        try:
            while True:
                try:
                    request_id, name, args = commands.recv()
                except (EOFError, OSError):
                    return  # the parent is gone: `finally` brings the robot to rest
                reply = self._handle(name, args)
                try:
                    commands.send((request_id, *reply))
                except OSError:
                    return
                if name == "close":
                    return
        finally:
            self.close()
            self._closing.set()
            self._wake.set()
            self._sender.join(timeout=2.0)

    def _handle(self, name: str, args: tuple[Any, ...]) -> tuple[bool, Any]:
        """``(True, result)``, or ``(False, (error class name, message))``."""
        try:
            return True, self._handlers[name](*args)
        except RobotError as exc:
            return False, (type(exc).__name__, str(exc))
        except Exception as exc:
            _log.exception("the robot process failed at %s", name)
            return False, ("RobotError", f"the robot process failed at {name}: {exc!r}")

    # --- commands ---------------------------------------------------------------------------

    def connect(self, url: str) -> Snapshot:
        self.disconnect()
        twin = None
        target = url
        if url == TWIN:
            twin = self.config.twin_factory(self.config.geometry)
            target = twin.start_tcp("127.0.0.1", 0)
        link = RobotLink(target, self.config.geometry, link_timeout_s=self.config.link_timeout_s)
        try:
            link.connect()
        except BaseException:
            link.close()
            if twin is not None:
                twin.stop()
            raise
        with self._lock:
            self._link, self._twin, self._url = link, twin, url
            self._unsubscribe = link.subscribe(self._on_sample)
        return self.snapshot()

    def disconnect(self) -> Snapshot:
        with self._lock:
            link, twin, unsubscribe = self._link, self._twin, self._unsubscribe
            self._link = self._twin = self._unsubscribe = self._playback = None
            self._url = None
        if unsubscribe is not None:
            unsubscribe()
        if link is not None:
            link.close()
        if twin is not None:
            twin.stop()
        self._queue.clear()
        return self.snapshot()

    def play(self, motion: Motion, motion_review: Review) -> Snapshot:
        playback = self._require().play(motion, motion_review)
        with self._lock:
            self._playback = playback
        return self.snapshot()

    def install(self, robot: RobotModel) -> Snapshot:
        """The robot's wheels run ``robot``'s feedforwards (`RobotLink.install_calibration`)."""
        self._require().install_calibration(robot)
        return self.snapshot()

    def stop(self) -> Snapshot:
        self._require().stop()
        return self.snapshot()

    def estop(self) -> Snapshot:
        self._require().estop()
        return self.snapshot()

    def close(self) -> None:
        """Stop the robot smoothly (waiting up to `STOP_WAIT_S`), then the link and twin."""
        with self._lock:
            playback = self._playback
        if playback is not None and not playback.done:
            playback.stop()
            with contextlib.suppress(TimeoutError):
                playback.wait(STOP_WAIT_S)
        self.disconnect()

    def _require(self) -> RobotLink:
        with self._lock:
            link = self._link
        if link is None or not link.connected:
            raise RobotError(NO_ROBOT)
        return link

    # --- snapshots --------------------------------------------------------------------------

    def snapshot(self, sample: TelemetrySample | None = None) -> Snapshot:
        """The link now; ``sample``: the telemetry frame it is sent for."""
        with self._lock:
            link, url, playback, twin = self._link, self._url, self._playback, self._twin
        if link is None:
            return Snapshot(next(self._seq), False, None, None, None, None, None, None)
        connected = link.connected
        return Snapshot(
            seq=next(self._seq),
            connected=connected,
            url=url,
            port=link.url,
            firmware=link.firmware_id if connected else None,
            lost=link.lost,
            sample=sample if sample is not None else link.telemetry(),
            run=playback.status() if playback is not None else None,
            fresh=sample is not None,
            twin_firmware=None if twin is None else twin.config.firmware_kind,
        )

    def _on_sample(self, sample: TelemetrySample) -> None:
        # On the link's IO thread: hand the frame on and return, whatever the parent does.
        self._queue.append(sample)
        self._wake.set()

    def _send_loop(self) -> None:
        while not self._closing.is_set():
            self._wake.wait(IDLE_SNAPSHOT_S)
            self._wake.clear()
            samples: list[TelemetrySample] = []
            with contextlib.suppress(IndexError):
                while True:
                    samples.append(self._queue.popleft())
            snapshots = [self.snapshot(s) for s in samples] or [self.snapshot()]
            try:
                for snapshot in snapshots:
                    self._snapshots.send(snapshot)
            except OSError:
                return  # the parent is gone; the command loop notices it too


def _modules() -> list[str]:
    """The top-level packages this process imported: a test checks that it stays light."""
    return sorted({name.partition(".")[0] for name in sys.modules})


def run_child(commands: Connection, snapshots: Connection, config: ChildConfig) -> None:
    """The robot process's entry point (multiprocessing's spawn target)."""
    # Ctrl-C reaches the whole foreground process group: the parent hears it and tells this
    # process to stop the robot smoothly; dying here at once would skip that.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    RobotChild(config, snapshots).serve(commands)
