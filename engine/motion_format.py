"""The file's JSON object of a motion, formats ixi-motion/1 and /2: reading both, writing /2.

`engine.motion.Motion.from_dict` and `Motion.to_dict` call these; they check the structure
(fields, JSON types) and convert units (degrees in the file, radians inside), and the `Motion`
constructor checks every rule. A /1 object reads as the same motion it always was (the same
arrays, bit for bit), so migrating a file is reading it and writing it back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from engine.bezier import IN, OUT, no_handles
from engine.interpolation import FORMAT_1_INTERPOLATIONS, Interpolation, interpolation_tuple
from engine.motion_rules import (
    HANDLE_FIELDS,
    HANDLE_SIDES,
    KEYFRAME_FIELDS,
    MOTION_FIELDS,
    POSE_FIELDS,
    MotionError,
    check_fields,
    check_keyframe_count,
    json_type,
    show_value,
    time_note,
)
from engine.soundtrack import SOUNDTRACK_FIELDS, Soundtrack

FloatArray = npt.NDArray[np.float64]

MOTION_FORMAT = "ixi-motion/2"
"""The value of the ``format`` field of the files the studio writes."""
MOTION_FORMAT_1 = "ixi-motion/1"
"""The first format, still read (and migrated): no bezier or cartoon, handles or soundtrack."""
MOTION_FORMATS = (MOTION_FORMAT_1, MOTION_FORMAT)
"""Every format the studio reads."""
MOTION_FIELDS_1 = tuple(field for field in MOTION_FIELDS if field != "soundtrack")
"""A motion's fields in an ixi-motion/1 file."""
KEYFRAME_FIELDS_1 = tuple(field for field in KEYFRAME_FIELDS if field != "handles")
"""A keyframe's fields in an ixi-motion/1 file; all of them are required in both formats."""
_NEWER_INTERPOLATIONS = frozenset(k.value for k in Interpolation) - FORMAT_1_INTERPOLATIONS
"""The interpolations that came with ixi-motion/2."""
ANGLE_DIGITS = 12
"""Significant digits of the angles (and angle handles) `motion_dict` writes: degrees →
radians → degrees is not exact in floating point (about one value in eight is off by an ulp),
and rounding to 12 digits makes it so, far below the encoder's resolution."""


def motion_arguments(data: object) -> dict[str, Any]:
    """The `Motion` constructor's arguments for a parsed ixi-motion/1 or /2 object."""
    if not isinstance(data, Mapping):
        raise MotionError(f"a motion must be a JSON object, not {json_type(data)}")
    fmt = data.get("format")
    first = fmt == MOTION_FORMAT_1
    _check_format_fields("a motion", "", data, MOTION_FIELDS_1 if first else MOTION_FIELDS, first)
    if fmt not in MOTION_FORMATS:
        raise MotionError(
            f"format = {show_value(fmt)} is not supported: it must be "
            f"{show_value(MOTION_FORMAT)} or {show_value(MOTION_FORMAT_1)}"
        )
    keyframes = data["keyframes"]
    if not isinstance(keyframes, Sequence) or isinstance(keyframes, str):
        raise MotionError(f"keyframes must be a list, not {json_type(keyframes)}")
    check_keyframe_count(len(keyframes))
    rows = np.empty((len(keyframes), 7))
    handles = no_handles(len(keyframes))
    interpolations: list[Any] = []
    for i, keyframe in enumerate(keyframes):
        interpolations.append(_read_keyframe(i, keyframe, rows[i], handles[i], first))
    poses = rows[:, 1:]
    poses[:, 3:] = np.radians(poses[:, 3:])
    handles[:, 3:, :, 1] = np.radians(handles[:, 3:, :, 1])
    soundtrack = Soundtrack.from_dict(data["soundtrack"]) if "soundtrack" in data else None
    return {
        "name": data["name"],
        "times_s": rows[:, 0],
        "poses": poses,
        "interpolations": interpolation_tuple(interpolations),
        "description": data.get("description", ""),
        "loop": data.get("loop", False),
        "handles": handles,
        "soundtrack": soundtrack,
    }


