"""`design_experiment`: the identification's noise, designed: amplitude, length, spectrum, why.

The noise (`engine.identification.noise`) is white and uniform on [−A, A]: its variance is
σ² = A²/3 (A(A + 1)/3 in the wire's 0.01 % units, the integers −A…A), its one-sided density
2σ²/f_s flat from 0 to Nyquist (250 Hz), so it excites every Welch bin alike and no band is
left without signal. The loop is the thesis's (figure 6.3): every reference 0 and a
proportional controller, kp = 15 %/rad, that keeps each wheel near home.

The amplitude is the largest whole percent that satisfies three conditions:

- the wheel stays near home. Under the P loop the angle is θ = PS·n; its standard deviation
  σ_θ = σ·‖PS‖₂ on the nominal plant (`predicted_excursion_rad`, taken at the strongest
  plausible wheel of `engine.control.robot_model`: gain 1.4, resonance ×1.3, the corner that
  moves most) must keep 4σ_θ within `EXCURSION_BOUND_RAD` = 0.1 rad: a stationary Gaussian
  angle passes 4σ in 6·10⁻⁵ of its samples. At 0.1 rad the head has moved about 2 mm and 3° of
  yaw, and one wheel alone stays feasible to about ±0.33 rad (`engine.workspace`), so the bound
  keeps a threefold margin; it also keeps the wheel near the home pose at which the thesis
  identified the plant. This bounds the integrating plant at 27 % (σ_θ ≤ 0.025 rad), the
  identified one, whose spring holds the wheel nearer home, at 42 %. The
  prediction is linear: a wheel with a dead band, in the twin's model, swings about twice as
  far (a moving sample after a held one keeps the drive's fast response, `quality`), up to
  0.24 rad over 30 random wheels' 61 s experiments: still inside the ±0.33 rad;
- the duty has room for the controller: A + kp·0.1 rad ≤ 50 % (the saturation would clip the
  noise otherwise, and the estimate would see a duty that is not the noise's);
- the wheel moves: A ≥ 2·db for the largest plausible dead band db (12 %, `DEAD_BAND_RANGE_PCT`
  of `random_robot`), so that at least half of the samples drive it (|n| ≥ db with probability
  1 − db/A). The thesis's 30 % (`THESIS_DEAD_BAND_PCT`) describes a wheel's holding at the end of
  a step, not its moving (docs/control.md); twice it would be past the duty limit anyway.

The length gives the asked number of Welch averages at the thesis's 1024-sample Hann frames with
512 of overlap (0.49 Hz resolution): 512·(K + 1) samples, rounded up to a whole number of the
robot's 5-sample IDENT_DATA frames (IDENTIFY takes only such lengths, docs/protocol.md). An
estimate's relative random error is √(1 − γ²)/(|γ|·√(2K)) at coherence γ² (Bendat & Piersol):
3 % at γ² = 0.9 with the default K = 59 averages (30,720 samples, 61 s a wheel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.control import DEFAULT_PLANT, DUTY_LIMIT_PCT, RATE_HZ
from engine.control.design import checked_plant_name
from engine.control.robot_model import DEAD_BAND_RANGE_PCT, GAIN_RANGE, POLE_SCALE_RANGE
from engine.errors import IdentificationError
from engine.identification.frequency import FRAME, OVERLAP, welch_averages
from engine.identification.model import increment_filter
from engine.identification.noise import MAX_AMPLITUDE_UNITS
from engine.identification.simulate import (
    DUTY_UNIT_PCT,
    KP_UNIT_PCT_PER_RAD,
    MAX_KP_UNITS,
    wire_units,
)

FloatArray = npt.NDArray[np.float64]

THESIS_KP_PCT_PER_RAD = 15.0
"""The identification loop's proportional gain (thesis §6.2)."""
EXCURSION_BOUND_RAD = 0.1
"""Largest wheel excursion the design allows (as `PEAK_FACTOR` standard deviations)."""
PEAK_FACTOR = 4.0
"""The excursion's peak, in standard deviations of the predicted angle."""
PLAUSIBLE_DEAD_BAND_PCT = DEAD_BAND_RANGE_PCT[1]
"""The largest dead band the design expects; the amplitude is at least twice it."""
DEFAULT_AVERAGES = 59
"""Welch averages by default: 30,720 samples, 3 % random error at coherence 0.9."""
SAMPLE_MULTIPLE = 5
"""IDENTIFY's lengths are whole numbers of IDENT_DATA's 5-sample frames (docs/protocol.md)."""


