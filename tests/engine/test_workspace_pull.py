"""Pull inside: poses with the margin stay, the others move to the nearest pose that keeps it."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from scipy.optimize import minimize

from engine import Geometry, KinematicsError
from engine import workspace_pull as pull
from engine.workspace import check, explain, kernel_geometry, pull_inside
from engine.workspace_specs import DETAIL_COLUMNS
from tests.poses import box_poses

FloatArray = npt.NDArray[np.float64]
MARGIN = pull.LIBRARY_MARGIN_MM
TOP_Z_MM = 9.5
"""Where the holes' top edges meet the top stop with the ring level (docs/workspace.md)."""


def _scale(result: pull.PullInside) -> FloatArray:
    w = result.mm_per_rad
    return np.array([1.0, 1.0, 1.0, w, w, w])


def _inside(geometry: Geometry, count: int, seed: int) -> FloatArray:
    """``count`` box poses that keep the library's margin."""
    poses = box_poses(400_000, seed)
    return poses[check(geometry, poses).margin >= MARGIN][:count]


def _slightly_outside(geometry: Geometry, count: int, seed: int) -> FloatArray:
    """Poses a little outside: feasible ones pushed 10 to 30 % further from home, where they
    lose the margin."""
    rng = np.random.default_rng(seed)
    poses = _inside(geometry, 4 * count, seed) * rng.uniform(1.1, 1.3, (4 * count, 1))
    return poses[check(geometry, poses).margin < MARGIN][:count]


def test_poses_with_the_margin_come_back_unchanged(geometry: Geometry) -> None:
    inside = _inside(geometry, 3000, seed=1)
    assert len(inside) == 3000
    result = pull_inside(geometry, inside)
    assert np.array_equal(result.poses, inside)
    assert result.succeeded.all() and not result.moved.any()
    assert np.array_equal(result.distance_mm, np.zeros(len(inside)))
    assert np.array_equal(result.margin_mm, check(geometry, inside).margin)
    assert set(result.limiting) == set(result.blocking) == {None}


def test_poses_outside_are_pulled_to_the_margin(geometry: Geometry) -> None:
    outside = np.concatenate([box_poses(600, seed=2), _slightly_outside(geometry, 400, seed=3)])
    before = check(geometry, outside).margin
    assert (before < MARGIN).mean() > 0.95
    result = pull_inside(geometry, outside)
    after = check(geometry, result.poses)
    assert result.succeeded.all()
    assert (after.margin >= MARGIN).all() and after.feasible.all()
    assert np.array_equal(result.margin_mm, after.margin)
    assert np.array_equal(result.moved, before < MARGIN)
    # A pulled pose ends on the margin's edge, not deeper inside: the edge is nearer.
    assert np.abs(after.margin[result.moved] - MARGIN).max() < 1e-4
    moved = np.linalg.norm((result.poses - outside) * _scale(result), axis=1)
    assert np.allclose(result.distance_mm, moved, rtol=0.0, atol=1e-12)
    assert all(
        name in DETAIL_COLUMNS for name, m in zip(result.limiting, result.moved, strict=True) if m
    )


def test_a_pull_is_no_longer_than_the_segment_to_home(geometry: Geometry) -> None:
    """The last point of the segment from home that keeps the margin is one candidate: the
    pull is never farther than it."""
    outside = np.concatenate([box_poses(300, seed=4), _slightly_outside(geometry, 200, seed=5)])
    result = pull_inside(geometry, outside)
    margins = pull._Margins.of(geometry, result.mm_per_rad)
    edge = pull._segment_point(margins, outside, MARGIN + pull.AIM_ABOVE_MM)
    along = np.linalg.norm((edge - outside) * _scale(result), axis=1)
    assert (result.distance_mm <= along + 1e-9).all()


