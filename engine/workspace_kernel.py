"""The six workspace margins (thesis 5.1 and parallel singularity) for one pose at a time, in numba.

`engine.workspace.check` is the public face; this module holds its inner loop. The tests are
exact geometry on a handful of numbers per wheel, so a compiled loop over poses, with every
intermediate in registers, runs them several times faster than numpy's whole-array passes
(about 1,100 element operations per pose, each a trip through memory). docs/workspace.md
derives each test; the docstrings here and in `engine.workspace_primitives` say how each is
computed. Where each test writes its margin and its parts comes from `engine.workspace_specs`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from engine import singular_value, workspace_margins, workspace_primitives
from engine.geometry import N_WHEELS, Geometry
from engine.kernel_stamp import code_stamp
from engine.singular_value import determinant_sign
from engine.supports import N_TUBES
from engine.workspace_margins import (
    LAYOUT,
    M_SINGULAR,
    M_SUPPORT,
    M_TUBES,
    TRANSMISSION,
    rods,
    support,
    transmission,
    tubes,
)
from engine.workspace_primitives import line_row, rotation
from engine.workspace_specs import DETAIL_COLUMNS, N_MARGINS, TESTS

FloatArray = npt.NDArray[np.float64]
UInt8Array = npt.NDArray[np.uint8]
BoolArray = npt.NDArray[np.bool_]

_NO_ANGLES, _NO_DETAIL = np.empty((0, N_WHEELS)), np.empty((0, len(DETAIL_COLUMNS)))
_NO_FAILED, _NO_LEAST, _NO_FEASIBLE = np.empty(0, np.uint8), np.empty(0), np.empty(0, np.bool_)
"""Outputs not asked for: the kernel writes no element of a zero-length array, so one each,
shared by every call and thread, saves an allocation a call (a single-pose `check` is a few
µs in all)."""


def _packing(*shapes: tuple[int, ...]) -> tuple[tuple[tuple[int, ...], int, int], ...]:
    """Each shape with its [start, stop) in a flat array that holds them in turn."""
    spans, start = [], 0
    for shape in shapes:
        stop = start + math.prod(shape)
        spans.append((shape, start, stop))
        start = stop
    return tuple(spans)


_PACKING = _packing((N_WHEELS, 16), (N_WHEELS, 9), (N_TUBES, 5), (N_WHEELS, 3), (16,), (N_MARGINS,))
"""Where `KernelGeometry.packed` holds wheels, frames, holes, coverings, scalars and scale."""
(_W, _W_END), (_F, _F_END), (_H, _H_END), (_C, _C_END), (_S, _S_END), (_K, _K_END) = (
    span[1:] for span in _PACKING
)


@dataclass(frozen=True)
class KernelGeometry:
    """The numbers the kernel reads, as contiguous float64 arrays (numba takes no dataclasses):
    views of one array, `packed`, that the kernel takes as one argument (each argument costs a
    single-pose call about 0.1 µs)."""

    packed: FloatArray
    """All of the arrays below, flat, in their order (`_PACKING`)."""
    wheels: FloatArray
    """(6, 16) per wheel: centre B (3), crank direction c (3), up u (3), ring joint J (3),
    covering segment start q0 (3), rod length L."""
    frames: FloatArray
    """(6, 9) per wheel: the ring joint's frame W0, C, A (see `workspace.joint_frames`)."""
    holes: FloatArray
    """(3, 5) per hole: its centre in the ring frame (3), its tube's foot x, y in the base."""
    coverings: FloatArray
    """(6, 3) per wheel: the covering segment's direction q1 − q0."""
    scalars: FloatArray
    """(16,) wheel radius, wheel limits (2), ring thickness, hole radius, tube radius,
    bottom z, top z, rod + covering radius, flex limits (2), ring-angle limits (2), the
    moment length of the line matrix (mm), home's sign of its determinant (±1) and the
    least transmission a pose needs."""
    scale: FloatArray
    """(N_MARGINS,) each margin's `TestSpec.scale`: what turns it into mm for the least
    margin."""

    @classmethod
    def of(
        cls,
        g: Geometry,
        frames: tuple[FloatArray, FloatArray, FloatArray],
        transmission_limit: float,
    ) -> KernelGeometry:
        s = g.supports
        segments = np.repeat(s.covering_segments, 2, axis=0)  # pair k covers wheels 2k, 2k+1
        wheels = np.column_stack(
            [
                g.wheel_centers,
                g.crank_dirs,
                g.crank_ups,
                g.ring_joints,
                segments[:, 0, :],
                g.link_lengths,
            ]
        )
        holes = np.column_stack([s.hole_centers, s.tube_centers[:, :2]])
        low, high = g.wheel_limits
        scalars = np.array(
            [
                g.wheel_radius,
                low,
                high,
                s.ring_thickness,
                s.hole_radius,
                s.tube_radius,
                s.bottom_z,
                s.top_z,
                s.rod_radius + s.covering_radius,
                *s.flex_limits,
                *s.ring_angle_limits,
                float(np.linalg.norm(g.ring_joints, axis=1).mean()),
                1.0,
                transmission_limit,
            ]
        )
        parts = (
            wheels,
            np.column_stack(frames),
            holes,
            segments[:, 1, :] - segments[:, 0, :],
            scalars,
            np.array([spec.scale(g) for spec in TESTS]),
        )
        packed = np.concatenate([np.asarray(a, dtype=np.float64).ravel() for a in parts])
        if [a.size for a in parts] != [stop - start for _, start, stop in _PACKING]:
            raise ValueError("the kernel's arrays do not have the shapes of _PACKING")
        views = [packed[start:stop].reshape(shape) for shape, start, stop in _PACKING]
        draft = cls(packed, *views)
        # Home fixes which sign of the line matrix's determinant is "this side".
        home = detail(draft, np.zeros((1, 6)))[0, TRANSMISSION]
        draft.scalars[14] = 1.0 if home >= 0.0 else -1.0
        return draft

    @property
    def transmission_limit(self) -> float:
        return float(self.scalars[15])


