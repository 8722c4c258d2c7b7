"""`RobotModel`: one robot's six wheels as they differ from the nominal plant, and random robots.

The thesis identified each wheel separately and found them different (§6.2, figure 6.4); the
piezo's resonance differs per motor and drifts with wear (§2.3). A `RobotModel` says how: per
wheel a gain, a resonance and a dead band around the nominal plant of `engine.control.plant`,
and, once identified, a feedforward of its own. A twin simulates one; identification estimates
one; a calibration carries one; the review runs the loop on one (docs/identification.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.control.checks import ControlError
from engine.control.design import (
    DEFAULT_GAIN_SPREAD,
    DEFAULT_PLANT,
    DUTY_LIMIT_PCT,
    FeedforwardModel,
    checked_plant_name,
)
from engine.control.options import LoopOptions
from engine.geometry import N_WHEELS

GAIN_RANGE = (0.6, 1.4)
"""A random robot's wheel gains, relative to the nominal plant: ±40 %."""
POLE_SCALE_RANGE = (0.7, 1.3)
"""A random robot's drive resonances, relative to the nominal 5.6 Hz: ±30 %."""
DEAD_BAND_RANGE_PCT = (0.0, 12.0)
"""A random robot's dead bands, duty %: up to a quarter of the duty limit."""


@dataclass(frozen=True)
class WheelModel:
    """One wheel relative to the nominal plant."""

    gain: float = 1.0
    """Factor on the plant's low-frequency gain (its velocity gain, for the integrating plant)."""
    pole_scale: float = 1.0
    """Factor on the drive's resonance (`engine.control.resonance_rad_s`), damping kept."""
    dead_band_pct: float = 0.0
    """Duty below which the drive does not move the wheel."""
    feedforward: FeedforwardModel | None = None
    """The wheel's own feedforward (a calibration's); None: the nominal one."""

    def __post_init__(self) -> None:
        for name in ("gain", "pole_scale"):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value > 0):
                raise ControlError(f"{name} = {getattr(self, name)!r}: must be finite and > 0")
            object.__setattr__(self, name, value)
        dead_band = float(self.dead_band_pct)
        if not (0.0 <= dead_band < DUTY_LIMIT_PCT):
            raise ControlError(
                f"dead_band_pct = {self.dead_band_pct!r}: must be in [0, {DUTY_LIMIT_PCT:g})"
            )
        object.__setattr__(self, "dead_band_pct", dead_band)


@dataclass(frozen=True)
class RobotModel:
    """A robot's six wheels on one plant model."""

    wheels: tuple[WheelModel, ...]
    plant: str = DEFAULT_PLANT
    name: str = "nominal"
    """What a review says it ran on: "nominal", a calibration's robot identity, a twin's seed."""

    def __post_init__(self) -> None:
        wheels = tuple(self.wheels)
        if len(wheels) != N_WHEELS or not all(isinstance(w, WheelModel) for w in wheels):
            raise ControlError(f"wheels must be six WheelModel, got {len(wheels)}")
        object.__setattr__(self, "wheels", wheels)
        object.__setattr__(self, "plant", checked_plant_name(self.plant))

    @property
    def gains(self) -> tuple[float, ...]:
        return tuple(w.gain for w in self.wheels)

    @property
    def pole_scales(self) -> tuple[float, ...]:
        return tuple(w.pole_scale for w in self.wheels)

    @property
    def dead_bands_pct(self) -> tuple[float, ...]:
        return tuple(w.dead_band_pct for w in self.wheels)

    @property
    def feedforwards(self) -> tuple[FeedforwardModel | None, ...] | None:
        models = tuple(w.feedforward for w in self.wheels)
        return None if all(m is None for m in models) else models

    def without_feedforwards(self) -> RobotModel:
        """This robot's plant with the nominal feedforward on every wheel: what a robot runs
        until its own feedforwards are installed (`studio.robot.feedforward`)."""
        wheels = tuple(dataclasses.replace(w, feedforward=None) for w in self.wheels)
        return dataclasses.replace(self, wheels=wheels)

    def loop_options(self, **overrides: Any) -> LoopOptions:
        """The loop on this robot's wheels (with its feedforwards where it has them)."""
        fields: dict[str, Any] = {
            "plant": self.plant,
            "gain_spread": self.gains,
            "pole_scale": self.pole_scales,
            "dead_band_pct": self.dead_bands_pct,
            "feedforward_models": self.feedforwards,
        }
        fields.update(overrides)
        return LoopOptions(**fields)


def nominal_robot(plant: str = DEFAULT_PLANT) -> RobotModel:
    """The review's robot when none is known: the default gain spread, nothing else."""
    return RobotModel(tuple(WheelModel(gain=g) for g in DEFAULT_GAIN_SPREAD), plant, "nominal")


def random_robot(seed: int, plant: str = DEFAULT_PLANT, dead_band: bool = True) -> RobotModel:
    """A reproducible robot drawn uniformly within `GAIN_RANGE`, `POLE_SCALE_RANGE` and
    `DEAD_BAND_RANGE_PCT` (numpy's PCG64 from `seed`); without its dead bands where not
    `dead_band` (the same gains and resonances: the draws are the same)."""
    rng = np.random.default_rng(int(seed))
    gains = rng.uniform(*GAIN_RANGE, N_WHEELS)
    poles = rng.uniform(*POLE_SCALE_RANGE, N_WHEELS)
    dead = rng.uniform(*DEAD_BAND_RANGE_PCT, N_WHEELS) * (1.0 if dead_band else 0.0)
    wheels = tuple(
        WheelModel(gain=round(float(g), 4), pole_scale=round(float(p), 4),
                   dead_band_pct=round(float(d), 3))
        for g, p, d in zip(gains, poles, dead, strict=True)
    )  # fmt: skip
    return RobotModel(wheels, plant, f"random robot {int(seed)}")
