"""`LoopOptions`: one set of options for `simulate` and `WheelLoop`, checked once, when made."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from engine.control import (
    DEFAULT_GAIN_SPREAD,
    DEFAULT_PLANT,
    RATE_HZ,
    TIMESTAMP_EVENTS,
    TIMESTAMP_ORDER,
    ControlError,
    LoopOptions,
    WheelLoop,
    simulate,
)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"plant": "spring"}, "plant = 'spring': must be one of 'integrating', 'identified'"),
        ({"feedforward": 1}, "feedforward = 1: must be True or False"),
        ({"timestamping": "yes"}, "timestamping = 'yes': must be True or False"),
        ({"rate_hz": 0.0}, "rate_hz = 0.0: must be finite and > 0"),
        ({"rate_hz": math.inf}, "rate_hz = inf: must be finite and > 0"),
        (
            {"gain_spread": np.ones(5)},
            r"gain_spread must have shape \(6,\) or \(B, 6\), got \(5,\)",
        ),
        ({"gain_spread": "fast"}, "gain_spread must be a numeric array"),
        ({"gain_spread": [1, 1, 1, 1, 1, -1]}, r"gain_spread\[5\] = -1.0: every value must be > 0"),
        (
            {"gain_spread": [[1, 1, 1, 1, 1, 1], [1, 1, np.nan, 1, 1, 1]]},
            r"gain_spread\[1, 2\] = nan: every value must be finite",
        ),
        ({"timestamp_order": 5}, "timestamp_order = 5: must be 1 or 2"),
        ({"timestamp_order": 0}, "timestamp_order = 0: must be 1 or 2"),
        ({"timestamp_order": True}, "timestamp_order = True: must be 1 or 2"),
        (
            {"timestamp_events": 2},
            r"timestamp_events = 2: must be an integer in \[timestamp_order \+ 1 = 3, 64\]",
        ),
        ({"timestamp_events": 65}, r"timestamp_events = 65: .*\[timestamp_order \+ 1 = 3, 64\]"),
        ({"dead_band_pct": -1.0}, r"dead_band_pct = -1.0: must be in \[0, 50\)"),
        (
            {"dead_band_pct": [0, 0, 0, 0, 0, 50]},
            r"dead_band_pct\[5\] = 50.0: must be in \[0, 50\)",
        ),
        ({"dead_band_pct": np.zeros(5)}, r"dead_band_pct must have shape \(6,\) or \(B, 6\)"),
        (
            {"capture_ticks_per_sample": -1},
            r"capture_ticks_per_sample = -1: must be in \[0, 2\*\*31\)",
        ),
        ({"capture_ticks_per_sample": 2**31}, r"capture_ticks_per_sample = 2147483648: must be in"),
        (
            {"capture_ticks_per_sample": 4.8e4},
            "capture_ticks_per_sample = 48000.0: must be an integer",
        ),
    ],
)
def test_a_bad_field_raises_naming_the_field_the_value_and_the_limit(
    fields: dict[str, object], match: str
) -> None:
    with pytest.raises(ControlError, match=match):
        LoopOptions(**fields)  # type: ignore[arg-type]


def test_the_defaults_are_the_review_loop_and_what_no_options_mean() -> None:
    options = LoopOptions()
    assert options.plant == DEFAULT_PLANT and options.rate_hz == RATE_HZ
    assert options.feedforward and not options.timestamping
    assert (options.timestamp_events, options.timestamp_order) == (
        TIMESTAMP_EVENTS,
        TIMESTAMP_ORDER,
    )
    np.testing.assert_array_equal(options.gains(2), np.tile(DEFAULT_GAIN_SPREAD, (2, 1)))
    np.testing.assert_array_equal(options.dead_band(1), np.zeros((1, 6)))
    refs = np.tile(np.linspace(-0.1, 0.1, 6), (50, 1))
    assert np.array_equal(simulate(refs).duty, simulate(refs, options).duty)
    loop, stepped = WheelLoop(refs[0]), WheelLoop(refs[0], options)
    assert np.array_equal(loop.step(refs[1]).duty, stepped.step(refs[1]).duty)


def test_the_checked_values_are_kept_and_cannot_change() -> None:
    spread = np.ones(6)
    # numpy's booleans pass too (an element of a mask), as Python's.
    flag = np.bool_(False)
    options = LoopOptions(gain_spread=spread, rate_hz=500, feedforward=flag)  # type: ignore[arg-type]
    assert type(options.rate_hz) is float and options.feedforward is False
    spread[0] = 2.0  # the caller's array is not the options'...
    assert options.gains(1)[0, 0] == 1.0
    options.gains(1)[0, 0] = 3.0  # ...nor are the ones it hands out
    assert options.gains(1)[0, 0] == 1.0
    assert isinstance(options.gain_spread, np.ndarray)
    with pytest.raises(ValueError, match="read-only"):
        options.gain_spread[0] = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.plant = "identified"  # type: ignore[misc]
    # A scalar dead band is every wheel's.
    np.testing.assert_array_equal(LoopOptions(dead_band_pct=20).dead_band(2), np.full((2, 6), 20))


def test_per_motion_values_must_match_the_motions() -> None:
    options = LoopOptions(gain_spread=np.ones((2, 6)), dead_band_pct=np.zeros((2, 6)))
    assert simulate(np.zeros((2, 4, 6)), options).angles.shape == (2, 4, 6)
    with pytest.raises(ControlError, match=r"gain_spread must have shape \(6,\) or \(3, 6\)"):
        simulate(np.zeros((3, 4, 6)), options)
    with pytest.raises(ControlError, match=r"gain_spread .* \(1, 6\), got \(2, 6\)"):
        WheelLoop(np.zeros(6), options)
    banded = LoopOptions(dead_band_pct=np.zeros((2, 6)))
    with pytest.raises(ControlError, match=r"dead_band_pct .* \(1, 6\), got \(2, 6\)"):
        WheelLoop(np.zeros(6), banded)
