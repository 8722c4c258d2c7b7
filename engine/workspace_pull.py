"""Pull inside: the nearest pose that keeps a margin from every workspace limit.

`pull_inside(geometry, poses, margin_mm)` moves each pose (N, 6) [x, y, z mm, roll, pitch, yaw
rad] whose least workspace margin (`Check.margin`, mm) is below ``margin_mm`` to the nearest pose
whose every margin is at least ``margin_mm``, in the weighted distance √(|Δxyz|² + (w·|Δrpy|)²),
w = `rotation_weight`, and leaves the others as they were. The margins are `check`'s, one per part
(the kernel's detail columns, as `explain` reads them), read from the kernel directly
(`engine.workspace` re-exports `pull_inside`, so this module must not import it). docs/workspace.md,
"Pull inside", has the method, the weight's reasons and the figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from engine import workspace_kernel
from engine.errors import IxiError
from engine.geometry import N_WHEELS, Geometry
from engine.kinematics import checked_rows
from engine.workspace_geometry import kernel_geometry
from engine.workspace_specs import DETAIL_SLICES, Angle

__all__ = ["LIBRARY_MARGIN_MM", "PullInside", "PullInsideError", "pull_inside", "rotation_weight"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

LIBRARY_MARGIN_MM = 0.3
"""The margin every sample of a library motion keeps (trajectories/README.md), mm."""
POSE_LIMIT = 1e6
"""The largest pose coordinate taken, mm or rad (far beyond any pose: the distance stays finite)."""
AIM_ABOVE_MM = 1e-6
"""The projection aims this far above ``margin_mm``, so that its pose passes the final check."""
MAX_ITERATIONS, MAX_STEP_MM = 40, 4.0
"""Trial steps of one projection at most, and its longest step, mm of the weighted distance."""
ACCURACY = 0.1
"""A trial step is taken where the margin's shortfall from the aim grew by at most this share of
its length (the linear model held); otherwise it is cut to a quarter and tried again."""
STEP_TOLERANCE_MM = 1e-7
"""The projection stops at a step this short, mm, or at two that keep the margin this close."""
DIFFERENCE_MM = 1e-5
"""Step of the central differences that give the margins' slopes, mm of the weighted distance."""
SEGMENT_SAMPLES, BISECTIONS = 32, 40
"""Samples of the segment from home to a pose, and halvings of its last feasible step."""
_EYE = np.eye(N_WHEELS)


class PullInsideError(IxiError):
    """A pose, the margin or the weight given to `pull_inside` is not a number within its limit."""


@dataclass(frozen=True)
class PullInside:
    """N poses pulled inside the workspace, each with what it took."""

    poses: FloatArray
    """(N, 6) [x, y, z mm, roll, pitch, yaw rad]: the nearest pose that keeps ``target_mm``
    where the pose kept less; the pose itself where it kept enough or the pull failed."""
    succeeded: BoolArray
    """(N,) True where the returned pose keeps it: its `Check.margin` ≥ ``target_mm``, exactly."""
    moved: BoolArray
    """(N,) True where the pose kept less than ``target_mm`` and was pulled inside."""
    distance_mm: FloatArray
    """(N,) how far each pose moved, mm of the distance; 0 where it stayed, NaN where it failed."""
    margin_mm: FloatArray
    """(N,) `Check.margin` of the returned pose, mm."""
    limiting: tuple[str | None, ...]
    """The part (a detail column, as `explain` names it: ``hole0_top_mm``) with the least margin
    at each moved pose, where the pull stopped; None for the others."""
    blocking: tuple[str | None, ...]
    """Where the pull failed, the part with the least margin at the pose tried with the most
    margin: what keeps it below ``target_mm``; None for the others."""
    target_mm: float
    """The margin asked for, mm."""
    mm_per_rad: float
    """The weight w of a radian of roll, pitch or yaw: the distance is √(|Δxyz|² + (w·|Δrpy|)²)."""


def rotation_weight(geometry: Geometry) -> float:
    """The mm a radian of roll, pitch or yaw counts in `pull_inside`'s distance: the ring joints'
    mean distance from the ring's centre, how far they move when the ring turns by a radian."""
    return float(np.linalg.norm(geometry.ring_joints, axis=1).mean())