Margins = tuple[FloatArray, UInt8Array, FloatArray, BoolArray, FloatArray | None]


def margins(kg: KernelGeometry, poses: FloatArray, with_angles: bool = False) -> Margins | None:
    """The (N, 6) margins of poses (N, 6) (float64), the (N,) bitmask of the negative
    ones (bit j for column j), the (N,) least margin on a common scale (column j times
    ``kg.scale[j]``) and the (N,) feasible flags, as `engine.workspace.Check`, and if asked the
    (N, 6) wheel angles of the exact IK (NaN where a rod cannot reach or a wheel is out of
    range, as `engine.kinematics.inverse`), which the loop finds on its way. A NaN margin
    counts as failed. None if a pose holds a value that is not finite."""
    n = poses.shape[0]
    out, failed, least = np.empty((n, N_MARGINS)), np.empty(n, np.uint8), np.empty(n)
    feasible = np.empty(n, np.bool_)
    angles = np.empty((n, N_WHEELS)) if with_angles else _NO_ANGLES
    poses = np.ascontiguousarray(poses)  # one compiled layout: C
    if not _kernel(poses, kg.packed, out, _NO_DETAIL, angles, failed, least, feasible):
        return None
    return out, failed, least, feasible, (angles if with_angles else None)


def detail(kg: KernelGeometry, poses: FloatArray) -> FloatArray:
    """(N, len(DETAIL_COLUMNS)) per-part values of poses (N, 6) (finite float64):
    what a failure report reads. The same loop as `margins`, writing each part's value as it
    goes."""
    n = poses.shape[0]
    out, parts = np.empty((n, N_MARGINS)), np.empty((n, len(DETAIL_COLUMNS)))
    poses = np.ascontiguousarray(poses)
    _kernel(poses, kg.packed, out, parts, _NO_ANGLES, _NO_FAILED, _NO_LEAST, _NO_FEASIBLE)
    return parts


# The entry point inlines functions from other modules (`engine.kernel_stamp`) and reads the
# specs' column layout; a change in this file numba's cache notices by itself.
_FAMILY = (workspace_margins, workspace_primitives, singular_value)
STAMP = code_stamp(
    *_FAMILY, extra=(N_WHEELS, N_TUBES, N_MARGINS, len(DETAIL_COLUMNS), LAYOUT, _PACKING)
)
"""What the cached kernel was compiled from: its sources and the specs' column layout."""


def _compile(stamp: str) -> Callable[..., bool]:
    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def kernel(
        poses: FloatArray,
        packed: FloatArray,
        out: FloatArray,
        detail: FloatArray,
        angles: FloatArray,
        failed: UInt8Array,
        least: FloatArray,
        feasible: BoolArray,
    ) -> bool:
        """Every margin of ``poses`` into ``out``, from `KernelGeometry.packed`; the parts'
        values into ``detail`` and the wheel angles into ``angles`` where those have rows;
        bits, least margins and feasibility into ``failed``, ``least`` and ``feasible`` where
        those do. False, and nothing computed, where a pose is not finite."""
        _ = stamp  # read, so that it is in the closure (see above)
        if not _finite(poses):
            return False
        wheels = packed[_W:_W_END].reshape((N_WHEELS, 16))
        frames = packed[_F:_F_END].reshape((N_WHEELS, 9))
        holes = packed[_H:_H_END].reshape((N_TUBES, 5))
        coverings = packed[_C:_C_END].reshape((N_WHEELS, 3))
        _pose_loop(poses, wheels, frames, holes, coverings, packed[_S:_S_END], out, detail, angles)
        _summarise(out, packed[_K:_K_END], failed, least, feasible)
        return True

    return kernel


