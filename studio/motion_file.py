"""Motion files (ixi-motion/2; /1 read and migrated): the pydantic schema, reading, writing."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import ErrorDetails, PydanticCustomError
from pydantic_core.core_schema import ValidatorFunctionWrapHandler

from engine.errors import IxiError
from engine.motion import (
    MAX_DURATION_S,
    MAX_KEYFRAMES,
    MAX_NAME_LENGTH,
    MOTION_FORMAT,
    MOTION_FORMAT_1,
    NAME_PATTERN,
    Interpolation,
    Motion,
    MotionError,
)
from engine.motion_format import fields_at
from engine.motion_rules import (
    MAX_HANDLE_DT_S,
    MAX_HANDLE_DVALUE,
    check_keyframe_count,
    json_type,
    show_value,
)
from engine.soundtrack import MAX_OFFSET_S, MAX_TEMPO_BPM, MIN_TEMPO_BPM, SOUND_FILE_PATTERN
from studio.atomic import write_atomic
from studio.json_text import JsonTextError, parse_json

MAX_FILE_BYTES = 5_000_000
"""The largest motion file read or written, bytes (5 MB): 10,000 keyframes take about 2.7 MB."""
SCHEMA_URI = "https://json-schema.org/draft/2020-12/schema"
"""The JSON Schema dialect of `motion_json_schema`."""
SCHEMA_ID = "urn:ixi-studio:schema:ixi-motion:2"
"""The ``$id`` of `motion_json_schema`: a URN, since the schema is served from no host."""
_ERROR_TYPE = "ixi_motion"
"""The pydantic error type of every motion validation error: its message says the rest."""


class MotionFileError(IxiError):
    """A motion file cannot be read or written: size, encoding, JSON syntax, or its content."""


def _number(description: str, **extra: Any) -> Any:
    """A strict, finite number field: no strings, no booleans, no NaN or infinity."""
    return Field(strict=True, allow_inf_nan=False, description=description, json_schema_extra=extra)


FiniteNumber = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A strict, finite number, for optional number fields."""


def _optional(description: str, alias: str | None = None, **extra: Any) -> Any:
    """An optional field that, where given, must not be null: its schema says so (neither
    null nor a default), and the engine refuses an explicit null."""

    def schema(field: dict[str, Any]) -> None:
        field.pop("default", None)
        options = field.pop("anyOf", [])
        field.update(next(o for o in options if o.get("type") != "null") if options else {})
        field.update(extra)

    return Field(None, alias=alias, description=description, json_schema_extra=schema)


def _config(title: str) -> ConfigDict:
    return ConfigDict(
        extra="forbid",
        frozen=True,
        title=title,
        field_title_generator=lambda name, info: info.alias or name,
    )


class HandleModel(BaseModel):
    """A bezier handle: its offset from its key in time and in value."""

    model_config = _config("Handle")

    dt_s: float = _number(
        "Time from the key, s: < 0 for an in-handle, > 0 for an out-handle, at least 0.0001 s "
        "long; clamped to the segment (docs/file-format.md).",
        minimum=-MAX_HANDLE_DT_S,
        maximum=MAX_HANDLE_DT_S,
    )
    dvalue: float = _number(
        "Value from the key, in the channel's unit (mm or degrees).",
        minimum=-MAX_HANDLE_DVALUE,
        maximum=MAX_HANDLE_DVALUE,
    )


class ChannelHandlesModel(BaseModel):
    """One channel's handles at a keyframe; an absent one is auto."""

    model_config = _config("ChannelHandles")

    in_: HandleModel | None = _optional(
        "The handle of the segment that ends at this keyframe.", alias="in"
    )
    out: HandleModel | None = _optional("The handle of the segment that starts at this keyframe.")


class HandlesModel(BaseModel):
    """A keyframe's bezier handles, per channel; a channel left out has auto handles."""

    model_config = _config("Handles")

    x_mm: ChannelHandlesModel | None = _optional("x, mm.")
    y_mm: ChannelHandlesModel | None = _optional("y, mm.")
    z_mm: ChannelHandlesModel | None = _optional("z, mm.")
    roll_deg: ChannelHandlesModel | None = _optional("roll, degrees.")
    pitch_deg: ChannelHandlesModel | None = _optional("pitch, degrees.")
    yaw_deg: ChannelHandlesModel | None = _optional("yaw, degrees.")


class SoundtrackModel(BaseModel):
    """The sound file a motion is authored to, beside it in the library."""

    model_config = _config("Soundtrack")

    file: str = Field(
        strict=True,
        description="The sound file's name beside the motion: letters, digits, '-' and '_', "
        "then .wav, .flac, .ogg or .mp3.",
        json_schema_extra={"pattern": SOUND_FILE_PATTERN},
    )
    offset_s: float = Field(
        0.0,
        strict=True,
        allow_inf_nan=False,
        description="Where the motion starts in the sound, s (negative: the sound starts that "
        "long after the motion).",
        json_schema_extra={"minimum": -MAX_OFFSET_S, "maximum": MAX_OFFSET_S},
    )
    tempo_bpm: FiniteNumber | None = _optional(
        "The tempo the motion is authored to, beats a minute.",
        minimum=MIN_TEMPO_BPM,
        maximum=MAX_TEMPO_BPM,
    )


