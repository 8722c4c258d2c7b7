"""Bezier segments: per-channel cubic Bezier curves in (time, value), shaped by tangent handles.

As in Blender's graph editor, each keyframe has per channel an in-handle (for the segment that
ends there) and an out-handle (for the one that starts there), each a (dt_s, dvalue) offset
from the key. A segment is, per channel, the cubic Bezier through its two keys whose inner
control points are the start's out-handle and the end's in-handle. Its time must keep
increasing, so the handles are clamped (`segment_handles`), and the value at a time t needs the
curve parameter u with x(u) = t (`solve_parameter`). Absent handles are auto-clamped, as
Blender's default. docs/file-format.md gives every formula.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

IN, OUT = 0, 1
"""The handles array's side axis: the in-handle (segment ending at the key), the out-handle."""
AUTO_FRACTION = 1.0 / 3.0
"""An auto (or aligned) handle lasts this fraction of its segment: with both handles auto the
curve's time runs uniformly (x(u) = t₀ + u·h) and the segment is a cubic Hermite."""
MAX_HANDLE_REACH = 1.0
"""A handle reaches at most this fraction of its segment in time (Blender's rule: no handle
past the other key); a longer one is shortened along itself, keeping its slope."""
MAX_HANDLE_SPAN = 1.5
"""The two handles of a segment reach together at most this fraction of it; two longer ones
are shortened by the same factor, keeping their slopes. Without it, two handles that both
reach the other key would stop time mid-segment (x'(½) = 0: infinite velocity)."""
SOLVE_TOLERANCE = 2e-15
"""`solve_parameter` stops where |x(u) − τ| is below this (τ the segment's normalised time):
the time is then exact to 2e-15 of the segment (1.2e-12 s for the longest)."""
_HALLEY_STEPS = 12
"""Halley steps at most, before bisection takes over."""
_BISECTIONS = 64
"""Bisection steps after them at most: 53 halve any bracket in [0, 1] to below an ulp."""


def no_handles(count: int) -> FloatArray:
    """(count, 6, 2, 2) handles that are all auto (NaN)."""
    return np.full((count, 6, 2, 2), np.nan)


def auto_slopes(times_s: FloatArray, poses: FloatArray, free: BoolArray, loop: bool) -> FloatArray:
    """(K, 6) the auto-clamped slope at each keyframe, per second.

    Where both segments at the key move freely (``free`` (K − 1,): bezier or linear), the mean
    of their secant slopes s₋ and s₊, limited to 3·min(|s₋|, |s₊|) so that the handle does not
    pass the neighbouring key's value, and 0 where the key is an extremum (s₋·s₊ ≤ 0). Where a
    side rests (the other types all arrive and leave at rest) or the motion ends, 0: the
    velocity stays continuous. A loop's ends are one key, with the wrap's segments around it.
    """
    secant = np.diff(poses, axis=0) / np.diff(times_s)[:, None]
    rest = np.zeros((1, 6))
    before = np.concatenate((secant[-1:] if loop else rest, secant))
    after = np.concatenate((secant, secant[:1] if loop else rest))
    free_before = np.concatenate(([loop and bool(free[-1])], free))
    free_after = np.concatenate((free, [loop and bool(free[0])]))
    limit = 3.0 * np.minimum(np.abs(before), np.abs(after))
    slopes = np.where(before * after > 0.0, np.clip(0.5 * (before + after), -limit, limit), 0.0)
    slopes[~(free_before & free_after)] = 0.0
    return slopes


