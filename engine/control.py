"""The wheel control loop of thesis chapters 6–8: designs, margins and a step-by-step simulation.

Per wheel (SISO, thesis §6.2), at 500 Hz: feedforward F(z) of the reference and controller C(z)
of the error (measured count, or the time-stamped estimate of chapter 8) add up to a duty in
percent, saturated at ±50 %, which drives a plant model (duty % in, wheel angle rad out) whose
speed is clipped to the motor's 30 rad/s, optionally through a dead band of the drive.
docs/control.md explains the models and the choices.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from scipy import optimize, signal

from engine import control_kernel
from engine.errors import IxiError
from engine.geometry import N_WHEELS
from engine.motion import CONTROL_RATE_HZ

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ComplexArray = npt.NDArray[np.complex128]
_Response = Callable[[FloatArray], ComplexArray]
_S = TypeVar("_S", bound=np.generic)

_MARGIN_LOW_HZ = 1e-3
"""Lowest frequency of the margins' grid."""
_MARGIN_POINTS = 20_001
"""Log-spaced points of the margins' grid: about 3,700 a decade up to 250 Hz."""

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


class ControlError(IxiError):
    """A control design or simulation got a malformed input or a value past its limit."""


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
class Margins:
    """Robustness of the loop C·P, as the thesis specifies it (§7.1)."""

    phase_margin_deg: float
    """180° plus the loop's phase at the gain crossover (the smallest, if it crosses more)."""
    gain_margin_db: float
    """Factor, in dB, by which the loop gain can rise before instability; inf when none."""
    modulus_margin_db: float
    """Peak of the sensitivity |S| = 1/|1 + L|, in dB (the thesis's use of the term)."""
    crossover_hz: float
    """Gain crossover frequency, |L| = 1, of the phase margin."""
    phase_crossover_hz: float
    """Where the loop's phase reaches −180° (of the gain margin); inf when it never does."""
    closed_loop_stable: bool
    """Every closed-loop pole inside the unit circle (discrete) or the left half-plane."""


@dataclass(frozen=True)
class Simulation:
    """The loop's signals, sample by sample, shaped like the references: (M, 6) or (B, M, 6)."""

    angles: FloatArray
    """True wheel angles in rad."""
    measured: FloatArray
    """What the controller saw, rad: the quantized count, or the time-stamped estimate."""
    duty: FloatArray
    """Duty in percent after saturation, held from this sample to the next."""
    saturated: BoolArray
    """True where the unsaturated command exceeded ±`DUTY_LIMIT_PCT`."""


@dataclass(frozen=True)
class _StateSpace:
    """A discrete SISO system x⁺ = A x + B u, y = C x + D u, for the kernel."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: float

    def steady(self, u: FloatArray) -> FloatArray:
        """States (K, n) at rest under the constant inputs u (K,): x = (I − A)⁻¹ B u."""
        n = self.A.shape[0]
        x_unit = np.linalg.solve(np.eye(n) - self.A, self.B)
        return np.ascontiguousarray(np.outer(u, x_unit))


@dataclass(frozen=True)
class _Design:
    """Everything the kernel needs for one plant at one rate."""

    controller: _StateSpace
    feedforward: _StateSpace
    feedforward_differenced: bool
    """`feedforward` is F(z)·z/(z − 1) and takes r_k − r_(k−1): F's zero at z = 1 exactly."""
    plant_a: FloatArray
    """ZOH step of the velocity model's state."""
    plant_b: FloatArray
    plant_e: FloatArray
    """Angle increment over one step: Δθ = E·z + F·v, the exact ZOH integral of the velocity."""
    plant_f: float
    plant_hold: FloatArray
    """Velocity-model state at rest under a unit plant input."""
    hold_pct_per_rad: float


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
    dt_s = 1.0 / _checked_rate(rate_hz)
    return continuous_controller().to_discrete(dt_s, method="bilinear")


def plant(name: str = DEFAULT_PLANT, roll_off_hz: float = ROLL_OFF_HZ) -> Plant:
    """The continuous plant model `name` ("integrating" or "identified") and its feedforward.

    `roll_off_hz` moves the roll-off pole, to study its effect on the margins; `simulate`
    always uses `ROLL_OFF_HZ`.
    """
    roll_off = float(roll_off_hz)
    if not (math.isfinite(roll_off) and roll_off > 0):
        raise ControlError(f"roll_off_hz = {roll_off_hz!r}: must be finite and > 0")
    return _plant(_checked_plant_name(name), roll_off)