def _check_format_fields(
    what: str, prefix: str, data: Mapping[str, Any], fields: tuple[str, ...], first: bool
) -> None:
    """`check_fields`, saying so where a field of ixi-motion/2 appears in a /1 object."""
    for key in data:
        if first and key in ("soundtrack", "handles"):
            raise MotionError(
                f"{prefix}{key}: not a field of {MOTION_FORMAT_1} (it came with "
                f"{MOTION_FORMAT}); write the file as {MOTION_FORMAT}"
            )
    required = ("format", "name", "keyframes") if what == "a motion" else KEYFRAME_FIELDS_1
    check_fields(what, prefix, data, fields, required=required)


def _read_keyframe(
    i: int, keyframe: object, row: FloatArray, handles: FloatArray, first: bool
) -> object:
    """Keyframe ``i``'s numbers into ``row`` (7,) [t_s, pose in file units] and its handles
    into ``handles`` (6, 2, 2) (file units); returns its interpolation as given."""
    where = f"keyframes[{i}]"
    if not isinstance(keyframe, Mapping):
        raise MotionError(f"{where} must be an object, not {json_type(keyframe)}")
    fields = KEYFRAME_FIELDS_1 if first else KEYFRAME_FIELDS
    _check_format_fields("a keyframe", f"{where}.", keyframe, fields, first)
    note = time_note(keyframe)
    for j, field in enumerate(KEYFRAME_FIELDS_1[:-1]):
        row[j] = _number(f"{where}.{field}", keyframe[field], "" if j == 0 else note)
    kind = keyframe["interpolation"]
    if first and isinstance(kind, str) and kind in _NEWER_INTERPOLATIONS:
        raise MotionError(
            f"{where}.interpolation = {show_value(kind)}{note} is not in {MOTION_FORMAT_1}, "
            f"which has {', '.join(k.value for k in Interpolation if k in FORMAT_1_INTERPOLATIONS)}"
            f": write the file as {MOTION_FORMAT}"
        )
    if "handles" in keyframe:
        _read_handles(f"{where}.handles", keyframe["handles"], note, handles)
    return kind


def _read_handles(where: str, data: object, note: str, handles: FloatArray) -> None:
    """A keyframe's ``handles`` object into ``handles`` (6, 2, 2), file units."""
    if not isinstance(data, Mapping):
        raise MotionError(f"{where}{note} must be an object, not {json_type(data)}")
    check_fields("a handles object", f"{where}.", data, POSE_FIELDS, required=())
    for j, channel in enumerate(POSE_FIELDS):
        if channel not in data:
            continue
        sides = data[channel]
        if not isinstance(sides, Mapping):
            raise MotionError(f"{where}.{channel}{note} must be an object, not {json_type(sides)}")
        check_fields(
            "a channel's handle pair", f"{where}.{channel}.", sides, HANDLE_SIDES, required=()
        )
        for side, name in ((IN, "in"), (OUT, "out")):
            if name not in sides:
                continue
            handle, at = sides[name], f"{where}.{channel}.{name}"
            if not isinstance(handle, Mapping):
                raise MotionError(f"{at}{note} must be an object, not {json_type(handle)}")
            check_fields("a handle", f"{at}.", handle, HANDLE_FIELDS)
            for k, field in enumerate(HANDLE_FIELDS):
                handles[j, side, k] = _number(f"{at}.{field}", handle[field], note)


