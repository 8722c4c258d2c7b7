"""What a robot's firmware is built with, and what one of its control ticks did.

Both firmwares share these: the Python reference (`studio.robot.firmware`) and the C core
(`firmware/`), which the twin runs in its place.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.control import DEFAULT_PLANT, LoopStep, RobotModel
from studio.robot.messages import State

FloatArray = npt.NDArray[np.float64]

WATCHDOG_TICKS = 50
"""100 ms without a valid frame while loading or running and the robot stops by itself."""
CAPTURE_TICKS_PER_SAMPLE = 48_000
"""The IXI-Play's capture timer (the LPC1768's Timer 2 at 24 MHz) in a 2 ms sample: how finely
the firmware times encoder events; both firmwares time them so (`engine.control.LoopOptions`)."""
STOP_TICKS = 50
"""The stop ramp decelerates the references to rest in 100 ms, which leaves the loop another
100 ms to settle within the promised 200 ms."""


@dataclass(frozen=True)
class FirmwareConfig:
    """What the firmware is built with."""

    capacity_setpoints: int = 512
    """Queue length: 1.02 s of setpoints, 6 KB of int16 on the MBED's 64 KB of RAM."""
    firmware_id: str = "ixi-twin/1"
    plant: str = DEFAULT_PLANT
    """The plant model the twin's wheels follow (`engine.control.PLANTS`)."""
    timestamping: bool = False
    """Feed back the chapter-8 time-stamped estimate instead of the raw count."""
    gain_spread: tuple[float, ...] | None = None
    """Per-wheel plant gains (None: `engine.control.DEFAULT_GAIN_SPREAD`)."""
    pole_scale: tuple[float, ...] | None = None
    """Per-wheel drive resonance factors of the twin's plant (None: the nominal plant's)."""
    dead_band_pct: tuple[float, ...] | None = None
    """Per-wheel dead bands of the twin's plant, duty % (None: none)."""
    watchdog_ticks: int = WATCHDOG_TICKS
    """Samples without a valid frame before the robot stops by itself. Only tests that are
    not about the watchdog lengthen it, so that a host starved by a loaded machine does not
    fail them; the robot's is 50 (100 ms)."""


def with_robot(config: FirmwareConfig, robot: RobotModel) -> FirmwareConfig:
    """`config` with the wheels of `robot` as the twin's plant (its gains, resonances, dead
    bands and plant model); the firmware's own controller and feedforward stay nominal."""
    return dataclasses.replace(
        config,
        plant=robot.plant,
        gain_spread=robot.gains,
        pole_scale=robot.pole_scales,
        dead_band_pct=robot.dead_bands_pct,
    )


@dataclass(frozen=True)
class TickRecord:
    """What one control sample did: the twin's log of execution."""

    tick: int
    state: State
    run_id: int
    executed_seq: int | None
    """The setpoint executed at this tick; None while holding, stopping or starved."""
    setpoint: tuple[int, ...] | None
    """Its six wire values, exactly as received."""
    reference_rad: FloatArray
    """(6,) the loop's reference at this tick."""
    step: LoopStep
    """The loop's true and measured angles, duty and saturation at this tick."""