def feedforward(
    plant: str | Plant = DEFAULT_PLANT, rate_hz: float = RATE_HZ
) -> signal.TransferFunction:
    """F(z): the plant's feedforward model by Tustin at `rate_hz`; (7.4) for "identified"."""
    model = _as_plant(plant)
    dt_s = 1.0 / _checked_rate(rate_hz)
    return model.inverse.to_discrete(dt_s, method="bilinear")


def margins(
    plant: str | Plant = DEFAULT_PLANT,
    rate_hz: float = RATE_HZ,
    gain: float = 1.0,
    continuous: bool = False,
) -> Margins:
    """Phase, gain and modulus margins and crossover of C·gain·P.

    By default on the discrete loop that `simulate` runs: C(z) by Tustin and the plant by ZOH at
    `rate_hz`, on a log grid from 1 mHz to Nyquist, crossings refined by Brent's method.
    `continuous=True` evaluates C(s)·P(s) instead (as the thesis's figures 7.3 and 7.4), up to
    ten times the Nyquist frequency.
    """
    model = _as_plant(plant)
    rate = _checked_rate(rate_hz)
    if not (math.isfinite(gain) and gain > 0):
        raise ControlError(f"gain = {gain}: must be finite and > 0")
    c_cont = continuous_controller()
    p_num = gain * np.asarray(model.transfer.num, dtype=np.float64)
    p_den = np.asarray(model.transfer.den, dtype=np.float64)
    if continuous:
        c_num, c_den = np.asarray(c_cont.num), np.asarray(c_cont.den)
        w_max = 10 * math.pi * rate
        dt_s = 0.0
    else:
        dt_s = 1.0 / rate
        c_d = c_cont.to_discrete(dt_s, method="bilinear")
        c_num, c_den = np.asarray(c_d.num), np.asarray(c_d.den)
        # ZOH through state space: the TF route trims a ~1e-17 leading numerator term, noisily.
        A, B, C, D = signal.tf2ss(p_num, p_den)
        Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), dt_s, method="zoh")
        num_d, p_den = signal.ss2tf(Ad, Bd, Cd, Dd)
        p_num = num_d[0]
        w_max = math.pi * rate

    def loop(w: FloatArray) -> ComplexArray:
        jw = 1j * np.asarray(w, dtype=np.complex128)
        s = jw if continuous else np.exp(jw * dt_s)
        num = np.polyval(c_num, s) * np.polyval(p_num, s)
        return np.asarray(num / (np.polyval(c_den, s) * np.polyval(p_den, s)), np.complex128)

    characteristic = np.polyadd(np.polymul(c_num, p_num), np.polymul(c_den, p_den))
    roots = np.roots(characteristic)
    stable = bool(np.all(np.abs(roots) < 1.0) if not continuous else np.all(roots.real < 0.0))
    return _margins_of(loop, w_max, stable)