def pull_inside(
    geometry: Geometry,
    poses: FloatArray,
    margin_mm: float = LIBRARY_MARGIN_MM,
    mm_per_rad: float | None = None,
) -> PullInside:
    """Pull every pose of ``poses`` (N, 6) that keeps less than ``margin_mm`` (≥ 0, mm) from a
    workspace limit to the nearest pose that keeps it, in the distance of `PullInside` (its
    weight of a radian ``mm_per_rad``, `rotation_weight` unless given).

    Each such pose is projected onto {every part's margin ≥ margin_mm} (`_project`) twice: from
    the pose, and from the point of the segment from home nearest it that keeps the margin; the
    nearest of the two and that point that passes the final check wins. A pull fails only where
    that segment has no such point either (a margin more than home's)."""
    poses, margin_mm, weight = _checked(geometry, poses, margin_mm, mm_per_rad)
    margins = _Margins.of(geometry, weight)
    result, least = poses.copy(), margins.least(poses)
    succeeded, distance = least >= margin_mm, np.zeros(len(poses))
    short, need = ~succeeded, np.flatnonzero(~succeeded)
    limiting: list[str | None] = [None] * len(poses)
    blocking: list[str | None] = [None] * len(poses)
    if need.size:
        found, ok, found_least, most = _pulled(margins, poses[need] * margins.scale, margin_mm)
        result[need[ok]], succeeded[need], least[need[ok]] = found[ok], ok, found_least[ok]
        distance[need] = np.where(ok, _norm((found - poses[need]) * margins.scale), np.nan)
        names = margins.least_names(np.where(ok[:, None], found, most))
        for i, name, good in zip(need.tolist(), names, ok.tolist(), strict=True):
            (limiting if good else blocking)[i] = name
    return PullInside(result, succeeded, short & succeeded, distance, least, tuple(limiting),
                      tuple(blocking), margin_mm, weight)  # fmt: skip


def _checked(
    geometry: Geometry, poses: FloatArray, margin_mm: float, mm_per_rad: float | None
) -> tuple[FloatArray, float, float]:
    """`pull_inside`'s arguments, checked: the first bad one raises, naming its limit."""
    poses = checked_rows("poses", poses)
    if (beyond := np.abs(poses) > POSE_LIMIT).any():
        i, j = np.argwhere(beyond)[0]
        raise PullInsideError(f"poses[{i}, {j}] = {poses[i, j]:g} is beyond ±{POSE_LIMIT:g}")
    weight = rotation_weight(geometry) if mm_per_rad is None else float(mm_per_rad)
    if not (math.isfinite(margin_mm) and margin_mm >= 0.0):
        raise PullInsideError(f"margin_mm = {margin_mm:g} must be a finite number ≥ 0 mm")
    if not (math.isfinite(weight) and weight > 0.0):
        raise PullInsideError(f"mm_per_rad = {weight:g} must be a finite number > 0 mm")
    return poses, float(margin_mm), weight


def _pulled(
    margins: _Margins, origins: FloatArray, margin_mm: float
) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray]:
    """For origins (n, 6) in scaled coordinates (pose × ``margins.scale``): the nearest pose
    found whose `Check.margin` is ``margin_mm`` or more, whether there is one, that margin, and
    the pose tried with the most margin (what blocks where none keeps it); poses in rad. Two
    starts, as the margins are not convex: the pose (far out, it may have no useful linear
    model) and its segment's point (which may lead to a farther edge)."""
    n, target_mm, scale = origins.shape[0], margin_mm + AIM_ABOVE_MM, margins.scale
    edge = _segment_point(margins, origins / scale, target_mm)
    starts = np.concatenate([origins, edge * scale])
    projected = _project(margins, np.concatenate([origins, origins]), starts, target_mm) / scale
    tried = np.stack([projected[:n], projected[n:], edge])  # (3, n, 6)
    least = margins.least(tried.reshape(-1, N_WHEELS)).reshape(3, n)
    far = np.where(least >= margin_mm, _norm(tried * scale - origins), np.inf)
    pick, columns = far.argmin(axis=0), np.arange(n)
    most = tried[np.nan_to_num(least, nan=-np.inf).argmax(axis=0), columns]
    return tried[pick, columns], np.isfinite(far[pick, columns]), least[pick, columns], most


