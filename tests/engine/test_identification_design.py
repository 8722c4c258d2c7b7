"""The experiment's design: white uniform noise, its amplitude's three conditions, its length."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from engine.control import RobotModel, WheelModel
from engine.errors import IdentificationError
from engine.identification import design_experiment, noise_units, simulate_experiment
from engine.identification.design import (
    EXCURSION_BOUND_RAD,
    PEAK_FACTOR,
    predicted_excursion_rad,
    samples_for,
)
from engine.identification.frequency import welch_averages


def test_the_default_design_and_its_reasons() -> None:
    design = design_experiment()
    assert design.kp_pct_per_rad == 15.0 and design.frame == 1024 and design.overlap == 512
    assert design.samples == 30720 and design.averages == 59 and design.duration_s == 61.44
    assert design.resolution_hz == pytest.approx(0.488, abs=1e-3)
    # The largest whole percent that keeps the strongest plausible wheel within 0.1 rad (4σ).
    assert design.amplitude_pct == 27.0
    assert PEAK_FACTOR * design.excursion_rms_rad <= EXCURSION_BOUND_RAD
    assert PEAK_FACTOR * design.excursion_rms_rad * 28 / 27 > EXCURSION_BOUND_RAD
    # Room for the controller, and twice the largest plausible dead band.
    assert design.amplitude_pct + 15.0 * EXCURSION_BOUND_RAD <= 50.0
    assert design.amplitude_pct >= 2 * 12.0


def test_the_noise_is_white_with_variance_a_squared_over_three() -> None:
    design = design_experiment(59)
    noise = noise_units(design.seed, round(design.amplitude_pct * 100), design.samples) / 100
    assert np.var(noise) == pytest.approx(design.noise_variance_pct2, rel=0.03)
    assert design.noise_variance_pct2 == pytest.approx(design.amplitude_pct**2 / 3, rel=1e-3)
    f, density = signal.welch(noise, fs=500.0, nperseg=1024)
    # Flat to Nyquist at 2σ²/f_s: each 0.49 Hz bin within its own random error of it.
    flat = density[1:-1] / design.noise_density_pct2_per_hz
    assert abs(np.mean(flat) - 1) < 0.02 and np.all(np.abs(flat - 1) < 0.6)
    assert f[-1] == 250.0


@pytest.mark.parametrize("averages", [1, 2, 9, 19, 59, 100])
def test_the_length_gives_the_averages_in_whole_five_sample_frames(averages: int) -> None:
    samples = samples_for(averages)
    assert samples % 5 == 0 and welch_averages(samples) == averages
    assert samples - 5 < 512 * (averages + 1)


def test_the_predicted_excursion_is_the_linear_wheels() -> None:
    # The prediction on a wheel without a dead band, against 60 s of its simulated experiment
    # (its std from an OU process with a 3.7 s time constant: ±20 % over 16 of them).
    wheel = WheelModel(gain=1.2, pole_scale=0.9)
    experiment = simulate_experiment(
        RobotModel((wheel,) * 6), 0, amplitude_pct=27.0, samples=30000, seed=9
    )
    measured = np.std(experiment.error_rad[:, 0])
    predicted = predicted_excursion_rad("integrating", 15.0, 27.0, 1.2, 0.9)
    assert measured == pytest.approx(predicted, rel=0.3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"amplitude_pct": 40.0},
            r"amplitude_pct = 40: the wheel would swing 4σ = 0.147 rad, past the bound 0.1 rad",
        ),
        ({"amplitude_pct": 49.0}, r"amplitude_pct = 49: must be <= 48.5"),
        ({"amplitude_pct": 20.0}, r"amplitude_pct = 20: must be >= 24, twice the dead band"),
        ({"dead_band_pct": 15.0}, r"amplitude_pct = 27: must be >= 30"),
        ({"averages": 0}, "averages = 0: must be an integer >= 1"),
        ({"kp_pct_per_rad": 0.0}, "kp_pct_per_rad = 0"),
        ({"seed": 0}, "seed = 0"),
        ({"plant": "spring"}, "plant = 'spring'"),
    ],
)
def test_a_design_that_breaks_a_condition_names_it(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises((IdentificationError, ValueError), match=message):
        design_experiment(**kwargs)  # type: ignore[arg-type]