@numba.njit(inline="always", error_model="numpy")
def _finite(poses: FloatArray) -> bool:
    for n in range(poses.shape[0]):
        for j in range(poses.shape[1]):
            if not math.isfinite(poses[n, j]):
                return False
    return True


@numba.njit(nogil=True, error_model="numpy")
def _pose_loop(
    poses: FloatArray,
    wheels: FloatArray,
    frames: FloatArray,
    holes: FloatArray,
    coverings: FloatArray,
    scalars: FloatArray,
    out: FloatArray,
    detail: FloatArray,
    angles: FloatArray,
) -> None:
    """Each test of `engine.workspace_margins` at each pose, in the specs' columns."""
    want = detail.shape[0] > 0  # the per-part values cost a few stores and 12 calls per pose
    # Scratch, reused pose to pose, in one allocation: a single-pose call would spend a
    # tenth of its time allocating six small arrays.
    space = np.empty((5, N_WHEELS, N_WHEELS))
    tangents, vector = space[0, 0], space[0, 1]
    lines = space[1]  # the line matrix
    scratch = (space[2], space[3], space[4], np.empty(N_WHEELS, np.int64), vector)
    least = scalars[15]
    for n in range(poses.shape[0]):
        x, y, z = poses[n, 0], poses[n, 1], poses[n, 2]
        R = rotation(poses[n, 3], poses[n, 4], poses[n, 5])
        out[n, M_SUPPORT] = support(holes, scalars, R, z, detail, n, want)
        out[n, M_TUBES] = tubes(holes, scalars, R, x, y, z, detail, n, want)
        rods(wheels, frames, coverings, scalars, R, x, y, z, tangents, out, detail, angles, n)
        # The line matrix in a loop of its own: stores in the loop of `rods` cost it half its
        # speed.
        value = transmission(wheels, tangents, scalars, R, x, y, z, lines, scratch)
        out[n, M_SINGULAR] = value - least
        if want:
            detail[n, TRANSMISSION] = value


@numba.njit(inline="always", error_model="numpy")
def _summarise(
    margins: FloatArray,
    scale: FloatArray,
    failed: UInt8Array,
    least: FloatArray,
    feasible: BoolArray,
) -> None:
    """Per pose of ``failed`` (none if it is empty): bit j where margin j is negative or NaN,
    the least margin times its scale, NaN if any is NaN, and whether no bit is set."""
    for n in range(failed.shape[0]):
        bits = 0
        low = math.inf
        for j in range(N_MARGINS):
            m = margins[n, j]
            if not m >= 0.0:  # NaN fails too
                bits |= 1 << j
            low = min(low, m * scale[j])
            if math.isnan(m):
                low = math.nan
        failed[n] = bits
        least[n] = low
        feasible[n] = bits == 0


_kernel = _compile(STAMP)


def sides(kg: KernelGeometry, poses: FloatArray, angles: FloatArray) -> FloatArray:
    """(N,) which side of the parallel singularity poses (N, 6) lie on, from wheel angles
    (N, 6) already known (e.g. forward kinematics' answers): +1 home's side, −1 past it, 0 on
    it, NaN if the line matrix is not finite. The sign of the line matrix's determinant that
    the SINGULAR test's transmission carries, from its LU factors alone: no IK, no other test
    and no singular value. Both arrays finite float64."""
    out = np.empty(poses.shape[0])
    _sides_kernel(np.ascontiguousarray(poses), np.ascontiguousarray(angles), kg.packed, out)
    return out


def _compile_sides(stamp: str) -> Callable[..., None]:
    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def kernel(poses: FloatArray, angles: FloatArray, packed: FloatArray, out: FloatArray) -> None:
        _ = stamp  # read, so that it is in the closure (see `_compile`)
        wheels = packed[_W:_W_END].reshape((N_WHEELS, 16))
        scalars = packed[_S:_S_END]
        r, per_moment, home_sign = scalars[0], 1.0 / scalars[13], scalars[14]
        lines, lu = np.empty((N_WHEELS, N_WHEELS)), np.empty((N_WHEELS, N_WHEELS))
        order = np.empty(N_WHEELS, np.int64)
        for n in range(poses.shape[0]):
            x, y, z = poses[n, 0], poses[n, 1], poses[n, 2]
            R = rotation(poses[n, 3], poses[n, 4], poses[n, 5])
            for i in range(N_WHEELS):
                t = math.tan(0.5 * angles[n, i])
                line_row(wheels[i], t, r, per_moment, R, x, y, z, lines[i])
            out[n] = home_sign * determinant_sign(lines, lu, order)

    return kernel


_sides_kernel = _compile_sides(STAMP)
