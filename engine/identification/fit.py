"""`fit_wheel`: one wheel's gain g, resonance factor ρ and dead band db, from its experiment.

The estimator, in the time domain, on the model of `engine.identification.model`:

1. The dead band's bound from the data. A held sample does not move the wheel, so the count
   changes from sample k to k + 1 only where |u_k| ≥ db: db ≤ min |u_k| over those samples.
   With 10⁴ samples the bound sits within a duty unit (0.01 %) or two of db.
2. The held mask m_k = [|u_k| ≥ db] then depends only on the measured duty and db, so the
   model's angle is linear in g for each (ρ, db): g has a closed-form least-squares solution,
   and only ρ and a refinement of db below the bound are searched (`search.WheelProblem`,
   which says how and why over one-second segments).
3. db is the middle of the interval of thresholds that hold the same samples as the best one
   (between two neighbouring duty levels of the record).

It fits the measured angle −e, the count times 0.005 rad. Its quantisation error, uniform on
±0.0025 rad and nearly independent of the angle once the wheel moves over many counts, is the
residual: unbiased and white, so least squares on θ is its maximum-likelihood fit (differencing
the angle would colour it), and a right model's residual has a floor, `QUANTISATION_RMS_RAD`
(1.44 mrad).

Quality figures: in the time domain the residual's RMS and the NRMSE of the model's angle over
the whole record (one offset, no segments: a fair simulation fit); in the frequency domain the
trusted band and the FRF misfit in it (`engine.identification.quality`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.control import DEFAULT_PLANT, ENCODER_STEP_RAD, WheelModel
from engine.control import plant as plant_model
from engine.control.design import FeedforwardModel, checked_plant_name
from engine.errors import IdentificationError
from engine.identification.frequency import ExperimentResponse
from engine.identification.model import continuous_transfer, predicted_angle
from engine.identification.quality import frequency_quality, model_plant_estimate
from engine.identification.record import Experiment
from engine.identification.search import DEAD_BAND_REFINE_PCT, WheelProblem

FloatArray = npt.NDArray[np.float64]

COHERENCE_THRESHOLD = 0.9
"""Coherence from which the frequency estimate is trusted (`engine.identification.quality`)."""
QUANTISATION_RMS_RAD = ENCODER_STEP_RAD / math.sqrt(12.0)
"""The encoder's rounding error's RMS: the residual of a right model."""


@dataclass(frozen=True)
class WheelFit:
    """One wheel's fitted model, g·P_ρ(s) behind a dead band, and how well it fits."""

    wheel: int
    plant: str
    gain: float
    """g: factor on the nominal plant's low-frequency gain."""
    pole_scale: float
    """ρ: factor on the nominal resonance (≈ 35 rad/s), damping kept."""
    dead_band_pct: float
    """db: the drive holds the wheel where |duty| < db."""
    dead_band_bound_pct: float
    """The data's bound on db: the least |u| at which the count changed."""
    offset_rad: float
    """θ₀: the angle the wheel started at, fitted with g, ρ and db held."""
    residual_rms_rad: float
    """RMS of measured − modelled angle over the record (floor: `QUANTISATION_RMS_RAD`)."""
    nrmse: float
    """‖θ_measured − θ_model‖ / ‖θ_measured − mean‖: 0 for a perfect fit."""
    coherence_threshold: float = COHERENCE_THRESHOLD
    trusted_band_hz: tuple[float, float] | None = None
    """The first and last bin where the estimate is trusted (`quality.trusted_bins`); None
    where there is none, or where no frequency estimate was given."""
    frf_misfit: float = math.nan
    """RMS of |G_measured / G_model − 1| over the trusted band (NaN where there is none), the
    model as the experiment measures it (`quality.model_plant_estimate`)."""

    @property
    def transfer(self) -> signal.TransferFunction:
        """The fitted wheel's continuous g·P_ρ(s), duty % in, wheel angle rad out."""
        return continuous_transfer(self.plant, self.gain, self.pole_scale)

    @property
    def dc_gain(self) -> float:
        """The low-frequency gain in physical units: rad/s per duty % (velocity gain K_v) for
        the integrating plant, rad per duty % (static gain P(0)) for the identified one."""
        transfer = self.transfer
        num, den = np.ravel(transfer.num), np.ravel(transfer.den)
        return float(num[-1] / (den[-2] if den[-1] == 0.0 else den[-1]))

    @property
    def dc_gain_unit(self) -> str:
        return "rad/s per %" if self.plant == "integrating" else "rad per %"

    def wheel_model(self, feedforward: FeedforwardModel | None = None) -> WheelModel:
        """The wheel as `engine.control` runs it, with `feedforward` where given."""
        return WheelModel(
            gain=self.gain,
            pole_scale=self.pole_scale,
            dead_band_pct=self.dead_band_pct,
            feedforward=feedforward,
        )


