"""Each wheel's robustness on a robot's own plant, against the thesis's criteria (§7.1)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from engine.control.design import RATE_HZ, plant
from engine.control.loop_margins import Margins, margins
from engine.control.robot_model import RobotModel

MIN_PHASE_MARGIN_DEG = 30.0
"""The thesis's design criterion: PM > 30° (§7.1)."""
MIN_GAIN_MARGIN_DB = 10.0
"""GM > 10 dB (§7.1)."""
MAX_MODULUS_MARGIN_DB = 6.0
"""MM < 6 dB: the peak of |S| (§7.1, the thesis's use of the term)."""


@dataclass(frozen=True)
class WheelMargins:
    """One wheel's loop C·P on its own plant (its gain and resonance; the dead band, a
    nonlinearity, is not in a linear margin), and what falls short of the criteria."""

    wheel: int
    margins: Margins
    shortfalls: tuple[str, ...]
    """In words, each criterion the wheel misses; empty when it meets them all."""


def robot_margins(robot: RobotModel, rate_hz: float = RATE_HZ) -> tuple[WheelMargins, ...]:
    """The discrete loop's margins of each of `robot`'s wheels (`engine.control.margins`)."""
    out = []
    for index, wheel in enumerate(robot.wheels):
        found = margins(plant(robot.plant, pole_scale=wheel.pole_scale), rate_hz, wheel.gain)
        out.append(WheelMargins(index, found, _shortfalls(index, found)))
    return tuple(out)


@lru_cache(maxsize=16)
def robustness_warnings(robot: RobotModel, rate_hz: float = RATE_HZ) -> tuple[str, ...]:
    """Every wheel's shortfalls, in words: what a review on this robot should warn of (once
    per robot: the editor reviews twenty times a second)."""
    return tuple(s for wheel in robot_margins(robot, rate_hz) for s in wheel.shortfalls)


def _shortfalls(wheel: int, m: Margins) -> tuple[str, ...]:
    found = []
    if not m.closed_loop_stable:
        found.append(f"wheel {wheel}: the loop is unstable on this robot's plant")
    if m.phase_margin_deg <= MIN_PHASE_MARGIN_DEG:
        found.append(
            f"wheel {wheel}: phase margin {m.phase_margin_deg:.1f}° is not above the "
            f"thesis's {MIN_PHASE_MARGIN_DEG:.0f}°"
        )
    if m.gain_margin_db <= MIN_GAIN_MARGIN_DB:
        found.append(
            f"wheel {wheel}: gain margin {m.gain_margin_db:.1f} dB is not above the "
            f"thesis's {MIN_GAIN_MARGIN_DB:.0f} dB"
        )
    if m.modulus_margin_db >= MAX_MODULUS_MARGIN_DB:
        found.append(
            f"wheel {wheel}: modulus margin (peak |S|) {m.modulus_margin_db:.1f} dB is not "
            f"below the thesis's {MAX_MODULUS_MARGIN_DB:.0f} dB"
        )
    return tuple(found)
