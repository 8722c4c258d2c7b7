"""The model the identification fits: g·P_ρ behind a dead band, as the twin's plant steps it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from engine.control import plant
from engine.control.discrete import design
from engine.identification.model import (
    continuous_response,
    continuous_transfer,
    discrete_response,
    increment_system,
    predicted_angle,
)
from studio.robot.cfirmware.plant import WheelPlant


@pytest.mark.parametrize("name", ["integrating", "identified"])
@pytest.mark.parametrize("rho", [0.7, 1.0, 1.3])
def test_the_model_is_the_control_packages_plant(name: str, rho: float) -> None:
    w = np.geomspace(0.05, 2000.0, 60)
    reference = plant(name, pole_scale=rho).transfer
    _, expected = signal.freqresp(reference, w)
    np.testing.assert_allclose(continuous_response(name, 1.3, rho, w / (2 * np.pi)),
                               1.3 * expected, rtol=1e-12)  # fmt: skip
    ours = continuous_transfer(name, 1.0, rho)
    assert (np.ravel(ours.den)[-1] == 0.0) == (name == "integrating")
    # The sampled system: the kernel's matrices (`design` pads them to four states).
    A, B, E, F = increment_system(name, rho, 500.0)
    system = design(name, 500.0, rho).system
    n = A.shape[0]
    np.testing.assert_allclose(A, system.plant_a[:n, :n], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(B, system.plant_b[:n], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(E, system.plant_e[:n], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(F, float(system.plant_f), rtol=1e-12)


@pytest.mark.parametrize("name", ["integrating", "identified"])
def test_the_models_angle_replays_the_twins_plant_under_the_same_duty(name: str) -> None:
    rng = np.random.default_rng(4)
    duty = np.round(rng.uniform(-30, 30, 4000), 2)
    gain, rho, dead_band, start = 1.23, 0.81, 7.5, 0.04
    twin = WheelPlant(name, np.full(6, start), (gain,) * 6, pole_scale=(rho,) * 6,
                      dead_band_pct=(dead_band,) * 6)  # fmt: skip
    angles = np.empty(duty.size)
    for k, u in enumerate(duty):
        angles[k] = twin.theta[0]
        twin.advance(np.full(6, u))
    modelled = predicted_angle(name, gain, rho, dead_band, start, duty, 500.0)
    # lfilter's transfer-function form against the state-space step: its poles near z = 1 cost
    # it digits, a few nanoradians here, a millionth of an encoder step.
    np.testing.assert_allclose(modelled, angles, rtol=0, atol=2e-8)
    assert np.ptp(angles) > 0.05, "the wheel moved"


def test_the_sampled_response_approaches_the_continuous_one_at_low_frequency() -> None:
    f = np.array([0.5, 1.0, 2.0, 5.0, 10.0])
    ratio = discrete_response("integrating", 1.0, 1.0, f, 500.0) / continuous_response(
        "integrating", 1.0, 1.0, f
    )
    # The hold's half-sample delay, 1 ms: 0.36° a hertz, to a fraction of a degree below 5 Hz.
    np.testing.assert_allclose(np.abs(ratio), 1.0, atol=0.012)
    np.testing.assert_allclose(np.degrees(np.angle(ratio))[:4], -0.36 * f[:4], atol=0.1)