def simulate(
    references: object,
    plant: str = DEFAULT_PLANT,
    feedforward: bool = True,
    timestamping: bool = False,
    gain_spread: object = None,
    rate_hz: float = RATE_HZ,
    initial_angles: object = None,
    timestamp_events: int = TIMESTAMP_EVENTS,
    timestamp_order: int = TIMESTAMP_ORDER,
    dead_band_pct: object = 0.0,
) -> Simulation:
    """Run the wheel loops on wheel-angle references (M, 6) rad, or (B, M, 6) for B motions.

    Samples are 1/`rate_hz` apart. `gain_spread` (6,) or (B, 6) scales each wheel's plant gain
    (None: `DEFAULT_GAIN_SPREAD`; ones: the nominal plant); the controller and feedforward stay
    designed on the nominal plant. `initial_angles` (6,) or (B, 6) are the true angles at the
    first sample (None: the first references). At the start the wheel is at rest: the plant's
    state is the one that holds the initial angle, and the controller and feedforward states are
    at steady state for their first inputs, so a constant reference on the encoder grid gives
    zero error and a steady duty (zero for the integrating plant). `dead_band_pct`, a scalar,
    (6,) or (B, 6), is the duty below which each wheel's drive does not move it (0: none;
    `THESIS_DEAD_BAND_PCT` reproduces the thesis's static error).
    """
    refs = _checked_references(references)
    name = _checked_plant_name(plant)
    rate = _checked_rate(rate_hz)
    _check_estimator(timestamp_events, timestamp_order)
    batch, n_samples = refs.shape[0], refs.shape[1]
    gains = _checked_per_wheel(
        "gain_spread",
        DEFAULT_GAIN_SPREAD if gain_spread is None else gain_spread,
        batch,
        positive=True,
    )
    theta0 = (
        refs[:, 0, :].copy()
        if initial_angles is None
        else _checked_per_wheel("initial_angles", initial_angles, batch)
    )
    dead_band = _checked_dead_band(dead_band_pct, batch)

    design = _design(name, rate)
    channels = batch * N_WHEELS
    # (B, M, 6) → (M, B·6): one column per wheel of every motion.
    ref_cols = np.ascontiguousarray(refs.transpose(1, 0, 2).reshape(n_samples, channels))
    theta_cols = np.ascontiguousarray(theta0.reshape(channels))
    gain_cols = np.ascontiguousarray(gains.reshape(channels))
    dead_cols = np.ascontiguousarray(dead_band.reshape(channels))
    ctrl_x0, ff_x0, plant_x0 = _initial_states(design, ref_cols[0], theta_cols)

    angles = np.empty((n_samples, channels))
    measured = np.empty((n_samples, channels))
    duty = np.empty((n_samples, channels))
    saturated = np.empty((n_samples, channels), dtype=np.bool_)
    control_kernel.run_loop(
        ref_cols,
        theta_cols,
        gain_cols,
        dead_cols,
        design.controller.A,
        design.controller.B,
        design.controller.C,
        design.controller.D,
        ctrl_x0,
        design.feedforward.A,
        design.feedforward.B,
        design.feedforward.C,
        design.feedforward.D,
        ff_x0,
        bool(feedforward),
        design.feedforward_differenced,
        design.plant_a,
        design.plant_b,
        design.plant_e,
        design.plant_f,
        plant_x0,
        1.0 / rate,
        ENCODER_STEP_RAD,
        SPEED_LIMIT_RAD_S / rate,
        DUTY_LIMIT_PCT,
        bool(timestamping),
        timestamp_events,
        timestamp_order,
        angles,
        measured,
        duty,
        saturated,
    )
    single = np.asarray(references).ndim == 2
    return Simulation(
        angles=_unflattened(angles, batch, single),
        measured=_unflattened(measured, batch, single),
        duty=_unflattened(duty, batch, single),
        saturated=_unflattened(saturated, batch, single),
    )


@dataclass(frozen=True)
class LoopStep:
    """One sample of the six wheel loops: row k of a `Simulation`, each (6,)."""

    angles: FloatArray
    """True wheel angles at this sample, rad (before the plant advances)."""
    measured: FloatArray
    """What the controller saw, rad."""
    duty: FloatArray
    """Duty in percent after saturation, held until the next sample."""
    saturated: BoolArray
    """True where the unsaturated command exceeded ±`DUTY_LIMIT_PCT`."""


