"""The thesis's designs (chapter 7): controller C(z), feedforward F(z), plant models, constants.

Per wheel (SISO, thesis §6.2), at 500 Hz: feedforward F(z) of the reference and controller C(z)
of the error add up to a duty in percent, saturated at ±50 %, which drives a plant model (duty %
in, wheel angle rad out). docs/control.md explains the models and the choices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.control.checks import ControlError
from engine.motion import CONTROL_RATE_HZ

FloatArray = npt.NDArray[np.float64]

DEFAULT_PLANT = "integrating"
"""The plant model of every review unless one asks for another (docs/control.md says why)."""
PLANTS: tuple[str, ...] = (DEFAULT_PLANT, "identified")
"""The plant models `plant` knows; the first is the default for reviews."""

RATE_HZ = CONTROL_RATE_HZ
"""Control rate of the thesis (§6.1): the motions' sample rate, defined in `engine.motion`."""
DUTY_LIMIT_PCT = 50.0
"""Largest PWM duty the piezo drive takes (thesis §6.2); the controller saturates there."""
ENCODER_STEP_RAD = 0.005
"""Resolution of the optical wheel encoders (thesis §6.2)."""
SPEED_LIMIT_RAD_S = 30.0
"""Top wheel speed of the piezo drive; beyond it the piezo slips."""
TIMESTAMP_EVENTS = 5
"""Encoder events the time-stamping fit uses (thesis §8.2: n = 5)."""
TIMESTAMP_ORDER = 2
"""Polynomial order of the time-stamping fit (thesis §8.2: m = 2); 1 or 2."""
THESIS_DEAD_BAND_PCT = 30.0
"""Duty below which the drive does not move a wheel, in the only experiment that shows it:
with it, the thesis's step (§7.2, figure 7.5: from a displaced head to 0 on every wheel)
leaves the 2.5° static error it reports; without it, no model leaves any (docs/control.md)."""

CONTROLLER_GAIN = 650.0
"""Static gain of C(s), duty % per rad (thesis §7.1)."""
LEAD_ZERO_HZ = 10.0 / 3.0
"""Zero of the lead filter: a third of the 10 Hz crossover (thesis §7.1)."""
LEAD_POLE_HZ = 30.0
"""Pole of the lead filter: three times the crossover (thesis §7.1)."""
LOW_PASS_HZ = 30.0
"""Pole of the first-order noise filter (thesis §7.1)."""

INVERSE_FIT_NUM = (2830.0, 8.091e04, 3.739e06, 1.369e07)
"""Numerator of the third-order inverse-plant fit G⁻¹(s), eq. (7.3): duty % per rad."""
INVERSE_FIT_DEN = (1.0, 31.03, 7941.0, 6.291e04)
"""Denominator of eq. (7.3)."""
ROLL_OFF_HZ = 200.0
"""Pole that makes the inverted fit strictly proper: 20× the crossover, below Nyquist (250 Hz)
so that the zero-order hold's delay shows in the discrete loop; 150–250 Hz move the margins by
under 2° and 0.6 dB (docs/control.md)."""

DEFAULT_GAIN_SPREAD = (1.00, 0.92, 1.08, 0.95, 1.05, 0.90)
"""Per-wheel plant gain factors: the ±10 % spread of the six identified motors (figure 6.4)."""


@dataclass(frozen=True)
class Plant:
    """A continuous wheel model: duty in percent in, wheel angle in rad out."""

    name: str
    """One of `PLANTS`."""
    transfer: signal.TransferFunction
    """P(s), strictly proper; rad per duty %."""
    inverse: signal.TransferFunction
    """The matched feedforward model F(s) ≈ P⁻¹(s) (without the roll-off), proper."""
    hold_pct_per_rad: float
    """Steady duty that holds the wheel at an angle, per rad: 1/P(0), or 0 where P integrates."""