def _segment_point(margins: _Margins, poses: FloatArray, target_mm: float) -> FloatArray:
    """The point of each segment from home to a pose of ``poses`` (n, 6) nearest the pose that
    keeps ``target_mm`` (home where no sample does): the last sample that does, then bisection
    of the step after it."""
    n, along = poses.shape[0], np.linspace(0.0, 1.0, SEGMENT_SAMPLES + 1)
    samples = (along[None, :, None] * poses[:, None, :]).reshape(-1, N_WHEELS)
    keeps = (margins.least(samples) >= target_mm).reshape(n, -1)
    low = along[np.where(keeps.any(axis=1), SEGMENT_SAMPLES - keeps[:, ::-1].argmax(axis=1), 0)]
    high = np.minimum(low + 1.0 / SEGMENT_SAMPLES, 1.0)
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        inside = margins.least(middle[:, None] * poses) >= target_mm
        low, high = np.where(inside, middle, low), np.where(inside, high, middle)
    result: FloatArray = low[:, None] * poses
    return result


def _project(
    margins: _Margins, origins: FloatArray, starts: FloatArray, target_mm: float
) -> FloatArray:
    """Gauss–Newton from ``starts`` towards the point nearest ``origins`` (both (n, 6), scaled)
    where every part's margin is ``target_mm`` or more: each step heads for the least-distance
    point of the margins' half-spaces (`_heading`), as far as a trust radius: twice the last
    step after one the margins bore out (`ACCURACY`), a quarter of one they did not. Scaled
    coordinates out: the nearest point that kept ``target_mm`` − `AIM_ABOVE_MM`, else the last
    point taken."""
    n, scale = starts.shape[0], margins.scale
    at, trial = np.array(starts, dtype=np.float64), np.array(starts, dtype=np.float64)
    heading, radius, short_mm = np.zeros((n, N_WHEELS)), np.full(n, MAX_STEP_MM), np.zeros(n)
    best, best_mm, last_mm = at.copy(), np.full(n, np.inf), np.full(n, 1e300)
    previous = np.full((n, len(margins.names), N_WHEELS), np.nan)  # NaN: left out by the LDP
    live, first = np.arange(n), True
    for _ in range(MAX_ITERATIONS):
        values = margins.values(trial[live] / scale)
        short = np.maximum(target_mm - values.min(axis=1), 0.0)  # NaN: never taken
        taken = _norm(trial[live] - at[live])
        took = first | (short <= short_mm[live] + ACCURACY * taken)
        far = np.where(short <= AIM_ABOVE_MM, _norm(trial[live] - origins[live]), np.inf)
        nearer = far < best_mm[live]
        best[live[nearer]], best_mm[live[nearer]] = trial[live[nearer]], far[nearer]
        back, on, first, taken_on = live[~took], live[took], False, taken[took]
        radius[back] = taken[~took] / 4.0
        radius[on] = np.where(taken_on > 0.0, np.minimum(2.0 * taken_on, MAX_STEP_MM), MAX_STEP_MM)
        at[on], short_mm[on] = trial[on], short[took]
        heading[on], solved = _heading(margins, previous, on, values[took], at[on], origins[on],
                                       target_mm)  # fmt: skip
        settled = np.abs(far[took] - last_mm[on]) <= STEP_TOLERANCE_MM  # kept, as far twice
        last_mm[on] = np.minimum(far[took], 1e300)
        on = on[solved & (_norm(heading[on]) > STEP_TOLERANCE_MM) & ~settled]
        live = np.sort(np.concatenate([back[radius[back] > STEP_TOLERANCE_MM], on]))
        if live.size == 0:
            break
        length = _norm(heading[live])
        trial[live] = at[live] + heading[live] * np.minimum(1.0, radius[live] / length)[:, None]
    return np.where(np.isfinite(best_mm)[:, None], best, at)


def _norm(rows: FloatArray) -> FloatArray:
    return np.asarray(np.linalg.norm(rows, axis=-1))


