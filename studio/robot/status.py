"""The service's robot at one moment, typed: what the editor reads, and the API's JSON made of it.

`RobotStatus` keeps the protocol's enums (`State`, `Phase`, `Outcome`) and the latest telemetry
as they are; `RobotStatus.to_json` is the one place they become strings, for the REST API, its
event stream and the landing page.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from studio.robot.messages import State
from studio.robot.process import Snapshot
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.stream import PlayStatus
from studio.robot.telemetry import TelemetrySample

FRESH_S = 0.5
"""Telemetry older than this says nothing about the robot's state now."""


@dataclass(frozen=True)
class RobotStatus:
    """Connection, the robot's state, the latest run and telemetry."""

    connected: bool
    url: str | None
    """What was connected to, as asked ("twin" or the port's URL); None with no link."""
    port: str | None
    """The link's pyserial URL (the twin's socket:// for "twin")."""
    firmware: str | None
    """The robot's firmware id while connected."""
    state: State | None
    """The robot's state by fresh telemetry; None when not connected or not heard from lately
    (never a stale state: a robot unplugged mid-run is not "running")."""
    error: str | None
    """Why the link was lost or could not be made."""
    run: PlayStatus | None
    """The latest run, done or not; None before the first."""
    sample: TelemetrySample | None
    """The latest telemetry, however old (the measured angles stay drawn)."""
    twin_firmware: str | None = None
    """While connected to the embedded twin, the firmware it runs: "c" (the C core of
    firmware/) or "python" (the reference); None on any other link."""
    warning: str | None = None
    """What the service settled for that was not asked (the twin on the Python reference
    because the C core cannot run here); None otherwise."""
    calibration: str | None = None
    """While connected, which model the previews use: the robot's calibration, or the nominal
    model with how to identify the robot; None when not connected."""

    @property
    def playing(self) -> str | None:
        """The motion playing now, by name; None when no run is in progress."""
        if self.run is None or self.run.outcome is not None:
            return None
        return self.run.motion

    def to_json(self) -> dict[str, Any]:
        """The API's robot summary: the fields of docs/service.md's ``GET /api/robot``."""
        sample = self.sample
        fresh = self.state is not None and sample is not None
        if self.state is not None:
            state = self.state.name.lower()
        else:
            state = "unknown" if self.connected else "disconnected"
        return {
            "connected": self.connected,
            "url": self.url,
            "port": self.port,
            "firmware": self.firmware,
            "twin_firmware": self.twin_firmware,
            "state": state,
            "warning": self.warning,
            "calibration": self.calibration,
            "error": self.error,
            "motion": self.playing,
            "run": None if self.run is None else _run_json(self.run),
            "buffer_ms": 1e3 * sample.buffer_level / CONTROL_RATE_HZ if fresh and sample else None,
            "measured_rad": None if sample is None else [float(v) for v in sample.measured_rad],
            "duty_pct": None if sample is None else [float(v) for v in sample.duty_pct],
            "saturated": None if sample is None else [bool(v) for v in sample.saturated],
        }  # fmt: skip


def status_of(
    snapshot: Snapshot | None,
    error: str | None,
    now: float,
    warning: str | None = None,
    calibration: str | None = None,
) -> RobotStatus:
    """The status a robot process's latest ``snapshot`` gives at ``now`` (`time.monotonic`);
    ``error``: this side's last connection error; ``warning``: the service's
    (`RobotStatus.warning`)."""
    if snapshot is None:
        return RobotStatus(False, None, None, None, None, error, None, None, warning=warning)
    sample = snapshot.sample
    # `received_s` is the robot process's time.monotonic(): the same system-wide clock.
    fresh = snapshot.connected and sample is not None and now - sample.received_s < FRESH_S
    return RobotStatus(
        connected=snapshot.connected,
        url=snapshot.url,
        port=snapshot.port,
        firmware=snapshot.firmware if snapshot.connected else None,
        state=sample.state if fresh and sample is not None else None,
        error=snapshot.lost or error,
        run=snapshot.run,
        sample=sample,
        twin_firmware=snapshot.twin_firmware if snapshot.connected else None,
        warning=warning,
        calibration=calibration if snapshot.connected else None,
    )


def _run_json(status: PlayStatus) -> dict[str, Any]:
    return {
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