@dataclass(frozen=True)
class ExperimentDesign:
    """One wheel's experiment: what `simulate_experiment` and the robot's IDENTIFY run."""

    kp_pct_per_rad: float
    amplitude_pct: float
    """The noise is uniform on [−A, A] duty %."""
    samples: int
    seed: int
    averages: int
    """Welch frames the estimate averages (`frame` long, `overlap` shared)."""
    excursion_rms_rad: float
    """Predicted standard deviation of the wheel angle (nominal plant, strongest wheel)."""
    frame: int = FRAME
    overlap: int = OVERLAP
    rate_hz: float = float(RATE_HZ)

    @property
    def noise_variance_pct2(self) -> float:
        """σ² of the noise, %²: A(A + 1)/3 in 0.01 % units, the integers −A…A (≈ A²/3)."""
        units = round(self.amplitude_pct / DUTY_UNIT_PCT)
        return units * (units + 1) / 3.0 * DUTY_UNIT_PCT**2

    @property
    def noise_density_pct2_per_hz(self) -> float:
        """The noise's one-sided spectral density, flat from 0 to Nyquist: 2σ²/f_s."""
        return 2.0 * self.noise_variance_pct2 / self.rate_hz

    @property
    def resolution_hz(self) -> float:
        """Welch bin spacing: f_s / frame (0.49 Hz)."""
        return self.rate_hz / self.frame

    @property
    def duration_s(self) -> float:
        return self.samples / self.rate_hz