def segment_handles(
    times_s: FloatArray,
    poses: FloatArray,
    handles: FloatArray | None,
    bezier: BoolArray,
    free: BoolArray,
    loop: bool,
) -> FloatArray:
    """(K − 1, 6, 2, 2) the handles each segment uses, clamped: per segment and channel, the
    end key's in-handle (side `IN`) and the start key's out-handle (`OUT`), each (dt_s, dvalue)
    from its key, in s and mm or rad.

    A given handle is used as it is; an absent one takes the slope of the given handle on the
    key's other side where that side is bezier too (aligned, so the velocity is continuous),
    else the auto slope (`auto_slopes`), and lasts `AUTO_FRACTION` of its segment. Then each
    handle is clamped to `MAX_HANDLE_REACH` of the segment and both to `MAX_HANDLE_SPAN`
    together, along themselves. ``bezier`` and ``free`` (K − 1,) say which segments are bezier
    and which move freely (bezier or linear).
    """
    count = len(times_s)
    given = no_handles(count) if handles is None else handles
    ins, outs = given[:, :, IN].copy(), given[:, :, OUT].copy()
    if loop:  # a loop's ends are one key: each end's missing side is the other end's
        ins[0], outs[-1] = given[-1, :, IN], given[0, :, OUT]
    bezier_before = np.concatenate(([loop and bool(bezier[-1])], bezier))
    bezier_after = np.concatenate((bezier, [loop and bool(bezier[0])]))
    auto = auto_slopes(times_s, poses, free, loop)
    lengths = np.diff(times_s)[:, None]
    start_slope, start_part = _side(outs[:-1], ins[:-1], bezier_before[:-1], auto[:-1], lengths)
    end_slope, end_part = _side(ins[1:], outs[1:], bezier_after[1:], auto[1:], lengths)
    start_part = np.minimum(start_part, MAX_HANDLE_REACH)
    end_part = np.minimum(end_part, MAX_HANDLE_REACH)
    span = start_part + end_part
    shrink = np.where(span > MAX_HANDLE_SPAN, MAX_HANDLE_SPAN / span, 1.0)
    start_part, end_part = start_part * shrink, end_part * shrink
    result = np.empty((count - 1, 6, 2, 2))
    result[:, :, OUT, 0] = start_part * lengths
    result[:, :, OUT, 1] = start_slope * result[:, :, OUT, 0]
    result[:, :, IN, 0] = -end_part * lengths
    result[:, :, IN, 1] = end_slope * result[:, :, IN, 0]
    return result


