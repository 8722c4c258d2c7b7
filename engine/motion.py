"""Motions: keyframes, their interpolation, sampling at the control rate, retiming and the hash.

A `Motion` is a value you sample: keyframe times (K,) s, poses (K, 6) [x, y, z mm, roll, pitch,
yaw rad] and an interpolation per keyframe for the segment that starts there. Orientation is
interpolated per roll/pitch/yaw component, the coordinates the workspace is defined in.
docs/file-format.md gives every formula and the file format ``ixi-motion/1``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from engine.motion_rules import (
    KEYFRAME_FIELDS,
    LOOP_TOLERANCE,
    MAX_DURATION_S,
    MAX_KEYFRAMES,
    MAX_NAME_LENGTH,
    MOTION_FIELDS,
    NAME_PATTERN,
    POSE_FIELDS,
    MotionError,
    check_closed,
    check_fields,
    check_keyframe_count,
    check_name,
    check_times_and_poses,
    json_type,
    number,
    show_value,
    time_note,
)

__all__ = [
    "ANGLE_DIGITS",
    "CONTROL_RATE_HZ",
    "KEYFRAME_FIELDS",
    "LOOP_TOLERANCE",
    "MAX_DURATION_S",
    "MAX_KEYFRAMES",
    "MAX_NAME_LENGTH",
    "MAX_SAMPLES",
    "MOTION_FIELDS",
    "MOTION_FORMAT",
    "NAME_PATTERN",
    "POSE_FIELDS",
    "SHAPES",
    "Interpolation",
    "Motion",
    "MotionError",
    "Samples",
    "Shape",
    "check_name",
]
"""The limits and rules live in `engine.motion_rules`; this module re-exports the public ones
so that `engine.motion` is the one place to import a motion's names from."""

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

MOTION_FORMAT = "ixi-motion/1"
"""The value of a motion file's ``format`` field."""
CONTROL_RATE_HZ = 500.0
"""The motor control loop's rate (thesis 6.1): motions are sampled at it."""
MAX_SAMPLES = 20_000_000
"""The most samples `Motion.sample_times` returns (600 s at 33 kHz): bounds memory."""
_BLOCK = 4096
"""Samples per block of `Motion._evaluate`: keeps the (block, 6) temporaries in cache."""
ANGLE_DIGITS = 12
"""Significant digits of the angles `Motion.to_dict` writes: degrees → radians → degrees is not
exact in floating point (about one value in eight is off by an ulp), and rounding to 12 digits
makes it so, far below the encoder's resolution."""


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


_CODES = {kind: code for code, kind in enumerate(Interpolation)}
"""Each interpolation's small-integer code, what the sampler's per-segment arrays hold."""
_CUBIC = _CODES[Interpolation.CUBIC]


class Samples(NamedTuple):
    """A motion sampled with its exact derivatives."""

    t_s: FloatArray
    """(M,) sample times, s."""
    poses: FloatArray
    """(M, 6) poses [x, y, z mm, roll, pitch, yaw rad]."""
    velocities: FloatArray
    """(M, 6) their time derivatives, mm/s and rad/s."""
    accelerations: FloatArray
    """(M, 6) their second time derivatives, mm/s² and rad/s²."""


@dataclass(frozen=True)
class _Segments:
    """Per-segment data for evaluation, (K − 1) rows."""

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


