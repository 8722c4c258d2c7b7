"""Duty noise: how much of a wheel's duty changes faster than 20 Hz, which a child hears."""

from __future__ import annotations

import functools

import numpy as np
import numpy.typing as npt
from scipy import signal

FloatArray = npt.NDArray[np.float64]

__all__ = ["NOISE_CUTOFF_HZ", "NOISE_WARNING_PCT", "NOISE_WINDOW_S", "duty_noise", "noise_warning"]

NOISE_CUTOFF_HZ = 20.0
"""The duty noise is the RMS duty above this frequency: the 80–100 kHz PWM is inaudible, but
duty changing fast makes the piezo's push change fast, which is what a child hears (7.3, 8.2)."""
NOISE_WINDOW_S = 0.25
"""The duty noise is also taken over every window this long (centred on each sample), so that
a warning can say when: about what an ear integrates into one sound."""
NOISE_WARNING_PCT = 4.0
"""A wheel whose duty noise over any `NOISE_WINDOW_S` exceeds this, in % of the PWM period RMS,
earns a warning. Every moving wheel carries the encoder's staircase (thesis 7.3, 8.2): the
library's motions, all quiet, peak at 2.3–2.7 %, a slow sweep at 2.6 %, linear segments' corners
at 3.0 %; 4 % is 1.5 times the loudest of them (3.5 dB), while a step (`hold` into another pose)
reaches 19 %. The thesis ranks noise above tracking for a children's robot (3, 6, 7.2)."""


def duty_noise(duty_pct: FloatArray, rate_hz: float) -> tuple[FloatArray, FloatArray]:
    """(6,) RMS of the duty above `NOISE_CUTOFF_HZ` (4th-order Butterworth high-pass), %, and
    (M, 6) the same over the `NOISE_WINDOW_S` centred on each sample (shorter at the ends)."""
    if duty_pct.shape[0] < 16 or rate_hz / 2 <= NOISE_CUTOFF_HZ:
        return np.zeros(duty_pct.shape[1]), np.zeros_like(duty_pct)
    high = signal.sosfilt(_high_pass(rate_hz), duty_pct - duty_pct[0], axis=0)
    power = high * high
    rms: FloatArray = np.sqrt(np.mean(power, axis=0))
    half = max(round(NOISE_WINDOW_S * rate_hz / 2), 1)
    total = np.concatenate([np.zeros((1, power.shape[1])), np.cumsum(power, axis=0)])
    index = np.arange(power.shape[0])
    low, high_end = np.maximum(index - half, 0), np.minimum(index + half + 1, power.shape[0])
    window = (total[high_end] - total[low]) / (high_end - low)[:, None]
    windowed: FloatArray = np.sqrt(np.maximum(window, 0.0))
    return rms, windowed


@functools.lru_cache(maxsize=8)
def _high_pass(rate_hz: float) -> FloatArray:
    """The 4th-order Butterworth high-pass at `NOISE_CUTOFF_HZ` as second-order sections:
    designed once per rate (the design costs as much as filtering a 30 s motion). scipy's
    filter wants it writable, and reads it only."""
    sos: FloatArray = signal.butter(4, NOISE_CUTOFF_HZ, btype="highpass", fs=rate_hz, output="sos")
    return sos


def noise_warning(window_pct: FloatArray, t_s: FloatArray) -> str:
    """Which wheel of ``window_pct`` (M, 6), the windowed duty noise at the times ``t_s`` (M,),
    is loudest, when, and for how long it stays above `NOISE_WARNING_PCT`."""
    index, wheel = np.unravel_index(int(np.argmax(window_pct)), window_pct.shape)
    loud = window_pct[:, wheel] > NOISE_WARNING_PCT
    start, stop = index, index
    while start > 0 and loud[start - 1]:
        start -= 1
    while stop + 1 < loud.size and loud[stop + 1]:
        stop += 1
    return (
        f"wheel {wheel} is noisy at t = {t_s[start]:.2f}–{t_s[stop]:.2f} s: duty noise "
        f"{window_pct[index, wheel]:.1f} % RMS above {NOISE_CUTOFF_HZ:.0f} Hz (more "
        f"than {NOISE_WARNING_PCT:.1f} %), loudest at t = {t_s[index]:.2f} s: the piezo "
        "will buzz; smooth the motion there or slow it down"
    )
