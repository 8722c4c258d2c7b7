"""What a play sends: refusals, the approach and its duration rule, the exact IK setpoints."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from engine import Geometry, inverse
from engine.motion import Interpolation, Motion
from engine.review import review
from studio.robot.errors import RefusedError
from studio.robot.messages import SETPOINT_UNIT_RAD
from studio.robot.plan import (
    APPROACH_BASE_S,
    APPROACH_SPEED_RAD_S,
    approach_duration_s,
    plan_play,
    wheel_setpoints,
)

from .conftest import gentle


def test_the_setpoints_are_the_exact_ik_of_the_500_hz_samples(geometry: Geometry) -> None:
    motion = gentle()
    plan = plan_play(motion, review(motion, geometry), geometry, np.zeros(6))
    _, poses = motion.sample(500)
    exact = inverse(geometry, poses).angles
    assert plan.approach is None and plan.total == len(poses) == 601
    assert np.abs(plan.commanded_rad - exact).max() <= SETPOINT_UNIT_RAD / 2


def test_an_unapproved_motion_is_refused_with_its_reason(geometry: Geometry) -> None:
    far = Motion.create("too-far", [0, 1], [[0] * 6, [10, 0, 0, 0, 0, 0]], ["linear"] * 2)
    with pytest.raises(RefusedError) as error:
        plan_play(far, review(far, geometry), geometry, np.zeros(6))
    assert str(error.value) == (
        "motion 'too-far' is not approved: t = 0.802 s: support tube 1 leaves its hole in the "
        "ring by 0.02 mm"
    )


def test_a_motion_edited_after_its_review_is_refused(geometry: Geometry) -> None:
    motion = gentle()
    approved = review(motion, geometry)
    edited = Motion.create("gentle", motion.times_s, motion.poses * 1.01, ["minimum-jerk"] * 3)
    with pytest.raises(RefusedError, match=r"motion 'gentle' changed since its review: its SHA"):
        plan_play(edited, approved, geometry, np.zeros(6))


def test_a_review_for_another_profile_is_refused(geometry: Geometry) -> None:
    motion = gentle()
    other = dataclasses.replace(review(motion, geometry), geometry_fingerprint="ab" * 32)
    with pytest.raises(RefusedError, match=r"was reviewed for robot profile abababababab…"):
        plan_play(motion, other, geometry, np.zeros(6))


def test_the_approach_is_a_reviewed_minimum_jerk_motion_growing_with_the_distance(
    geometry: Geometry,
) -> None:
    motion = gentle()
    start = inverse(geometry, np.array([[2.0, -1.0, 3.0, 0.05, -0.05, 0.1]])).angles[0]
    plan = plan_play(motion, review(motion, geometry), geometry, start)
    assert plan.approach is not None and plan.approach_review is not None
    assert plan.approach_review.approved
    assert set(plan.approach.segment_interpolations) == {Interpolation.MINIMUM_JERK}
    distance = float(np.abs(start).max())
    assert plan.approach.duration_s == pytest.approx(approach_duration_s(distance), abs=2e-3)
    assert plan.approach_setpoints == round(plan.approach.duration_s * 500)
    lead = plan.commanded_rad[: plan.approach_setpoints]
    assert np.abs(lead[0] - start).max() <= SETPOINT_UNIT_RAD / 2  # it starts where the robot is
    speed = np.abs(np.diff(lead, axis=0)).max() * 500
    assert speed <= 1.875 * APPROACH_SPEED_RAD_S * 1.01  # minimum-jerk peak over the mean speed
    body = wheel_setpoints(motion, geometry)
    assert np.abs(plan.commanded_rad[plan.approach_setpoints :] - body).max() <= 25e-6
    assert approach_duration_s(0.0) == APPROACH_BASE_S
    assert approach_duration_s(0.5) == APPROACH_BASE_S + 2.0


def test_no_approach_within_one_encoder_count(geometry: Geometry) -> None:
    motion = gentle()
    plan = plan_play(motion, review(motion, geometry), geometry, np.full(6, 0.004))
    assert plan.approach is None and plan.approach_setpoints == 0


def test_an_infeasible_approach_is_refused(geometry: Geometry) -> None:
    motion = gentle()
    # Wheel angles of a pose outside the workspace (its support tube leaves the ring's hole).
    outside = inverse(geometry, np.array([[10.0, 0, 0, 0, 0, 0]])).angles[0]
    with pytest.raises(
        RefusedError, match=r"no safe approach to motion 'gentle': .*\(t = 0.000 s: support tube 0"
    ):
        plan_play(motion, review(motion, geometry), geometry, outside)