class WheelLoop:
    """The six wheel loops of `simulate`, stepped one sample at a time: a real-time controller.

    ``WheelLoop(r0, ...)`` starts at rest exactly as ``simulate(references, ...)`` does with
    ``references[0] == r0``, and ``step(references[k])`` for k = 0, 1, ... returns row k of that
    simulation, bit for bit: both run the same compiled kernel on the same discretised systems.
    The options are `simulate`'s; the gain spread and the dead band are one (6,) vector (or,
    for the dead band, a scalar).
    """

    def __init__(
        self,
        first_references: object,
        plant: str = DEFAULT_PLANT,
        feedforward: bool = True,
        timestamping: bool = False,
        gain_spread: object = None,
        rate_hz: float = RATE_HZ,
        initial_angles: object = None,
        timestamp_events: int = TIMESTAMP_EVENTS,
        timestamp_order: int = TIMESTAMP_ORDER,
        dead_band_pct: object = 0.0,
    ) -> None:
        r_first = _checked_wheel_vector("first_references", first_references)
        self._rate_hz = _checked_rate(rate_hz)
        _check_estimator(timestamp_events, timestamp_order)
        self._design = _design(_checked_plant_name(plant), self._rate_hz)
        self._feedforward = bool(feedforward)
        self._timestamping = bool(timestamping)
        self._order = timestamp_order
        gains = DEFAULT_GAIN_SPREAD if gain_spread is None else gain_spread
        self._gains = _checked_per_wheel("gain_spread", gains, 1, positive=True)[0].copy()
        self._dead_band = _checked_dead_band(dead_band_pct, 1)[0].copy()
        theta = (
            r_first.copy()
            if initial_angles is None
            else _checked_per_wheel("initial_angles", initial_angles, 1)[0].copy()
        )
        self._xc, self._xf, self._xz = _initial_states(self._design, r_first, theta)
        self._theta: FloatArray = theta
        self._counts = np.floor(theta / ENCODER_STEP_RAD + 0.5)
        capacity = max(timestamp_events, 1)
        self._event_t = np.zeros((N_WHEELS, capacity))
        self._event_x = np.zeros((N_WHEELS, capacity))
        self._head = np.zeros(N_WHEELS, dtype=np.int64)
        self._stored = np.zeros(N_WHEELS, dtype=np.int64)
        self._track = np.zeros((N_WHEELS, control_kernel.TRACK))
        self._coef = np.zeros((N_WHEELS, timestamp_order + 1))
        # Before the first sample the reference was r0: the differenced feedforward starts at 0.
        self._r_prev = r_first
        self._k = 0

    @property
    def samples(self) -> int:
        """Samples stepped so far."""
        return self._k

    @property
    def angles(self) -> FloatArray:
        """(6,) the true wheel angles now, rad: where the next `step` starts."""
        return self._theta.copy()

    def step(self, references: object) -> LoopStep:
        """Run one sample towards the wheel-angle references (6,) rad; the plant advances."""
        row = np.ascontiguousarray(_checked_wheel_vector("references", references)[np.newaxis])
        out = np.empty((4, 1, N_WHEELS))
        saturated = np.empty((1, N_WHEELS), dtype=np.bool_)
        d = self._design
        control_kernel.advance(
            row, self._k, self._r_prev, self._gains, self._dead_band,
            d.controller.A, d.controller.B, d.controller.C, d.controller.D,
            d.feedforward.A, d.feedforward.B, d.feedforward.C, d.feedforward.D,
            self._feedforward, d.feedforward_differenced,
            d.plant_a, d.plant_b, d.plant_e, d.plant_f,
            1.0 / self._rate_hz, ENCODER_STEP_RAD, SPEED_LIMIT_RAD_S / self._rate_hz,
            DUTY_LIMIT_PCT, self._timestamping, self._order,
            self._xc, self._xf, self._xz, self._theta, self._counts,
            self._event_t, self._event_x, self._head, self._stored, self._track, self._coef,
            out[0], out[1], out[2], saturated,
        )  # fmt: skip
        self._k += 1
        return LoopStep(
            angles=out[0, 0], measured=out[1, 0], duty=out[2, 0], saturated=saturated[0]
        )


def _unflattened(cols: npt.NDArray[_S], batch: int, single: bool) -> npt.NDArray[_S]:
    """(M, B·6) columns back to (B, M, 6), or (M, 6) for a single motion."""
    if single:
        return cols
    n_samples = cols.shape[0]
    return np.ascontiguousarray(cols.reshape(n_samples, batch, N_WHEELS).transpose(1, 0, 2))


