"""The rules of a motion and the errors that name them: keyframe, field, value and limit."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from engine.errors import IxiError

FloatArray = npt.NDArray[np.float64]

MAX_DURATION_S = 600.0
"""The longest motion, s: ten minutes is far beyond any head gesture."""
MAX_KEYFRAMES = 10_000
"""The most keyframes in a motion (one every 60 ms over the longest motion)."""
MAX_NAME_LENGTH = 64
"""The longest motion name, characters: names become file names in the library."""
NAME_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
"""What a motion name may be: ASCII letters, digits, '-' and '_', so that it is a safe file name
on every platform."""
RESERVED_NAMES = frozenset(
    {"CON", "PRN", "AUX", "NUL", *(f"{port}{n}" for port in ("COM", "LPT") for n in range(10))}
)
"""Names Windows keeps for devices in every folder, whatever the case: a file ``con.json``
cannot be made there, so no motion may be called so."""
LOOP_TOLERANCE = 1e-9
"""A looping motion's last pose must equal its first to this, per component (mm, rad)."""
POSE_FIELDS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
"""A keyframe's pose fields in the file, in the order of a pose's columns."""
KEYFRAME_FIELDS = ("t_s", *POSE_FIELDS, "interpolation", "handles")
"""A keyframe's fields in the file (ixi-motion/2), in the documented order; ``handles`` is
optional."""
MOTION_FIELDS = ("format", "name", "description", "loop", "soundtrack", "keyframes")
"""A motion's fields in the file (ixi-motion/2), in the documented order."""
HANDLE_FIELDS = ("dt_s", "dvalue")
"""A handle's fields in the file: its offset from its key in time (s) and in value (the
channel's unit: mm or degrees)."""
HANDLE_SIDES = ("in", "out")
"""A channel's two handles at a keyframe: for the segment that ends there, and the one that
starts there (the order of the handles array's third axis)."""
MIN_HANDLE_DT_S = 1e-4
"""The shortest handle, s (a twentieth of a control period): the slope at the key is its
dvalue / dt_s, and a shorter one would make it all but vertical."""
MAX_HANDLE_DT_S = MAX_DURATION_S
"""The longest handle, s: a handle longer than its segment is shortened to it anyway."""
MAX_HANDLE_DVALUE = 1e4
"""The largest handle value, mm or degrees in size: far beyond the workspace, it bounds the
slopes (at most 1e8 mm/s or °/s) so that nothing overflows."""

_NAME = re.compile(r"[A-Za-z0-9_-]")
_IN_FILE_UNITS = np.array([1.0, 1.0, 1.0, 180.0 / math.pi, 180.0 / math.pi, 180.0 / math.pi])
"""Multiplies a pose's columns into the file's units (mm, deg) for messages."""


class MotionError(IxiError):
    """A motion or a motion file breaks a rule: the message names the keyframe and the field."""


def number(value: float) -> str:
    """A number for messages: 12 significant digits, as the file writes angles."""
    return f"{value:.12g}"


def show_value(value: object) -> str:
    """A value as the file would show it (JSON), for messages."""
    if isinstance(value, float):
        return number(value)
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def json_type(value: object) -> str:
    """The JSON name of a value's type, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, Sequence):
        return "a list"
    return type(value).__name__


def time_note(keyframe: Mapping[str, Any]) -> str:
    """ " at t_s = …" for messages about a keyframe's other fields, where its time is known."""
    t = keyframe.get("t_s")
    if isinstance(t, int | float) and not isinstance(t, bool):
        return f" at t_s = {number(t)}"
    return ""


def check_name(name: object) -> None:
    """Raise `MotionError` unless ``name`` is a valid motion name (`NAME_PATTERN`)."""
    why = "names become file names in the library"
    if not isinstance(name, str):
        raise MotionError(f"name = {show_value(name)} must be a string")
    if not name:
        raise MotionError(
            f"name is empty: give 1 to {MAX_NAME_LENGTH} letters, digits, '-' or '_' ({why})"
        )
    if len(name) > MAX_NAME_LENGTH:
        raise MotionError(
            f"name = {show_value(name)} has {len(name)} characters: "
            f"at most {MAX_NAME_LENGTH} ({why})"
        )
    for char in name:
        if not _NAME.fullmatch(char):
            raise MotionError(
                f"name = {show_value(name)} contains {show_value(char)}: "
                f"use only ASCII letters, digits, '-' and '_' ({why})"
            )
    if name.upper() in RESERVED_NAMES:
        raise MotionError(
            f"name = {show_value(name)} is a device name on Windows (CON, PRN, AUX, NUL, "
            f"COM0-9, LPT0-9, in any case), where it cannot be a file name: choose another"
        )


def check_keyframe_count(count: int) -> None:
    """Raise `MotionError` unless a motion may have ``count`` keyframes (2 to 10,000)."""
    if count < 2:
        raise MotionError(
            f"keyframes: {count} given, at least 2 are needed: a motion is made of the "
            "segments between keyframes, and a single keyframe makes no segment"
        )
    if count > MAX_KEYFRAMES:
        raise MotionError(f"keyframes: {count:,} given, at most {MAX_KEYFRAMES:,} are allowed")


def check_fields(
    what: str,
    prefix: str,
    data: Mapping[str, Any],
    fields: tuple[str, ...],
    required: tuple[str, ...] | None = None,
) -> None:
    """Raise `MotionError` for a key of ``data`` not in ``fields``, or a missing one of
    ``required`` (default: all); ``what`` ("a keyframe") and ``prefix`` ("keyframes[2].") go
    into the message."""
    for key in data:
        if key not in fields:
            raise MotionError(f"{prefix}{key}: unknown field; {what} has only {', '.join(fields)}")
    for key in fields if required is None else required:
        if key not in data:
            raise MotionError(f"{prefix}{key} is missing")


