"""The time-stamping estimator of chapter 8: its state and `timestamp_estimate`, offline."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine.control import estimator_kernel
from engine.control.checks import ControlError, check_estimator, check_finite, checked_ticks
from engine.control.design import (
    ENCODER_STEP_RAD,
    RATE_HZ,
    TIMESTAMP_EVENTS,
    TIMESTAMP_ORDER,
    checked_rate,
)
from engine.control.estimator_kernel import TRACK, EstimatorState
from engine.control.jit import plain

FloatArray = npt.NDArray[np.float64]


def estimator_state(channels: int, n_events: int, order: int) -> EstimatorState:
    """The estimator of `channels` wheels before their first encoder event."""
    capacity = max(n_events, 1)
    return EstimatorState(
        event_t=np.zeros((channels, capacity)),
        event_x=np.zeros((channels, capacity)),
        head=np.zeros(channels, dtype=np.int64),
        stored=np.zeros(channels, dtype=np.int64),
        track=np.zeros((channels, TRACK)),
        coef=np.zeros((channels, order + 1)),
        normal=np.empty((order + 1, order + 1)),
    )


def timestamp_estimate(
    angles: object,
    rate_hz: float = RATE_HZ,
    n_events: int = TIMESTAMP_EVENTS,
    order: int = TIMESTAMP_ORDER,
    capture_ticks_per_sample: int = 0,
) -> FloatArray:
    """The chapter-8 estimate of sampled true angles (M, C), offline, as the loop computes it.

    Encoder events are the instants the angle, linear between samples, crosses a count
    boundary; the estimate at each sample fits order `order` through the last `n_events` of the
    current direction and extrapolates within the raw count's cell (docs/control.md, "Time
    stamping", gives the rules for reversals, stale fits and standstill). Events are timed
    exactly, or as a capture timer of `capture_ticks_per_sample` ticks a sample does (the
    firmware's: `LoopOptions.capture_ticks_per_sample`).
    """
    array = np.asarray(angles, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < 1:
        raise ControlError(f"angles must have shape (M, C) with M ≥ 1, got {array.shape}")
    check_finite("angles", array)
    rate = checked_rate(rate_hz)
    check_estimator(n_events, order, ("n_events", "order"))
    ticks = checked_ticks(capture_ticks_per_sample)
    out = np.empty_like(array)
    estimator_kernel.run_estimator(
        np.ascontiguousarray(array),
        1.0 / rate,
        ENCODER_STEP_RAD,
        order,
        ticks,
        plain(estimator_state(array.shape[1], n_events, order)),
        out,
    )
    return out
