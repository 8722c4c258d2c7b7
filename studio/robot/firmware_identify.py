"""The identification experiment on the robot's side (IDENTIFY), one control sample at a time.

Thesis §6.2, figure 6.3: every reference 0, a proportional controller on each wheel, white
noise added after the controller on one wheel, and the error, the noise and the plant input of
all six recorded at 500 Hz. In integers, as docs/protocol.md ("IDENTIFY") specifies them, so
that the Python reference and the C core (firmware/core/identify.c) agree bit for bit: the
error in 50 µrad from the encoder count, the controller's output rounded half away from zero to
0.01 % of duty, the noise from `engine.identification.noise`, the sum saturated at ±50 %. The
wheels are the firmware's own plant: `studio.robot.cfirmware.plant.WheelPlant`, the kernel's
plant step driven by these duties.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine.control import DEFAULT_GAIN_SPREAD, ENCODER_STEP_RAD, LoopStep
from engine.geometry import N_WHEELS
from engine.identification.noise import MAX_AMPLITUDE_UNITS, noise_block
from engine.identification.simulate import ERROR_UNITS_PER_COUNT, controller_units
from studio.robot.cfirmware.plant import WheelPlant
from studio.robot.firmware_config import FirmwareConfig
from studio.robot.messages import IDENT_BATCH, MAX_IDENT_SAMPLES, IdentData, Identify

IntArray = npt.NDArray[np.int64]

DUTY_LIMIT_UNITS = MAX_AMPLITUDE_UNITS
"""±50 % of duty in 0.01 % units."""
NOISE_CHUNK = 5000
"""Noise values generated at a time (10 s of an experiment, about 2 ms of Python): a long
experiment never holds its whole sequence, nor stalls a sample generating it."""


def parameters_valid(message: Identify) -> bool:
    """Whether every IDENTIFY parameter is within its range (else NAK PARAMETER)."""
    return (
        0 <= message.wheel < N_WHEELS
        and message.flags == 0
        and 1 <= message.kp_units <= 0xFFFF
        and 0 <= message.amplitude_units <= MAX_AMPLITUDE_UNITS
        and IDENT_BATCH <= message.samples <= MAX_IDENT_SAMPLES
        and message.samples % IDENT_BATCH == 0
        and 0 < message.seed < 1 << 32
    )


def experiment_plant(config: FirmwareConfig, angles_rad: npt.NDArray[np.float64]) -> WheelPlant:
    """The wheels of `config`'s robot (its plant, gains, resonances and dead bands) at rest at
    `angles_rad`, their plant alone (the loop's controller and feedforward are off during the
    experiment)."""
    return WheelPlant(
        config.plant,
        angles_rad,
        config.gain_spread or DEFAULT_GAIN_SPREAD,
        pole_scale=config.pole_scale,
        dead_band_pct=config.dead_band_pct,
    )


class Identification:
    """One experiment in progress: its parameters, its wheels, the samples not yet sent."""

    def __init__(self, message: Identify, plant: WheelPlant) -> None:
        self.message = message
        self.plant = plant
        self.k = 0
        """The next sample of the experiment."""
        self._state = message.seed
        self._chunk: IntArray = np.zeros(0, dtype=np.int64)
        self._rows: list[tuple[int, IntArray, IntArray]] = []

    @property
    def done(self) -> bool:
        """Whether every sample has run."""
        return self.k >= self.message.samples

    def _noise(self) -> int:
        offset = self.k % NOISE_CHUNK
        if offset == 0:
            count = min(NOISE_CHUNK, self.message.samples - self.k)
            amplitude = self.message.amplitude_units
            self._chunk, self._state = noise_block(self._state, amplitude, count)
        return int(self._chunk[offset])

    def step(self) -> tuple[LoopStep, IdentData | None]:
        """Sample k: the wheels' counts, the duties, the plant moved by them; every 5th sample
        the IDENT_DATA of the last five."""
        m = self.message
        angles = self.plant.theta.copy()
        counts = self.plant.counts
        error = -ERROR_UNITS_PER_COUNT * counts
        noise = np.zeros(N_WHEELS, dtype=np.int64)
        noise[m.wheel] = self._noise()
        command = controller_units(m.kp_units, error) + noise
        duty = np.clip(command, -DUTY_LIMIT_UNITS, DUTY_LIMIT_UNITS)
        duty_pct = duty / 100.0  # exactly u · 0.01 %, to the last bit of a float64
        self.plant.advance(duty_pct)
        self._rows.append((int(noise[m.wheel]), error, duty))
        self.k += 1
        step = LoopStep(
            angles=angles,
            measured=counts.astype(np.float64) * ENCODER_STEP_RAD,
            duty=duty_pct,
            saturated=duty != command,
        )
        if self.k % IDENT_BATCH:
            return step, None
        rows, self._rows = self._rows, []
        data = IdentData(
            run_id=m.run_id,
            first_sample=self.k - IDENT_BATCH,
            noise=tuple(n for n, _, _ in rows),
            error=tuple(int(v) for _, e, _ in rows for v in np.clip(e, -32768, 32767)),
            duty=tuple(int(v) for _, _, u in rows for v in u),
        )
        return step, data