def fit_wheel(
    experiment: Experiment,
    plant: str = DEFAULT_PLANT,
    *,
    response: ExperimentResponse | None = None,
    coherence_threshold: float = COHERENCE_THRESHOLD,
) -> WheelFit:
    """Fit the excited wheel of `experiment` (module docstring); `response`, its frequency
    estimate, gives the frequency-domain quality figures (without it: no band, NaN misfit)."""
    name = checked_plant_name(plant)
    j = int(experiment.wheel)
    duty = np.asarray(experiment.input_pct, dtype=np.float64)[:, j]
    angle = -np.asarray(experiment.error_rad, dtype=np.float64)[:, j]
    rate = float(experiment.rate_hz)
    moved = angle[1:] != angle[:-1]
    if not moved.any():
        raise IdentificationError(
            f"experiment on wheel {j}: the wheel's count never changed: the noise is below its"
            " dead band, or the wheel is blocked"
        )
    bound = float(np.min(np.abs(duty[:-1][moved])))
    levels = np.unique(np.abs(duty))
    window = levels[(levels <= bound) & (levels >= bound - DEAD_BAND_REFINE_PCT)]
    problem = WheelProblem(name, rate, duty, angle)
    rho, threshold = problem.search(window)
    gain = problem.solve(rho, np.array([threshold]))[1][0]
    below = levels[levels < threshold]
    # Every db in (the next lower level, threshold] holds the same samples: take the middle.
    dead_band = 0.5 * (threshold + float(below[-1])) if below.size else threshold / 2
    if threshold == 0.0:
        dead_band = 0.0
    offset = _offset(name, float(gain), rho, dead_band, duty, angle, rate)
    residual = angle - predicted_angle(name, float(gain), rho, dead_band, offset, duty, rate)
    centred = angle - np.mean(angle)
    band, misfit = (None, math.nan)
    if response is not None:
        model = model_plant_estimate(experiment, name, float(gain), rho, dead_band, offset)
        band, misfit = frequency_quality(response, model, coherence_threshold)
    return WheelFit(
        wheel=j,
        plant=name,
        gain=float(gain),
        pole_scale=rho,
        dead_band_pct=dead_band,
        dead_band_bound_pct=bound,
        offset_rad=offset,
        residual_rms_rad=math.sqrt(float(np.mean(residual**2))),
        nrmse=math.sqrt(float(np.dot(residual, residual)) / float(np.dot(centred, centred))),
        coherence_threshold=float(coherence_threshold),
        trusted_band_hz=band,
        frf_misfit=misfit,
    )


def _offset(
    name: str,
    gain: float,
    pole_scale: float,
    dead_band_pct: float,
    duty: FloatArray,
    angle: FloatArray,
    rate_hz: float,
) -> float:
    """θ₀ by least squares with the rest held: the model's angle from rest at 0 is g·φ, and a
    start at θ₀ adds θ₀·(1 + ψ) (`model.predicted_angle` at θ₀ = 1 less that at 0)."""
    at_zero = predicted_angle(name, gain, pole_scale, dead_band_pct, 0.0, duty, rate_hz)
    if plant_model(name).hold_pct_per_rad == 0.0:  # no relaxation: θ₀ is an offset
        return float(np.mean(angle - at_zero))
    unit = predicted_angle(name, gain, pole_scale, dead_band_pct, 1.0, duty, rate_hz) - at_zero
    return float(np.dot(unit, angle - at_zero) / np.dot(unit, unit))
