"""The Python firmware's experiment alone: its integers, its noise in chunks, its plant."""

from __future__ import annotations

import numpy as np
import pytest

from engine.identification.noise import noise_units
from engine.identification.simulate import controller_units
from studio.robot import firmware_identify
from studio.robot.firmware_config import FirmwareConfig
from studio.robot.firmware_identify import (
    Identification,
    experiment_plant,
    parameters_valid,
)
from studio.robot.messages import Identify


def test_the_controller_rounds_halves_away_from_zero() -> None:
    # kp 1 · e 10,000 / 20,000 = 0.5 → 1; 30,000: 1.5 → 2; just below a half → 0.
    e = np.array([10_000, -10_000, 30_000, -30_000, 9_999, -9_999, 0])
    assert controller_units(1, e).tolist() == [1, -1, 2, -2, 0, 0, 0]
    assert controller_units(1500, np.array([-6200])).tolist() == [-465]


def test_the_noise_in_chunks_is_noise_units_sequence(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(firmware_identify, "NOISE_CHUNK", 7)  # chunks of 7 in 40 samples
    message = Identify(1, 2, 0, 1500, 4321, 40, 0xDEAD_BEEF)
    x = Identification(message, experiment_plant(FirmwareConfig(), np.zeros(6)))
    data = [d for _ in range(40) if (d := x.step()[1]) is not None]
    noise = np.concatenate([d.noise_units() for d in data])
    assert np.array_equal(noise, noise_units(0xDEAD_BEEF, 4321, 40)) and x.done


def test_the_parameters_and_their_limits() -> None:
    good = Identify(1, 5, 0, 1, 5000, (1 << 24) - 1, 0xFFFF_FFFF)
    assert parameters_valid(good)
    for bad in (
        Identify(1, 6, 0, 1, 0, 5, 1),
        Identify(1, 0, 2, 1, 0, 5, 1),
        Identify(1, 0, 0, 0, 0, 5, 1),
        Identify(1, 0, 0, 1, 5001, 5, 1),
        Identify(1, 0, 0, 1, 0, 0, 1),
        Identify(1, 0, 0, 1, 0, 7, 1),
        Identify(1, 0, 0, 1, 0, 5, 0),
    ):
        assert not parameters_valid(bad), bad


def test_the_wheels_are_the_configured_plant_at_rest() -> None:
    config = FirmwareConfig(gain_spread=(1.0, 0.9, 1.1, 1.0, 0.8, 1.2))  # integrating
    angles = np.array([0.01, -0.02, 0.0, 0.3, -0.3, 0.005])
    plant = experiment_plant(config, angles)
    assert np.array_equal(plant.theta, angles)
    assert plant.gains.tolist() == list(config.gain_spread or ())
    plant.advance(np.zeros(6))  # at rest: no duty, no motion (the piezos hold unpowered)
    assert np.allclose(plant.theta, angles, atol=1e-12)
    banded = experiment_plant(FirmwareConfig(dead_band_pct=(1.0,) * 6), np.zeros(6))
    banded.advance(np.full(6, 0.9))  # below the dead band: held
    assert not banded.theta.any()
