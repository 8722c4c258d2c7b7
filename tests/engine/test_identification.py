"""Identification end to end (thesis §6.2, §7.3): random robots' wheels recovered from the
experiment the firmware runs, the frequency estimate against the true plant, the RGA.

Tolerances. The gain g and the resonance factor ρ: within 2 % (the brief asks 10 %; over 120
random wheels at these lengths the largest errors were 0.6 % and 0.4 %). The dead band: the
brief asks half an encoder step expressed in duty through the loop controller's static gain,
0.5 × 0.005 rad × 650 %/rad = 1.625 % (the duty by which a db error shows in the loop at rest:
it moves where a held wheel stops by half a count); asserted: 0.05 %, five duty units of
0.01 % (largest seen 0.015 %, the estimate's resolution being one unit).

Experiments: `design_experiment(19)`: 19 Welch averages, 10,240 samples (20.5 s) a wheel, the
designed 27 % amplitude (42 % on the identified plant).
"""

from __future__ import annotations

import numpy as np
import pytest

from engine.control import (
    CONTROLLER_GAIN,
    ENCODER_STEP_RAD,
    RobotModel,
    WheelModel,
    plant,
    random_robot,
)
from engine.errors import IdentificationError
from engine.identification import (
    Identification,
    design_experiment,
    identify,
    simulate_experiment,
    simulate_identification,
)
from engine.identification.fit import QUANTISATION_RMS_RAD
from engine.identification.model import discrete_response

SEEDS = (1, 2, 3)
AVERAGES = 19
GAIN_TOLERANCE = 0.02
"""Relative, on g and on ρ."""
DEAD_BAND_TOLERANCE_PCT = 0.05
BRIEF_DEAD_BAND_TOLERANCE_PCT = 0.5 * ENCODER_STEP_RAD * CONTROLLER_GAIN


@pytest.fixture(scope="module")
def identified() -> dict[int, tuple[RobotModel, Identification]]:
    design = design_experiment(AVERAGES)
    robots = {seed: random_robot(seed) for seed in SEEDS}
    return {seed: (r, identify(simulate_identification(r, design))) for seed, r in robots.items()}


@pytest.fixture(scope="module")
def linear() -> tuple[RobotModel, Identification]:
    """A robot without dead bands: its frequency estimate is its linear plant's."""
    wheels = tuple(WheelModel(w.gain, w.pole_scale) for w in random_robot(2).wheels)
    robot = RobotModel(wheels)
    return robot, identify(simulate_identification(robot, design_experiment(AVERAGES)))


@pytest.mark.parametrize("seed", SEEDS)
def test_every_wheel_of_a_random_robot_is_recovered(
    identified: dict[int, tuple[RobotModel, Identification]], seed: int
) -> None:
    robot, identification = identified[seed]
    assert DEAD_BAND_TOLERANCE_PCT < BRIEF_DEAD_BAND_TOLERANCE_PCT == pytest.approx(1.625)
    model = identification.robot_model()
    np.testing.assert_allclose(model.gains, robot.gains, rtol=GAIN_TOLERANCE)
    np.testing.assert_allclose(model.pole_scales, robot.pole_scales, rtol=GAIN_TOLERANCE)
    np.testing.assert_allclose(
        model.dead_bands_pct, robot.dead_bands_pct, atol=DEAD_BAND_TOLERANCE_PCT
    )
    for item in identification.wheels:
        fit = item.fit
        # The fit explains the angle to its quantisation: the residual is the rounding.
        assert fit.residual_rms_rad == pytest.approx(QUANTISATION_RMS_RAD, rel=0.1)
        assert fit.nrmse < 0.2
        assert fit.dead_band_pct <= fit.dead_band_bound_pct
        # K_v in rad/s per %: the nominal 0.01816 times the wheel's gain.
        assert fit.dc_gain_unit == "rad/s per %"
        assert fit.dc_gain == pytest.approx(0.018164 * robot.wheels[fit.wheel].gain, rel=0.02)


def test_the_rga_of_a_robot_without_coupling_is_the_identity(
    identified: dict[int, tuple[RobotModel, Identification]],
) -> None:
    _, identification = identified[1]
    assert identification.mimo is not None
    diagonal = np.diagonal(identification.mimo.rga, axis1=1, axis2=2)
    np.testing.assert_allclose(diagonal, 1.0, atol=1e-9)
    g = identification.mimo.plant
    for item in identification.wheels:
        np.testing.assert_allclose(g[:, item.wheel, item.wheel], item.response.plant)


def test_the_frequency_estimate_is_the_true_plant_where_the_coherence_is_high(
    linear: tuple[RobotModel, Identification],
) -> None:
    robot, identification = linear
    for item in identification.wheels:
        response, fit = item.response, item.fit
        f = response.frequencies_hz
        truth = robot.wheels[item.wheel]
        exact = discrete_response("integrating", truth.gain, truth.pole_scale, f, 500.0)
        # Near 1 at low frequency (but for the first bin, in the window's main lobe around
        # 0 Hz where the wheel's slow wander lives: `engine.identification.quality`).
        assert np.all(response.coherence[(f > 1.4) & (f < 5.0)] > 0.95)
        assert fit.trusted_band_hz is not None
        low, high = fit.trusted_band_hz
        assert low <= 1.5 and high >= 8.0
        band = (f >= low) & (f <= high)
        relative = np.abs(response.plant[band] / exact[band] - 1)
        # Random error only: the magnitude's is ε = √(1 − γ²)/(γ√(2K)), 5.4 % at γ² = 0.9 and
        # K = 19; the complex ratio's is √2·ε, and a 19-frame coherence reads a little high,
        # so the squared errors average up to 3·(√2·ε)² (measured: 1.2 to 2.3) and stay
        # within 8 % RMS (measured: 3 to 6 %), 20 % at worst (15 %).
        coherence = response.coherence[band]
        spread = np.sqrt(2 * (1 - coherence) / (2 * response.averages * coherence))
        assert np.mean((relative / spread) ** 2) < 3.0
        assert np.sqrt(np.mean(relative**2)) < 0.08 and relative.max() < 0.2
        assert fit.frf_misfit < 0.08
        np.testing.assert_allclose(fit.dead_band_pct, 0.0, atol=0.01)


