"""The wheels' plant in Python for the C controller: `engine.control`'s kernel, its plant half."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.control import DEFAULT_GAIN_SPREAD, ENCODER_STEP_RAD, RATE_HZ, SPEED_LIMIT_RAD_S
from engine.control.discrete import channel_system, design

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class PlantDesign:
    """The discretised plant of each wheel, as `engine.control`'s kernel runs it (rows:
    wheels; padded to the kernel's four states)."""

    a: FloatArray
    """(6, 4, 4)"""
    b: FloatArray
    """(6, 4)"""
    e: FloatArray
    """(6, 4)"""
    f: FloatArray
    """(6,)"""
    hold: FloatArray
    """(6, 4) the state at rest under a unit input."""
    hold_pct_per_rad: FloatArray
    """(6,)"""


def plant_design(name: str, pole_scale: tuple[float, ...] | None = None) -> PlantDesign:
    """The plant `name` of each wheel, its resonance moved by `pole_scale` (None: the nominal
    plant's), as the kernel runs it (`engine.control.discrete.design`)."""
    scales = (1.0,) * 6 if pole_scale is None else tuple(float(v) for v in pole_scale)
    designs = [design(name, float(RATE_HZ), scale) for scale in scales]
    system, rest, hold = channel_system(designs)
    return PlantDesign(system.plant_a, system.plant_b, system.plant_e, system.plant_f, rest,
                       hold)  # fmt: skip


def counts_of(angles: FloatArray) -> IntArray:
    """The encoder count of each angle (round half up, as the kernel's `count_of`)."""
    counts: IntArray = np.floor(angles / ENCODER_STEP_RAD + 0.5).astype(np.int64)
    return counts


def event_ticks(
    start: FloatArray, end: FloatArray, k: int, ticks_per_sample: int
) -> tuple[IntArray, IntArray]:
    """The capture times (timer ticks) of the first and the last count boundary crossed while
    each angle moves linearly from `start` (sample k) to `end` (sample k + 1), as the kernel
    times its encoder events; where no boundary is crossed, the time of sample k + 1.

    Wheel by wheel in Python floats (the same IEEE operations as numpy's, a tenth of the time
    on six wheels: the twin runs this 500 times a second)."""
    step = ENCODER_STEP_RAD
    base = k * ticks_per_sample
    first, last = [], []
    for a, b in zip(start.tolist(), end.tolist(), strict=True):
        c_from, c_to = math.floor(a / step + 0.5), math.floor(b / step + 0.5)
        if c_from == c_to:
            first.append(base + ticks_per_sample)
            last.append(base + ticks_per_sample)
            continue
        direction = 1.0 if c_to > c_from else -1.0
        span = b - a
        first_edge = (c_from + direction * 0.5) * step
        last_edge = (c_from + direction * (abs(c_to - c_from) - 0.5)) * step
        first.append(base + round(ticks_per_sample * (first_edge - a) / span))
        last.append(base + round(ticks_per_sample * (last_edge - a) / span))
    return np.array(first, dtype=np.int64), np.array(last, dtype=np.int64)


class WheelPlant:
    """Six wheels driven by a duty each, as `engine.control`'s kernel moves them.

    The kernel (`advance`) steps plant and controller together: measure, control, saturate,
    then the plant's held-duty step. This is that plant step alone, operation for operation:
    the velocity model's ZOH step on the same matrices, the angle's increment clipped to the
    top speed, and a wheel below its dead band held, so that a controller elsewhere (the C
    firmware, the identification experiment) drives the wheels `engine.control.simulate`
    would. Each wheel may be its own (`pole_scale`, `dead_band_pct`: a twin's robot)."""

    def __init__(
        self,
        name: str,
        initial_angles: FloatArray,
        gain_spread: tuple[float, ...] = DEFAULT_GAIN_SPREAD,
        *,
        pole_scale: tuple[float, ...] | None = None,
        dead_band_pct: tuple[float, ...] | None = None,
    ) -> None:
        self.design = plant_design(name, pole_scale)
        self.gains = np.array(gain_spread, dtype=np.float64)
        self.dead_band = np.zeros(6) if dead_band_pct is None else np.array(dead_band_pct, float)
        self.theta = np.array(initial_angles, dtype=np.float64)
        self.z = np.zeros((6, 4))
        self.rest()

    def rest(self) -> None:
        """At rest where the wheels are (the state that holds them there)."""
        d = self.design
        self.z = (self.theta * d.hold_pct_per_rad)[:, np.newaxis] * d.hold

    @property
    def counts(self) -> IntArray:
        return counts_of(self.theta)

    def advance(self, duty_pct: FloatArray) -> None:
        """One sample with `duty_pct` held: the kernel's plant step (each wheel's products
        summed in the kernel's order, the six wheels at once)."""
        d = self.design
        held = np.abs(duty_pct) < self.dead_band
        v = np.where(held, 0.0, self.gains * duty_pct)
        delta = d.f * v
        for i in range(4):
            delta = delta + d.e[:, i] * self.z[:, i]
        limit = SPEED_LIMIT_RAD_S / RATE_HZ
        delta = np.where(held, 0.0, np.minimum(np.maximum(delta, -limit), limit))
        nxt = v[:, np.newaxis] * d.b
        for j in range(4):
            nxt = nxt + self.z[:, j : j + 1] * d.a[:, :, j]
        self.z = nxt
        self.theta = self.theta + delta
