"""What a twin executed, from its log: the wheels' and the head's tracking error, per sample.

The twin logs every control sample of a run (`ixi-studio twin --log`, docs/protocol.md): the
true wheel angles and the setpoint executed there. Read back, they say how the robot tracked
a motion, in the review's own terms, so that a review's prediction can be held against the
execution (docs/identification.md: the calibrated review within 20 % of the twin).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from engine import Geometry
from engine.kinematics import forward
from studio.robot.messages import SETPOINT_UNIT_RAD

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Executed:
    """One run's samples from the motion's first on (its approach left out), as the review
    has them: row k is sample k of the motion."""

    angles_rad: FloatArray
    """(M, 6) the true wheel angles at each sample."""
    references_rad: FloatArray
    """(M, 6) the setpoint executed there."""

    @property
    def wheel_error_rad(self) -> FloatArray:
        """(M,) the worst wheel's |true − reference|."""
        error: FloatArray = np.abs(self.angles_rad - self.references_rad).max(axis=1)
        return error

    def position_error_mm(self, geometry: Geometry, poses: FloatArray) -> FloatArray:
        """(M,) |FK(true angles) − commanded| of the ring's centre, mm, against the motion's
        commanded `poses` (M, 6), warm-started there (NaN where FK does not converge)."""
        result = forward(geometry, self.angles_rad, initial=poses)
        head = np.where(result.converged[:, np.newaxis], result.poses, math.nan)
        error: FloatArray = np.linalg.norm(head[:, :3] - poses[:, :3], axis=1)
        return error


def executed_run(log: Path, approach_setpoints: int, samples: int) -> Executed:
    """The last run in the twin's `log` whose sequence numbers reach `approach_setpoints` +
    `samples` − 1: its `samples` samples after the approach."""
    angles: dict[int, list[float]] = {}
    setpoints: dict[int, list[int]] = {}
    run_of: dict[int, int] = {}
    with log.open(encoding="utf-8") as file:
        for line in file:
            entry = json.loads(line)
            if entry.get("event") != "tick" or "seq" not in entry:
                continue
            seq = int(entry["seq"]) - approach_setpoints
            if 0 <= seq < samples:
                angles[seq] = entry["angles_rad"]
                setpoints[seq] = entry["setpoint"]
                run_of[seq] = int(entry["run_id"])
    missing = [k for k in range(samples) if k not in angles]
    if missing or len(set(run_of.values())) > 1:
        raise ValueError(
            f"{log}: the run's samples are not all logged once "
            f"({len(missing)} of {samples} missing, runs {sorted(set(run_of.values()))})"
        )
    order = range(samples)
    return Executed(
        angles_rad=np.array([angles[k] for k in order], dtype=np.float64),
        references_rad=np.array([setpoints[k] for k in order], dtype=np.float64)
        * SETPOINT_UNIT_RAD,
    )