class KeyframeModel(BaseModel):
    """A keyframe: a time, a pose, and the interpolation of the segment that starts here."""

    model_config = _config("Keyframe")

    t_s: float = _number(
        "Time from the motion's start, s: 0 for the first keyframe, then strictly increasing, "
        f"at most {MAX_DURATION_S:g}.",
        minimum=0,
        maximum=MAX_DURATION_S,
    )
    x_mm: float = _number(
        "Position of the ring's centre from home along +x (IXI-Play's right), mm."
    )
    y_mm: float = _number("Position along +y (where IXI-Play looks), mm.")
    z_mm: float = _number("Position along +z (up), mm.")
    roll_deg: float = _number("Rotation about x, degrees: positive nods up.")
    pitch_deg: float = _number("Rotation about y, degrees: positive tilts the head to its right.")
    yaw_deg: float = _number("Rotation about z, degrees: positive turns to IXI-Play's left.")
    interpolation: Interpolation = Field(
        description="How the segment from this keyframe to the next one is interpolated; "
        "the last keyframe's is ignored."
    )
    handles: HandlesModel | None = _optional(
        "Bezier handles, per channel (ixi-motion/2); left out: auto."
    )


class MotionModel(BaseModel):
    """An IXI-Play head motion, file format ixi-motion/2 (docs/file-format.md); ixi-motion/1
    documents are read too, and migrated."""

    model_config = _config(MOTION_FORMAT)

    format: Literal["ixi-motion/2", "ixi-motion/1"] = Field(
        description="The file format and its version."
    )
    name: str = Field(
        strict=True,
        description="The motion's name and file name in the library: ASCII letters, digits, "
        "'-' and '_'.",
        json_schema_extra={"pattern": NAME_PATTERN, "minLength": 1, "maxLength": MAX_NAME_LENGTH},
    )
    description: str = Field("", strict=True, description="Free text for people.")
    loop: bool = Field(
        False,
        strict=True,
        description="Whether playback wraps from the end to the start; then the last keyframe's "
        "pose must equal the first's.",
    )
    soundtrack: SoundtrackModel | None = _optional(
        "The sound file the motion is authored to (ixi-motion/2)."
    )
    keyframes: list[KeyframeModel] = Field(
        description="At least 2 keyframes, in time order.",
        json_schema_extra={"minItems": 2, "maxItems": MAX_KEYFRAMES},
    )

    @model_validator(mode="wrap")
    @classmethod
    def _check(cls, data: Any, handler: ValidatorFunctionWrapHandler) -> MotionModel:
        """Types by pydantic, the rules by the engine, each error as one message that names
        the keyframe (index and t_s), the field, the value and the limit."""
        keyframes = data.get("keyframes") if isinstance(data, dict) else None
        if isinstance(keyframes, list) and len(keyframes) > MAX_KEYFRAMES:
            # Refused before pydantic builds a model for each.
            _raise(check_keyframe_count, len(keyframes))
        try:
            model: MotionModel = handler(data)
        except ValidationError as exc:
            errors = exc.errors()
            message = _describe(errors[0], data)
            if (more := len(errors) - 1) > 0:
                message += f" (and {more} more problem{'s' if more > 1 else ''})"
            raise PydanticCustomError(_ERROR_TYPE, "{message}", {"message": message}) from None
        _raise(model.to_motion)
        return model

    def to_motion(self) -> Motion:
        """The engine's motion: angles in radians, every rule checked (`MotionError`)."""
        return Motion.from_dict(self.model_dump(by_alias=True, exclude_unset=True))

    @classmethod
    def from_motion(cls, motion: Motion) -> MotionModel:
        """The file model of an engine motion."""
        return cls.model_validate(motion.to_dict())


def parse_motion(data: object) -> Motion:
    """The motion of a parsed JSON value; `MotionError` names the first problem."""
    try:
        return MotionModel.model_validate(data).to_motion()
    except ValidationError as exc:
        raise MotionError(exc.errors()[0]["msg"]) from None