def _heading(
    margins: _Margins,
    previous: FloatArray,
    rows: IntArray,
    values: FloatArray,
    at: FloatArray,
    origins: FloatArray,
    target_mm: float,
) -> tuple[FloatArray, BoolArray]:
    """The steps (m, 6) from scaled points ``at`` to the least-distance points, from their
    ``origins``, of the half-spaces of their margins (``values`` (m, K) there, and the slopes),
    and whether each has one. The slopes at each row's point before (``previous``, which this
    updates) cut too, through today's margins: a margin with a kink (a tube nearer its hole's
    top or bottom edge, a hole's edge as the ring tilts either way) is then cut by both sides,
    and the steps settle on the kink instead of crossing it and back."""
    slopes = margins.slopes(at)
    planes = np.concatenate([slopes, previous[rows]], axis=1)  # (m, 2K, 6)
    offset = at - origins
    right = target_mm - np.tile(values, 2) + np.einsum("mkj,mj->mk", planes, offset)
    previous[rows] = slopes
    nearest = np.zeros_like(offset)
    solved = _least_distance_points(planes, right, nearest)
    step = nearest - offset
    return step, solved & np.isfinite(step).all(axis=1)


@dataclass(frozen=True)
class _Margins:
    """Every part's margin, mm, as an affine function of its detail column: scale · (sign ·
    value − offset); an angle gives two, one per limit. Their least is `Check.margin`."""

    kg: workspace_kernel.KernelGeometry
    columns: IntArray
    """(K,) the detail column of each margin; its scale · sign and scale · offset follow."""
    gains: FloatArray
    biases: FloatArray
    names: tuple[str, ...]
    """(K,) the part of each margin: its detail column's name."""
    scale: FloatArray
    """(6,) the scaled coordinates of a pose, in whose length the distance is: pose × scale."""

    @classmethod
    def of(cls, geometry: Geometry, mm_per_rad: float) -> _Margins:
        rows: list[tuple[int, float, float, str]] = []
        for spec, span in DETAIL_SLICES:
            k = spec.scale(geometry)
            for column, part in zip(range(span.start, span.stop), spec.parts, strict=True):
                if isinstance(part.reading, Angle):
                    low, high = part.reading.limits(geometry)
                    rows.append((column, k, k * low, part.column))
                    rows.append((column, -k, -k * high, part.column))
                else:  # past its limit by value + past(0)
                    rows.append((column, k, -k * part.reading.past(0.0, geometry), part.column))
        columns, gains, biases, names = zip(*rows, strict=True)
        weights = np.array([1.0, 1.0, 1.0, mm_per_rad, mm_per_rad, mm_per_rad])
        return cls(kernel_geometry(geometry), np.array(columns, np.intp), np.array(gains),
                   np.array(biases), tuple(names), weights)  # fmt: skip

    def values(self, poses: FloatArray) -> FloatArray:
        """(n, K) every part's margin at poses (n, 6) (finite), mm."""
        detail = workspace_kernel.detail(self.kg, np.ascontiguousarray(poses, dtype=np.float64))
        return np.asarray(detail[:, self.columns] * self.gains - self.biases)

    def least(self, poses: FloatArray) -> FloatArray:
        """(n,) `Check.margin` at poses (n, 6), mm, as the kernel gives it; NaN fails."""
        found = workspace_kernel.margins(self.kg, np.ascontiguousarray(poses, dtype=np.float64))
        return np.full(poses.shape[0], -np.inf) if found is None else found[2]

    def slopes(self, at: FloatArray) -> FloatArray:
        """(m, K, 6) the margins' slopes at scaled points ``at`` (m, 6) with respect to the
        scaled coordinates, by central differences of `DIFFERENCE_MM`."""
        probes = at[:, None, :] + DIFFERENCE_MM * np.concatenate([_EYE, -_EYE])  # (m, 12, 6)
        found = self.values((probes / self.scale).reshape(-1, N_WHEELS))
        found = found.reshape(at.shape[0], 2 * N_WHEELS, len(self.names))
        slopes = (found[:, :N_WHEELS] - found[:, N_WHEELS:]) / (2.0 * DIFFERENCE_MM)
        return np.ascontiguousarray(slopes.transpose(0, 2, 1))

    def least_names(self, poses: FloatArray) -> list[str]:
        """The part with the least margin at each pose of ``poses`` (n, 6), NaN the least."""
        values = np.nan_to_num(self.values(poses), nan=-np.inf)
        return [self.names[k] for k in values.argmin(axis=1).tolist()]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _least_distance_points(slopes: FloatArray, bounds: FloatArray, out: FloatArray) -> BoolArray:
    """Per row n, the shortest x with slopes[n] @ x ≥ bounds[n] into out[n] (rows of zero or
    non-finite slope left out); False where that set is empty."""
    n, k, d = slopes.shape
    solved = np.zeros(n, np.bool_)
    rows, right = np.empty((k, d)), np.empty(k)
    for i in range(n):
        m = 0
        for j in range(k):
            norm = 0.0
            for c in range(d):
                norm += slopes[i, j, c] * slopes[i, j, c]
            norm = math.sqrt(norm)
            if norm > 1e-12 and math.isfinite(norm) and math.isfinite(bounds[i, j]):
                for c in range(d):
                    rows[m, c] = slopes[i, j, c] / norm
                right[m], m = bounds[i, j] / norm, m + 1
        solved[i] = _least_distance(rows[:m], right[:m], out[i])
    return solved


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _least_distance(rows: FloatArray, right: FloatArray, out: FloatArray) -> bool:
    """The shortest x with rows @ x ≥ right (unit rows) into ``out``, False where there is
    none: Lawson and Hanson's least-distance programming (Solving Least Squares Problems, 1974,
    ch. 23), NNLS on E = [rowsᵀ; rightᵀ], f = (0, …, 0, 1), then x = −r[:d] / r[d] with
    r = E u − f. At most d + 1 columns are passive; their least squares by `_cholesky_solve`."""
    k, d = rows.shape
    u, state = np.zeros(k), np.zeros(k, np.int8)  # state: 0 free, 1 passive, 2 dependent
    index, z, low = np.empty(d + 1, np.intp), np.empty(d + 1), np.empty((d + 1, d + 1))
    p, stuck = 0, False
    for _ in range(3 * k + 3):
        residual, scaled = np.zeros(d), 1.0  # f − E u
        for a in range(p):
            residual -= u[index[a]] * rows[index[a]]
            scaled -= u[index[a]] * right[index[a]]
        best, add = 1e-12, -1
        for j in range(k):
            gain = right[j] * scaled
            for c in range(d):
                gain += rows[j, c] * residual[c]
            if state[j] == 0 and gain > best:
                best, add = gain, j
        if stuck or add < 0 or p > d:
            break
        index[p], state[add], p = add, 1, p + 1
        for _inner in range(d + 2):
            if not _cholesky_solve(rows, right, index, p, low, z):
                stuck = index[p - 1] != add  # else it depends on the others: never again
                p, state[add] = (p, state[add]) if stuck else (p - 1, 2)
                break
            alpha, held = 1.0, index[:p]
            for a in range(p):
                if z[a] <= 0.0:
                    alpha = min(alpha, u[held[a]] / (u[held[a]] - z[a]))
            u[held] += alpha * (z[:p] - u[held])
            if alpha >= 1.0:
                break
            dropped = u[held] <= 1e-15
            u[held[dropped]], state[held[dropped]] = 0.0, 0
            kept = held[~dropped]
            p, index[: kept.size] = kept.size, kept
    last = u[index[:p]] @ right[index[:p]] - 1.0  # r[d]
    out[:] = (u[index[:p]] @ rows[index[:p]]) / -last
    return bool(last < -1e-12)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _cholesky_solve(
    rows: FloatArray, right: FloatArray, index: IntArray, p: int, low: FloatArray, z: FloatArray
) -> bool:
    """z[:p]: the least squares of the passive columns E[:, index[:p]] against f, by the normal
    equations: their Gram matrix (at most 7 × 7) factorised L Lᵀ into ``low``. False where it is
    singular."""
    for a in range(p):
        i = index[a]
        for b in range(a + 1):
            j = index[b]
            value = right[i] * right[j] + (rows[i] * rows[j]).sum()
            value -= (low[a, :b] * low[b, :b]).sum()
            if a == b and value <= 1e-12:
                return False
            low[a, b] = math.sqrt(value) if a == b else value / low[b, b]
        z[a] = (right[i] - (low[a, :a] * z[:a]).sum()) / low[a, a]  # L y = Eᵀ f
    for a in range(p - 1, -1, -1):  # Lᵀ z = y
        z[a] = (z[a] - (low[a + 1 : p, a] * z[a + 1 : p]).sum()) / low[a, a]
    return True
