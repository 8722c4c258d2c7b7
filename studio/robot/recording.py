"""A run's telemetry kept as a recording: measured against commanded, saved beside the motion.

The file is JSON (``ixi-recording/1``) so that the studio's browser side can plot it as it is:
one array per signal, a row per telemetry frame (100 Hz). `plot_recording` in
`studio.robot.recording_plot` draws it as the thesis's figure 6.1 does.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from studio.atomic import write_atomic
from studio.robot.errors import RobotError
from studio.robot.messages import NO_SEQUENCE, State, Telemetry
from studio.robot.protocol import CONTROL_RATE_HZ

FloatArray = npt.NDArray[np.float64]
RECORDING_FORMAT = "ixi-recording/1"
RECORDINGS_FOLDER = "recordings"
"""Recordings go in this folder beside the motion file, not beside it in the library: the
library holds only motions (`trajectories/*.json`)."""


@dataclass(frozen=True)
class Recording:
    """The telemetry of one run, in SI units: rows are telemetry frames, in order."""

    motion: str
    sha256: str
    geometry_fingerprint: str
    firmware_id: str
    result: str
    """"completed", "stopped", "estopped", "link-lost" or "fault"."""
    error: str | None
    approach_setpoints: int
    """The run's first setpoints that belong to the approach, not the motion."""
    t_s: FloatArray
    """(R,) robot time since the run's first telemetry frame, s (the robot's tick × 2 ms)."""
    executed_seq: npt.NDArray[np.int64]
    """(R,) the setpoint executing (−1 before the first)."""
    state: tuple[str, ...]
    commanded_rad: FloatArray
    """(R, 6) the reference the loop ran: the setpoint, the stop ramp or the hold."""
    measured_rad: FloatArray
    """(R, 6) what the robot's controller measured."""
    duty_pct: FloatArray
    saturated: npt.NDArray[np.bool_]
    buffer_level: npt.NDArray[np.int64]

    @classmethod
    def of(
        cls,
        frames: list[Telemetry],
        *,
        motion: str,
        sha256: str,
        geometry_fingerprint: str,
        firmware_id: str,
        result: str,
        error: str | None,
        approach_setpoints: int,
    ) -> Recording:
        """The recording of telemetry ``frames`` (in arrival order)."""
        ticks = np.array([f.tick for f in frames], dtype=np.int64)
        t = (ticks - ticks[0]) / CONTROL_RATE_HZ if len(frames) else np.zeros(0)
        return cls(
            motion=motion,
            sha256=sha256,
            geometry_fingerprint=geometry_fingerprint,
            firmware_id=firmware_id,
            result=result,
            error=error,
            approach_setpoints=approach_setpoints,
            t_s=np.asarray(t, dtype=np.float64),
            executed_seq=np.array(
                [-1 if f.executed_seq == NO_SEQUENCE else f.executed_seq for f in frames],
                dtype=np.int64,
            ),
            state=tuple(State(f.state).name for f in frames),
            commanded_rad=_rows([f.reference_rad() for f in frames]),
            measured_rad=_rows([f.measured_rad() for f in frames]),
            duty_pct=_rows([f.duty_pct() for f in frames]),
            saturated=np.array(
                [[bool(f.saturated >> i & 1) for i in range(6)] for f in frames], dtype=np.bool_
            ).reshape(-1, 6),
            buffer_level=np.array([f.buffer_level for f in frames], dtype=np.int64),
        )

    @property
    def tracking_error_rad(self) -> FloatArray:
        """(R, 6) measured − commanded."""
        error: FloatArray = self.measured_rad - self.commanded_rad
        return error

    def max_tracking_error_rad(self) -> float:
        """The largest |measured − commanded| of any wheel while running; 0 with no such row."""
        running = np.array([s == State.RUNNING.name for s in self.state], dtype=bool)
        if not running.any():
            return 0.0
        return float(np.abs(self.tracking_error_rad[running]).max())

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": RECORDING_FORMAT,
            "motion": self.motion,
            "sha256": self.sha256,
            "geometry_fingerprint": self.geometry_fingerprint,
            "firmware_id": self.firmware_id,
            "result": self.result,
            "error": self.error,
            "approach_setpoints": self.approach_setpoints,
            "rate_hz": CONTROL_RATE_HZ,
            "t_s": [round(float(v), 6) for v in self.t_s],
            "executed_seq": [int(v) for v in self.executed_seq],
            "state": list(self.state),
            "commanded_rad": _rounded(self.commanded_rad),
            "measured_rad": _rounded(self.measured_rad),
            "duty_pct": np.round(self.duty_pct, 2).tolist(),
            "saturated": self.saturated.astype(int).tolist(),
            "buffer_level": [int(v) for v in self.buffer_level],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Recording:
        if data.get("format") != RECORDING_FORMAT:
            raise RobotError(
                f"format = {data.get('format')!r} is not supported: it must be {RECORDING_FORMAT!r}"
            )
        try:
            return cls(
                motion=str(data["motion"]),
                sha256=str(data["sha256"]),
                geometry_fingerprint=str(data["geometry_fingerprint"]),
                firmware_id=str(data["firmware_id"]),
                result=str(data["result"]),
                error=data["error"],
                approach_setpoints=int(data["approach_setpoints"]),
                t_s=np.asarray(data["t_s"], dtype=np.float64),
                executed_seq=np.asarray(data["executed_seq"], dtype=np.int64),
                state=tuple(data["state"]),
                commanded_rad=_rows(data["commanded_rad"]),
                measured_rad=_rows(data["measured_rad"]),
                duty_pct=_rows(data["duty_pct"]),
                saturated=np.asarray(data["saturated"], dtype=np.bool_).reshape(-1, 6),
                buffer_level=np.asarray(data["buffer_level"], dtype=np.int64),
            )
        except (KeyError, TypeError, ValueError) as error:
            raise RobotError(f"not a valid {RECORDING_FORMAT} recording: {error!r}") from None


def recording_path(motion_path: str | os.PathLike[str]) -> Path:
    """Where the recording of ``motion_path`` goes: ``recordings/NAME.json`` beside it."""
    path = Path(motion_path)
    return path.parent / RECORDINGS_FOLDER / f"{path.stem}.json"


def save_recording(recording: Recording, path: str | os.PathLike[str]) -> Path:
    """Write ``recording`` as JSON, atomically (temporary file, fsync, rename)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(recording.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"
    return write_atomic(target, text.encode("utf-8"))


def load_recording(path: str | os.PathLike[str]) -> Recording:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise RobotError(f"{path}: cannot read the recording: {error}") from None
    if not isinstance(data, dict):
        raise RobotError(f"{path}: a recording is a JSON object")
    return Recording.from_dict(data)


def _rows(values: Any) -> FloatArray:
    return np.asarray(values, dtype=np.float64).reshape(-1, 6)


def _rounded(array: FloatArray) -> list[list[float]]:
    # 1e-7 rad is far below the 50 µrad wire unit; it keeps the file small.
    rounded: list[list[float]] = np.round(array, 7).tolist()
    return rounded
