"""The reachable workspace: the five feasibility tests of thesis 5.1 and parallel singularity.

`check(geometry, poses)` tells, for every pose, which tests fail and by how much. Each test gives
a margin that is ≥ 0 exactly when it passes, in mm for the geometric tests and rad for the
angular ones, so that a failure says which part of the robot is at fault and how far off it is.
`engine.workspace_specs` lists the tests, their columns and their words; docs/workspace.md
draws each test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine import workspace_kernel
from engine.errors import KinematicsError
from engine.geometry import N_WHEELS, Geometry
from engine.kinematics import checked_rows
from engine.rotations import angular_velocity_map
from engine.workspace_geometry import KERNEL_GEOMETRIES, joint_frames, kernel_geometry
from engine.workspace_pull import PullInside, pull_inside
from engine.workspace_specs import (
    DETAIL_SLICES,
    MARGIN_COLUMNS,
    SUPPORT_TESTS,
    TESTS,
    TRANSMISSION_LIMIT,
    Test,
)

__all__ = [
    "CHECK_VERSION",
    "MARGIN_COLUMNS",
    "SUPPORT_TESTS",
    "TESTS",
    "TRANSMISSION_LIMIT",
    "Check",
    "Finding",
    "PullInside",
    "Test",
    "check",
    "explain",
    "joint_frames",
    "kernel_geometry",
    "pull_inside",
    "rotation_to_singularity_deg",
    "transmission",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]
_FLOAT64 = np.dtype(np.float64)  # native float64: any other dtype is converted first

CHECK_VERSION = 2
"""Bumped whenever the tests change what they compute: stored tables of older versions are
rebuilt even when the robot profile has not changed."""


@dataclass(frozen=True, init=False)
class Check:
    """Feasibility of N poses."""

    feasible: BoolArray
    """(N,) True where every test passes."""
    failed: UInt8Array
    """(N,) bitmask of the failed tests (`Test` flags); 0 where feasible."""
    margins: FloatArray
    """(N, 6) signed margin of each test, ≥ 0 where it passes (columns: `MARGIN_COLUMNS`):
    support and tubes and covering clearances in mm, the link angles' and wheel angles' distance
    to their limits in rad (the wheel column turns negative also where a rod cannot reach), and
    the transmission less `TRANSMISSION_LIMIT` (dimensionless, about rad of rod tilt)."""
    margin: FloatArray
    """(N,) the least margin on a common scale, in mm: angular margins are turned into the
    distance the part's end travels, the rod length for link angles and the transmission, the
    crank radius for wheel angles. ≥ 0 exactly where feasible."""
    angles: FloatArray | None = None
    """(N, 6) the wheel angles of the exact IK, rad, NaN where unreachable or out of range (as
    `engine.kinematics.inverse`), when asked for with ``check(..., with_angles=True)``."""

    def __init__(
        self,
        feasible: BoolArray,
        failed: UInt8Array,
        margins: FloatArray,
        margin: FloatArray,
        angles: FloatArray | None = None,
    ) -> None:
        # A frozen dataclass's own __init__ sets each field through object.__setattr__, a
        # tenth of a single-pose `check`; that call only writes the instance's __dict__, and
        # this does so directly (tests/engine/test_workspace.py checks it takes every field).
        fields = self.__dict__
        fields["feasible"] = feasible
        fields["failed"] = failed
        fields["margins"] = margins
        fields["margin"] = margin
        fields["angles"] = angles

    def failed_tests(self, i: int) -> tuple[Test, ...]:
        """The tests pose ``i`` fails, in `Test` order (empty where it is feasible)."""
        bits = int(self.failed[i])
        return tuple(spec.test for spec in TESTS if bits & spec.test)


def check(geometry: Geometry, poses: FloatArray, with_angles: bool = False) -> Check:
    """Run the six tests on poses (N, 6) [x, y, z mm, roll, pitch, yaw rad].

    ``with_angles`` also returns the wheel angles, which the tests find on their way: the
    editor's path while dragging needs both, for the price of one pass."""
    # Scripts check one pose per call as often as a batch, and then the Python around the
    # kernel is most of the cost: a float64 (N, 6) array goes straight in, and the kernel
    # itself tells whether every value is finite.
    if (
        type(poses) is not np.ndarray
        or poses.dtype is not _FLOAT64
        or poses.ndim != 2
        or poses.shape[1] != N_WHEELS
    ):
        poses = checked_rows("poses", poses)
    entry = KERNEL_GEOMETRIES.get(id(geometry))  # `kernel_geometry`'s hit, without the call
    kg = entry[1] if entry is not None and entry[0]() is geometry else kernel_geometry(geometry)
    # Far outside the workspace some intermediate values overflow or divide by zero; every
    # margin is still a number there (or NaN, counted as failed).
    found = workspace_kernel.margins(kg, poses, with_angles)
    if found is None:
        checked_rows("poses", poses)  # raises, naming the first value that is not finite
    assert found is not None
    margins, failed, margin, feasible, angles = found
    return Check(feasible, failed, margins, margin, angles)


