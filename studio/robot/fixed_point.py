"""The C core's fixed-point form of a wheel filter, as coefficients.h and FEEDFORWARD carry it.

A discrete SISO system of `engine.control`'s design (the state-space systems its kernel runs)
is put in its balanced realisation and scaled to integers as `firmware/core/design.h` runs
them: states int32 of a power-of-two LSB chosen from a proven bound, A in Q30, B, C and D
int32 mantissas of the constant shifts `SHIFTS`, the output in 2⁻³² % of duty
(firmware/README.md, "Numerics"). `firmware/tools/gen_coefficients.py` writes the nominal
designs with it into `coefficients.h`; the host converts a calibrated wheel's feedforward with
the same code at run time (`fixed_feedforward`), for the FEEDFORWARD message.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import linalg

from engine.control import RATE_HZ, FeedforwardModel
from engine.control.discrete import design

FloatArray = npt.NDArray[np.float64]

UNIT_RAD = 5e-5 / 32768
"""A Q15 wire unit in rad: every input of the loops is an int32 in these units."""
DUTY_BITS = 32
"""The filters' outputs are int64 in 2⁻³² % of duty."""
STATE_HEADROOM_BITS = 31
"""Each state's bound, as `peak_gains` or `telescoped_gains` gives it, stays below 2³¹ LSBs."""
REFERENCE_LIMIT_UNITS = 2**30
"""The loops clip references to ±2³⁰ Q15 units (±1.6384 rad, the wire's int16 of 50 µrad):
every reference the protocol can express is within, and it bounds the feedforward's states."""
SHIFTS = {"B": 32, "C": 13, "D": 15}
"""The shifts of B's, C's and D's mantissas, the same for the three systems: constants in the C
code (a 64-bit shift by a constant is 3 Cortex-M3 instructions, by a variable 8 or more)."""
ERROR_LIMIT_UNITS = 2**31
"""The controller's input, the error, is an int32 (clipped): ±3.2768 rad."""
MANTISSA_LIMIT = 2**30
"""Every mantissa and every entry of A (Q30) is below this in magnitude: what the robot checks."""
GAIN_SAMPLES = 60_000
"""Samples of the impulse response the state bounds sum (2 minutes at 500 Hz)."""


class FixedPointError(ValueError):
    """A system that the C core's fixed point cannot hold (too slow to bound, out of range)."""


@dataclass(frozen=True)
class System:
    """A discrete SISO system x⁺ = A x + B u, y = C x + D u of order n."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: float

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    def response(self, z: complex) -> complex:
        n = self.order
        x = np.linalg.solve(z * np.eye(n) - self.A, self.B)
        return complex(self.C @ x + self.D)


@dataclass(frozen=True)
class FixedFilter:
    """`ixi_filter_design`: A in Q30, B, C, D mantissas of `SHIFTS`; states in 2^-state_bits."""

    order: int
    a: tuple[tuple[int, ...], ...]
    b: tuple[int, ...]
    c: tuple[int, ...]
    d: int
    state_bits: int
    bound: float
    """The states' bound, rad-equivalent, that `state_bits` was chosen from."""


@dataclass(frozen=True)
class FixedFeedforward:
    """`ixi_feedforward_design`: the filter, whether it runs on differenced references, and its
    state at rest under a unit input (mantissas of 2^-steady_shift per Q15 unit)."""

    filter: FixedFilter
    differenced: bool
    steady: tuple[int, ...]
    steady_shift: int


def trimmed(A: FloatArray, B: FloatArray, C: FloatArray, D: float) -> System:
    """The engine's zero-padded system cut to its true order."""
    n = A.shape[0]
    while n > 0 and not (A[n - 1, :].any() or A[:, n - 1].any() or B[n - 1] or C[n - 1]):
        n -= 1
    return System(A[:n, :n].copy(), B[:n].copy(), C[:n].copy(), float(D))


