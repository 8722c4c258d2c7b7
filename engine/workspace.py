"""The reachable workspace: the five feasibility tests of thesis 5.1, with signed margins.

`check(geometry, poses)` tells, for every pose, which tests fail and by how much. Each test gives
a margin that is ≥ 0 exactly when it passes, in mm for the geometric tests and rad for the
angular ones, so that a failure says which part of the robot is at fault and how far off it is.
docs/workspace.md draws each test.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine import workspace_kernel
from engine.geometry import N_WHEELS, Geometry
from engine.kinematics import checked_rows

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]


class Test(enum.IntFlag):
    """The bits of `Check.failed`, one per test of thesis 5.1."""

    __test__ = False  # not a pytest test class, whatever its name

    SUPPORT = 1
    """A hole edge of the ring meets the bottom support or the top stop."""
    TUBES = 2
    """A support tube leaves its hole: it meets the hole's top or bottom edge."""
    COVERING = 4
    """A rod meets the plastic covering of its wheel axis."""
    LINK_ANGLES = 8
    """A rod's flex-angle or ring-angle at the ring is out of range."""
    WHEEL = 16
    """A wheel angle is out of range, or the rod cannot reach its crank circle at all."""


SUPPORT_TESTS = Test.SUPPORT | Test.TUBES
"""The tests of the support structure: the thesis wants them to bound the workspace."""

MARGIN_COLUMNS = ("support_mm", "tubes_mm", "covering_mm", "link_angles_rad", "wheel_rad")
"""The columns of `Check.margins`, in the order of the `Test` bits."""

CHECK_VERSION = 1
"""Bumped whenever the tests change what they compute: stored tables of older versions are
rebuilt even when the robot profile has not changed."""


@dataclass(frozen=True)
class Check:
    """Feasibility of N poses."""

    feasible: BoolArray
    """(N,) True where every test passes."""
    failed: UInt8Array
    """(N,) bitmask of the failed tests (`Test` flags); 0 where feasible."""
    margins: FloatArray
    """(N, 5) signed margin of each test, ≥ 0 where it passes (columns: `MARGIN_COLUMNS`):
    support and tubes and covering clearances in mm, the link angles' and wheel angles' distance
    to their limits in rad (the wheel column turns negative also where a rod cannot reach)."""
    margin: FloatArray
    """(N,) the least margin on a common scale, in mm: angular margins are turned into the
    distance the part's end travels, the rod length for link angles and the crank radius for
    wheel angles. ≥ 0 exactly where feasible."""


def check(geometry: Geometry, poses: FloatArray) -> Check:
    """Run the five tests of thesis 5.1 on poses (N, 6) [x, y, z mm, roll, pitch, yaw rad]."""
    poses = checked_rows("poses", poses)
    # Far outside the workspace some intermediate values overflow or divide by zero; every
    # margin is still a number there (or NaN, counted as failed).
    lengths = float(geometry.link_lengths.mean())
    scale = np.array([1.0, 1.0, 1.0, lengths, geometry.wheel_radius])
    kernel_geometry = workspace_kernel.KernelGeometry.of(geometry, joint_frames(geometry))
    margins, failed, margin = workspace_kernel.margins(kernel_geometry, poses, scale)
    return Check(feasible=failed == 0, failed=failed, margins=margins, margin=margin)


def joint_frames(g: Geometry) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each ring joint's frame (W0, C, A), three (6, 3) unit-vector arrays in the ring frame.

    W0 is the rod's direction at home, from the ring joint down to the crank. A is the
    rotational joint's axis: horizontal and square to the plane in which the rod leans, so that
    the ring-angle α swings the rod in that plane; C = W0 × A completes the frame. The flexible
    hinge bends the rod out of that plane by the flex-angle β:
    w = cos β (cos α W0 + sin α C) + sin β A (thesis figure 5.4a).
    """
    w0 = g.crank_points(np.zeros((1, N_WHEELS)))[0] - g.ring_joints
    w0 /= np.linalg.norm(w0, axis=1, keepdims=True)
    axis = np.cross(np.array([0.0, 0.0, 1.0]), w0)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return w0, np.cross(w0, axis), axis
