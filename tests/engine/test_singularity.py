"""The sixth workspace test: parallel singularities, and the review's assembly-mode check."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from engine import Geometry, inverse
from engine.errors import KinematicsError
from engine.kinematics import forward, jacobian
from engine.motion import Motion
from engine.review import ASSEMBLY_MODE, review
from engine.review_stages import assembly_lost
from engine.rotations import place, rotation_matrices
from engine.workspace import (
    TRANSMISSION_LIMIT,
    Test,
    check,
    explain,
    rotation_to_singularity_deg,
    singularity_side,
    transmission,
)
from tests.poses import reachable_box_poses

FloatArray = npt.NDArray[np.float64]

ISSUE_POSE = np.array(
    [-0.8204, 0.3708, -0.9276, *np.radians([-14.4156, 26.3217, 22.8839])], dtype=np.float64
)
"""A feasible pose by the thesis's five tests, past a parallel singularity on the straight line
from home (issue 11)."""


def _line_matrix(geometry: Geometry, poses: FloatArray) -> FloatArray:
    """(N, 6, 6) the rods' lines in Plücker coordinates, each row of unit length: the reference
    for the kernel, in plain numpy."""
    angles = inverse(geometry, poses).angles
    joints = place(geometry.ring_joints, poses)
    rods = geometry.crank_points(angles) - joints
    rods /= np.linalg.norm(rods, axis=2, keepdims=True)
    moment_mm = float(np.linalg.norm(geometry.ring_joints, axis=1).mean())
    lines = np.concatenate([rods, np.cross(joints - poses[:, None, :3], rods) / moment_mm], axis=2)
    result: FloatArray = lines / np.linalg.norm(lines, axis=2, keepdims=True)
    return result


def _straight_line(count: int) -> FloatArray:
    return np.linspace(0.0, 1.0, count)[:, None] * ISSUE_POSE


def test_transmission_is_the_least_singular_value_with_the_determinants_sign(
    geometry: Geometry,
) -> None:
    poses = reachable_box_poses(geometry, 20_000, seed=11)
    lines = _line_matrix(geometry, poses)
    values = np.linalg.svd(lines, compute_uv=False)
    home_sign = np.sign(np.linalg.det(_line_matrix(geometry, np.zeros((1, 6)))))[0]
    signs = np.sign(np.linalg.det(lines)) * home_sign
    got = transmission(geometry, poses)
    assert np.array_equal(np.sign(got), signs)
    assert (signs < 0).any() and (signs > 0).any()  # both sides are in the sample
    # Power iteration approaches σ₆ from above, never past σ₅; exact where it decides.
    assert np.all(np.abs(got) >= values[:, 5] - 1e-12)
    assert np.all(np.abs(got) <= values[:, 4] + 1e-12)
    near = values[:, 5] < 0.05
    assert near.sum() > 100
    assert np.abs(np.abs(got[near]) - values[near, 5]).max() < 1e-9


def test_its_sign_is_the_jacobians_side_of_the_singularity(geometry: Geometry) -> None:
    poses = reachable_box_poses(geometry, 20_000, seed=12)
    det = np.linalg.det(jacobian(geometry, poses))
    home = np.linalg.det(jacobian(geometry, np.zeros((1, 6))))[0]
    assert np.array_equal(np.sign(transmission(geometry, poses)), np.sign(det * home))


def test_home_is_far_from_any_singularity(geometry: Geometry) -> None:
    home = transmission(geometry, np.zeros((1, 6)))[0]
    assert home == pytest.approx(0.2364, abs=1e-4)
    assert home > 5 * TRANSMISSION_LIMIT


def test_the_straight_move_of_issue_11_crosses_a_singularity_that_the_five_tests_miss(
    geometry: Geometry,
) -> None:
    poses = _straight_line(601)
    result = check(geometry, poses)
    five = Test.SUPPORT | Test.TUBES | Test.COVERING | Test.LINK_ANGLES | Test.WHEEL
    assert not np.any(result.failed & five)
    det = np.linalg.det(jacobian(geometry, poses))
    assert det[0] > 0 > det[-1]
    assert result.failed[-1] == Test.SINGULAR
    # The danger is real: FK from home of the end's wheel angles finds another pose.
    end = forward(geometry, inverse(geometry, poses[-1:]).angles)
    assert not (end.converged[0] and np.allclose(end.poses[0], poses[-1], atol=1e-6))
    assert "past a parallel singularity" in explain(geometry, poses[-1])[0].text


def test_the_margin_changes_sign_where_the_transmission_meets_the_limit(
    geometry: Geometry,
) -> None:
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if transmission(geometry, mid * ISSUE_POSE[None])[0] >= TRANSMISSION_LIMIT:
            lo = mid
        else:
            hi = mid
    result = check(geometry, np.stack([lo * ISSUE_POSE, hi * ISSUE_POSE]))
    assert result.margins[0, 5] >= 0.0 > result.margins[1, 5]
    assert result.failed.tolist() == [0, Test.SINGULAR]


def test_check_marks_the_singular_bit_exactly_where_its_margin_is_negative(
    geometry: Geometry,
) -> None:
    poses = reachable_box_poses(geometry, 20_000, seed=13)
    result = check(geometry, poses)
    singular = (result.failed & Test.SINGULAR) != 0
    assert np.array_equal(singular, result.margins[:, 5] < 0.0)
    np.testing.assert_allclose(
        result.margins[:, 5], transmission(geometry, poses) - TRANSMISSION_LIMIT, rtol=0, atol=1e-16
    )
    assert singular.any()


def test_explain_says_how_far_the_head_may_turn(geometry: Geometry) -> None:
    s = np.linspace(0.9, 1.0, 2001)
    values = transmission(geometry, s[:, None] * ISSUE_POSE)
    near = s[np.argmin(np.abs(values - 0.02))] * ISSUE_POSE
    (finding,) = explain(geometry, near)
    assert finding.test == Test.SINGULAR
    estimate = rotation_to_singularity_deg(geometry, near)
    assert f"{estimate:.1f}° of head rotation from a parallel singularity" in finding.text
    # Along the straight line the head turns at least as far as the steepest way needs.
    crossing = s[np.argmax(values < 0.0)] * ISSUE_POSE
    turned = _rotation_between_deg(near, crossing)
    assert 0.3 * turned < estimate < 1.1 * turned


def _rotation_between_deg(a: FloatArray, b: FloatArray) -> float:
    R = rotation_matrices(np.stack([a[3:], b[3:]]))
    cosine = (np.trace(R[0].T @ R[1]) - 1.0) / 2.0
    return math.degrees(math.acos(min(max(cosine, -1.0), 1.0)))


def test_the_review_rejects_the_straight_move_naming_the_singularity(
    geometry: Geometry,
) -> None:
    motion = Motion.create(
        "singular-move", [0.0, 6.0, 7.0], [np.zeros(6), ISSUE_POSE, ISSUE_POSE], ["linear"] * 3
    )
    r = review(motion, geometry)
    assert not r.approved
    assert r.reason is not None and "parallel singularity" in r.reason
    assert r.failed_counts["singular"] > 0
    assert r.first_infeasible_s is not None and 5.0 < r.first_infeasible_s < 6.0


def test_the_side_from_known_angles_is_the_transmissions_sign(geometry: Geometry) -> None:
    # Random reachable poses, and the line from home through the singularity: both sides.
    poses = np.concatenate([reachable_box_poses(geometry, 20_000, seed=12), _straight_line(201)])
    angles = inverse(geometry, poses).angles
    reachable = ~np.isnan(angles).any(axis=1)
    poses, angles = poses[reachable], angles[reachable]
    expected = np.sign(transmission(geometry, poses))
    got = singularity_side(geometry, poses, angles)
    assert (expected < 0).sum() > 50 and (expected > 0).sum() > 50  # both sides are tried
    np.testing.assert_array_equal(got, expected)
    # The side is the poses' with *their* angles: FK's answers for simulated angles too.
    solved = forward(geometry, angles, initial=poses)
    np.testing.assert_array_equal(singularity_side(geometry, solved.poses, angles), expected)


def test_the_side_needs_angles_of_the_poses_shape(geometry: Geometry) -> None:
    with pytest.raises(KinematicsError, match=r"angles must have the poses' shape \(2, 6\)"):
        singularity_side(geometry, np.zeros((2, 6)), np.zeros((3, 6)))


def test_a_simulated_head_past_the_singularity_or_nowhere_is_lost(geometry: Geometry) -> None:
    simulated = np.stack([np.zeros(6), ISSUE_POSE, np.full(6, np.nan), 0.5 * ISSUE_POSE])
    feasible = np.array([True, True, True, False])
    angles = np.full_like(simulated, np.nan)
    found = ~np.isnan(simulated).any(axis=1)
    angles[found] = inverse(geometry, simulated[found]).angles
    lost = assembly_lost(geometry, simulated, angles, feasible)
    assert lost.tolist() == [False, True, True, False]


def test_the_review_counts_lost_samples_beside_the_workspace_tests(geometry: Geometry) -> None:
    down = np.array([0.0, 0.0, 0.0, 0.0, 0.2, 0.0])
    nod = Motion.create("nod", [0.0, 1.0, 2.0], [np.zeros(6), down, np.zeros(6)], ["cubic"] * 3)
    r = review(nod, geometry)
    assert r.approved and r.failed_counts[ASSEMBLY_MODE] == 0
    assert not r.assembly_lost.any()
