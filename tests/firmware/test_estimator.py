"""The C core's fixed-point time-stamping estimator (core/estimator.c) and its integer arithmetic
(core/fixed.c) against the engine's double-precision estimator and exact integer math.

Both estimators are fed the same events: the wheels' count changes, timed by the robot's
capture timer (48,000 ticks a sample; `timestamp_estimate(..., capture_ticks_per_sample)` times
them as the firmware does). Then they differ only in arithmetic: the C core's Q-formats against
the engine's double, within 1e-4 of a step at every sample of every trajectory below, reversals,
hovering, five edges a sample and clustered events included.
"""

from __future__ import annotations

import ctypes
import math
from fractions import Fraction

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.control import ENCODER_STEP_RAD
from engine.control.estimator import timestamp_estimate
from studio.robot.cfirmware.binding import Library
from studio.robot.cfirmware.plant import counts_of, event_ticks
from studio.robot.firmware_config import CAPTURE_TICKS_PER_SAMPLE

FloatArray = npt.NDArray[np.float64]
TICKS = CAPTURE_TICKS_PER_SAMPLE
SAMPLES = 1000
TOLERANCE_STEPS = 1e-4
"""The fixed point's cost: measured below 5e-5 of a step (0.25 µrad)."""


def c_estimate(library: Library, angles: FloatArray) -> FloatArray:
    """The C estimator of each wheel of `angles` (M, C), rad, as the loop runs it: events when
    the count changes, the estimate at every sample."""
    dll = library.dll
    out = np.empty_like(angles)
    for ch in range(angles.shape[1]):
        memory = ctypes.create_string_buffer(dll.ixi_host_estimator_size())
        dll.ixi_host_estimator_reset(memory)
        a = angles[:, ch]
        counts = counts_of(a)
        for k in range(len(a)):
            if k and counts[k] != counts[k - 1]:
                first, last = event_ticks(a[k - 1 : k], a[k : k + 1], k - 1, TICKS)
                dll.ixi_host_estimator_events(
                    memory, int(counts[k - 1]), int(counts[k]), int(first[0]), int(last[0])
                )
            offset = dll.ixi_host_estimator_offset(memory, k * TICKS, TICKS)
            out[k, ch] = (counts[k] + offset / 2**26) * ENCODER_STEP_RAD
    return out


def trajectories(kind: str, seed: int) -> FloatArray:
    """Six wheels' angles (SAMPLES, 6), rad, of one kind of motion."""
    rng = np.random.default_rng(seed)
    t = np.arange(SAMPLES)[:, None] / 500
    start = rng.uniform(-0.01, 0.01, 6)
    if kind == "smooth":  # 0.2-3 Hz swings: one edge every few samples, turns
        amp, f = rng.uniform(0.01, 0.2, 6), rng.uniform(0.2, 3, 6)
        return start + amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 6, 6))
    if kind == "fast":  # up to 12 rad/s: five edges a sample and more, sharp turns
        amp, f = rng.uniform(0.1, 0.3, 6), rng.uniform(4, 8, 6)
        return start + amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 6, 6))
    if kind == "noisy":  # jitter across edges: rough fits, reversals, hovering
        drift = rng.uniform(-0.05, 0.05, 6) * t
        return start + drift + rng.normal(0, rng.uniform(5e-4, 3e-3), (SAMPLES, 6))
    # stop and go: bursts of speed between holds, so events cluster, then nothing for long
    speed = np.where(rng.random((SAMPLES, 6)) < 0.02, rng.uniform(-0.03, 0.03, (SAMPLES, 6)), 0)
    held: FloatArray = np.repeat(speed[::25], 25, axis=0)[:SAMPLES]
    return start + np.cumsum(held, axis=0)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kind", ["smooth", "fast", "noisy", "stop-and-go"])
