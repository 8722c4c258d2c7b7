"""How well a fitted wheel model explains its experiment, in the frequency domain.

The trusted band: where the coherence of G_jj (the weaker of S's and PS's) is at least the
threshold (0.9 by default, `fit.COHERENCE_THRESHOLD`), contiguous, from the lowest bins up.
There the estimate's random error is √(1 − γ²)/(γ·√(2K)) (Bendat & Piersol), under 5 % with
K = 19 averages and 3 % with 59, and what is not linear in the noise (the encoder's rounding,
the dead band's distortion) carries under a tenth of the output's power. The first bin (0.49 Hz)
is the exception that `LOW_END_HZ` allows for: it lies in the Hann window's main lobe around
0 Hz, where an integrating wheel under the weak P loop wanders (its closed-loop pole at
kp·K_v ≈ 0.27 rad/s, 0.04 Hz) with a hundred times its power, so that its coherence stays near
0.8 however long the experiment.

The FRF misfit compares like with like: the measured G_jj against the fitted model's G_jj as
the same experiment measures it, the model's angle under the recorded duty through the same
estimator. A wheel with a dead band is not linear, and its measured FRF is not g·P_ρ: each
sample that moves the wheel after one held keeps the drive's fast response, which the next
held sample would have taken back (the plant's response to a duty step jumps by 3.3·10⁻⁴ rad
per % within a sample and returns within the next), so that below 5 Hz its gain reads two
to four times g·P_ρ's, and its coherence stays low: such a wheel has no trusted band.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from engine.identification.frequency import ExperimentResponse, transfer_estimate
from engine.identification.model import predicted_angle
from engine.identification.record import Experiment

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
BoolArray = npt.NDArray[np.bool_]

LOW_END_HZ = 2.0
"""The trusted band starts at the first bin below this whose coherence is high enough."""


def trusted_bins(frequencies_hz: FloatArray, coherence: FloatArray, threshold: float) -> BoolArray:
    """True on the band where the estimate is trusted: from the first bin below `LOW_END_HZ`
    whose coherence reaches `threshold` up to the last before it first drops below again; all
    False where no bin below `LOW_END_HZ` reaches it."""
    good = np.asarray(coherence) >= threshold
    result = np.zeros(good.shape, dtype=bool)
    starts = np.flatnonzero(good & (np.asarray(frequencies_hz) <= LOW_END_HZ))
    if starts.size:
        start = int(starts[0])
        ends = np.flatnonzero(~good[start:])
        result[start : start + (int(ends[0]) if ends.size else good.size - start)] = True
    return result


def model_plant_estimate(
    experiment: Experiment,
    plant: str,
    gain: float,
    pole_scale: float,
    dead_band_pct: float,
    offset_rad: float = 0.0,
) -> ComplexArray:
    """(F,) G_jj of the model (g, ρ, db) as `experiment` measures it: the model's angle under
    the recorded duty, through the same estimator, P_dθ̂ / P_du."""
    j = int(experiment.wheel)
    rate = float(experiment.rate_hz)
    duty = np.asarray(experiment.input_pct, dtype=np.float64)[:, j]
    angle = predicted_angle(plant, gain, pole_scale, dead_band_pct, offset_rad, duty, rate)
    noise = np.asarray(experiment.noise_pct, dtype=np.float64)
    _, transfer, _ = transfer_estimate(noise, np.column_stack([angle, duty]), rate)
    result: ComplexArray = transfer[:, 0] / transfer[:, 1]
    return result


def frequency_quality(
    response: ExperimentResponse, model: ComplexArray, threshold: float
) -> tuple[tuple[float, float] | None, float]:
    """The trusted band (its first and last bin, Hz; None if empty) and the RMS of
    |G_measured / G_model − 1| over it (NaN if empty)."""
    trusted = trusted_bins(response.frequencies_hz, response.coherence, threshold)
    if not trusted.any():
        return None, math.nan
    f = response.frequencies_hz[trusted]
    relative = response.plant[trusted] / model[trusted] - 1.0
    return (float(f[0]), float(f[-1])), float(np.sqrt(np.mean(np.abs(relative) ** 2)))