def load_motion(path: str | os.PathLike[str]) -> Motion:
    """Read a motion file. `MotionFileError` names the file and the problem: larger than
    `MAX_FILE_BYTES` (checked before reading), what `parse_json` refuses (not UTF-8, a JSON
    syntax error with its line and column, a key given twice), or content that breaks the
    format."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size <= MAX_FILE_BYTES:
            with path.open("rb") as file:
                # Read one byte past the limit: a file that grew since stat is caught too.
                data = file.read(MAX_FILE_BYTES + 1)
            size = len(data)
    except OSError as exc:
        raise MotionFileError(f"{path}: cannot read the motion file: {exc.strerror}") from None
    if size > MAX_FILE_BYTES:
        raise MotionFileError(
            f"{path}: the file has {size:,} bytes: a motion file may have at most "
            f"{MAX_FILE_BYTES:,} bytes (5 MB)"
        )
    try:
        raw = parse_json(data)
    except JsonTextError as exc:
        raise MotionFileError(f"{path}: {exc}") from None
    try:
        return parse_motion(raw)
    except MotionError as exc:
        raise MotionFileError(f"{path}: {exc}") from None


def motion_file_text(motion: Motion) -> str:
    """The file's text: `Motion.to_dict` as JSON with indent 2 and a trailing newline."""
    return json.dumps(motion.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def save_motion(motion: Motion, path: str | os.PathLike[str]) -> Path:
    """Write ``motion`` to ``path`` as UTF-8 JSON (`motion_file_text`), atomically: a temporary
    file in the same directory, fsync, then rename over the old file. A reader sees the old
    file or the new one, never a part; when anything fails the old file is left as it was."""
    path = Path(path)
    data = motion_file_text(motion).encode("utf-8")
    if len(data) > MAX_FILE_BYTES:
        raise MotionFileError(
            f"{path}: the motion takes {len(data):,} bytes: a motion file may have at most "
            f"{MAX_FILE_BYTES:,} bytes (5 MB); shorten the description or use fewer keyframes"
        )
    try:
        return write_atomic(path, data)
    except OSError as exc:
        raise MotionFileError(
            f"{path}: cannot write the motion file: {exc.strerror or exc}"
        ) from exc


def motion_json_schema() -> JsonSchemaValue:
    """The JSON Schema of ``ixi-motion/2`` files, the ones the studio writes
    (docs/ixi-motion-2.schema.json): `MotionModel`'s, whose ``format`` admits /1 too, with
    ``format`` fixed to /2. It cannot say everything: times must also increase strictly, a
    loop must end where it starts, an in-handle point back and an out-handle forward."""
    schema = MotionModel.model_json_schema()
    written = schema["properties"]["format"]
    del written["enum"]
    written["const"] = MOTION_FORMAT
    return {"$schema": SCHEMA_URI, "$id": SCHEMA_ID, **schema}


def _raise(check: Any, *args: Any) -> None:
    """Run an engine check; its `MotionError` becomes a pydantic error with the same message."""
    try:
        check(*args)
    except MotionError as exc:
        raise PydanticCustomError(_ERROR_TYPE, "{message}", {"message": str(exc)}) from None


def _describe(error: ErrorDetails, data: object) -> str:
    """One pydantic error as a motion message: ``keyframes[3].x_mm = "1" at t_s = 1.5 must
    be a number, not a string``."""
    loc, kind, value = error["loc"], error["type"], error.get("input")
    at = ""
    what, fields = fields_at(loc)
    if len(loc) >= 2 and loc[0] == "keyframes" and isinstance(loc[1], int):
        where = f"keyframes[{loc[1]}]" + "".join(f".{part}" for part in loc[2:])
        keyframe = _keyframe(data, loc[1])
        t = keyframe.get("t_s")
        if loc[2:] and loc[2] != "t_s" and isinstance(t, int | float) and not isinstance(t, bool):
            at = f" at t_s = {show_value(float(t))}"
    else:
        where = ".".join(str(part) for part in loc) or "the motion"
    if kind == "missing":
        return f"{where}{at} is missing"
    if kind == "extra_forbidden":
        return f"{where}{at}: unknown field; {what} has only {', '.join(fields)}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"{where} must be a JSON object, not {json_type(value)}"
    if kind == "list_type":
        return f"{where} must be a list, not {json_type(value)}"
    shown = f"{where} = {show_value(value)}{at}"
    if kind == "finite_number" or (kind == "float_type" and json_type(value) == "a number"):
        # pydantic gives integers beyond the float range float_type.
        return f"{shown} is not a finite number"
    if kind in ("float_type", "float_parsing"):
        return f"{shown} must be a number, not {json_type(value)}"
    if kind == "string_type":
        return f"{shown} must be a string, not {json_type(value)}"
    if kind == "bool_type":
        return f"{shown} must be true or false, not {json_type(value)}"
    if kind == "literal_error":
        return (
            f"{shown} is not supported: it must be {show_value(MOTION_FORMAT)} or "
            f"{show_value(MOTION_FORMAT_1)}"
        )
    if kind == "enum":
        options = ", ".join(option.value for option in Interpolation)
        return f"{shown} must be one of {options}"
    return f"{shown}: {error['msg']}"


def _keyframe(data: object, index: int) -> dict[str, Any]:
    """The raw keyframe ``index`` of the input, or {} where there is none."""
    keyframes = data.get("keyframes") if isinstance(data, dict) else None
    if isinstance(keyframes, list) and 0 <= index < len(keyframes):
        keyframe = keyframes[index]
        if isinstance(keyframe, dict):
            return keyframe
    return {}
