"""Motions: keyframes, their interpolation, sampling at the control rate, retiming and the hash.

A `Motion` is a value you sample: keyframe times (K,) s, poses (K, 6) [x, y, z mm, roll, pitch,
yaw rad] and an interpolation per keyframe for the segment that starts there. Orientation is
interpolated per roll/pitch/yaw component, the coordinates the workspace is defined in. Bezier
segments also have per-channel handles, and a motion may name a soundtrack. docs/file-format.md
gives every formula and the file format ``ixi-motion/2`` (``ixi-motion/1`` is read too).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from engine import bezier
from engine.interpolation import (
    FORMAT_1_INTERPOLATIONS,
    SHAPES,
    Interpolation,
    Segments,
    Shape,
    checked_interpolations,
    evaluate,
    interpolation_tuple,
    segments_of,
)
from engine.motion_format import (
    ANGLE_DIGITS,
    MOTION_FORMAT,
    MOTION_FORMAT_1,
    MOTION_FORMATS,
    keyframe_dicts,
    motion_arguments,
    motion_dict,
)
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
    check_keyframe_count,
    check_name,
    check_times_and_poses,
    checked_handles,
    show_value,
)
from engine.soundtrack import Soundtrack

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
    "MOTION_FORMATS",
    "MOTION_FORMAT_1",
    "NAME_PATTERN",
    "POSE_FIELDS",
    "SHAPES",
    "Interpolation",
    "Motion",
    "MotionError",
    "Samples",
    "Shape",
    "Soundtrack",
    "check_name",
]
"""The limits and rules live in `engine.motion_rules`; this module re-exports the public ones
so that `engine.motion` is the one place to import a motion's names from."""

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

CONTROL_RATE_HZ = 500.0
"""The motor control loop's rate (thesis 6.1): motions are sampled at it."""
MAX_SAMPLES = 20_000_000
"""The most samples `Motion.sample_times` returns (600 s at 33 kHz): bounds memory."""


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
    handles: FloatArray | None = None
    """(K, 6, 2, 2) the bezier handles [keyframe, channel, in/out, (dt_s, dvalue)] in s and
    mm or rad, NaN where a handle is auto; None when every one is (an all-NaN array becomes
    None). They shape only bezier segments; elsewhere they are kept, unused."""
    soundtrack: Soundtrack | None = None
    """The sound file the motion is authored to, or None."""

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
        interpolations = checked_interpolations(self.interpolations, times)
        check_times_and_poses(times, poses)
        if self.loop:
            check_closed(poses)
        handles = None if self.handles is None else _float_array("handles", self.handles)
        handles = checked_handles(handles, times)
        if self.soundtrack is not None and not isinstance(self.soundtrack, Soundtrack):
            raise MotionError(
                f"soundtrack = {show_value(self.soundtrack)} must be a Soundtrack or None"
            )
        object.__setattr__(self, "handles", handles)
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
        handles: npt.ArrayLike | None = None,
        soundtrack: Soundtrack | None = None,
    ) -> Motion:
        """A motion from any array-likes and interpolation names ("cubic" or
        `Interpolation.CUBIC`); the constructor checks every rule (`MotionError`)."""
        return cls(
            name=name,
            times_s=_float_array("times_s", times_s),
            poses=_float_array("poses", poses),
            interpolations=interpolation_tuple(interpolations),
            description=description,
            loop=loop,
            handles=None if handles is None else _float_array("handles", handles),
            soundtrack=soundtrack,
        )

    # --- construction from and to the file's JSON object -------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Motion:
        """The motion of a parsed ``ixi-motion/2`` or ``ixi-motion/1`` file (its JSON object,
        angles in degrees): a /1 object is migrated, the same motion bit for bit.

        Checks the structure (fields, types) in `engine.motion_format` and every rule in the
        constructor; the pydantic model in `studio.motion_file` is the full schema at the edge.
        """
        return cls(**motion_arguments(data))

    def to_dict(self) -> dict[str, Any]:
        """The file's JSON object, ``ixi-motion/2``: fields in the documented order, angles in
        degrees rounded to `ANGLE_DIGITS` significant digits, −0.0 written as 0.0."""
        keyframes = keyframe_dicts(self.times_s, self.poses, self.interpolations, self.handles)
        return motion_dict(self.name, self.description, self.loop, self.soundtrack, keyframes)

    @property
    def oldest_format(self) -> str:
        """The oldest format that holds this motion: ``ixi-motion/1`` unless it has a bezier or
        cartoon interpolation, a handle or a soundtrack."""
        if (
            self.handles is None
            and self.soundtrack is None
            and FORMAT_1_INTERPOLATIONS.issuperset(self.interpolations)
        ):
            return MOTION_FORMAT_1
        return MOTION_FORMAT

    def canonical_json(self) -> str:
        """`to_dict` as compact JSON with sorted keys, its ``format`` the `oldest_format`: what
        `sha256` hashes. So a motion that ixi-motion/1 holds keeps the hash it had there, and
        migrating its file changes neither its version nor what its reviews approve."""
        return json.dumps(
            self.to_dict() | {"format": self.oldest_format},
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
        handles = None
        if self.handles is not None:
            # A handle's time scales with its segment's; its value stays: the shape in τ.
            handles = np.array(self.handles)
            handles[:-1, :, bezier.OUT, 0] *= array[:, None]
            handles[1:, :, bezier.IN, 0] *= array[:, None]
        return Motion(
            name=self.name,
            times_s=times,
            poses=self.poses,
            interpolations=self.interpolations,
            description=self.description,
            loop=self.loop,
            handles=handles,
            soundtrack=self.soundtrack,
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
        """Poses and their derivatives up to ``order`` at times (M,), all (M, 6)."""
        return evaluate(self._segments, t, order)

    def segment_handles(self) -> FloatArray:
        """(K − 1, 6, 2, 2) the handles each segment uses, auto ones filled in and all clamped
        (`engine.bezier.segment_handles`): per segment and channel the end key's in-handle
        (side 0) and the start key's out-handle (side 1), (dt_s, dvalue) from their keys in s
        and mm or rad. Only the bezier segments' are used; an editor draws those."""
        return self._segments.handles

    @cached_property
    def _segments(self) -> Segments:
        return segments_of(self.times_s, self.poses, self.interpolations, self.loop, self.handles)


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


def _float_array(field: str, values: object) -> FloatArray:
    try:
        return np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionError(f"{field} must be an array of numbers") from None