def check_times_and_poses(times: FloatArray, poses: FloatArray) -> None:
    """Raise `MotionError` unless every number is finite and the times (K,) start at 0,
    increase strictly and end by `MAX_DURATION_S`; poses (K, 6) mm and rad."""
    bad = ~np.isfinite(times)
    if bad.any():
        i = int(np.argmax(bad))
        raise MotionError(f"keyframes[{i}].t_s = {times[i]} is not a finite number")
    bad_poses = ~np.isfinite(poses)
    if bad_poses.any():
        i, j = (int(v) for v in np.argwhere(bad_poses)[0])
        raise MotionError(
            f"keyframes[{i}].{POSE_FIELDS[j]} = {poses[i, j]} at t_s = {number(times[i])} "
            "is not a finite number"
        )
    if times[0] != 0.0:
        raise MotionError(
            f"keyframes[0].t_s = {number(times[0])}: the first keyframe must be at t_s = 0"
        )
    steps = np.diff(times)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise MotionError(
            f"keyframes[{i}].t_s = {number(times[i])} is not after "
            f"keyframes[{i - 1}].t_s = {number(times[i - 1])}: times must increase strictly"
        )
    if times[-1] > MAX_DURATION_S:
        raise MotionError(
            f"keyframes[{len(times) - 1}].t_s = {number(times[-1])}: the motion would last "
            f"{number(times[-1])} s, at most {number(MAX_DURATION_S)} s are allowed"
        )


def check_closed(poses: FloatArray) -> None:
    """Raise `MotionError` unless the last pose equals the first within `LOOP_TOLERANCE`."""
    gap = np.abs(poses[-1] - poses[0])
    if (gap > LOOP_TOLERANCE).any():
        j = int(np.argmax(gap > LOOP_TOLERANCE))
        field, last = POSE_FIELDS[j], len(poses) - 1
        end, start = poses[-1, j] * _IN_FILE_UNITS[j], poses[0, j] * _IN_FILE_UNITS[j]
        raise MotionError(
            f"loop is true, but keyframes[{last}].{field} = {number(end)} differs from "
            f"keyframes[0].{field} = {number(start)}: a looping motion must end where it starts "
            f"(within {LOOP_TOLERANCE:g} mm or rad) so that playback wraps without a jump"
        )


def checked_handles(handles: FloatArray | None, times: FloatArray) -> FloatArray | None:
    """``handles`` (K, 6, 2, 2) for keyframe times (K,) read-only, or None where there are
    none or all are auto (NaN); `MotionError` names a bad one (`check_handles`)."""
    if handles is None:
        return None
    if handles.shape != (len(times), 6, 2, 2):
        raise MotionError(
            f"handles must have shape (K, 6, 2, 2) with K = {len(times)} keyframes, "
            f"got {handles.shape}"
        )
    check_handles(handles, times)
    if np.isnan(handles).all():
        return None
    handles.setflags(write=False)
    return handles


def check_handles(handles: FloatArray, times: FloatArray) -> None:
    """Raise `MotionError` unless every given handle of ``handles`` (K, 6, 2, 2) [keyframe,
    channel, in/out, (dt_s, dvalue)] in s and mm or rad is valid: both numbers given (a NaN pair
    is an auto handle), finite, dt_s < 0 for an in-handle and > 0 for an out-handle, between
    `MIN_HANDLE_DT_S` and `MAX_HANDLE_DT_S` long, and dvalue at most `MAX_HANDLE_DVALUE` (mm or
    degrees) in size. The first bad handle in file order (keyframe, channel, in, out) is named."""
    dt, dvalue = handles[..., 0], handles[..., 1] * _IN_FILE_UNITS[:, None]
    size = np.abs(dt)
    points_back = dt * np.array([-1.0, 1.0]) <= 0
    problems = [
        (np.isnan(dt) != np.isnan(dvalue), ": give both dt_s and dvalue, or neither (auto)"),
        (np.isinf(dt), " is not a finite number"),
        (np.isinf(dvalue), " is not a finite number"),
        (points_back, ""),
        (size < MIN_HANDLE_DT_S, f": a handle lasts at least {MIN_HANDLE_DT_S:g} s"),
        (size > MAX_HANDLE_DT_S, f": a handle lasts at most {MAX_HANDLE_DT_S:g} s"),
        (
            np.abs(dvalue) > MAX_HANDLE_DVALUE,
            f": a handle's dvalue is at most {MAX_HANDLE_DVALUE:g} (mm or degrees) in size",
        ),
    ]
    firsts = [int(np.argmax(bad)) if bad.any() else bad.size for bad, _ in problems]
    first = min(firsts)
    if first == handles[..., 0].size:
        return
    kind = firsts.index(first)
    i, j, side = np.unravel_index(first, dt.shape)
    # Which number to show: the missing one of a half-given pair, else the one that is bad.
    component = int(not np.isnan(dt[i, j, side])) if kind == 0 else int(kind in (2, 6))
    value = (dt, dvalue)[component][i, j, side]
    why = problems[kind][1] or (
        " must be < 0: an in-handle points back in time, to the keyframe before"
        if side == 0
        else " must be > 0: an out-handle points forward in time, to the next keyframe"
    )
    raise MotionError(
        f"keyframes[{i}].handles.{POSE_FIELDS[j]}.{HANDLE_SIDES[side]}.{HANDLE_FIELDS[component]}"
        f" = {number(float(value))} at t_s = {number(float(times[i]))}{why}"
    )