@dataclass(frozen=True, eq=False)
class Motion:
    """A keyframed head motion. Arrays are read-only; the constructor checks every rule.

    Build one in code with `Motion.create` (any array-likes) or the constructor (float64
    arrays and `Interpolation` values), or from a parsed file with `Motion.from_dict`;
    `studio.motion_file` reads and writes the files.
    """

    name: str
    """1 to 64 ASCII letters, digits, '-' or '_': the motion's file name in the library."""
    times_s: FloatArray
    """(K,) keyframe times, s: the first 0, strictly increasing, the last ≤ 600."""
    poses: FloatArray
    """(K, 6) keyframe poses [x, y, z mm, roll, pitch, yaw rad]."""
    interpolations: tuple[Interpolation, ...]
    """(K,) the interpolation of the segment that starts at each keyframe; the last keyframe's
    starts no segment and is ignored (the file keeps it for uniformity)."""
    description: str = ""
    """Free text for people."""
    loop: bool = False
    """Whether playback wraps from the end to the start; then the last pose equals the first."""

    def __post_init__(self) -> None:
        check_name(self.name)
        if not isinstance(self.description, str):
            raise MotionError(f"description = {show_value(self.description)} must be a string")
        try:
            self.description.encode("utf-8")
        except UnicodeEncodeError as exc:
            raise MotionError(
                f"description has a character that UTF-8 cannot encode at index {exc.start}"
            ) from None
        if not isinstance(self.loop, bool | np.bool_):
            raise MotionError(f"loop = {show_value(self.loop)} must be true or false")
        times = _float_array("times_s", self.times_s)
        poses = _float_array("poses", self.poses)
        if times.ndim != 1:
            raise MotionError(f"times_s must have shape (K,), got {times.shape}")
        count = times.shape[0]
        check_keyframe_count(count)
        if poses.shape != (count, 6):
            raise MotionError(
                f"poses must have shape (K, 6) with K = {count} keyframe times, got {poses.shape}"
            )
        interpolations = _interpolations(self.interpolations, times)
        check_times_and_poses(times, poses)
        if self.loop:
            check_closed(poses)
        times.setflags(write=False)
        poses.setflags(write=False)
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "interpolations", interpolations)
        object.__setattr__(self, "loop", bool(self.loop))

    @classmethod
    def create(
        cls,
        name: str,
        times_s: npt.ArrayLike,
        poses: npt.ArrayLike,
        interpolations: Iterable[str],
        description: str = "",
        loop: bool = False,
    ) -> Motion:
        """A motion from any array-likes and interpolation names ("cubic" or
        `Interpolation.CUBIC`); the constructor checks every rule (`MotionError`)."""
        return cls(
            name=name,
            times_s=_float_array("times_s", times_s),
            poses=_float_array("poses", poses),
            interpolations=_interpolation_tuple(interpolations),
            description=description,
            loop=loop,
        )

    # --- construction from and to the file's JSON object -------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Motion:
        """The motion of a parsed ``ixi-motion/1`` file (its JSON object, angles in degrees).

        Checks the structure (fields, types) here and every rule in the constructor; the
        pydantic model in `studio.motion_file` is the full schema at the edge.
        """
        if not isinstance(data, Mapping):
            raise MotionError(f"a motion must be a JSON object, not {json_type(data)}")
        check_fields("a motion", "", data, MOTION_FIELDS, required=("format", "name", "keyframes"))
        if (fmt := data["format"]) != MOTION_FORMAT:
            raise MotionError(
                f"format = {show_value(fmt)} is not supported: "
                f"it must be {show_value(MOTION_FORMAT)}"
            )
        keyframes = data["keyframes"]
        if not isinstance(keyframes, Sequence) or isinstance(keyframes, str):
            raise MotionError(f"keyframes must be a list, not {json_type(keyframes)}")
        check_keyframe_count(len(keyframes))
        rows = np.empty((len(keyframes), 7))
        interpolations: list[Any] = []
        for i, keyframe in enumerate(keyframes):
            where = f"keyframes[{i}]"
            if not isinstance(keyframe, Mapping):
                raise MotionError(f"{where} must be an object, not {json_type(keyframe)}")
            check_fields("a keyframe", f"{where}.", keyframe, KEYFRAME_FIELDS)
            for j, field in enumerate(KEYFRAME_FIELDS[:-1]):
                value = keyframe[field]
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise MotionError(
                        f"{where}.{field} = {show_value(value)}{time_note(keyframe)} "
                        f"must be a number, not {json_type(value)}"
                    )
                # An integer too large for a float becomes inf, which the constructor names.
                rows[i, j] = value if isinstance(value, float) or abs(value) < 2**1023 else math.inf
            interpolations.append(keyframe["interpolation"])
        poses = rows[:, 1:]
        poses[:, 3:] = np.radians(poses[:, 3:])
        return cls(
            name=data["name"],
            times_s=rows[:, 0],
            poses=poses,
            interpolations=_interpolation_tuple(interpolations),
            description=data.get("description", ""),
            loop=data.get("loop", False),
        )

    def to_dict(self) -> dict[str, Any]:
        """The file's JSON object: fields in the documented order, angles in degrees rounded to
        `ANGLE_DIGITS` significant digits, −0.0 written as 0.0."""
        columns = np.array(self.poses, dtype=np.float64)
        columns[:, 3:] = np.degrees(columns[:, 3:])
        # + 0.0 turns -0.0 into 0.0, which json would otherwise print differently.
        times = (self.times_s + 0.0).tolist()
        positions = (columns[:, :3] + 0.0).tolist()
        angles = [[float(f"{v:.{ANGLE_DIGITS}g}") + 0.0 for v in row] for row in columns[:, 3:]]
        keyframes = [
            {
                "t_s": t,
                **dict(zip(POSE_FIELDS, (*position, *angle), strict=True)),
                "interpolation": kind.value,
            }
            for t, position, angle, kind in zip(
                times, positions, angles, self.interpolations, strict=True
            )
        ]
        return {
            "format": MOTION_FORMAT,
            "name": self.name,
            "description": self.description,
            "loop": self.loop,
            "keyframes": keyframes,
        }

    def canonical_json(self) -> str:
        """`to_dict` as compact JSON with sorted keys: what `sha256` hashes."""
        return json.dumps(
            self.to_dict(),
            sort_keys=True,
            separators=(",", ":"),
            allow_nan=False,
            ensure_ascii=False,
        )

    def sha256(self) -> str:
        """SHA-256 (hex) of `canonical_json`'s UTF-8 bytes: keys reviews and approvals.
        Computed once: a motion is immutable (frozen, read-only arrays)."""
        cached: str | None = self.__dict__.get("_sha256")
        if cached is None:
            cached = hashlib.sha256(self.canonical_json().encode("utf-8")).hexdigest()
            object.__setattr__(self, "_sha256", cached)
        return cached

    # --- time ----------------------------------------------------------------------------------

    @property
    def duration_s(self) -> float:
        """The last keyframe's time, s."""
        return float(self.times_s[-1])

    @property
    def segment_interpolations(self) -> tuple[Interpolation, ...]:
        """(K − 1,) the interpolation of each segment (the last keyframe's dropped)."""
        return self.interpolations[:-1]

    def stretched(self, factors: float | npt.ArrayLike) -> Motion:
        """A motion whose segment i lasts ``factors[i]`` times as long: same poses and
        interpolations. ``factors`` (K − 1,), or one number for all, each finite and > 0."""
        count = len(self.times_s) - 1
        array = np.asarray(factors, dtype=np.float64)
        if array.ndim == 0:
            array = np.full(count, float(array))
        if array.shape != (count,):
            raise MotionError(
                f"factors must have shape ({count},), one per segment, got {array.shape}"
            )
        bad = ~(np.isfinite(array) & (array > 0))
        if bad.any():
            i = int(np.argmax(bad))
            raise MotionError(f"factors[{i}] = {array[i]:.12g} must be a finite number > 0")
        # Each keyframe moves by what the segments before it gained: the times of segments
        # that keep factor 1 before any stretch stay bit for bit, so stretched(1) is the same
        # motion with the same hash, which re-adding up the durations would not give.
        gained = np.cumsum((array - 1.0) * np.diff(self.times_s))
        times = self.times_s + np.concatenate(([0.0], gained))
        return Motion(
            name=self.name,
            times_s=times,
            poses=self.poses,
            interpolations=self.interpolations,
            description=self.description,
            loop=self.loop,
        )

    # --- sampling ------------------------------------------------------------------------------

    def sample_times(self, rate_hz: float = CONTROL_RATE_HZ) -> FloatArray:
        """(M,) the sample times t_k = k / rate_hz for k = 0 … floor(duration · rate_hz), and the
        duration itself as the last sample where it falls between grid points.

        Both ends are always sampled, loops too: a loop's last sample equals its first, so a
        player repeating it drops one of the two.
        """
        if isinstance(rate_hz, bool) or not (math.isfinite(rate_hz) and rate_hz > 0):
            raise MotionError(f"rate_hz = {rate_hz!r} must be a finite number > 0")
        duration = self.duration_s
        steps = duration * rate_hz
        last = round(steps)
        # A duration on the grid up to rounding (1.2 s · 500 Hz) ends the grid.
        on_grid = abs(steps - last) <= 1e-9 * max(1.0, steps)
        if not on_grid:
            last = math.floor(steps)
        count = last + 1 + (0 if on_grid else 1)
        if count > MAX_SAMPLES:
            raise MotionError(
                f"rate_hz = {rate_hz:.12g} gives {count:,} samples over {duration:.12g} s: "
                f"at most {MAX_SAMPLES:,} are allowed"
            )
        t = np.empty(count)
        # k / rate, not k · (1 / rate): keyframes on the grid (1.2 s at 500 Hz) are hit exactly.
        t[: last + 1] = np.arange(last + 1) / rate_hz
        t[-1] = duration
        return t

    def sample(self, rate_hz: float = CONTROL_RATE_HZ) -> tuple[FloatArray, FloatArray]:
        """Sample times (M,) s (`sample_times`) and the poses (M, 6) there."""
        t = self.sample_times(rate_hz)
        return t, self._evaluate(t, 0)[0]

    def sample_derivatives(self, rate_hz: float = CONTROL_RATE_HZ) -> Samples:
        """Sample times, poses and their exact first and second time derivatives."""
        t = self.sample_times(rate_hz)
        poses, velocities, accelerations = self._evaluate(t, 2)
        return Samples(t, poses, velocities, accelerations)

    def at_time(self, t_s: float | npt.ArrayLike) -> FloatArray:
        """Poses (N, 6) at times ``t_s`` (a number, N = 1, or (N,)). Outside [0, duration] they
        are clamped to the ends, or wrapped modulo the duration when the motion loops."""
        return self._evaluate(_times(t_s), 0)[0]

    def evaluate(self, t_s: float | npt.ArrayLike, derivative: int = 0) -> FloatArray:
        """The poses (``derivative`` 0), velocities (1, mm/s and rad/s) or accelerations
        (2, mm/s² and rad/s²) at times ``t_s``, (N, 6), as in `at_time`. Where a motion that
        does not loop is clamped, the derivatives are 0."""
        if derivative not in (0, 1, 2):
            raise MotionError(f"derivative = {derivative!r} must be 0, 1 or 2")
        return self._evaluate(_times(t_s), derivative)[derivative]

    def _evaluate(self, t: FloatArray, order: int) -> list[FloatArray]:
        """Poses and their derivatives up to ``order`` at times (M,), all (M, 6).

        Vectorized: each sample's segment by binary search, then `_evaluate_block` on blocks
        of `_BLOCK` samples, so that its (block, 6) temporaries stay in cache and are reused
        by the allocator: fresh (M, 6) temporaries cost page faults that take longer than the
        arithmetic.
        """
        duration = self.duration_s
        if self.loop:
            t = np.mod(t, duration)
            outside = None
        else:
            outside = np.flatnonzero((t < 0.0) | (t > duration))
            t = np.clip(t, 0.0, duration)
        last = len(self.times_s) - 2
        seg = np.minimum(np.searchsorted(self.times_s, t, side="right") - 1, last)
        out = [np.empty((len(t), 6)) for _ in range(order + 1)]
        for start in range(0, len(t), _BLOCK):
            stop = min(start + _BLOCK, len(t))
            _evaluate_block(
                self._segments, seg[start:stop], t[start:stop], [o[start:stop] for o in out]
            )
        # p0 + (p1 − p0) · 1 need not equal p1 in floating point: the end is the last keyframe.
        out[0][np.flatnonzero(t >= duration)] = self.poses[-1]
        if outside is not None and outside.size:
            for k in range(1, order + 1):
                out[k][outside] = 0.0
        return out

    @cached_property
    def _segments(self) -> _Segments:
        codes = np.array([_CODES[kind] for kind in self.segment_interpolations], dtype=np.int8)
        times, poses = self.times_s, self.poses
        cubic = np.zeros((4, len(codes), 6))
        is_cubic = codes == _CUBIC
        # Maximal runs of consecutive cubic segments [a, b): each is one spline.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], is_cubic.astype(np.int8), [0]))))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            knots = poses[a : b + 1].copy()
            if self.loop and a == 0 and b == len(codes):
                # The loop rule makes the ends equal within 1e-9; scipy wants them exact.
                knots[-1] = knots[0]
                bc_type = "periodic"
            else:
                bc_type = "clamped"
            spline = CubicSpline(times[a : b + 1], knots, axis=0, bc_type=bc_type)
            cubic[:, a:b] = spline.c
        c3, c2, c1, c0 = cubic
        return _Segments(
            codes=codes,
            starts_s=times[:-1],
            rates_hz=1.0 / np.diff(times),
            p0=poses[:-1],
            delta=np.diff(poses, axis=0),
            cubic=tuple(np.ascontiguousarray(c) for c in (c3, c2, c1, c0, 3 * c3, 2 * c2, 6 * c3)),
        )


