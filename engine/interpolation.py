"""Interpolations: each segment's shape function, and sampling a motion's keyframes fast.

`engine.motion.Motion` holds the keyframes and checks the rules; this module turns them into
per-segment arrays once (`segments_of`) and evaluates poses and their exact time derivatives at
many times at once (`evaluate`). docs/file-format.md gives every formula.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from engine import bezier as bz
from engine.motion_rules import MotionError, number, show_value

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

_BLOCK = 4096
"""Samples per block of `evaluate`: keeps the (block, 6) temporaries in cache."""


class Interpolation(StrEnum):
    """How a segment goes from its start keyframe to the next one (docs/file-format.md)."""

    LINEAR = "linear"
    """A straight line in each component."""
    CUBIC = "cubic"
    """One C2 cubic spline through each maximal run of cubic segments."""
    MINIMUM_JERK = "minimum-jerk"
    """Rest to rest: zero velocity and acceleration at both ends."""
    EASE_IN_OUT = "ease-in-out"
    """A sinusoidal ease: zero velocity at both ends."""
    HOLD = "hold"
    """Stay at the start pose for the segment's duration."""
    BEZIER = "bezier"
    """Per channel a cubic Bezier in (time, value) through the keys and their handles."""
    CARTOON = "cartoon"
    """Rest to rest with anticipation and overshoot: back 10 %, past the end 10 %, settle."""


FORMAT_1_INTERPOLATIONS = frozenset(
    {
        Interpolation.LINEAR,
        Interpolation.CUBIC,
        Interpolation.MINIMUM_JERK,
        Interpolation.EASE_IN_OUT,
        Interpolation.HOLD,
    }
)
"""The interpolations that ixi-motion/1 files have: the others came with ixi-motion/2."""
CARTOON_BACK = 1.70158 * 1.525
"""c of the cartoon ease (Penner's "back" ease in and out, as the Reachy Mini SDK's "cartoon"):
1.70158 makes a one-sided back ease overshoot by 10 %, and the factor 1.525 does the same for
the two-sided one."""


_CODES = {kind: code for code, kind in enumerate(Interpolation)}
"""Each interpolation's small-integer code, what the sampler's per-segment arrays hold."""
_CUBIC = _CODES[Interpolation.CUBIC]
_BEZIER = _CODES[Interpolation.BEZIER]


@dataclass(frozen=True)
class Segments:
    """A motion's keyframes as per-segment data for evaluation, (K − 1) rows."""

    times_s: FloatArray
    """(K,) keyframe times, s."""
    last_pose: FloatArray
    """(6,) the last keyframe's pose: where the motion ends exactly."""
    loop: bool
    """Whether times wrap modulo the duration instead of clamping."""
    codes: npt.NDArray[np.int8]
    """Interpolation code of each segment."""
    starts_s: FloatArray
    """Start time of each segment."""
    rates_hz: FloatArray
    """1 / duration of each segment."""
    p0: FloatArray
    """(K − 1, 6) start pose of each segment."""
    delta: FloatArray
    """(K − 1, 6) end pose minus start pose."""
    cubic: tuple[FloatArray, ...]
    """Seven (K − 1, 6) arrays, zero outside cubic segments: the spline's coefficients c3, c2,
    c1, c0 of p = c3 x³ + c2 x² + c1 x + c0 (x = t − start), then 3c3, 2c2 and 6c3 for the
    derivatives. Separate contiguous arrays gather several times faster than one (K − 1, 4, 6)."""
    handles: FloatArray
    """(K − 1, 6, 2, 2) the handles each segment uses: `engine.bezier.segment_handles`."""
    bezier: tuple[FloatArray, ...]
    """Twelve (K − 1, 6) arrays, zero outside bezier segments: `engine.bezier.coefficients`."""
    has_bezier: bool
    """Whether any segment is bezier (the others skip their search)."""

    @property
    def duration_s(self) -> float:
        """The last keyframe's time, s."""
        return float(self.times_s[-1])