def test_the_c_estimator_is_the_engines_on_the_same_capture_times(
    library: Library, kind: str, seed: int
) -> None:
    angles = trajectories(kind, seed)
    engine = timestamp_estimate(angles, capture_ticks_per_sample=TICKS)
    c = c_estimate(library, angles)
    error = np.abs(c - engine) / ENCODER_STEP_RAD
    k, w = np.unravel_index(int(np.argmax(error)), error.shape)
    assert error.max() <= TOLERANCE_STEPS, f"sample {k}, wheel {w}: {error.max():.3g} steps"
    # the estimate is time-stamped, not the count: it moves within the cells (the least where
    # wheels hover on edges or hold, where the estimate is the count)
    off_grid = np.abs(c - np.round(c / ENCODER_STEP_RAD) * ENCODER_STEP_RAD) > 1e-6
    assert np.mean(off_grid) > 0.01


def test_capture_times_are_what_the_estimator_sees() -> None:
    """Timing events to 1/48,000 of a sample moves the estimate by far less than a step, but
    not by nothing: the two estimators must be fed alike to agree to 1e-4."""
    angles = trajectories("fast", 0)
    exact = timestamp_estimate(angles)
    timed = timestamp_estimate(angles, capture_ticks_per_sample=TICKS)
    fine = timestamp_estimate(angles, capture_ticks_per_sample=2**30)
    assert 0 < np.max(np.abs(exact - timed)) / ENCODER_STEP_RAD < 1.0
    assert np.max(np.abs(exact - fine)) < np.max(np.abs(exact - timed))


INT64 = st.integers(-(2**63) + 1, 2**63 - 1)


@settings(max_examples=400, deadline=None)
@given(num=INT64, den=st.integers(1, 2**63 - 1), shift=st.integers(-40, 60))
def test_the_quotient_has_31_significant_bits(
    library: Library, num: int, den: int, shift: int
) -> None:
    got = library.dll.ixi_host_fx_quotient(num, den, shift)
    exact = Fraction(num) * Fraction(2) ** shift / den
    if abs(exact) >= 2**63 - 1:
        assert abs(got) == 2**63 - 1 or abs(got) >= 2**62  # saturated
        return
    assert abs(Fraction(got) - exact) <= abs(exact) * Fraction(1, 2**29) + 1


@settings(max_examples=400, deadline=None)
@given(x=st.integers(0, 2**64 - 1) | st.integers(0, 2**34))
def test_the_square_root_is_exact(library: Library, x: int) -> None:
    assert library.dll.ixi_host_fx_sqrt(x) == math.isqrt(x)


@settings(max_examples=400, deadline=None)
@given(v=st.integers(2**31, 2**32 - 1), data=st.data())
def test_the_64_by_32_division_is_exact(library: Library, v: int, data: st.DataObject) -> None:
    u = data.draw(st.integers(0, v * 2**32 - 1))
    assert library.dll.ixi_host_fx_div64_32(u, v) == u // v


@settings(max_examples=400, deadline=None)
@given(a=st.integers(-(2**62), 2**62), b=st.integers(-(2**31), 2**31 - 1), s=st.integers(1, 32))
def test_the_multiply_shift_rounds_half_up(library: Library, a: int, b: int, s: int) -> None:
    exact = (a * b + 2 ** (s - 1)) >> s
    if abs(exact) < 2**62:
        assert library.dll.ixi_host_fx_mul_shift(a, b, s) == exact


def test_a_creeping_wheel_whose_events_span_thousands_of_samples(library: Library) -> None:
    """Events 700 to 1,100 samples apart: the fit's window spans more than 2^26 ticks, where
    the C core scales its times in 64 bits instead of 32."""
    rng = np.random.default_rng(7)
    t = np.arange(6000)[:, None]
    per_step = rng.uniform(700, 1100, 6)
    signs = rng.choice([-1.0, 1.0], 6)
    angles = (t / per_step + rng.uniform(0, 1, 6)) * ENCODER_STEP_RAD * signs
    engine = timestamp_estimate(angles, capture_ticks_per_sample=TICKS)
    c = c_estimate(library, angles)
    error = np.abs(c - engine) / ENCODER_STEP_RAD
    assert error.max() <= TOLERANCE_STEPS, f"{error.max():.3g} steps"
    # once five events are in, it tracks the creep (before, it is the count)
    assert np.max(np.abs(c[5600:] - angles[5600:])) < 0.05 * ENCODER_STEP_RAD
