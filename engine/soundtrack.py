"""A motion's soundtrack: a reference to a sound file beside the motion in the library.

Only the reference and its rules live here (ixi-motion/2's ``soundtrack`` field): which file,
where in it the motion starts, and the tempo the motion was authored to. Playing, decoding or
even finding the file is the studio's business (`studio.store.MotionStore.sound_path`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from engine.motion_rules import (
    RESERVED_NAMES,
    MotionError,
    check_fields,
    json_type,
    number,
    show_value,
)

SOUNDTRACK_FIELDS = ("file", "offset_s", "tempo_bpm")
"""A soundtrack's fields in the file, in the documented order; only ``file`` is required."""
SOUND_EXTENSIONS = ("wav", "flac", "ogg", "mp3")
"""The sound files a soundtrack may name, by extension (lower case)."""
SOUND_FILE_PATTERN = r"^[A-Za-z0-9_-]{1,64}\.(wav|flac|ogg|mp3)$"
"""What a soundtrack's file may be: a motion-like name (a file beside the motion, never a path)
and one of `SOUND_EXTENSIONS`."""
MAX_OFFSET_S = 3600.0
"""The largest soundtrack offset, s in size: an hour into (or before) the sound."""
MIN_TEMPO_BPM = 20.0
"""The slowest tempo, beats a minute."""
MAX_TEMPO_BPM = 400.0
"""The fastest tempo, beats a minute."""

_FILE = re.compile(SOUND_FILE_PATTERN)
_STEM = re.compile(r"[A-Za-z0-9_-]")
_RULE = (
    "a soundtrack is a file beside the motion in the library: 1 to 64 ASCII letters, digits, "
    f"'-' and '_', then .{', .'.join(SOUND_EXTENSIONS[:-1])} or .{SOUND_EXTENSIONS[-1]}"
)


@dataclass(frozen=True)
class Soundtrack:
    """The sound a motion is authored to; the constructor checks every rule (`MotionError`)."""

    file: str
    """The sound file's name, beside the motion in the library (`SOUND_FILE_PATTERN`)."""
    offset_s: float = 0.0
    """Where the motion starts in the sound, s: positive, the motion's t = 0 is that far into
    the sound; negative, the sound starts that long after the motion. At most `MAX_OFFSET_S`
    in size."""
    tempo_bpm: float | None = None
    """The beat the motion is authored to, beats a minute (`MIN_TEMPO_BPM` to
    `MAX_TEMPO_BPM`), for an editor's beat grid; None: not given."""

    def __post_init__(self) -> None:
        check_sound_file(self.file)
        offset = _number("soundtrack.offset_s", self.offset_s)
        if abs(offset) > MAX_OFFSET_S:
            raise MotionError(
                f"soundtrack.offset_s = {number(offset)}: the motion may start at most "
                f"{number(MAX_OFFSET_S)} s into the sound or before it"
            )
        object.__setattr__(self, "offset_s", offset + 0.0)
        if self.tempo_bpm is not None:
            tempo = _number("soundtrack.tempo_bpm", self.tempo_bpm)
            if not MIN_TEMPO_BPM <= tempo <= MAX_TEMPO_BPM:
                raise MotionError(
                    f"soundtrack.tempo_bpm = {number(tempo)} is outside "
                    f"{number(MIN_TEMPO_BPM)} to {number(MAX_TEMPO_BPM)} beats a minute"
                )
            object.__setattr__(self, "tempo_bpm", tempo)

    @classmethod
    def from_dict(cls, data: object) -> Soundtrack:
        """The soundtrack of a file's ``soundtrack`` object."""
        if not isinstance(data, Mapping):
            raise MotionError(f"soundtrack must be an object, not {json_type(data)}")
        check_fields("a soundtrack", "soundtrack.", data, SOUNDTRACK_FIELDS, required=("file",))
        if "tempo_bpm" in data and data["tempo_bpm"] is None:
            raise MotionError("soundtrack.tempo_bpm = null must be a number: leave it out instead")
        return cls(
            file=data["file"],
            offset_s=data.get("offset_s", 0.0),
            tempo_bpm=data.get("tempo_bpm"),
        )

    def to_dict(self) -> dict[str, Any]:
        """The file's ``soundtrack`` object: ``tempo_bpm`` only where it is given."""
        data: dict[str, Any] = {"file": self.file, "offset_s": self.offset_s}
        if self.tempo_bpm is not None:
            data["tempo_bpm"] = self.tempo_bpm
        return data


def check_sound_file(file: object) -> None:
    """Raise `MotionError` unless ``file`` is a valid soundtrack file name."""
    if not isinstance(file, str):
        raise MotionError(f"soundtrack.file = {show_value(file)} must be a string")
    if _FILE.fullmatch(file):
        stem = file.rsplit(".", 1)[0]
        if stem.upper() in RESERVED_NAMES:
            raise MotionError(
                f"soundtrack.file = {show_value(file)} is a device name on Windows (CON, PRN, "
                "AUX, NUL, COM0-9, LPT0-9, in any case), where it cannot be a file name"
            )
        return
    stem, dot, extension = file.rpartition(".")
    if not dot or extension not in SOUND_EXTENSIONS:
        raise MotionError(
            f"soundtrack.file = {show_value(file)} must end in "
            f".{', .'.join(SOUND_EXTENSIONS)}: {_RULE}"
        )
    odd = next((char for char in "/\\" if char in stem), None) or next(
        (char for char in stem if not _STEM.fullmatch(char)), None
    )
    if odd is not None:
        raise MotionError(
            f"soundtrack.file = {show_value(file)} contains {show_value(odd)}: {_RULE}"
        )
    raise MotionError(
        f"soundtrack.file = {show_value(file)} has {len(stem)} characters before the "
        f"extension: {_RULE}"
    )


def _number(field: str, value: object) -> float:
    """``value`` as a finite float, or `MotionError` naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MotionError(f"{field} = {show_value(value)} must be a number, not {json_type(value)}")
    result = float(value) if isinstance(value, float) or abs(value) < 2**1023 else math.inf
    if not math.isfinite(result):
        raise MotionError(f"{field} = {show_value(result)} is not a finite number")
    return result
