"""The reachable workspace: the five feasibility tests of thesis 5.1 and parallel singularity.

`check(geometry, poses)` tells, for every pose, which tests fail and by how much. Each test gives
a margin that is ≥ 0 exactly when it passes, in mm for the geometric tests and rad for the
angular ones, so that a failure says which part of the robot is at fault and how far off it is.
docs/workspace.md draws each test.
"""

from __future__ import annotations

import enum
import math
import weakref
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine import workspace_kernel
from engine.geometry import N_WHEELS, Geometry
from engine.kinematics import checked_rows
from engine.rotations import angular_velocity_map
from engine.supports import Supports

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]


class Test(enum.IntFlag):
    """The bits of `Check.failed`: the five tests of thesis 5.1, then parallel singularity."""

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
    SINGULAR = 32
    """The mechanism is past a parallel singularity from home, or closer to one than
    `TRANSMISSION_LIMIT`: there the wheels no longer hold the head (the supports do not
    prevent it; docs/workspace.md)."""


SUPPORT_TESTS = Test.SUPPORT | Test.TUBES
"""The tests of the support structure: the thesis wants them to bound the workspace."""

MARGIN_COLUMNS = (
    "support_mm",
    "tubes_mm",
    "covering_mm",
    "link_angles_rad",
    "wheel_rad",
    "singular_transmission",
)
"""The columns of `Check.margins`, in the order of the `Test` bits."""

TRANSMISSION_LIMIT = 0.04
"""The least transmission a feasible pose keeps: the smallest singular value of the rods' line
matrix (each rod's line in Plücker coordinates, its moment about the ring's centre taken over
the ring joints' mean radius, scaled to unit length), with the sign of its determinant at home.
It is the smallest change of the six lines, as unit 6-vectors (about radians of rod tilt), that
makes them dependent: 0 on a parallel singularity, 0.236 at home. Near the singular surface it
falls by about 0.03 per degree of head rotation, so 0.04 keeps a pose about 1.4° (median over
the near-singular grid poses) from it: the rotation error the thesis accepts from the
firmware's approximate IK (4.4), which must not carry the robot across. It removes 0.56 % of
the thesis grid's feasible poses (docs/workspace.md has the figures)."""

CHECK_VERSION = 2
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

    def failed_tests(self, i: int) -> tuple[Test, ...]:
        """The tests pose ``i`` fails, in `Test` order (empty where it is feasible)."""
        failed = Test(int(self.failed[i]))
        return tuple(test for test in Test if test in failed)


def check(geometry: Geometry, poses: FloatArray, with_angles: bool = False) -> Check:
    """Run the six tests on poses (N, 6) [x, y, z mm, roll, pitch, yaw rad].

    ``with_angles`` also returns the wheel angles, which the tests find on their way: the
    editor's path while dragging needs both, for the price of one pass."""
    poses = checked_rows("poses", poses)
    # Far outside the workspace some intermediate values overflow or divide by zero; every
    # margin is still a number there (or NaN, counted as failed).
    lengths = float(geometry.link_lengths.mean())
    scale = np.array([1.0, 1.0, 1.0, lengths, geometry.wheel_radius, lengths])
    margins, failed, margin, angles = workspace_kernel.margins(
        kernel_geometry(geometry), poses, scale, with_angles
    )
    return Check(feasible=failed == 0, failed=failed, margins=margins, margin=margin, angles=angles)


_KERNEL_GEOMETRIES: dict[int, tuple[weakref.ref[Geometry], workspace_kernel.KernelGeometry]] = {}


def kernel_geometry(geometry: Geometry) -> workspace_kernel.KernelGeometry:
    """The kernel's arrays of ``geometry``, built once per `Geometry` object: the editor checks
    a few hundred poses per drag event, and building them costs as much as checking those."""
    key = id(geometry)
    entry = _KERNEL_GEOMETRIES.get(key)
    if entry is not None and entry[0]() is geometry:
        return entry[1]
    built = workspace_kernel.KernelGeometry.of(geometry, joint_frames(geometry), TRANSMISSION_LIMIT)
    _KERNEL_GEOMETRIES[key] = (
        weakref.ref(geometry, lambda _: _KERNEL_GEOMETRIES.pop(key, None)),
        built,
    )
    return built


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


@dataclass(frozen=True)
class Finding:
    """One part of the robot that breaks its test at a pose, in words and numbers."""

    test: Test
    """The test it fails."""
    part: str
    """The column of `workspace_kernel.DETAIL_COLUMNS` it comes from, e.g. ``tube2_mm``."""
    value: float
    """The part's value: a clearance in mm (negative: the overlap), or an angle in rad."""
    margin_mm: float
    """How far it is past its limit on the common scale of `Check.margin` (< 0)."""
    text: str
    """What happens, for a person: "support tube 2 leaves its hole in the ring by 0.31 mm"."""