def _side(
    own: FloatArray, partner: FloatArray, partner_used: BoolArray, auto: FloatArray, h: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The slope (per second) and the length (a fraction of the segment, before clamping) of
    one side of the segments: ``own`` (K − 1, 6, 2) the handles given there, ``partner`` those
    on the key's other side, used where ``partner_used`` (K − 1,), ``auto`` (K − 1, 6) the auto
    slopes, h (K − 1, 1) the segments' durations."""
    with np.errstate(invalid="ignore"):
        own_slope = own[..., 1] / own[..., 0]
        partner_slope = partner[..., 1] / partner[..., 0]
    aligned = partner_used[:, None] & ~np.isnan(partner_slope)
    slope = np.where(np.isnan(own_slope), np.where(aligned, partner_slope, auto), own_slope)
    part = np.where(np.isnan(own_slope), AUTO_FRACTION, np.abs(own[..., 0]) / h)
    return slope, part


def coefficients(
    times_s: FloatArray, poses: FloatArray, handles: FloatArray, bezier: BoolArray
) -> tuple[FloatArray, ...]:
    """Twelve (K − 1, 6) arrays, zero outside bezier segments, from `segment_handles`'s
    ``handles``: the normalised time X(u) = x(u)/h = c₁u + c₂u² + c₃u³ and the value's rise
    y(u) − y₀ = e₁u + e₂u² + e₃u³ of each segment's Bezier, u in [0, 1], in the order c₁, c₂,
    c₃, e₁, e₂, e₃, then the derivatives' 2c₂, 3c₃, 6c₃, 2e₂, 3e₃, 6e₃ (gathering them is
    cheaper than multiplying)."""
    h = np.diff(times_s)[:, None]
    alpha, beta = handles[:, :, OUT, 0] / h, -handles[:, :, IN, 0] / h
    rise, fall = handles[:, :, OUT, 1], -handles[:, :, IN, 1]
    delta = np.diff(poses, axis=0)
    c = (3.0 * alpha, 3.0 - 3.0 * beta - 6.0 * alpha, 3.0 * (alpha + beta) - 2.0)
    e = (3.0 * rise, 3.0 * (delta - fall - 2.0 * rise), 3.0 * (rise + fall) - 2.0 * delta)
    result = (*c, *e, 2.0 * c[1], 3.0 * c[2], 6.0 * c[2], 2.0 * e[1], 3.0 * e[2], 6.0 * e[2])
    return tuple(np.ascontiguousarray(np.where(bezier[:, None], v, 0.0)) for v in result)


def solve_parameter(c1: FloatArray, c2: FloatArray, c3: FloatArray, tau: FloatArray) -> FloatArray:
    """The u in [0, 1] with X(u) = c₁u + c₂u² + c₃u³ = τ, elementwise (1-D arrays), for curves
    whose time increases strictly in u.

    Halley's method (Newton's with the second derivative: cubic convergence), on whole arrays,
    from u = 2τ − X(τ) (one fixed-point step: exact where the time runs uniformly), kept inside
    a bracket that shrinks at every step: a step that would leave it bisects instead. Where the
    residual is still above `SOLVE_TOLERANCE` after `_HALLEY_STEPS` (it takes 3 to 5 for
    any handles the clamps allow), bisection finishes, down to an ulp."""
    u = np.clip(2.0 * tau - ((c3 * tau + c2) * tau + c1) * tau, 0.0, 1.0)
    low, high = np.zeros_like(tau), np.ones_like(tau)
    c2x2, c3x3, c3x6 = 2.0 * c2, 3.0 * c3, 6.0 * c3
    for _ in range(_HALLEY_STEPS):
        residual = ((c3 * u + c2) * u + c1) * u - tau
        if not (np.abs(residual) > SOLVE_TOLERANCE).any():
            return u
        above = residual > 0.0
        np.copyto(high, u, where=above)
        np.copyto(low, u, where=~above)
        slope = (c3x3 * u + c2x2) * u + c1
        bend = c3x6 * u + c2x2
        with np.errstate(divide="ignore", invalid="ignore"):
            step = u - 2.0 * residual * slope / (2.0 * slope * slope - residual * bend)
        u = np.where((step >= low) & (step <= high), step, 0.5 * (low + high))
    rows = np.flatnonzero(np.abs(((c3 * u + c2) * u + c1) * u - tau) > SOLVE_TOLERANCE)
    for _ in range(_BISECTIONS):
        if rows.size == 0:
            break
        middle = 0.5 * (low[rows] + high[rows])
        residual = ((c3[rows] * middle + c2[rows]) * middle + c1[rows]) * middle - tau[rows]
        above = residual > 0.0
        high[rows] = np.where(above, middle, high[rows])
        low[rows] = np.where(above, low[rows], middle)
        u[rows] = middle
        rows = rows[np.abs(residual) > SOLVE_TOLERANCE]
    return u


_C1, _C2, _C3, _E1, _E2, _E3, _DC2, _DC3, _AC3, _DE2, _DE3, _AE3 = range(12)
"""Indices into `coefficients`' arrays."""


def evaluate_rows(
    coefficients: tuple[FloatArray, ...],
    seg: IntArray,
    tau: FloatArray,
    rate_hz: FloatArray,
    out: list[FloatArray],
) -> None:
    """Add to ``out[0]`` (the start poses, (B, 6)) the Bezier's rise and write its derivatives
    into ``out[1:]`` (up to order 2) for segments ``seg`` (B,) at normalised times τ (B,):
    the parameter u by `solve_parameter`, then y(u) and, by the chain rule with x = h·X(u),
    v = Y'/(h X') and a = (Y''X' − Y'X'')/(h² X'³). ``rate_hz`` (B,) is 1/h. In place on
    (B, 6) buffers, as `engine.interpolation` does: fresh temporaries cost more than the
    arithmetic."""
    work = np.empty((len(seg), 6))

    def horner(result: FloatArray, *indices: int) -> FloatArray:
        np.take(coefficients[indices[0]], seg, axis=0, out=result, mode="clip")
        for index in indices[1:]:
            result *= u
            result += np.take(coefficients[index], seg, axis=0, out=work, mode="clip")
        return result

    c1, c2, c3 = (np.take(coefficients[i], seg, axis=0) for i in (_C1, _C2, _C3))
    u = np.empty((len(seg), 6))
    u[:] = tau[:, None]
    # Where both handles are auto, c₂ = c₃ = 0 and c₁ = 1 exactly: u = τ.
    curved = (c2 != 0.0) | (c3 != 0.0)
    if curved.all():
        u = solve_parameter(c1.ravel(), c2.ravel(), c3.ravel(), u.ravel()).reshape(u.shape)
    elif curved.any():
        u[curved] = solve_parameter(c1[curved], c2[curved], c3[curved], u[curved])
    rise = horner(np.empty((len(seg), 6)), _E3, _E2, _E1)
    rise *= u
    out[0] += rise
    if len(out) < 2:
        return
    rate = rate_hz[:, None]
    dy = horner(rise, _DE3, _DE2, _E1)
    dx = horner(c2, _DC3, _DC2, _C1) if curved.any() else None
    np.multiply(dy if dx is None else np.divide(dy, dx, out=c3), rate, out=out[1])
    if len(out) < 3:
        return
    acceleration = horner(out[2], _AE3, _DE2)
    if dx is not None:
        acceleration *= dx
        acceleration -= dy * horner(c1, _AC3, _DC2)
        acceleration /= dx * dx * dx
    acceleration *= rate * rate