@dataclass(frozen=True)
class FeedforwardModel:
    """A wheel's own feedforward F(s) ≈ P⁻¹(s), proper: a calibration's refit (thesis §7.3).

    Coefficients in descending powers of s, duty % per rad. For the integrating plant F has a
    zero at s = 0 (`num[-1] == 0`), as P has its pole there.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]

    def __post_init__(self) -> None:
        num = tuple(float(v) for v in self.num)
        den = tuple(float(v) for v in self.den)
        if not num or not den or len(num) > len(den):
            raise ControlError(f"feedforward {num}/{den}: must be proper, with a non-empty den")
        if not all(math.isfinite(v) for v in num + den) or den[0] == 0.0:
            raise ControlError(f"feedforward den = {den}: finite, with a non-zero leading term")
        if np.any(np.real(np.roots(den)) >= 0.0):
            raise ControlError(f"feedforward den = {den}: every pole must be stable (Re < 0)")
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)

    @property
    def transfer(self) -> signal.TransferFunction:
        return signal.TransferFunction(self.num, self.den)


def continuous_controller() -> signal.TransferFunction:
    """C(s) of eq. (7.1), built from its design: gain 650, lead zero 10/3 Hz, poles 30 Hz.

    The thesis prints (7.1) rounded (and with 2.814e5 for 2.814e-5 s²); the design values, not
    the rounded coefficients, reproduce (7.2) to every printed digit.
    """
    w_zero = 2 * math.pi * LEAD_ZERO_HZ
    w_lead = 2 * math.pi * LEAD_POLE_HZ
    w_low = 2 * math.pi * LOW_PASS_HZ
    num = CONTROLLER_GAIN * np.array([1 / w_zero, 1.0])
    den = np.polymul([1 / w_lead, 1.0], [1 / w_low, 1.0])
    return signal.TransferFunction(num, den)


def controller(rate_hz: float = RATE_HZ) -> signal.TransferFunction:
    """C(z): eq. (7.1) by Tustin at `rate_hz` (eq. 7.2 at 500 Hz); duty % per rad of error."""
    dt_s = 1.0 / checked_rate(rate_hz)
    return continuous_controller().to_discrete(dt_s, method="bilinear")


def plant(
    name: str = DEFAULT_PLANT, roll_off_hz: float = ROLL_OFF_HZ, pole_scale: float = 1.0
) -> Plant:
    """The continuous plant model `name` ("integrating" or "identified") and its feedforward.

    `roll_off_hz` moves the roll-off pole, to study its effect on the margins; `simulate`
    always uses `ROLL_OFF_HZ`. `pole_scale` moves the drive's resonance, the complex pole
    pair (`RESONANCE_RAD_S`, damping kept), by that factor and keeps the low-frequency gain:
    one robot's wheel (docs/identification.md). Its `inverse` is then that wheel's exact
    feedforward model, not the nominal one.
    """
    roll_off = float(roll_off_hz)
    if not (math.isfinite(roll_off) and roll_off > 0):
        raise ControlError(f"roll_off_hz = {roll_off_hz!r}: must be finite and > 0")
    scale = float(pole_scale)
    if not (math.isfinite(scale) and scale > 0):
        raise ControlError(f"pole_scale = {pole_scale!r}: must be finite and > 0")
    return _plant(checked_plant_name(name), roll_off, scale)


def feedforward(
    plant: str | Plant = DEFAULT_PLANT, rate_hz: float = RATE_HZ
) -> signal.TransferFunction:
    """F(z): the plant's feedforward model by Tustin at `rate_hz`; (7.4) for "identified"."""
    model = as_plant(plant)
    dt_s = 1.0 / checked_rate(rate_hz)
    return model.inverse.to_discrete(dt_s, method="bilinear")


def quantize(angles: object) -> FloatArray:
    """The encoder's count of each angle, in rad: round(θ / step)·step, halves rounded up."""
    array = np.asarray(angles, dtype=np.float64)
    result: FloatArray = np.floor(array / ENCODER_STEP_RAD + 0.5) * ENCODER_STEP_RAD
    return result


def checked_rate(rate_hz: float) -> float:
    rate = float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise ControlError(f"rate_hz = {rate_hz!r}: must be finite and > 0")
    return rate


def checked_plant_name(name: object) -> str:
    if name not in PLANTS:
        raise ControlError(f"plant = {name!r}: must be one of {', '.join(map(repr, PLANTS))}")
    return str(name)


def as_plant(model: str | Plant) -> Plant:
    """A `Plant` as it is, a name as its model."""
    return model if isinstance(model, Plant) else plant(model)


def _slow_pole_index(poles: npt.NDArray[np.complex128]) -> int:
    real = np.flatnonzero(np.abs(poles.imag) < 1e-9)
    return int(real[np.argmin(np.abs(poles[real]))])


def _resonance_indices(poles: npt.NDArray[np.complex128]) -> npt.NDArray[np.intp]:
    return np.flatnonzero(np.abs(poles.imag) >= 1e-9)


def resonance_rad_s() -> float:
    """Natural frequency of the nominal drive's complex pole pair, rad/s (about 35: 5.6 Hz)."""
    poles = np.roots(INVERSE_FIT_NUM).astype(np.complex128)
    return float(np.abs(poles[_resonance_indices(poles)[0]]))


@lru_cache(maxsize=64)
def _plant(name: str, roll_off_hz: float, pole_scale: float = 1.0) -> Plant:
    # P = 1/(7.3): its poles are the fit's zeros and vice versa.
    poles = np.roots(INVERSE_FIT_NUM).astype(np.complex128)
    zeros = np.roots(INVERSE_FIT_DEN).astype(np.complex128)
    gain = INVERSE_FIT_DEN[0] / INVERSE_FIT_NUM[0]
    fit = signal.TransferFunction(INVERSE_FIT_NUM, INVERSE_FIT_DEN)
    w_roll = 2 * math.pi * roll_off_hz
    slow = _slow_pole_index(poles)
    if pole_scale != 1.0:
        # The pair moves by the factor; the gain rises by its square, so that P(s) is unchanged
        # where s is far below the resonance: the wheel's static (or velocity) gain stays.
        pair = _resonance_indices(poles)
        poles[pair] *= pole_scale
        gain *= pole_scale**2
        fit_num = np.real(np.poly(poles)) / gain
        fit = signal.TransferFunction(fit_num, np.real(np.poly(zeros)))
    if name == "identified":
        inverse = fit
        hold = float(np.asarray(fit.num)[-1] / np.asarray(fit.den)[-1])
    else:
        # The slow real pole (−3.95 rad/s) moves to the origin, in the plant and its inverse.
        poles = poles.copy()
        poles[slow] = 0.0
        inv_zeros = poles
        inv_num, inv_den = signal.zpk2tf(inv_zeros, zeros, 1.0 / gain)
        inverse = signal.TransferFunction(np.real(inv_num), np.real(inv_den))
        hold = 0.0
    num, den = signal.zpk2tf(zeros, np.append(poles, -w_roll), gain * w_roll)
    den = np.real(den)
    if name == "integrating":
        den[-1] = 0.0  # exactly: the plant integrates
    return Plant(
        name=name,
        transfer=signal.TransferFunction(np.real(num), den),
        inverse=inverse,
        hold_pct_per_rad=float(hold),
    )
