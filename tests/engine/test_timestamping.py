"""Time stamping in the closed loop: closer to the truth than the count, never worse at rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.control import (
    DEFAULT_GAIN_SPREAD,
    ENCODER_STEP_RAD,
    RATE_HZ,
    LoopOptions,
    quantize,
    simulate,
    timestamp_estimate,
)

STEP = ENCODER_STEP_RAD
SETTLED = slice(500, None)
"""Samples after the first second: the start's transient is not what the estimator is for."""


def sinusoid(frequency_hz: float, amplitude_rad: float = 0.1, seconds: float = 20.0) -> np.ndarray:
    t = np.arange(int(seconds * RATE_HZ)) / RATE_HZ
    wave: np.ndarray = amplitude_rad * np.sin(2 * np.pi * frequency_hz * t)
    return wave[:, np.newaxis] * np.ones(6)


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


@pytest.mark.parametrize("frequency_hz", [0.2, 1.0, 2.0])
def test_in_the_loop_the_estimate_beats_the_count_and_stays_within_a_step(
    frequency_hz: float,
) -> None:
    # The review's loop: integrating plant, feedforward, the six motors' gain spread.
    refs = sinusoid(frequency_hz)
    stamped = simulate(refs, LoopOptions(timestamping=True))
    truth = stamped.angles[SETTLED]
    error = stamped.measured[SETTLED] - truth
    raw_error = quantize(truth) - truth  # the count of the same run
    assert rms(error) <= 0.85 * rms(raw_error)
    assert np.abs(error).max() <= 0.9 * STEP
    # ...and better than what the count loop itself feeds back.
    counted = simulate(refs)
    assert rms(error) <= 0.85 * rms((counted.measured - counted.angles)[SETTLED])


def test_it_helps_slow_and_small_motions_and_other_plants_too() -> None:
    for refs, kwargs in (
        (sinusoid(0.5), {}),
        (sinusoid(1.0, 0.05), {}),
        (sinusoid(0.2, 0.2), {}),
        (sinusoid(1.0), {"plant": "identified"}),
        (sinusoid(1.0), {"feedforward": False}),
        (sinusoid(0.2), {"gain_spread": np.ones(6)}),
    ):
        stamped = simulate(refs, LoopOptions(timestamping=True, **kwargs))
        truth = stamped.angles[SETTLED]
        error = stamped.measured[SETTLED] - truth
        assert rms(error) < rms(quantize(truth) - truth), kwargs
        assert np.abs(error).max() < STEP, kwargs


def _holds() -> tuple[np.ndarray, np.ndarray]:
    """120 wheels holding poses all across a cell, each started 3 mrad away: (M, 120) refs and
    the gains."""
    offsets = np.repeat(np.linspace(0.0, 1.0, 20, endpoint=False), 6)
    poses = 0.02 + offsets * STEP
    return np.tile(poses, (3000, 1)), np.tile(DEFAULT_GAIN_SPREAD, 20)


def _duty_swing(**kwargs: object) -> tuple[np.ndarray, np.ndarray]:
    """Peak-to-peak duty of every held wheel over the last 3 s, count loop and stamped loop."""
    refs, gains = _holds()
    swings = []
    for stamped in (False, True):
        # 120 wheels as 20 motions of six.
        batch = refs.reshape(len(refs), 20, 6).transpose(1, 0, 2)
        options = LoopOptions(
            timestamping=stamped,
            gain_spread=gains.reshape(20, 6),
            **kwargs,  # type: ignore[arg-type]
        )
        sim = simulate(batch, options, initial_angles=batch[:, 0, :] + 0.003)
        swings.append(np.ptp(sim.duty[:, 1500:, :], axis=1))
    return swings[0], swings[1]


@pytest.mark.parametrize("plant", ["integrating", "identified"])
def test_at_standstill_it_drives_no_larger_duty_swing_than_the_count(plant: str) -> None:
    counted, stamped = _duty_swing(plant=plant)
    assert counted.max() > 1.0  # the count loop does hunt off the grid...
    assert stamped.max() <= counted.max() + 1e-9  # ...and time stamping hunts no harder:
    # at rest the estimator hands over to the count, so the wheels hunt as in the count loop
    # (a wheel or two settle into the same cycle a little later, or in another phase).
    assert stamped.mean() <= 1.01 * counted.mean()


def test_the_thesis_step_tail_hunts_no_harder_with_time_stamping() -> None:
    # The 10° step of docs/control.md (identified, feedback only): its tail is a hold.
    refs = np.zeros((1500, 6))
    refs[50:] = math.radians(10)
    swing = []
    for stamped in (False, True):
        sim = simulate(refs, LoopOptions(plant="identified", feedforward=False,
                                         gain_spread=np.ones(6), timestamping=stamped))  # fmt: skip
        swing.append(np.ptp(sim.duty[1000:], axis=0).max())
    assert swing[1] <= swing[0] + 1e-9


def test_a_wheel_hovering_on_an_edge_is_measured_by_its_count() -> None:
    # Back and forth across the edge at 2.5 mrad: the events carry no speed.
    t = np.arange(400) / RATE_HZ
    x = 0.0025 + 0.0004 * np.sin(2 * np.pi * 25 * t)
    est = timestamp_estimate(x[:, np.newaxis])[:, 0]
    np.testing.assert_array_equal(est[100:], quantize(x)[100:])


def test_a_stopping_wheel_is_not_extrapolated_past_its_cell() -> None:
    # A ramp at 0.1 rad/s that stops dead just past an edge.
    x = np.concatenate([np.linspace(0.0, 0.0226, 114), np.full(200, 0.0226)])
    est = timestamp_estimate(x[:, np.newaxis])[:, 0]
    error = est - x
    assert np.abs(error).max() <= STEP
    # Within the cell it entered, and no further than the count once the events are stale.
    assert np.all(np.abs(est[120:] - quantize(x[120:])) <= STEP / 2 + 1e-15)
    assert abs(error[-1]) <= STEP / 2


def test_events_are_timed_between_ticks() -> None:
    # A constant speed of 0.3 edges a sample: the estimate recovers the true angle within
    # rounding, which only events timed between the ticks allow.
    x = np.arange(300) * 0.3 * STEP + 0.1 * STEP
    est = timestamp_estimate(x[:, np.newaxis])[:, 0]
    np.testing.assert_allclose(est[50:], x[50:], atol=1e-12)


def test_a_capture_timer_times_events_to_its_tick() -> None:
    # A constant speed timed by a capture timer: the estimate is as good as the timer's tick,
    # and no better; a finer timer comes as close to exact timing as it likes. (At 0.37 edges
    # a sample the edges fall between 48,000ths of a sample; at 0.3 they would not.)
    x = np.arange(300) * 0.37 * STEP + 0.1 * STEP
    errors = []
    for ticks in (48_000, 2**30):
        est = timestamp_estimate(x[:, np.newaxis], capture_ticks_per_sample=ticks)[:, 0]
        errors.append(np.max(np.abs(est[50:] - x[50:])))
    assert 1e-12 < errors[0] <= 1e-4 * STEP
    assert errors[1] <= 1e-8 * STEP
    options = LoopOptions(timestamping=True, capture_ticks_per_sample=48_000)
    references = sinusoid(2.0, seconds=1.0)
    timed = simulate(references, options).angles
    exact = simulate(references, LoopOptions(timestamping=True)).angles
    assert 0 < np.max(np.abs(timed - exact)) < 0.2 * STEP
