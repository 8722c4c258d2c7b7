"""The service's robot: connect to a URL or an in-process twin, play library motions, stop.

`RobotControl` is what the REST API and the editor call. It plays motions by name and hash
from the library, with the review the studio holds for that exact version, so that a motion
edited since its review, or never approved, never reaches the robot; it keeps the link's state
in one summary that both the landing page and the editor show.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from typing import Any

from studio.listeners import Listeners
from studio.robot.errors import RefusedError, RobotError
from studio.robot.link import (
    LINK_TIMEOUT_S,
    Playback,
    RobotLink,
    TelemetrySample,
    available_ports,
)
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.twin import Twin
from studio.service import Studio

TWIN = "twin"
"""The robot URL that means: start a twin in this process and connect to it."""
STOP_WAIT_S = 0.5
"""On shutdown, how long to wait for the robot to come to rest before closing the link."""


class PlayRefusedError(RefusedError):
    """A play request names a motion version that is not the saved one, or is not approved."""


class RobotControl:
    """The robot of an ``ixi-studio serve`` process: at most one link at a time."""

    def __init__(
        self, studio: Studio, url: str | None = TWIN, link_timeout_s: float = LINK_TIMEOUT_S
    ) -> None:
        """``link_timeout_s``: no frame from the robot for this long and the link is lost. Only
        tests that are not about a lost link lengthen it, so that a host starved by a loaded
        machine (a software-rendering browser beside it) does not fail them."""
        self.studio = studio
        self.initial_url = url
        self.link_timeout_s = link_timeout_s
        self._lock = threading.RLock()
        self._link: RobotLink | None = None
        self._twin: Twin | None = None
        self._playback: Playback | None = None
        self._error: str | None = None
        self._subscribers: Listeners[TelemetrySample] = Listeners()
        self._unsubscribe: Callable[[], None] | None = None

    # --- the app's lifespan ----------------------------------------------------------------

    def start(self) -> None:
        """Connect to the initial URL (the embedded twin by default); a robot that does not
        answer leaves the service running, disconnected, with the error in `summary`."""
        if self.initial_url is None:
            return
        try:
            self.connect(self.initial_url)
        except RobotError as exc:
            self._error = str(exc)

    def close(self) -> None:
        """Stop the robot (smoothly, waiting up to `STOP_WAIT_S`), then close the link and twin."""
        with self._lock:
            playback = self._playback
        if playback is not None and not playback.done:
            playback.stop()
            with contextlib.suppress(TimeoutError):
                playback.wait(STOP_WAIT_S)
        self.disconnect()

    # --- connection ------------------------------------------------------------------------

    def connect(self, url: str) -> dict[str, Any]:
        """Connect to ``url`` (a device path, ``socket://host:port``, or ``twin``)."""
        self.disconnect()
        with self._lock:
            twin = None
            if url == TWIN:
                twin = Twin(self.studio.geometry)
                target = twin.start_tcp("127.0.0.1", 0)
            else:
                target = url
            link = RobotLink(target, self.studio.geometry, link_timeout_s=self.link_timeout_s)
            try:
                link.connect()
            except RobotError as exc:
                link.close()
                if twin is not None:
                    twin.stop()
                self._error = str(exc)
                raise
            self._link, self._twin, self._error = link, twin, None
            self._unsubscribe = link.subscribe(self._forward)
        return self.summary()

    def disconnect(self) -> None:
        with self._lock:
            link, twin, unsubscribe = self._link, self._twin, self._unsubscribe
            self._link = self._twin = self._unsubscribe = self._playback = None
        if unsubscribe is not None:
            unsubscribe()
        if link is not None:
            link.close()
        if twin is not None:
            twin.stop()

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
        link = self._require_link()
        playback = link.play(stored.motion, review)
        with self._lock:
            self._playback = playback
        return self.summary()

    def stop(self) -> None:
        self._require_link().stop()

    def estop(self) -> None:
        self._require_link().estop()

    def _require_link(self) -> RobotLink:
        with self._lock:
            link = self._link
        if link is None or not link.connected:
            raise RobotError("no robot connected: connect to the twin or a serial port first")
        return link

    # --- state -----------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Connection, state, the run in progress and the latest telemetry, as JSON values."""
        with self._lock:
            link, playback, error, twin = self._link, self._playback, self._error, self._twin
        sample = link.telemetry() if link is not None else None
        connected = link is not None and link.connected
        status = playback.status() if playback is not None else None
        if link is not None and link.lost:
            error = link.lost
        run = None
        if status is not None:
            run = {
                "motion": status.motion,
                "phase": str(status.phase),
                "progress": status.progress,
                "outcome": None if status.outcome is None else str(status.outcome),
                "error": status.error,
                "sent": status.sent,
                "executed": status.executed,
                "total": status.total,
                "approach_setpoints": status.approach_setpoints,
                "retransmits": status.retransmits,
                "underruns": status.underruns,
            }
        fresh = sample is not None and time.monotonic() - sample.received_s < 0.5
        return {
            "connected": connected,
            "url": None if link is None else (TWIN if twin is not None else link.url),
            "port": None if link is None else link.url,
            "firmware": link.firmware_id if connected and link is not None else None,
            "state": sample.state.name.lower() if fresh and sample is not None else
                     ("disconnected" if not connected else "unknown"),
            "error": error,
            "motion": run["motion"] if run and run["outcome"] is None else None,
            "run": run,
            "buffer_ms": 1e3 * sample.buffer_level / CONTROL_RATE_HZ if fresh and sample else None,
            "measured_rad": None if sample is None else [float(v) for v in sample.measured_rad],
            "duty_pct": None if sample is None else [float(v) for v in sample.duty_pct],
            "saturated": None if sample is None else [bool(v) for v in sample.saturated],
        }  # fmt: skip

    def subscribe(self, callback: Callable[[TelemetrySample], None]) -> Callable[[], None]:
        """Call ``callback`` with each telemetry frame (from the link's thread)."""
        return self._subscribers.subscribe(callback)

    def _forward(self, sample: TelemetrySample) -> None:
        self._subscribers.emit(sample)