def samples_for(averages: int) -> int:
    """The shortest length giving `averages` Welch frames, in whole 5-sample frames."""
    if not (isinstance(averages, int | np.integer) and averages >= 1):
        raise IdentificationError(f"averages = {averages!r}: must be an integer >= 1")
    hop = FRAME - OVERLAP
    samples = FRAME + hop * (int(averages) - 1)
    return -(-samples // SAMPLE_MULTIPLE) * SAMPLE_MULTIPLE


def predicted_excursion_rad(
    plant: str, kp_pct_per_rad: float, amplitude_pct: float, gain: float, pole_scale: float
) -> float:
    """σ_θ = σ·‖PS‖₂: the standard deviation of the angle of a wheel (g, ρ) under the P loop,
    driven by the uniform noise of amplitude A (σ² = A²/3), encoder quantisation left out.

    PS = g·P_d/(1 + kp·g·P_d), P_d the wheel sampled with the duty held; ‖PS‖₂² is the energy
    of its impulse response, summed until the slowest closed-loop pole has died away."""
    b, a = increment_filter(plant, pole_scale, float(RATE_HZ))
    a_angle = np.polymul(a, [1.0, -1.0])  # P_d = H/(z − 1): the angle sums the increments
    b_angle = np.concatenate(([0.0], b))
    num = gain * b_angle
    den = a_angle + kp_pct_per_rad * gain * b_angle
    poles = np.roots(den)
    # A pole the numerator cancels (the identified plant's z = 1, where V = s·P has its zero)
    # carries no energy; the rest must be stable.
    zeros = np.roots(num[np.argmax(num != 0) :])
    live = [p for p in poles if zeros.size == 0 or np.min(np.abs(zeros - p)) > 1e-6]
    slowest = max((abs(p) for p in live), default=0.0)
    if slowest >= 1.0:
        raise IdentificationError(
            f"kp_pct_per_rad = {kp_pct_per_rad!r}: the identification loop is unstable"
        )
    length = min(int(np.ceil(30.0 / max(-math.log(max(slowest, 1e-300)), 1e-9))) + 64, 10**6)
    impulse = np.zeros(length)
    impulse[0] = 1.0
    response = signal.lfilter(num, den, impulse)
    sigma = amplitude_pct / math.sqrt(3.0)
    return float(sigma * math.sqrt(float(np.dot(response, response))))


def strongest_excursion_rad(plant: str, kp_pct_per_rad: float, amplitude_pct: float) -> float:
    """`predicted_excursion_rad` at the corner of the plausible gains and resonances that
    moves most (random_robot's ranges: gains ±40 %, resonances ±30 %)."""
    return max(
        predicted_excursion_rad(plant, kp_pct_per_rad, amplitude_pct, g, rho)
        for g in GAIN_RANGE
        for rho in POLE_SCALE_RANGE
    )


def design_experiment(
    averages: int = DEFAULT_AVERAGES,
    *,
    plant: str = DEFAULT_PLANT,
    kp_pct_per_rad: float = THESIS_KP_PCT_PER_RAD,
    amplitude_pct: float | None = None,
    seed: int = 1,
    dead_band_pct: float = PLAUSIBLE_DEAD_BAND_PCT,
) -> ExperimentDesign:
    """The experiment of one wheel (module docstring): the amplitude designed where not given,
    else checked against the same three conditions; an error names the one it breaks."""
    name = checked_plant_name(plant)
    kp = wire_units("kp_pct_per_rad", kp_pct_per_rad, KP_UNIT_PCT_PER_RAD, MAX_KP_UNITS)
    kp_pct = kp / 100
    if kp == 0:
        raise IdentificationError("kp_pct_per_rad = 0: must be > 0 (the loop keeps the wheel home)")
    if not (0 < seed < 2**32):
        raise IdentificationError(f"seed = {seed}: must be in [1, 2^32)")
    room = DUTY_LIMIT_PCT - kp_pct * EXCURSION_BOUND_RAD
    unit = strongest_excursion_rad(name, kp_pct, 1.0)
    if amplitude_pct is None:
        limit = min(room, EXCURSION_BOUND_RAD / (PEAK_FACTOR * unit))
        amplitude = float(math.floor(limit))
    else:
        units = wire_units("amplitude_pct", amplitude_pct, DUTY_UNIT_PCT, MAX_AMPLITUDE_UNITS)
        amplitude = units / 100
    if amplitude > room:
        raise IdentificationError(
            f"amplitude_pct = {amplitude:g}: must be <= {room:g} (the duty limit less the"
            f" controller's kp·{EXCURSION_BOUND_RAD:g} rad)"
        )
    excursion = unit * amplitude
    if PEAK_FACTOR * excursion > EXCURSION_BOUND_RAD * (1 + 1e-9):
        raise IdentificationError(
            f"amplitude_pct = {amplitude:g}: the wheel would swing {PEAK_FACTOR:g}σ ="
            f" {PEAK_FACTOR * excursion:.3g} rad, past the bound {EXCURSION_BOUND_RAD:g} rad"
        )
    if amplitude < 2.0 * float(dead_band_pct):
        raise IdentificationError(
            f"amplitude_pct = {amplitude:g}: must be >= {2.0 * float(dead_band_pct):g}, twice"
            f" the dead band {float(dead_band_pct):g} %, so that the wheel moves"
        )
    samples = samples_for(averages)
    return ExperimentDesign(
        kp_pct_per_rad=kp_pct,
        amplitude_pct=amplitude,
        samples=samples,
        seed=int(seed),
        averages=welch_averages(samples),
        excursion_rms_rad=excursion,
    )