def _number(field: str, value: object, note: str) -> float:
    """A JSON number as a float; `MotionError` names ``field`` for anything else. An integer
    too large for a float becomes inf, which the constructor names."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MotionError(
            f"{field} = {show_value(value)}{note} must be a number, not {json_type(value)}"
        )
    return value if isinstance(value, float) or abs(value) < 2**1023 else math.inf


def fields_at(loc: Sequence[int | str]) -> tuple[str, tuple[str, ...]]:
    """What holds the field at the JSON path ``loc`` (("keyframes", 2, "handles", "x_mm"))
    and the fields it may have (in ixi-motion/2), for messages: ("a handles object",
    `POSE_FIELDS`)."""
    if tuple(loc[:1]) == ("soundtrack",):
        return "a soundtrack", SOUNDTRACK_FIELDS
    if tuple(loc[:1]) != ("keyframes",) or len(loc) < 3:
        return "a motion", MOTION_FIELDS
    inner = loc[2:]
    if inner[0] != "handles" or len(inner) == 1:
        return "a keyframe", KEYFRAME_FIELDS
    objects = (
        ("a handles object", POSE_FIELDS),
        ("a channel's handle pair", HANDLE_SIDES),
        ("a handle", HANDLE_FIELDS),
    )
    return objects[min(len(inner), 4) - 2]


def motion_dict(
    name: str,
    description: str,
    loop: bool,
    soundtrack: Soundtrack | None,
    keyframes: list[dict[str, Any]],
) -> dict[str, Any]:
    """The file's JSON object (ixi-motion/2): fields in the documented order, ``soundtrack``
    only where there is one."""
    data: dict[str, Any] = {
        "format": MOTION_FORMAT,
        "name": name,
        "description": description,
        "loop": loop,
    }
    if soundtrack is not None:
        data["soundtrack"] = soundtrack.to_dict()
    data["keyframes"] = keyframes
    return data


def keyframe_dicts(
    times_s: FloatArray,
    poses: FloatArray,
    interpolations: Sequence[Interpolation],
    handles: FloatArray | None,
) -> list[dict[str, Any]]:
    """The file's keyframe objects: angles in degrees rounded to `ANGLE_DIGITS` significant
    digits, −0.0 written as 0.0, ``handles`` only where a keyframe has a given one."""
    columns = np.array(poses, dtype=np.float64)
    columns[:, 3:] = np.degrees(columns[:, 3:])
    # + 0.0 turns -0.0 into 0.0, which json would otherwise print differently.
    times = (times_s + 0.0).tolist()
    positions = (columns[:, :3] + 0.0).tolist()
    angles = [[_angle(v) for v in row] for row in columns[:, 3:]]
    keyframes = [
        {
            "t_s": t,
            **dict(zip(POSE_FIELDS, (*position, *angle), strict=True)),
            "interpolation": kind.value,
        }
        for t, position, angle, kind in zip(times, positions, angles, interpolations, strict=True)
    ]
    if handles is not None:
        values = np.array(handles, dtype=np.float64)
        values[:, 3:, :, 1] = np.degrees(values[:, 3:, :, 1])
        for keyframe, given in zip(keyframes, values, strict=True):
            written = _handle_dicts(given)
            if written:
                keyframe["handles"] = written
    return keyframes


def _angle(value: float) -> float:
    """An angle in degrees as the file writes it: `ANGLE_DIGITS` significant digits, no −0.0."""
    return float(f"{value:.{ANGLE_DIGITS}g}") + 0.0


def _handle_dicts(given: FloatArray) -> dict[str, Any]:
    """One keyframe's handles (6, 2, 2), angles' values in degrees, as its ``handles``
    object: the channels that have a given handle, each with its given sides."""
    written: dict[str, Any] = {}
    for j, channel in enumerate(POSE_FIELDS):
        sides = {
            name: {
                "dt_s": float(given[j, side, 0]) + 0.0,
                "dvalue": _angle(given[j, side, 1]) if j >= 3 else float(given[j, side, 1]) + 0.0,
            }
            for side, name in ((IN, "in"), (OUT, "out"))
            if not math.isnan(given[j, side, 0])
        }
        if sides:
            written[channel] = sides
    return written