@dataclass(frozen=True)
class Finding:
    """One part of the robot that breaks its test at a pose, in words and numbers."""

    test: Test
    """The test it fails."""
    part: str
    """The column of `workspace_specs.DETAIL_COLUMNS` it comes from, e.g. ``tube2_mm``."""
    value: float
    """The part's value: a clearance in mm (negative: the overlap), or an angle in rad."""
    margin_mm: float
    """How far it is past its limit on the common scale of `Check.margin` (< 0)."""
    text: str
    """What happens, for a person: "support tube 2 leaves its hole in the ring by 0.31 mm"."""


def explain(geometry: Geometry, pose: FloatArray) -> tuple[Finding, ...]:
    """Every part that fails its test at ``pose``, (6,) or one row (1, 6) as `check` takes, the
    worst first; empty if feasible. The parts and their words are the specs' (`TESTS`)."""
    pose = checked_rows("pose", np.asarray(pose, dtype=np.float64).reshape(1, -1))
    values = workspace_kernel.detail(kernel_geometry(geometry), pose)[0]
    findings = []
    for spec, columns in DETAIL_SLICES:
        scale = spec.scale(geometry)
        for part, value in zip(spec.parts, values[columns].tolist(), strict=True):
            margin_mm = part.reading.past(value, geometry) * scale
            if margin_mm >= 0.0:
                continue
            text = part.reading.text(
                value, geometry, lambda: rotation_to_singularity_deg(geometry, pose[0])
            )
            findings.append(Finding(spec.test, part.column, value, margin_mm, text))
    return tuple(sorted(findings, key=lambda f: f.margin_mm))


def transmission(geometry: Geometry, poses: FloatArray) -> FloatArray:
    """(N,) the transmission of poses (N, 6): `TRANSMISSION_LIMIT` says what it measures;
    negative past a parallel singularity from home."""
    poses = checked_rows("poses", poses)
    kg = kernel_geometry(geometry)
    found = workspace_kernel.margins(kg, poses)
    assert found is not None  # checked_rows lets finite values through only
    values: FloatArray = found[0][:, _SINGULAR_COLUMN]
    return values + kg.transmission_limit


def singularity_side(geometry: Geometry, poses: FloatArray, angles: FloatArray) -> FloatArray:
    """(N,) the sign of the transmission of poses (N, 6) whose wheel angles (N, 6) are known,
    e.g. forward kinematics' answers: +1 on home's side of the parallel singularity, −1 past
    it, 0 on it. It is `transmission`'s sign (the same LU factors decide it) without the IK,
    the other tests or the singular value: what asks only "has the assembly flipped?" pays
    for no more."""
    poses = checked_rows("poses", poses)
    angles = checked_rows("angles", angles)
    if angles.shape != poses.shape:
        raise KinematicsError(
            f"angles must have the poses' shape {poses.shape}, got {angles.shape}"
        )
    return workspace_kernel.sides(kernel_geometry(geometry), poses, angles)


_SINGULAR_COLUMN = [spec.test for spec in TESTS].index(Test.SINGULAR)


def rotation_to_singularity_deg(
    geometry: Geometry, pose: FloatArray, step_rad: float = 1e-6
) -> float:
    """How far the head at ``pose`` (6,) may turn before the transmission reaches 0, deg: its
    value over its gradient with respect to the head's rotation (a first-order estimate,
    within a few % at the limit: the transmission falls nearly linearly there)."""
    pose = np.asarray(pose, dtype=np.float64).reshape(6)
    steps = np.zeros((7, 6))
    steps[:] = pose
    for k in range(3):
        steps[1 + 2 * k, 3 + k] += step_rad
        steps[2 + 2 * k, 3 + k] -= step_rad
    values = transmission(geometry, steps)
    by_rpy = (values[1::2] - values[2::2]) / (2.0 * step_rad)
    # ω = E·d(rpy), so the gradient over the rotation vector is E⁻ᵀ times the one over rpy.
    E = angular_velocity_map(pose[None, 3:])[0]
    by_rotation = np.linalg.solve(E.T, by_rpy)
    return math.degrees(abs(values[0]) / float(np.linalg.norm(by_rotation)))