def test_no_nearby_pose_with_the_margin_is_nearer(geometry: Geometry) -> None:
    """Near-minimal: a dense random search around each pulled pose (within 0.02, 0.2 and 1 mm
    of the weighted distance) finds no pose that keeps the margin and lies nearer the original
    by more than 1 µm, and a 1 µm step from the pulled pose towards the original loses it."""
    outside = _slightly_outside(geometry, 120, seed=6)
    result = pull_inside(geometry, outside)
    scale, rng = _scale(result), np.random.default_rng(7)
    at, origins = result.poses * scale, outside * scale
    for radius in (0.02, 0.2, 1.0):
        steps = rng.normal(size=(len(at), 1500, 6))
        steps *= radius * rng.uniform(0, 1, (len(at), 1500, 1)) ** (1 / 6)
        steps /= np.linalg.norm(steps, axis=2, keepdims=True)
        probes = (at[:, None, :] + steps).reshape(-1, 6)
        keeps = (check(geometry, probes / scale).margin >= MARGIN).reshape(len(at), -1)
        far = np.linalg.norm(probes.reshape(len(at), -1, 6) - origins[:, None, :], axis=2)
        nearest = np.where(keeps, far, np.inf).min(axis=1)
        assert (nearest >= result.distance_mm - 1e-3).all(), radius
    towards = (origins - at) / np.linalg.norm(origins - at, axis=1, keepdims=True)
    closer = (at + 1e-3 * towards) / scale
    assert (check(geometry, closer).margin < MARGIN).all()


def test_a_keyframe_15_mm_too_high_comes_down_to_the_top(geometry: Geometry) -> None:
    high = np.array([[0.0, 0.0, TOP_Z_MM + 15.0, 0.0, 0.0, 0.0]])
    result = pull_inside(geometry, high)
    assert result.succeeded[0] and result.moved[0]
    expected = np.array([0.0, 0.0, TOP_Z_MM - MARGIN, 0.0, 0.0, 0.0])
    assert np.abs(result.poses[0] - expected).max() < 1e-5
    assert math.isclose(result.distance_mm[0], 15.0 + MARGIN, abs_tol=1e-5)
    assert result.limiting[0] is not None and result.limiting[0].endswith("_top_mm")
    # Off centre and tilted, it comes down no farther than straight down to that pose's top:
    # here less, levelling the ring (5.4°, 1.7 mm of the distance) to come down only to 9.2 mm.
    pose = np.array([2.0, -1.5, 0.0, 0.08, -0.05, 0.2])
    top = _highest_z(geometry, pose)
    pose[2] = top + 15.0
    result = pull_inside(geometry, pose[None])
    assert result.succeeded[0] and result.distance_mm[0] < 15.0
    assert top <= result.poses[0, 2] <= TOP_Z_MM - MARGIN + 1e-6


def _highest_z(geometry: Geometry, pose: FloatArray) -> float:
    """The highest z at which ``pose`` (its other coordinates) keeps the margin, by bisection."""
    low, high = 0.0, 20.0
    for _ in range(60):
        middle, probe = 0.5 * (low + high), pose.copy()
        probe[2] = middle
        low, high = (
            (middle, high) if check(geometry, probe[None]).margin[0] >= MARGIN else (low, middle)
        )
    return low


def test_a_roll_too_far_turns_back(geometry: Geometry) -> None:
    roll = np.array([[0.0, 0.0, 0.0, math.radians(35.0), 0.0, 0.0]])
    assert explain(geometry, roll)
    result = pull_inside(geometry, roll)
    assert result.succeeded[0]
    assert math.radians(24.0) < result.poses[0, 3] < math.radians(30.0)
    # Not farther than turning back alone, which keeps the margin at the roll found by bisection.
    low, high = 0.0, math.radians(35.0)
    for _ in range(60):
        middle = 0.5 * (low + high)
        keeps = check(geometry, np.array([[0, 0, 0, middle, 0, 0.0]])).margin[0] >= MARGIN
        low, high = (middle, high) if keeps else (low, middle)
    assert result.distance_mm[0] <= (math.radians(35.0) - low) * result.mm_per_rad + 1e-9


def test_far_and_wild_poses_are_pulled_or_say_why(geometry: Geometry) -> None:
    wild = np.array(
        [
            [0.0, 0.0, 200.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 3.0],
            [1e6, -1e6, 1e6, 1e3, -1e3, 1e3],
            [30.0, 30.0, -30.0, 1.0, 1.0, 1.0],
        ]
    )
    result = pull_inside(geometry, wild)
    assert result.succeeded.all()
    assert (check(geometry, result.poses).margin >= MARGIN).all()


def test_an_impossible_margin_names_what_blocks(geometry: Geometry) -> None:
    poses = np.array([[0.0, 0.0, 15.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.6, 0.0, 0.0]])
    home_margin = check(geometry, np.zeros((1, 6))).margin[0]
    result = pull_inside(geometry, poses, margin_mm=home_margin + 10.0)
    assert not result.succeeded.any() and not result.moved.any()
    assert np.array_equal(result.poses, poses)
    assert np.isnan(result.distance_mm).all()
    assert set(result.limiting) == {None}
    assert all(name in DETAIL_COLUMNS for name in result.blocking)