def segments_of(
    times_s: FloatArray,
    poses: FloatArray,
    interpolations: Sequence[Interpolation],
    loop: bool,
    handles: FloatArray | None = None,
) -> Segments:
    """The per-segment arrays of keyframes (K,) s, (K, 6), their interpolations (K,) and their
    bezier handles (K, 6, 2, 2) (None: all auto)."""
    codes = np.array([_CODES[kind] for kind in interpolations[:-1]], dtype=np.int8)
    is_bezier = codes == _BEZIER
    cubic = np.zeros((4, len(codes), 6))
    is_cubic = codes == _CUBIC
    # Maximal runs of consecutive cubic segments [a, b): each is one spline.
    edges = np.flatnonzero(np.diff(np.concatenate(([0], is_cubic.astype(np.int8), [0]))))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        knots = poses[a : b + 1].copy()
        if loop and a == 0 and b == len(codes):
            # The loop rule makes the ends equal within 1e-9; scipy wants them exact.
            knots[-1] = knots[0]
            bc_type = "periodic"
        else:
            bc_type = "clamped"
        spline = CubicSpline(times_s[a : b + 1], knots, axis=0, bc_type=bc_type)
        cubic[:, a:b] = spline.c
    c3, c2, c1, c0 = cubic
    free = is_bezier | (codes == _CODES[Interpolation.LINEAR])
    used = bz.segment_handles(times_s, poses, handles, is_bezier, free, loop)
    return Segments(
        times_s=times_s,
        last_pose=poses[-1],
        loop=loop,
        codes=codes,
        starts_s=times_s[:-1],
        rates_hz=1.0 / np.diff(times_s),
        p0=poses[:-1],
        delta=np.diff(poses, axis=0),
        cubic=tuple(np.ascontiguousarray(c) for c in (c3, c2, c1, c0, 3 * c3, 2 * c2, 6 * c3)),
        handles=used,
        bezier=bz.coefficients(times_s, poses, used, is_bezier),
        has_bezier=bool(is_bezier.any()),
    )


def evaluate(segments: Segments, t: FloatArray, order: int) -> list[FloatArray]:
    """Poses and their derivatives up to ``order`` at times (M,), all (M, 6).

    Vectorized: each sample's segment by binary search, then `_evaluate_block` on blocks
    of `_BLOCK` samples, so that its (block, 6) temporaries stay in cache and are reused
    by the allocator: fresh (M, 6) temporaries cost page faults that take longer than the
    arithmetic.
    """
    duration = segments.duration_s
    if segments.loop:
        t = np.mod(t, duration)
        outside = None
    else:
        outside = np.flatnonzero((t < 0.0) | (t > duration))
        t = np.clip(t, 0.0, duration)
    last = len(segments.times_s) - 2
    seg = np.minimum(np.searchsorted(segments.times_s, t, side="right") - 1, last)
    out = [np.empty((len(t), 6)) for _ in range(order + 1)]
    for start in range(0, len(t), _BLOCK):
        stop = min(start + _BLOCK, len(t))
        _evaluate_block(segments, seg[start:stop], t[start:stop], [o[start:stop] for o in out])
    # p0 + (p1 − p0) · 1 need not equal p1 in floating point: the end is the last keyframe.
    out[0][np.flatnonzero(t >= duration)] = segments.last_pose
    if outside is not None and outside.size:
        for k in range(1, order + 1):
            out[k][outside] = 0.0
    return out