def _evaluate_block(
    segments: _Segments, seg: IntArray, t: FloatArray, out: list[FloatArray]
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
    if cubic.size < len(seg):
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
    if cubic.size == len(seg):
        _cubic(segments.cubic, seg, dt, out)
    elif cubic.size:
        pieces = [np.empty((cubic.size, 6)) for _ in out]
        _cubic(segments.cubic, seg[cubic], dt[cubic], pieces)
        for o, piece in zip(out, pieces, strict=True):
            o[cubic] = piece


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


SHAPES: dict[Interpolation, Shape | None] = {
    Interpolation.LINEAR: _linear,
    Interpolation.CUBIC: None,  # the spline through its run of cubic segments (`_cubic`)
    Interpolation.MINIMUM_JERK: _minimum_jerk,
    Interpolation.EASE_IN_OUT: _ease_in_out,
    Interpolation.HOLD: _hold,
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


def _times(t_s: float | npt.ArrayLike) -> FloatArray:
    """Query times as a finite float (N,) array."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    if t.ndim != 1:
        raise MotionError(f"t_s must be a number or have shape (N,), got {t.shape}")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise MotionError(f"t_s[{i}] = {t[i]} is not a finite number")
    return t


def _interpolation_tuple(values: Iterable[Any]) -> tuple[Interpolation, ...]:
    """The values (a list, a tuple, a numpy array of names...) as a tuple for the constructor,
    which converts and checks each one: names that are not interpolations stay as they are so
    that its message can name them."""
    if isinstance(values, str | bytes | Mapping) or not isinstance(values, Iterable):
        raise MotionError("interpolations must be a sequence, one per keyframe")
    return tuple(values)


def _float_array(field: str, values: object) -> FloatArray:
    try:
        return np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionError(f"{field} must be an array of numbers") from None


def _interpolations(values: object, times: FloatArray) -> tuple[Interpolation, ...]:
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