def test_the_identified_plant_is_recovered_too() -> None:
    design = design_experiment(AVERAGES, plant="identified")
    assert design.amplitude_pct == 42.0
    # Robot 4's wheel 3 once fell into another dead band's ρ valley (engine.identification.search).
    robot = random_robot(4, "identified")
    experiments = simulate_identification(robot, design, wheels=(0, 3))
    identification = identify(experiments, "identified")
    assert identification.mimo is None
    for item in identification.wheels:
        truth = robot.wheels[item.wheel]
        assert item.fit.gain == pytest.approx(truth.gain, rel=GAIN_TOLERANCE)
        assert item.fit.pole_scale == pytest.approx(truth.pole_scale, rel=GAIN_TOLERANCE)
        assert item.fit.dead_band_pct == pytest.approx(truth.dead_band_pct, abs=0.05)
        # The static gain P(0) in rad per %: the nominal 4.595e-3 times the wheel's gain.
        assert item.fit.dc_gain_unit == "rad per %"
        assert item.fit.dc_gain == pytest.approx(4.595e-3 * truth.gain, rel=0.02)


def test_the_calibrated_robot_has_the_fitted_wheels_and_their_own_feedforwards(
    identified: dict[int, tuple[RobotModel, Identification]],
) -> None:
    _, identification = identified[2]
    model = identification.robot_model(name="robot 2")
    assert model.name == "robot 2" and model.plant == "integrating"
    for item, wheel in zip(identification.wheels, model.wheels, strict=True):
        assert wheel.feedforward is item.feedforward and wheel.gain == item.fit.gain
        # The zero at s = 0 exactly, and every pole stable (FeedforwardModel checks that).
        assert item.feedforward.num[-1] == 0.0
        exact = plant("integrating", pole_scale=item.fit.pole_scale).inverse
        s = 2j * np.pi * np.geomspace(0.1, 10.0, 50)
        ours = np.polyval(item.feedforward.num, s) / np.polyval(item.feedforward.den, s)
        theirs = np.polyval(exact.num, s) / np.polyval(exact.den, s) / item.fit.gain
        np.testing.assert_allclose(ours, theirs, rtol=1e-7)
    # The loop runs on it: the kernel takes the six feedforwards.
    options = model.loop_options()
    assert options.feedforward_models is not None


def test_a_subset_of_wheels_keeps_the_other_wheels_of_the_base_robot() -> None:
    robot = random_robot(6)
    experiments = simulate_identification(robot, design_experiment(9), wheels=(5, 1))
    calls: list[tuple[int, int]] = []
    identification = identify(experiments, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 2), (2, 2)]
    assert [w.wheel for w in identification.wheels] == [1, 5] and identification.mimo is None
    base = RobotModel(tuple(WheelModel(gain=0.5 + 0.1 * i) for i in range(6)))
    model = identification.robot_model(base)
    assert model.wheels[0] == base.wheels[0] and model.wheels[3] == base.wheels[3]
    assert model.wheels[5].gain == pytest.approx(robot.wheels[5].gain, rel=GAIN_TOLERANCE)
    with pytest.raises(
        IdentificationError, match=r"wheel = 2: not identified \(identified: \[1, 5\]\)"
    ):
        identification.wheel(2)
    with pytest.raises(IdentificationError, match=r"base\.plant = 'identified'"):
        identification.robot_model(RobotModel(base.wheels, "identified"))


def test_bad_experiment_sets_name_the_problem() -> None:
    robot = RobotModel(tuple(WheelModel(dead_band_pct=20.0) for _ in range(6)))
    still = simulate_experiment(robot, 0, amplitude_pct=15.0, samples=2048, seed=1)
    with pytest.raises(IdentificationError, match="wheel 0: the wheel's count never changed"):
        identify([still])
    with pytest.raises(IdentificationError, match="experiments: none given"):
        identify([])
    with pytest.raises(IdentificationError, match=r"on wheels \[0, 0\]: each must be one of 0–5"):
        identify([still, still])


def test_the_designed_experiment_keeps_the_wheels_near_home(
    linear: tuple[RobotModel, Identification],
    identified: dict[int, tuple[RobotModel, Identification]],
) -> None:
    def peak(identification: Identification) -> float:
        return max(
            float(np.abs(item.experiment.error_rad[:, item.wheel]).max())
            for item in identification.wheels
        )

    # Within the design's bound where its linear prediction holds; with a dead band, about
    # twice as far (engine.identification.design), still inside one wheel's ±0.33 rad.
    assert peak(linear[1]) <= 0.1
    assert max(peak(identification) for _, identification in identified.values()) < 0.33