def _evaluate_block(
    segments: Segments, seg: IntArray, t: FloatArray, out: list[FloatArray]
) -> None:
    """Write the poses and derivatives at times t (B,) in segments seg (B,) into ``out``
    (one (B, 6) array per derivative order): the shape functions by per-type masks over (B,)
    arrays, then a few (B, 6) expressions in place, the cubic rows only where there are some.
    (np.take gathers rows several times faster than fancy indexing; with ``out``, mode "clip"
    avoids its buffered copy, and the indices are valid anyway.)"""
    order = len(out) - 1
    codes = np.take(segments.codes, seg)
    dt = t - np.take(segments.starts_s, seg)
    cubic = np.flatnonzero(codes == _CUBIC)
    bezier = np.flatnonzero(codes == _BEZIER) if segments.has_bezier else cubic[:0]
    if cubic.size + bezier.size < len(seg):
        rate = np.take(segments.rates_hz, seg)
        shapes = _shape_functions(codes, dt * rate, order)
        delta = np.take(segments.delta, seg, axis=0)
        np.take(segments.p0, seg, axis=0, out=out[0], mode="clip")
        if order >= 1:
            np.multiply(delta, (shapes[1] * rate)[:, None], out=out[1])
        if order >= 2:
            np.multiply(delta, (shapes[2] * rate * rate)[:, None], out=out[2])
        delta *= shapes[0][:, None]
        out[0] += delta
    _overwrite(cubic, lambda s, d, o: _cubic(segments.cubic, s, d, o), seg, dt, out)
    _overwrite(bezier, lambda s, d, o: _bezier(segments, s, d, o), seg, dt, out)


def _overwrite(
    rows: IntArray,
    fill: Callable[[IntArray, FloatArray, list[FloatArray]], None],
    seg: IntArray,
    dt: FloatArray,
    out: list[FloatArray],
) -> None:
    """``fill`` the rows ``rows`` of ``out``: in place where they are all of them, else in
    pieces that are then scattered."""
    if rows.size == len(seg):
        fill(seg, dt, out)
    elif rows.size:
        pieces = [np.empty((rows.size, 6)) for _ in out]
        fill(seg[rows], dt[rows], pieces)
        for o, piece in zip(out, pieces, strict=True):
            o[rows] = piece


def _bezier(segments: Segments, seg: IntArray, dt: FloatArray, out: list[FloatArray]) -> None:
    """Write the bezier segments' values and derivatives at dt (B,) into ``out`` (B, 6)."""
    rate = np.take(segments.rates_hz, seg)
    np.take(segments.p0, seg, axis=0, out=out[0], mode="clip")
    bz.evaluate_rows(segments.bezier, seg, dt * rate, rate, out)


def _cubic(
    coefficients: tuple[FloatArray, ...], seg: IntArray, dt: FloatArray, out: list[FloatArray]
) -> None:
    """Write the spline pieces' values and derivatives at x = dt (B,) into ``out`` (B, 6)."""
    c3, c2, c1, c0, d2, d1, a1 = coefficients
    # x as a full (B, 6) array: multiplying by a (B, 1) column runs numpy's inner loop six
    # elements at a time, several times slower.
    x = np.empty((len(seg), 6))
    x[:] = dt[:, None]
    scratch = np.empty((len(seg), 6))

    def horner(result: FloatArray, first: FloatArray, *rest: FloatArray) -> None:
        np.take(first, seg, axis=0, out=result, mode="clip")
        for c in rest:
            result *= x
            result += np.take(c, seg, axis=0, out=scratch, mode="clip")

    horner(out[0], c3, c2, c1, c0)
    if len(out) > 1:
        horner(out[1], d2, d1, c1)
    if len(out) > 2:
        horner(out[2], a1, d1)


Shape = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]
"""s(τ), s'(τ), s''(τ) of a segment's normalised time τ in [0, 1], (M,) each: the segment's
pose is p0 + (p1 − p0) s(τ)."""


