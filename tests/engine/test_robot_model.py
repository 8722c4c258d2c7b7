"""Each wheel its own plant: `RobotModel`, `LoopOptions.pole_scale`, per-wheel feedforwards."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from engine import control
from engine.control import (
    ControlError,
    FeedforwardModel,
    LoopOptions,
    RobotModel,
    WheelLoop,
    WheelModel,
    nominal_robot,
    random_robot,
    resonance_rad_s,
    simulate,
)
from engine.control.robot_model import DEAD_BAND_RANGE_PCT, GAIN_RANGE, POLE_SCALE_RANGE


def _circle(samples: int = 2000) -> np.ndarray:
    t = np.arange(samples) / 500.0
    phase = np.arange(6) * np.pi / 3
    return 0.15 * np.sin(2 * np.pi * t[:, None] + phase)


def test_the_nominal_robot_is_the_default_loop_to_the_bit() -> None:
    refs = _circle()
    default = simulate(refs)
    nominal = simulate(refs, nominal_robot().loop_options())
    assert np.array_equal(default.angles, nominal.angles)
    assert np.array_equal(default.duty, nominal.duty)


@pytest.mark.parametrize("name", control.PLANTS)
def test_a_moved_resonance_keeps_the_low_frequency_gain_and_moves_the_peak(name: str) -> None:
    nominal, moved = control.plant(name), control.plant(name, pole_scale=1.3)
    w_low = np.array([1e-3 if name == "identified" else 1e-2])
    _, h_nominal = signal.freqresp(nominal.transfer, w_low)
    _, h_moved = signal.freqresp(moved.transfer, w_low)
    assert abs(h_moved[0] / h_nominal[0] - 1) < 1e-3
    poles = np.roots(moved.transfer.den)
    pair = poles[np.abs(poles.imag) > 1e-6]
    assert np.allclose(np.abs(pair), 1.3 * resonance_rad_s(), rtol=1e-9)
    # The exact inverse of the moved wheel is its own feedforward model.
    w = np.geomspace(0.5, 60, 50)
    _, p = signal.freqresp(moved.transfer, w)
    _, f = signal.freqresp(moved.inverse, w)
    roll_off = 1 / (1 + 1j * w / (2 * np.pi * control.ROLL_OFF_HZ))
    assert np.allclose(p * f, roll_off, rtol=1e-6)


def test_each_wheel_runs_its_own_plant_and_stepping_matches_the_batch() -> None:
    robot = random_robot(4)
    refs = _circle(600)
    options = robot.loop_options()
    batch = simulate(refs, options)
    loop = WheelLoop(refs[0], options)
    for k in range(refs.shape[0]):
        step = loop.step(refs[k])
        assert np.array_equal(step.angles, batch.angles[k])
        assert np.array_equal(step.duty, batch.duty[k])
    # A wheel alone on the robot's parameters tracks as that wheel of the robot does.
    for wheel in (0, 3):
        w = robot.wheels[wheel]
        alone = LoopOptions(
            gain_spread=np.full(6, w.gain),
            pole_scale=np.full(6, w.pole_scale),
            dead_band_pct=np.full(6, w.dead_band_pct),
        )
        single = simulate(refs, alone)
        assert np.array_equal(single.angles[:, wheel], batch.angles[:, wheel])


def test_a_batch_of_robots_is_each_robot_alone() -> None:
    robots = [random_robot(seed) for seed in (1, 2)]
    refs = _circle(500)
    batch = simulate(
        np.stack([refs, refs]),
        LoopOptions(
            gain_spread=np.array([r.gains for r in robots]),
            pole_scale=np.array([r.pole_scales for r in robots]),
            dead_band_pct=np.array([r.dead_bands_pct for r in robots]),
        ),
    )
    for i, robot in enumerate(robots):
        assert np.array_equal(batch.angles[i], simulate(refs, robot.loop_options()).angles)


def test_a_wheels_own_matched_feedforward_tracks_better_than_the_nominal_one() -> None:
    wheel = WheelModel(gain=1.0, pole_scale=0.7)
    inverse = control.plant("integrating", pole_scale=0.7).inverse
    matched = FeedforwardModel(tuple(np.ravel(inverse.num)), tuple(np.ravel(inverse.den)))
    refs = _circle()
    plain = RobotModel((wheel,) * 6)
    fitted = RobotModel((WheelModel(1.0, 0.7, 0.0, matched),) * 6)
    error_plain = np.sqrt(np.mean((simulate(refs, plain.loop_options()).angles - refs) ** 2))
    error_fitted = np.sqrt(np.mean((simulate(refs, fitted.loop_options()).angles - refs) ** 2))
    assert error_fitted < 0.8 * error_plain


def test_random_robots_are_reproducible_and_within_their_spreads() -> None:
    assert random_robot(7) == random_robot(7)
    assert random_robot(7) != random_robot(8)
    for seed in range(20):
        robot = random_robot(seed)
        assert all(GAIN_RANGE[0] <= g <= GAIN_RANGE[1] for g in robot.gains)
        assert all(POLE_SCALE_RANGE[0] <= p <= POLE_SCALE_RANGE[1] for p in robot.pole_scales)
        low, high = DEAD_BAND_RANGE_PCT
        assert all(low <= d <= high for d in robot.dead_bands_pct)


def test_bad_wheels_and_feedforwards_are_refused_by_name() -> None:
    with pytest.raises(ControlError, match="gain = -1"):
        WheelModel(gain=-1)
    with pytest.raises(ControlError, match="dead_band_pct = 60"):
        WheelModel(dead_band_pct=60)
    with pytest.raises(ControlError, match="six WheelModel"):
        RobotModel((WheelModel(),) * 5)
    with pytest.raises(ControlError, match="stable"):
        FeedforwardModel((1.0, 0.0), (1.0, -2.0))
    with pytest.raises(ControlError, match="pole_scale"):
        LoopOptions(pole_scale=[1, 1, 1, 1, 1, 0])


def test_a_robot_less_robust_than_the_thesis_asks_is_warned_of_in_its_reviews() -> None:
    from engine.control.robot_margins import robot_margins, robustness_warnings
    from engine.interpolation import Interpolation
    from engine.motion import Motion
    from engine.review import review

    assert robustness_warnings(nominal_robot()) == ()
    hot = RobotModel(
        (WheelModel(gain=1.4, pole_scale=1.3), *nominal_robot().wheels[1:]), name="hot"
    )
    wheel0 = robot_margins(hot)[0]
    assert wheel0.margins.gain_margin_db < 10.0
    assert wheel0.shortfalls and all(s.startswith("wheel 0:") for s in wheel0.shortfalls)
    still = Motion("still", np.array([0.0, 0.5]), np.zeros((2, 6)), (Interpolation("linear"),) * 2)
    warned = review(still, robot=hot)
    assert warned.robot == "hot"
    assert set(wheel0.shortfalls) <= set(warned.warnings)
    assert review(still).warnings == ()