def test_the_weight_is_the_ring_joints_radius_and_can_be_chosen(geometry: Geometry) -> None:
    assert math.isclose(pull.rotation_weight(geometry), 17.93, abs_tol=0.01)
    pose = np.array([[0.0, 0.0, 0.0, math.radians(32.0), 0.0, 0.0]])
    light, heavy = pull_inside(geometry, pose), pull_inside(geometry, pose, mm_per_rad=200.0)
    assert heavy.mm_per_rad == 200.0 and light.mm_per_rad == pull.rotation_weight(geometry)
    turned = [abs(math.radians(32.0) - r.poses[0, 3]) for r in (light, heavy)]
    assert turned[1] < turned[0]  # turning back costs more: the heavy weight moves more instead


def test_each_pose_is_pulled_as_if_alone(geometry: Geometry) -> None:
    poses = np.concatenate([box_poses(15, seed=8), _inside(geometry, 5, seed=9)])
    together = pull_inside(geometry, poses)
    for i, pose in enumerate(poses):
        alone = pull_inside(geometry, pose[None])
        assert np.array_equal(alone.poses[0], together.poses[i])


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"margin_mm": -0.1}, "margin_mm"),
        ({"margin_mm": math.nan}, "margin_mm"),
        ({"mm_per_rad": 0.0}, "mm_per_rad"),
        ({"mm_per_rad": math.inf}, "mm_per_rad"),
    ],
)
def test_bad_options_are_refused_by_name(
    geometry: Geometry, options: dict[str, float], field: str
) -> None:
    with pytest.raises(pull.PullInsideError, match=field):
        pull_inside(geometry, np.zeros((1, 6)), **options)


def test_bad_poses_are_refused_by_name(geometry: Geometry) -> None:
    with pytest.raises(KinematicsError, match="poses"):
        pull_inside(geometry, np.zeros((2, 5)))
    with pytest.raises(KinematicsError, match=r"poses\[0, 2\]"):
        pull_inside(geometry, np.array([[0.0, 0.0, math.nan, 0.0, 0.0, 0.0]]))
    with pytest.raises(pull.PullInsideError, match=r"poses\[1, 3\] = 2e\+06 is beyond ±1e\+06"):
        pull_inside(geometry, np.array([[0.0] * 6, [0.0, 0.0, 0.0, 2e6, 0.0, 0.0]]))


def test_the_margins_are_those_of_check(geometry: Geometry) -> None:
    """The module's own kernel arrays and part margins agree with `engine.workspace`'s."""
    margins = pull._Margins.of(geometry, 1.0)
    assert np.array_equal(margins.kg.packed, kernel_geometry(geometry).packed)
    poses = np.concatenate([box_poses(5000, seed=10), _inside(geometry, 500, seed=11)])
    least = margins.values(poses).min(axis=1)  # the same to rounding: scale · (v − limit)
    assert np.allclose(least, check(geometry, poses).margin, rtol=0.0, atol=1e-12)
    assert np.array_equal(margins.least(poses), check(geometry, poses).margin)
    assert set(margins.names) == set(DETAIL_COLUMNS)


def test_the_least_distance_step_is_the_quadratic_programs() -> None:
    """Lawson and Hanson's least distance against SLSQP on random half-spaces."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        rows = rng.normal(size=(int(rng.integers(1, 25)), 6))
        rows /= np.linalg.norm(rows, axis=1, keepdims=True)
        right = rng.normal(size=len(rows)) - rng.uniform(0.0, 2.0)
        found = np.zeros(6)
        solved = pull._least_distance(rows, right, found)
        reference = _shortest_by_slsqp(rows, right)
        if solved:
            assert (rows @ found - right).min() > -1e-9
            assert np.linalg.norm(found) <= np.linalg.norm(reference) + 1e-6
        else:  # no x keeps every half-space: SLSQP finds none either
            assert (rows @ reference - right).min() < -1e-6


def _shortest_by_slsqp(rows: FloatArray, right: FloatArray) -> FloatArray:
    found = minimize(
        lambda x: x @ x,
        np.zeros(rows.shape[1]),
        jac=lambda x: 2.0 * x,
        constraints=[{"type": "ineq", "fun": lambda x: rows @ x - right, "jac": lambda x: rows}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 1000},
    )
    result: FloatArray = found.x
    return result