def _linear(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    return x.copy(), np.ones_like(x), np.zeros_like(x)


def _minimum_jerk(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    # 10τ³ − 15τ⁴ + 6τ⁵ (Flash and Hogan's rest-to-rest minimum-jerk profile), by products:
    # numpy's float power is an order of magnitude slower.
    x2, y = x * x, x * (1.0 - x)
    return x2 * x * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * y * y, 60.0 * y * (1.0 - 2.0 * x)


def _ease_in_out(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    angle = math.pi * x
    return (
        0.5 * (1.0 - np.cos(angle)),
        0.5 * math.pi * np.sin(angle),
        0.5 * math.pi**2 * np.cos(angle),
    )


def _hold(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    zeros = np.zeros_like(x)
    return zeros, zeros, zeros


def _cartoon(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    # Two cubic halves in y = 2τ (first) and y = 2τ − 2 (second), with k = ∓c:
    # s = ((c + 1) y³ + k y²)/2 (+ 1 in the second), s' = y (3(c + 1) y + 2k),
    # s'' = 12(c + 1) y + 4k.
    first = x < 0.5
    y = np.where(first, 2.0 * x, 2.0 * x - 2.0)
    k = np.where(first, -CARTOON_BACK, CARTOON_BACK)
    c = CARTOON_BACK + 1.0
    return (
        0.5 * y * y * (c * y + k) + np.where(first, 0.0, 1.0),
        y * (3.0 * c * y + 2.0 * k),
        12.0 * c * y + 4.0 * k,
    )


SHAPES: dict[Interpolation, Shape | None] = {
    Interpolation.LINEAR: _linear,
    Interpolation.CUBIC: None,  # the spline through its run of cubic segments (`_cubic`)
    Interpolation.MINIMUM_JERK: _minimum_jerk,
    Interpolation.EASE_IN_OUT: _ease_in_out,
    Interpolation.HOLD: _hold,
    Interpolation.BEZIER: None,  # per channel a Bezier in (time, value) (`engine.bezier`)
    Interpolation.CARTOON: _cartoon,
}
"""Each interpolation's shape function: a new `Interpolation` needs an entry here, and one line
in docs/file-format.md."""


def _shape_functions(codes: npt.NDArray[np.int8], tau: FloatArray, order: int) -> list[FloatArray]:
    """s(τ) and its τ-derivatives up to ``order``, (M,) each, for the non-cubic types. Cubic
    rows keep the linear one: their spline replaces it."""
    s = list(_linear(tau))[: order + 1]
    for kind, shape in SHAPES.items():
        if shape is None or shape is _linear:
            continue
        rows = np.flatnonzero(codes == _CODES[kind])
        if rows.size == 0:
            continue
        values = shape(tau[rows])
        for k in range(order + 1):
            s[k][rows] = values[k]
    return s


def interpolation_tuple(values: Iterable[Any]) -> tuple[Interpolation, ...]:
    """The values (a list, a tuple, a numpy array of names...) as a tuple for the constructor,
    which converts and checks each one: names that are not interpolations stay as they are so
    that its message can name them."""
    if isinstance(values, str | bytes | Mapping) or not isinstance(values, Iterable):
        raise MotionError("interpolations must be a sequence, one per keyframe")
    return tuple(values)


def checked_interpolations(values: object, times: FloatArray) -> tuple[Interpolation, ...]:
    """``values`` as interpolations, one per keyframe time (K,); `MotionError` names a bad one."""
    if isinstance(values, str) or not isinstance(values, Sequence):
        raise MotionError("interpolations must be a sequence, one per keyframe")
    if len(values) != len(times):
        raise MotionError(
            f"interpolations: {len(values)} given for {len(times)} keyframes: give one per "
            "keyframe (the last one's is ignored)"
        )
    kinds = []
    for i, value in enumerate(values):
        try:
            kinds.append(Interpolation(value))
        except ValueError:
            at = f" at t_s = {number(times[i])}" if math.isfinite(times[i]) else ""
            raise MotionError(
                f"keyframes[{i}].interpolation = {show_value(value)}{at} must be one of "
                f"{', '.join(kind.value for kind in Interpolation)}"
            ) from None
    return tuple(kinds)
