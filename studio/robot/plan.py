"""What a play sends: the approval checks, the approach from the measured pose, the setpoints.

A motion plays only when its review approved it and still holds for it: the same SHA-256 and
the robot profile the link talks to. Before its first pose the robot travels there from where
it is measured to be, along an approach that is itself a `Motion` (minimum-jerk, rest to rest)
and is reviewed like any motion; its duration grows with the distance. The wheel setpoints are
the exact IK of both motions sampled at 500 Hz, in the wire's units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.control import ENCODER_STEP_RAD
from engine.geometry import Geometry
from engine.kinematics import forward, inverse
from engine.motion import CONTROL_RATE_HZ, Interpolation, Motion
from engine.review import Review, review
from studio.robot.errors import RefusedError
from studio.robot.messages import SETPOINT_UNIT_RAD
from studio.robot.protocol import to_units

FloatArray = npt.NDArray[np.float64]

APPROACH_BASE_S = 0.3
"""Shortest approach: even a short way starts and ends at rest, never as a jolt."""
APPROACH_SPEED_RAD_S = 0.25
"""The approach lasts `APPROACH_BASE_S` plus the largest wheel travel at this mean speed. A
minimum-jerk segment peaks at 1.875 times its mean speed, so no wheel turns faster than
0.47 rad/s: half of what 50 % duty sustains on the integrating plant (0.91 rad/s), so that
the feedforward stays clear of saturation (docs/review.md)."""
APPROACH_SKIP_RAD = ENCODER_STEP_RAD
"""No approach when every wheel is within one encoder count of the first setpoint: the robot
cannot tell those poses apart, and the loop absorbs the difference (≤ 3.3 % duty)."""


@dataclass(frozen=True)
class PlayPlan:
    """Everything a play streams, and what it was derived from."""

    motion: Motion
    review: Review
    approach: Motion | None
    """The approach from the measured pose to the motion's first pose; None when not needed."""
    approach_review: Review | None
    setpoints: npt.NDArray[np.int16]
    """(N, 6) wheel setpoints in wire units (`SETPOINT_UNIT_RAD`): the approach's samples
    without its last (the motion's first pose), then every sample of the motion."""
    approach_setpoints: int
    """How many of `setpoints` belong to the approach."""

    @property
    def total(self) -> int:
        return int(self.setpoints.shape[0])

    @property
    def commanded_rad(self) -> FloatArray:
        """(N, 6) the setpoints in rad, exactly as the robot executes them."""
        commanded: FloatArray = self.setpoints.astype(np.float64) * SETPOINT_UNIT_RAD
        return commanded

    @property
    def duration_s(self) -> float:
        return self.total / CONTROL_RATE_HZ


def check_approved(motion: Motion, motion_review: Review, geometry: Geometry) -> None:
    """Raise `RefusedError` unless ``motion_review`` approves exactly ``motion`` on ``geometry``."""
    if motion_review.sha256 != motion.sha256():
        raise RefusedError(
            f"motion {motion.name!r} changed since its review: its SHA-256 is "
            f"{motion.sha256()[:12]}…, the review approved {motion_review.sha256[:12]}…; "
            "review it again"
        )
    if motion_review.geometry_fingerprint != geometry.fingerprint():
        raise RefusedError(
            f"motion {motion.name!r} was reviewed for robot profile "
            f"{motion_review.geometry_fingerprint[:12]}…, this robot is "
            f"{geometry.fingerprint()[:12]}… ({geometry.name}); review it for this robot"
        )
    if not motion_review.approved:
        raise RefusedError(
            f"motion {motion.name!r} is not approved: {motion_review.reason or 'infeasible'}"
        )


def approach_duration_s(distance_rad: float) -> float:
    """The approach's duration for the largest wheel travel ``distance_rad``."""
    return APPROACH_BASE_S + abs(distance_rad) / APPROACH_SPEED_RAD_S


def wheel_setpoints(motion: Motion, geometry: Geometry) -> FloatArray:
    """(M, 6) the exact IK of ``motion.sample(500)``, rad; `RefusedError` if a sample has none."""
    _, poses = motion.sample(CONTROL_RATE_HZ)
    angles = inverse(geometry, poses).angles
    if np.isnan(angles).any():
        row, wheel = (int(i) for i in np.argwhere(np.isnan(angles))[0])
        raise RefusedError(
            f"motion {motion.name!r}: wheel {wheel} cannot reach the sample at "
            f"t = {row / CONTROL_RATE_HZ:.3f} s"
        )
    return angles


def plan_play(
    motion: Motion,
    motion_review: Review,
    geometry: Geometry,
    measured_rad: object,
) -> PlayPlan:
    """The setpoints that take the robot from its measured wheel angles (6,) through ``motion``.

    Raises `RefusedError` when the review does not approve the motion as it is, when the
    measured angles give no pose, or when the approach is not feasible.
    """
    check_approved(motion, motion_review, geometry)
    measured = np.asarray(measured_rad, dtype=np.float64).reshape(6)
    body = wheel_setpoints(motion, geometry)
    distance = float(np.abs(body[0] - measured).max())
    approach: Motion | None = None
    approach_review: Review | None = None
    lead = np.empty((0, 6))
    if distance > APPROACH_SKIP_RAD:
        approach = approach_motion(motion, geometry, measured, distance)
        approach_review = review(approach, geometry, plant=motion_review.plant)
        if not approach_review.approved:
            raise RefusedError(
                f"no safe approach to motion {motion.name!r}: the way from the robot's measured "
                f"pose to the first pose is not feasible ({approach_review.reason}); move the "
                "robot nearer first"
            )
        lead = wheel_setpoints(approach, geometry)[:-1]
    setpoints = to_units(np.concatenate([lead, body]))
    return PlayPlan(
        motion=motion,
        review=motion_review,
        approach=approach,
        approach_review=approach_review,
        setpoints=setpoints,
        approach_setpoints=int(lead.shape[0]),
    )


def approach_motion(
    motion: Motion, geometry: Geometry, measured_rad: FloatArray, distance_rad: float
) -> Motion:
    """A minimum-jerk motion from the pose of the measured wheel angles to the motion's first."""
    low, high = geometry.wheel_limits
    inside = np.clip(measured_rad, low, high)
    fk = forward(geometry, inside[np.newaxis])
    if not fk.converged[0]:
        raise RefusedError(
            "the robot's measured wheel angles "
            f"[{', '.join(f'{a:.4f}' for a in measured_rad)}] rad give no pose (FK did not "
            "converge): move the robot by hand towards home"
        )
    start = fk.poses[0]
    end = motion.at_time(0.0)[0]
    duration = math.ceil(approach_duration_s(distance_rad) * CONTROL_RATE_HZ) / CONTROL_RATE_HZ
    return Motion.create(
        "approach",
        [0.0, duration],
        [start, end],
        [Interpolation.MINIMUM_JERK, Interpolation.MINIMUM_JERK],
        description=f"from the measured pose to the first pose of {motion.name}",
    )