def balanced(system: System) -> tuple[System, FloatArray]:
    """The balanced realisation of `system` and the map T⁻¹ of its states (x_bal = T⁻¹ x).

    Signs are fixed so that every entry of B is ≥ 0, which makes the result unique.
    """
    A, B, C = system.A, system.B[:, None], system.C[None, :]
    try:
        Wc = linalg.solve_discrete_lyapunov(A, B @ B.T)
        Wo = linalg.solve_discrete_lyapunov(A.T, C.T @ C)
        Lc = linalg.cholesky(Wc, lower=True)
        Lo = linalg.cholesky(Wo, lower=True)
    except (linalg.LinAlgError, ValueError) as error:
        raise FixedPointError(f"no balanced realisation: {error}") from None
    U, s, Vt = linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T @ np.diag(s**-0.5)
    T_inv = np.diag(s**-0.5) @ U.T @ Lo.T
    signs = np.where((T_inv @ B)[:, 0] < 0, -1.0, 1.0)
    T, T_inv = T * signs, signs[:, None] * T_inv
    result = System(T_inv @ A @ T, (T_inv @ B)[:, 0], (C @ T)[0], system.D)
    for z in np.exp(1j * np.linspace(0.01, np.pi, 7)):
        want, got = system.response(z), result.response(z)
        if not abs(got - want) <= 1e-9 * (abs(want) + abs(system.D)):
            raise FixedPointError(f"the balanced realisation differs at z = {z}: {got} ≠ {want}")
    return result, T_inv


def _impulse(system: System, samples: int) -> FloatArray:
    """(n, samples + 1) the states AᵏB, k = 0 … samples, by blocks of doubling powers."""
    columns = system.B[:, None]
    power = system.A
    while columns.shape[1] < min(1024, samples + 1):
        columns = np.hstack([columns, power @ columns])
        power = power @ power
    blocks, step = [columns], power
    while sum(b.shape[1] for b in blocks) < samples + 1:
        blocks.append(step @ blocks[-1])
    return np.hstack(blocks)[:, : samples + 1]


def _settled(x: FloatArray) -> None:
    if not (np.all(np.isfinite(x)) and np.max(np.abs(x[:, -1])) < 1e-12):
        raise FixedPointError("the filter is not stable enough to bound (poles too near 1)")


def peak_gains(system: System, samples: int = GAIN_SAMPLES) -> FloatArray:
    """Each state's ℓ1 gain Σ|(AᵏB)ᵢ|: its largest magnitude under any input of magnitude ≤ 1."""
    x = _impulse(system, samples)
    _settled(x)
    result: FloatArray = np.abs(x).sum(axis=1)
    return result


def telescoped_gains(system: System, samples: int = GAIN_SAMPLES) -> FloatArray:
    """Each state's largest magnitude when the input is the difference r_k − r_(k−1) of a
    reference |r| ≤ 1, from rest: by summation by parts x_n = B r_n + Σ (Aᵏ − Aᵏ⁻¹) B r_(n−k)
    − Aⁿ⁻¹ B r_0, so |B| + Σ|(Aᵏ − Aᵏ⁻¹)B| + maxₖ|AᵏB| bounds it (8× below the ℓ1 gain of the
    differences for the integrating feedforward, whose poles are near 1)."""
    x = _impulse(system, samples)
    _settled(x)
    steps = np.abs(np.diff(x, axis=1)).sum(axis=1)
    result: FloatArray = np.abs(system.B) + steps + np.abs(x).max(axis=1)
    return result