def explain(geometry: Geometry, pose: FloatArray) -> tuple[Finding, ...]:
    """Every part that fails its test at ``pose``, (6,) or one row (1, 6) as `check` takes, the
    worst first; empty if feasible."""
    pose = checked_rows("pose", np.asarray(pose, dtype=np.float64).reshape(1, -1))
    values = workspace_kernel.detail(kernel_geometry(geometry), pose)[0]
    s, length = geometry.supports, float(geometry.link_lengths.mean())
    findings = []
    for name, value in zip(workspace_kernel.DETAIL_COLUMNS, values, strict=True):
        if name == "mechanism_transmission":
            finding = _singular(geometry, pose[0], float(value), length)
        else:
            finding = _finding(name, float(value), geometry, s, length)
        if finding is not None:
            findings.append(finding)
    return tuple(sorted(findings, key=lambda f: f.margin_mm))


def _finding(name: str, value: float, g: Geometry, s: Supports, length: float) -> Finding | None:
    """The finding of one detail column, or None where that part passes."""
    part, _, quantity = name.partition("_")
    index = int(part[-1])
    if quantity in ("bottom_mm", "top_mm"):
        stop = "the bottom support" if quantity == "bottom_mm" else "the top stop"
        text = f"hole {index} of the ring hits {stop} by {_overlap(value)}"
        return _failed(Test.SUPPORT, name, value, value, text)
    if part.startswith("tube"):
        text = f"support tube {index} leaves its hole in the ring by {_overlap(value)}"
        return _failed(Test.TUBES, name, value, value, text)
    if quantity == "covering_mm":
        text = f"rod {index} hits the covering of its wheel axis by {_overlap(value)}"
        return _failed(Test.COVERING, name, value, value, text)
    if quantity == "reach":
        text = f"rod {index} cannot reach the crank circle of wheel {index}"
        return _failed(Test.WHEEL, name, value, value * g.wheel_radius, text)
    angle = {
        "flex_rad": (Test.LINK_ANGLES, s.flex_limits, length, f"rod {index}'s flex-angle"),
        "ring_angle_rad": (Test.LINK_ANGLES, s.ring_angle_limits, length,
                           f"rod {index}'s ring-angle"),
        "angle_rad": (Test.WHEEL, g.wheel_limits, g.wheel_radius, f"wheel {index}'s angle"),
    }  # fmt: skip
    test, (low, high), scale, what = angle[quantity]
    past = min(value - low, high - value)
    limit = (
        f"±{math.degrees(high):.0f}°"
        if math.isclose(-low, high)
        else f"[{math.degrees(low):.0f}°, {math.degrees(high):.0f}°]"
    )
    text = f"{what} is {math.degrees(value):.1f}°, beyond its limit of {limit}"
    return _failed(test, name, value, past * scale, text)


def _singular(g: Geometry, pose: FloatArray, transmission: float, length: float) -> Finding | None:
    """The finding of the mechanism's transmission at ``pose`` (6,), or None where it passes."""
    past = transmission - TRANSMISSION_LIMIT
    if past >= 0.0:
        return None
    if transmission < 0.0:
        text = (
            "the mechanism is past a parallel singularity from home: on the way the wheels "
            "would lose hold of the head, and could bring it to another pose"
        )
    else:
        text = (
            f"the mechanism is {rotation_to_singularity_deg(g, pose):.1f}° of head "
            f"rotation from a parallel singularity (transmission {transmission:.4f}, below "
            f"{TRANSMISSION_LIMIT:g})"
        )
    return Finding(Test.SINGULAR, "mechanism_transmission", transmission, past * length, text)


def transmission(geometry: Geometry, poses: FloatArray) -> FloatArray:
    """(N,) the transmission of poses (N, 6): `TRANSMISSION_LIMIT` says what it measures;
    negative past a parallel singularity from home."""
    poses = checked_rows("poses", poses)
    kg = kernel_geometry(geometry)
    margins = workspace_kernel.margins(kg, poses, np.ones(len(MARGIN_COLUMNS)))[0]
    values: FloatArray = margins[:, MARGIN_COLUMNS.index("singular_transmission")]
    return values + kg.transmission_limit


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


def _overlap(clearance_mm: float) -> str:
    """A negative clearance as the overlap, in µm below 0.01 mm so that it never reads 0."""
    overlap = -clearance_mm
    return f"{overlap:.2f} mm" if overlap >= 0.01 else f"{1000 * overlap:.1f} µm"


def _failed(test: Test, part: str, value: float, margin_mm: float, text: str) -> Finding | None:
    if margin_mm >= 0.0:
        return None
    return Finding(test=test, part=part, value=value, margin_mm=margin_mm, text=text)
