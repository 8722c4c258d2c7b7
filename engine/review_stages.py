"""The review's row-wise stages around the control loop: the held references, the simulated head's
pose, whether it keeps home's assembly mode, its rotation error; and the check's parts joined."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from engine.geometry import Geometry
from engine.kinematics import forward
from engine.parts import Parts, in_parts
from engine.rotations import rotation_entries
from engine.workspace import Check, singularity_side

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def joined(checks: list[Check]) -> Check:
    """One `Check` of the rows of ``checks``, in order."""
    if len(checks) == 1:
        return checks[0]
    angles = [c.angles for c in checks]
    return Check(
        np.concatenate([c.feasible for c in checks]),
        np.concatenate([c.failed for c in checks]),
        np.concatenate([c.margins for c in checks]),
        np.concatenate([c.margin for c in checks]),
        None if any(a is None for a in angles) else np.concatenate(angles),  # type: ignore[arg-type]
    )


def held(angles: FloatArray) -> FloatArray:
    """NaN rows (unreachable samples) replaced by the last reachable row, the first reachable
    row before it; zeros (home) if no sample is reachable."""
    bad = np.isnan(angles)
    if not bad.any():
        return angles
    rows = np.arange(angles.shape[0])[:, None]
    last = np.where(bad, -1, rows)
    np.maximum.accumulate(last, axis=0, out=last)
    first_good = np.argmax(~bad, axis=0)
    source = np.where(last < 0, first_good[None, :], last)
    held = np.take_along_axis(angles, source, axis=0)
    result: FloatArray = np.where(np.isnan(held), 0.0, held)
    return result


def simulated_poses(
    geometry: Geometry,
    angles: FloatArray,
    commanded: FloatArray,
    feasible: BoolArray,
    parts: Parts | None = None,
) -> FloatArray:
    """FK of the simulated angles where the sample is feasible, warm-started at the commanded
    pose; NaN elsewhere. Angles past the wheel limits (an overshoot) have no pose: NaN too."""
    low, high = geometry.wheel_limits
    usable = feasible & np.all((angles >= low) & (angles <= high), axis=1)
    out = np.full_like(commanded, np.nan)
    if usable.any():
        wheels, starts = angles[usable], commanded[usable]

        def solve(rows: slice) -> FloatArray:
            solved = forward(geometry, wheels[rows], initial=starts[rows])
            found: FloatArray = np.where(solved.converged[:, None], solved.poses, np.nan)
            return found

        out[usable] = np.concatenate(in_parts(parts, len(wheels), solve))
    return out


def assembly_lost(
    geometry: Geometry,
    simulated: FloatArray,
    angles: FloatArray,
    feasible: BoolArray,
    parts: Parts | None = None,
) -> BoolArray:
    """(M,) feasible samples whose simulated pose is missing or past a parallel singularity.
    The simulated ``angles`` are the poses' own (forward kinematics solved them): the side of
    the singularity needs no IK."""
    lost = feasible & np.isnan(simulated).any(axis=1)
    found = feasible & ~lost
    if found.any():
        poses, wheels = simulated[found], angles[found]
        sides = in_parts(
            parts, len(poses), lambda r: singularity_side(geometry, poses[r], wheels[r])
        )
        lost[found] = np.concatenate(sides) < 0.0
    return lost


def rotation_angle_deg(a: FloatArray, b: FloatArray) -> FloatArray:
    """(M,) angle of the rotation taking orientation a to b, deg, from the chord
    |R_a − R_b|_F = 2√2 sin(φ/2), which keeps its precision at small angles."""
    ok = ~np.isnan(b).any(axis=1)
    out = np.full(a.shape[0], np.nan)
    if ok.any():
        # Entry by entry: the nine (N, 1) columns cost a third of stacking two (N, 3, 3) sets.
        squared = np.zeros((int(ok.sum()), 1))
        for ra, rb in zip(rotation_entries(a[ok, 3:]), rotation_entries(b[ok, 3:]), strict=True):
            difference = ra - rb
            squared += difference * difference
        chord = np.sqrt(squared[:, 0])
        out[ok] = np.degrees(2.0 * np.arcsin(np.minimum(chord / (2.0 * math.sqrt(2.0)), 1.0)))
    return out