def mantissas(values: FloatArray, shift: int | None = None) -> tuple[list[int], int]:
    """One shared shift for `values` putting the largest mantissa in [2²⁹, 2³⁰), or the
    `shift` given (the same for every system, so that the C code shifts by a constant), which
    must keep it within [2²⁵, 2³⁰): 25 bits or more."""
    largest = float(np.max(np.abs(values)))
    if not (np.isfinite(largest) and largest > 0):
        raise FixedPointError(f"mantissas of {values}: finite and not all 0")
    if shift is None:
        shift = 29 - int(np.floor(np.log2(largest)))
    if not 1 <= shift <= 62:
        raise FixedPointError(f"{values}: a shift of {shift}, outside 1 … 62")
    ints = [int(np.rint(v * 2.0**shift)) for v in values]
    if not all(abs(i) < MANTISSA_LIMIT for i in ints) or max(abs(i) for i in ints) < 2**25:
        raise FixedPointError(f"{values} at 2^-{shift}: mantissas outside [2^25, 2^30)")
    return ints, shift


def fixed_filter(system: System, bound: float, slack_bits: int = 0) -> FixedFilter:
    """The fixed-point system: states int32 of LSB 2⁻ᵏ (k from the states' `bound`, rad, less
    `slack_bits`: a coarser LSB, more headroom), A in Q30, B, C and D as int32 mantissas of
    the shifts `SHIFTS`."""
    if not (np.isfinite(bound) and bound > 0):
        raise FixedPointError(f"a state bound of {bound}")
    state_bits = STATE_HEADROOM_BITS - int(np.ceil(np.log2(bound))) - slack_bits
    lsb = 2.0**-state_bits
    a = tuple(tuple(int(np.rint(v * 2**30)) for v in row) for row in system.A)
    if not all(abs(v) < MANTISSA_LIMIT for row in a for v in row):
        raise FixedPointError("an entry of A beyond ±1")
    b, _ = mantissas(system.B * UNIT_RAD / lsb, SHIFTS["B"])
    c, _ = mantissas(system.C * lsb * 2**DUTY_BITS, SHIFTS["C"])
    d, _ = mantissas(np.array([system.D * UNIT_RAD * 2**DUTY_BITS]), SHIFTS["D"])
    return FixedFilter(system.order, a, tuple(b), tuple(c), d[0], state_bits, bound)


def fixed_feedforward_of(ff: System, differenced: bool) -> FixedFeedforward:
    """A discrete feedforward (the engine's realisation) in the C core's fixed point."""
    ff_bal, T_inv = balanced(ff)
    unit = T_inv @ np.linalg.solve(np.eye(ff.order) - ff.A, ff.B)
    gains = telescoped_gains(ff_bal) if differenced else peak_gains(ff_bal)
    bound = float(np.max(gains)) * REFERENCE_LIMIT_UNITS * UNIT_RAD
    try:
        filt = fixed_filter(ff_bal, bound)
    except FixedPointError:
        # B's mantissas past 2³⁰ at the fixed shift (a state gaining more from the input
        # than the nominal's): a bit more headroom than the bound needs makes them fit.
        filt = fixed_filter(ff_bal, bound, slack_bits=1)
    steady, steady_shift = mantissas(unit * UNIT_RAD * 2.0**filt.state_bits)
    return FixedFeedforward(filt, differenced, tuple(steady), steady_shift)


def engine_feedforward(plant: str, model: FeedforwardModel | None = None) -> tuple[System, bool]:
    """F(z) as `engine.control` runs it for `plant` (with `model` in place of the nominal
    inverse where given), cut to its order, and whether it takes differenced references."""
    d = design(plant, float(RATE_HZ), 1.0, model)
    ff = d.feedforward
    return trimmed(ff.A, ff.B, ff.C, ff.D), bool(d.system.ff_differenced)


def fixed_feedforward(plant: str, model: FeedforwardModel | None = None) -> FixedFeedforward:
    """The fixed-point feedforward the C core runs for `plant`'s loop with `model` (None: the
    nominal one, as coefficients.h holds it); `FixedPointError` where it does not fit."""
    ff, differenced = engine_feedforward(plant, model)
    if ff.order != 3:
        raise FixedPointError(f"a feedforward of order {ff.order}: the robot runs order 3")
    return fixed_feedforward_of(ff, differenced)