def _initial_states(
    design: _Design, r0: FloatArray, theta0: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Controller, feedforward and plant states (K, n) at rest: the wheels at `theta0` (K,),
    the controller settled on its first error r0 − count(θ0), the feedforward on r0."""
    ctrl_x0 = design.controller.steady(r0 - quantize(theta0))
    ff_x0 = design.feedforward.steady(np.zeros_like(r0) if design.feedforward_differenced else r0)
    # Plant input v = gain·duty; the state that holds θ0 is the nominal one for v = θ0 / P(0).
    plant_x0 = np.ascontiguousarray(np.outer(theta0 * design.hold_pct_per_rad, design.plant_hold))
    return ctrl_x0, ff_x0, plant_x0


def quantize(angles: object) -> FloatArray:
    """The encoder's count of each angle, in rad: round(θ / step)·step, halves rounded up."""
    array = np.asarray(angles, dtype=np.float64)
    result: FloatArray = np.floor(array / ENCODER_STEP_RAD + 0.5) * ENCODER_STEP_RAD
    return result


def timestamp_estimate(
    angles: object,
    rate_hz: float = RATE_HZ,
    n_events: int = TIMESTAMP_EVENTS,
    order: int = TIMESTAMP_ORDER,
) -> FloatArray:
    """The chapter-8 estimate of sampled true angles (M, C), offline, as the loop computes it.

    Encoder events are the instants the angle, linear between samples, crosses a count
    boundary; the estimate at each sample fits order `order` through the last `n_events` of the
    current direction and extrapolates within the raw count's cell (docs/control.md, "Time
    stamping", gives the rules for reversals, stale fits and standstill).
    """
    array = np.asarray(angles, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < 1:
        raise ControlError(f"angles must have shape (M, C) with M ≥ 1, got {array.shape}")
    _check_finite("angles", array)
    rate = _checked_rate(rate_hz)
    _check_estimator(n_events, order, ("n_events", "order"))
    out = np.empty_like(array)
    control_kernel.run_estimator(
        np.ascontiguousarray(array), 1.0 / rate, ENCODER_STEP_RAD, n_events, order, out
    )
    return out


# --- models and designs -------------------------------------------------------------------


def _slow_pole_index(poles: npt.NDArray[np.complex128]) -> int:
    real = np.flatnonzero(np.abs(poles.imag) < 1e-9)
    return int(real[np.argmin(np.abs(poles[real]))])


@lru_cache(maxsize=32)
def _plant(name: str, roll_off_hz: float = ROLL_OFF_HZ) -> Plant:
    # P = 1/(7.3): its poles are the fit's zeros and vice versa.
    poles = np.roots(INVERSE_FIT_NUM).astype(np.complex128)
    zeros = np.roots(INVERSE_FIT_DEN).astype(np.complex128)
    gain = INVERSE_FIT_DEN[0] / INVERSE_FIT_NUM[0]
    fit = signal.TransferFunction(INVERSE_FIT_NUM, INVERSE_FIT_DEN)
    w_roll = 2 * math.pi * roll_off_hz
    slow = _slow_pole_index(poles)
    if name == "identified":
        inverse = fit
        hold = INVERSE_FIT_NUM[-1] / INVERSE_FIT_DEN[-1]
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


def _padded(matrix: FloatArray) -> FloatArray:
    """A state matrix or vector zero-padded to the kernel's `STATES` (extra states stay 0)."""
    n = control_kernel.STATES
    if max(matrix.shape) > n:
        raise ControlError(f"a system of order {max(matrix.shape)} exceeds the kernel's {n} states")
    out = np.zeros((n, n) if matrix.ndim == 2 else (n,))
    out[tuple(slice(0, k) for k in matrix.shape)] = matrix
    return out


def _discrete_ss(tf: signal.TransferFunction) -> _StateSpace:
    A, B, C, D = signal.tf2ss(np.ravel(tf.num), np.ravel(tf.den))
    return _StateSpace(
        A=_padded(np.asarray(A, dtype=np.float64)),
        B=_padded(np.asarray(B[:, 0], dtype=np.float64)),
        C=_padded(np.asarray(C[0], dtype=np.float64)),
        D=float(D[0, 0]),
    )


@lru_cache(maxsize=16)
def _design(name: str, rate_hz: float) -> _Design:
    model = _plant(name)
    dt_s = 1.0 / rate_hz
    # Velocity model V = s·P (proper, as P is strictly proper); the angle is its integral, so
    # the kernel can clip the angle's increment (the speed) and keep V's state as it is.
    num = np.asarray(model.transfer.num, dtype=np.float64)
    den = np.asarray(model.transfer.den, dtype=np.float64)
    if den[-1] == 0.0:
        v_num, v_den = num, den[:-1]
    else:
        v_num, v_den = np.asarray(np.polymul(num, [1.0, 0.0]), np.float64), den
    Av, Bv, Cv, Dv = signal.tf2ss(v_num, v_den)
    n = Av.shape[0]
    A_aug = np.zeros((n + 1, n + 1))
    A_aug[:n, :n] = Av
    A_aug[n, :n] = Cv[0]
    B_aug = np.zeros((n + 1, 1))
    B_aug[:n] = Bv
    B_aug[n, 0] = Dv[0, 0]
    C_aug = np.zeros((1, n + 1))
    C_aug[0, n] = 1.0
    # ZOH: the duty is held over each sample, so this is the plant's exact sampled response.
    Ad, Bd, _, _, _ = signal.cont2discrete((A_aug, B_aug, C_aug, np.zeros((1, 1))), dt_s, "zoh")
    plant_a = _padded(Ad[:n, :n])
    plant_b = _padded(Bd[:n, 0])
    hold = _padded(np.linalg.solve(np.eye(n) - Ad[:n, :n], Bd[:n, 0]))
    ff = model.inverse.to_discrete(dt_s, method="bilinear")
    ff_num, ff_den = np.ravel(ff.num), np.ravel(ff.den)
    differenced = model.hold_pct_per_rad == 0.0
    if differenced:
        # F(z) has a zero at z = 1 (Tustin keeps s = 0 there), but its expanded coefficients
        # only sum to ~1e-12: a held pose would creep. Deflate it and difference the input.
        quotient, _ = np.polydiv(ff_num, [1.0, -1.0])
        ff_num = np.polymul(quotient, [1.0, 0.0])
    return _Design(
        controller=_discrete_ss(controller(rate_hz)),
        feedforward=_discrete_ss(signal.TransferFunction(ff_num, ff_den, dt=dt_s)),
        feedforward_differenced=differenced,
        plant_a=plant_a,
        plant_b=plant_b,
        plant_e=_padded(Ad[n, :n]),
        plant_f=float(Bd[n, 0]),
        plant_hold=hold,
        hold_pct_per_rad=model.hold_pct_per_rad,
    )


# --- margins ------------------------------------------------------------------------------


def _margins_of(loop: _Response, w_max: float, stable: bool) -> Margins:
    w = np.geomspace(2 * math.pi * _MARGIN_LOW_HZ, w_max, _MARGIN_POINTS)
    L = loop(w)

    def at(x: float) -> complex:
        return complex(loop(np.array([x]))[0])

    def log_magnitude(x: float) -> float:
        return math.log(abs(at(x)))

    def imaginary(x: float) -> float:
        return at(x).imag

    phase = np.unwrap(np.angle(L))
    best_pm, best_wc = math.inf, math.nan
    magnitude = np.log(np.abs(L))
    for i in np.flatnonzero(np.diff(np.sign(magnitude)) != 0):
        wc = optimize.brentq(log_magnitude, w[i], w[i + 1], xtol=1e-12, rtol=1e-13)
        # The refined crossing's phase, on the branch the grid's unwrapped phase is on.
        guess = float(np.interp(wc, w[i : i + 2], phase[i : i + 2]))
        angle = np.angle(at(wc))
        angle += 2 * math.pi * round((guess - angle) / (2 * math.pi))
        pm = 180.0 + math.degrees(angle)
        if pm < best_pm:
            best_pm, best_wc = pm, wc

    best_gm, best_wp = math.inf, math.inf
    candidates: list[float] = []
    im = L.imag
    for i in np.flatnonzero((np.diff(np.sign(im)) != 0) & (L.real[:-1] < 0) & (L.real[1:] < 0)):
        candidates.append(optimize.brentq(imaginary, w[i], w[i + 1], xtol=1e-12, rtol=1e-13))
    if L.real[-1] < 0 and abs(im[-1]) <= 1e-9 * abs(L[-1]):
        candidates.append(float(w[-1]))  # a discrete loop is real, here negative, at Nyquist
    for wp in candidates:
        value = abs(at(wp))
        if value < 1.0 and -20 * math.log10(value) < best_gm:
            best_gm, best_wp = -20 * math.log10(value), wp

    sensitivity = 1.0 / np.abs(1.0 + L)
    peak = int(np.argmax(sensitivity))
    lo, hi = math.log(w[max(peak - 1, 0)]), math.log(w[min(peak + 1, len(w) - 1)])
    refined = optimize.minimize_scalar(
        lambda x: -1.0 / abs(1.0 + at(math.exp(x))),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    peak_s = max(float(sensitivity[peak]), -float(refined.fun))
    return Margins(
        phase_margin_deg=best_pm,
        gain_margin_db=best_gm,
        modulus_margin_db=20 * math.log10(peak_s),
        crossover_hz=best_wc / (2 * math.pi),
        phase_crossover_hz=best_wp / (2 * math.pi),
        closed_loop_stable=stable,
    )


# --- input checks -------------------------------------------------------------------------


def _checked_rate(rate_hz: float) -> float:
    rate = float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise ControlError(f"rate_hz = {rate_hz!r}: must be finite and > 0")
    return rate


def _checked_plant_name(name: object) -> str:
    if name not in PLANTS:
        raise ControlError(f"plant = {name!r}: must be one of {', '.join(map(repr, PLANTS))}")
    return str(name)


def _as_plant(model: str | Plant) -> Plant:
    return model if isinstance(model, Plant) else plant(model)


def _checked_wheel_vector(name: str, values: object) -> FloatArray:
    """Six finite wheel values (6,) as a fresh float64 array."""
    try:
        array = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"{name} must be a numeric array: {error}") from None
    if array.shape != (N_WHEELS,):
        raise ControlError(f"{name} must have shape (6,), got {array.shape}")
    _check_finite(name, array)
    return array


def _check_estimator(
    events: int,
    order: int,
    names: tuple[str, str] = ("timestamp_events", "timestamp_order"),
) -> None:
    # Orders 1 and 2 only: the fit's next event (its horizon) is solved in closed form.
    n_name, m_name = names
    if not (isinstance(order, int) and not isinstance(order, bool) and order in (1, 2)):
        raise ControlError(f"{m_name} = {order!r}: must be 1 or 2")
    if not (isinstance(events, int) and order < events <= 64):
        raise ControlError(
            f"{n_name} = {events!r}: must be an integer in [{m_name} + 1 = {order + 1}, 64]"
        )


def _checked_dead_band(values: object, batch: int) -> FloatArray:
    """A dead band in duty %: a scalar, (6,) or (B, 6), each in [0, `DUTY_LIMIT_PCT`)."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"dead_band_pct must be a number or an array: {error}") from None
    scalar = array.ndim == 0
    checked = _checked_per_wheel(
        "dead_band_pct", np.full(N_WHEELS, float(array)) if scalar else array, batch
    )
    bad = (array < 0) | (array >= DUTY_LIMIT_PCT)
    if bad.any():
        index = [int(i) for i in np.argwhere(bad)[0]]
        where = "" if scalar else f"{index}"
        raise ControlError(
            f"dead_band_pct{where} = {array[tuple(index)]}: must be in [0, {DUTY_LIMIT_PCT:g})"
        )
    return checked


def _check_finite(name: str, array: FloatArray) -> None:
    bad = ~np.isfinite(array)
    if bad.any():
        index = [int(i) for i in np.argwhere(bad)[0]]
        raise ControlError(f"{name}{index} = {array[tuple(index)]}: every value must be finite")


def _checked_references(references: object) -> FloatArray:
    """References as (B, M, 6) float64."""
    try:
        array = np.asarray(references, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"references must be a numeric array: {error}") from None
    if array.ndim == 2:
        array = array[np.newaxis]
    if array.ndim != 3 or array.shape[2] != N_WHEELS or array.shape[1] < 1:
        raise ControlError(
            "references must have shape (M, 6) or (B, M, 6) with M ≥ 1, "
            f"got {np.asarray(references).shape}"
        )
    _check_finite("references", array)
    return array


def _checked_per_wheel(name: str, values: object, batch: int, positive: bool = False) -> FloatArray:
    """A per-wheel vector (6,) or (B, 6), broadcast to (B, 6)."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"{name} must be a numeric array: {error}") from None
    if array.shape not in ((N_WHEELS,), (batch, N_WHEELS)):
        raise ControlError(f"{name} must have shape (6,) or ({batch}, 6), got {array.shape}")
    _check_finite(name, array)
    if positive and (array <= 0).any():
        index = [int(i) for i in np.argwhere(array <= 0)[0]]
        raise ControlError(f"{name}{index} = {array[tuple(index)]}: every value must be > 0")
    return np.ascontiguousarray(np.broadcast_to(array, (batch, N_WHEELS)), dtype=np.float64)
