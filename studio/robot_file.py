"""Robot files (TOML, `ixi-robot/1`): a twin's robot, or a calibration measured over the link.

One format for both. A twin's robot file says how its wheels differ from the nominal plant
(`ixi-studio twin --robot FILE.toml`); a calibration adds the robot's identity (as it reports
it in INFO), the date, each wheel's refitted feedforward and the figures of the fit, and is
what `ixi-studio identify` writes and `review --calibration` reads. A calibration is also a
robot file: `twin --robot CALIBRATION.toml` runs a twin of that robot. docs/identification.md
describes the fields.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, Literal

import platformdirs
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from engine.control import PLANTS, FeedforwardModel, RobotModel, WheelModel
from engine.errors import IxiError
from studio.atomic import write_atomic

FORMAT = "ixi-robot/1"
"""The `format` field of every robot file."""


class RobotFileError(IxiError):
    """A robot file is missing a field, has a wrong one, or cannot be read."""


class Identity(BaseModel):
    """Which robot a calibration belongs to: what it reports in INFO."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    firmware_id: str = Field(min_length=1, max_length=16)
    """INFO's `firmware_id`: the robot's own name (a twin's: `ixi-twin-sN` for `--robot-seed N`)."""
    fingerprint: str = Field(pattern=r"^[0-9a-f]{64}$")
    """INFO's profile fingerprint, hex."""


class WheelEntry(BaseModel):
    """One wheel: how it differs from the nominal plant, and what identification found."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gain: float = Field(gt=0, allow_inf_nan=False)
    pole_scale: float = Field(default=1.0, gt=0, allow_inf_nan=False)
    dead_band_pct: float = Field(default=0.0, ge=0, lt=50, allow_inf_nan=False)
    feedforward_num: list[float] | None = None
    """The wheel's refitted feedforward F(s), descending powers of s (with `feedforward_den`)."""
    feedforward_den: list[float] | None = None
    fit: dict[str, float | str | list[float]] | None = None
    """Figures of the fit: trusted band, misfit, coherence, margins (calibrations only)."""


class RobotFile(BaseModel):
    """A whole robot file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: Literal["ixi-robot/1"] = "ixi-robot/1"
    name: str = Field(min_length=1)
    plant: str = "integrating"
    identity: Identity | None = None
    date: str | None = None
    """When it was identified (ISO 8601, UTC)."""
    wheel: list[WheelEntry] = Field(min_length=6, max_length=6)

    @field_validator("plant")
    @classmethod
    def _known_plant(cls, value: str) -> str:
        if value not in PLANTS:
            raise ValueError(f"must be one of {', '.join(PLANTS)}")
        return value

    def robot(self) -> RobotModel:
        """The engine's model of this robot."""
        wheels = []
        for entry in self.wheel:
            feedforward = None
            if entry.feedforward_num is not None and entry.feedforward_den is not None:
                feedforward = FeedforwardModel(
                    tuple(entry.feedforward_num), tuple(entry.feedforward_den)
                )
            wheels.append(
                WheelModel(entry.gain, entry.pole_scale, entry.dead_band_pct, feedforward)
            )
        return RobotModel(tuple(wheels), self.plant, self.name)

    @classmethod
    def of(
        cls,
        robot: RobotModel,
        *,
        identity: Identity | None = None,
        date: str | None = None,
        fits: Iterable[dict[str, float | str | list[float]] | None] | None = None,
    ) -> RobotFile:
        """The file of `robot`, with a calibration's identity, date and fit figures."""
        figures = list(fits) if fits is not None else [None] * 6
        return cls(
            name=robot.name,
            plant=robot.plant,
            identity=identity,
            date=date,
            wheel=[
                WheelEntry(
                    gain=w.gain,
                    pole_scale=w.pole_scale,
                    dead_band_pct=w.dead_band_pct,
                    feedforward_num=None if w.feedforward is None else list(w.feedforward.num),
                    feedforward_den=None if w.feedforward is None else list(w.feedforward.den),
                    fit=fit,
                )
                for w, fit in zip(robot.wheels, figures, strict=True)
            ],
        )


def load_robot_file(path: Path) -> RobotFile:
    """Read and check a robot file; `RobotFileError` names the file, the field and the value."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise RobotFileError(f"{path}: cannot read it as TOML: {error}") from None
    try:
        return RobotFile.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "(file)"
        got = first.get("input")
        raise RobotFileError(
            f"{path}: {where} = {got!r}: {first['msg']} ({error.error_count()} error(s))"
        ) from None


def save_robot_file(robot_file: RobotFile, path: Path) -> Path:
    """Write `robot_file` atomically as TOML."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, to_toml(robot_file).encode("utf-8"))


def to_toml(robot_file: RobotFile) -> str:
    """The file's TOML text: top-level fields, `[identity]`, then one `[[wheel]]` a wheel."""
    data = robot_file.model_dump(exclude_none=True)
    lines = ["# IXI-Play robot file (docs/identification.md)"]
    for key in ("format", "name", "plant", "date"):
        if key in data:
            lines.append(f"{key} = {_value(data[key])}")
    if "identity" in data:
        lines += ["", "[identity]"]
        lines += [f"{k} = {_value(v)}" for k, v in data["identity"].items()]
    for index, wheel in enumerate(data["wheel"]):
        lines += ["", f"[[wheel]]  # wheel {index}"]
        lines += [f"{k} = {_value(v)}" for k, v in wheel.items() if k != "fit"]
        if "fit" in wheel:
            lines.append("[wheel.fit]")
            lines += [f"{k} = {_value(v)}" for k, v in wheel["fit"].items()]
    return "\n".join(lines) + "\n"


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, int | float):
        number = float(value)
        if math.isnan(number):
            return "nan"
        if math.isinf(number):
            return "inf" if number > 0 else "-inf"
        return repr(number) if isinstance(value, float) else str(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise RobotFileError(f"cannot write {value!r} to TOML")


def default_calibrations() -> Path:
    """Where the studio keeps calibrations unless told otherwise: the user's data folder."""
    return Path(platformdirs.user_data_dir("ixi-studio")) / "calibrations"


def calibration_path(directory: Path, identity: Identity) -> Path:
    """Where the calibration of `identity` lives in `directory`: one file a robot."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in identity.firmware_id)
    return directory / f"{safe}-{identity.fingerprint[:12]}.toml"


def find_calibration(directory: Path, identity: Identity) -> RobotFile | None:
    """The calibration of the robot `identity` in `directory`, or None."""
    path = calibration_path(directory, identity)
    if not path.is_file():
        return None
    found = load_robot_file(path)
    return found if found.identity == identity else None
