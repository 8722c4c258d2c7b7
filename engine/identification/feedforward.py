"""The thesis's feedforward refit (§7.3): a stable third-order fit of a wheel's inverse to 10 Hz.

The thesis inverted the nominal frequency response and fitted a stable third-order system to
it up to the loop's 10 Hz bandwidth: (7.3), whose Tustin form is (7.4). A calibrated wheel gets
the same, fitted to the inverse of its own model:

    F(s) = (b3 s³ + b2 s² + b1 s + b0) / (s³ + a2 s² + a1 s + a0)     ("identified")
    F(s) = s·(b3 s² + b2 s + b1) / (s³ + a2 s² + a1 s + a0)          ("integrating": b0 = 0
                                                                       exactly, the pole of P
                                                                       at 0 its zero, as the
                                                                       nominal inverse has)

by Levy's linearised least squares, then Sanathanan–Koerner iterations (each reweighted by
the last denominator, so that the linearised error becomes the true one), on relative error,
in s/ω₀ with ω₀ = 2π·10 Hz for conditioning; any pole in the right half-plane is reflected to
the left and the numerator refitted on the reflected denominator.

The fit's target is the fitted model's response, not the measured FRF (`fit_inverse` fits
either): the model's is noise-free and defined below the first Welch bin (0.49 Hz), where the
integrating wheel's zero at s = 0 lives; it has no dead-band distortion (a measured FRF of a
wheel with a dead band is not its linear dynamics, `engine.identification.quality`); and it has no
sample-and-hold delay, which the Tustin form (7.4) does not model either. The model's roll-off
pole (200 Hz, `ROLL_OFF_HZ`: it only makes the model strictly proper) is divided out, as the
nominal feedforward leaves it out, so that for this model class the refit is exact.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from engine.control import ROLL_OFF_HZ, FeedforwardModel
from engine.control.design import checked_plant_name
from engine.errors import IdentificationError
from engine.identification.model import continuous_response

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

FEEDFORWARD_BAND_HZ = 10.0
"""The fit's upper edge: the loop's bandwidth (thesis §7.3)."""
FIT_LOW_HZ = 0.05
"""The model-based fit's lower edge: a decade below the first Welch bin."""
FIT_POINTS = 200
"""Log-spaced frequencies of the model-based fit."""
ITERATIONS = 30
"""Sanathanan–Koerner iterations at most; they stop once the denominator settles."""
ORDER = 3
"""The thesis's order: a second order fitted badly (figure 7.7), a third well."""


def refit_feedforward(
    plant: str, gain: float, pole_scale: float, band_hz: float = FEEDFORWARD_BAND_HZ
) -> FeedforwardModel:
    """The third-order feedforward of the wheel g·P_ρ, fitted to 1/(g·P_ρ(jω)) (roll-off
    divided out) from `FIT_LOW_HZ` to `band_hz` (module docstring)."""
    name = checked_plant_name(plant)
    frequencies = np.geomspace(FIT_LOW_HZ, float(band_hz), FIT_POINTS)
    roll_off = 1.0 / (1.0 + 1j * frequencies / ROLL_OFF_HZ)
    target = roll_off / continuous_response(name, gain, pole_scale, frequencies)
    return fit_inverse(frequencies, target, name, band_hz=band_hz)


def fit_inverse(
    frequencies_hz: FloatArray,
    response: ComplexArray,
    plant: str,
    *,
    weights: FloatArray | None = None,
    band_hz: float = FEEDFORWARD_BAND_HZ,
) -> FeedforwardModel:
    """A stable proper third-order F(s) fitted to samples `response` of the inverse at
    `frequencies_hz` (> 0), minimising Σ wₖ²·|F(jωₖ)/responseₖ − 1|² (relative error, `weights`
    1 by default: a measured FRF's could be its coherence-based weights), with the zero at
    s = 0 fixed for the integrating plant."""
    name = checked_plant_name(plant)
    f = np.asarray(frequencies_hz, dtype=np.float64)
    h = np.asarray(response, dtype=np.complex128)
    w = np.ones_like(f) if weights is None else np.asarray(weights, dtype=np.float64)
    if f.ndim != 1 or h.shape != f.shape or w.shape != f.shape:
        raise IdentificationError(
            f"frequencies_hz, response, weights: shapes {f.shape}, {h.shape}, {w.shape}: must"
            " be one and the same (N,)"
        )
    if f.size < 2 * ORDER + 2 or not (np.all(f > 0) and np.all(np.isfinite(h)) and np.all(h != 0)):
        raise IdentificationError(
            f"frequencies_hz: {f.size} points: need at least {2 * ORDER + 2}, each > 0, with a"
            " finite non-zero response"
        )
    w0 = 2 * math.pi * float(band_hz)
    s: ComplexArray = (2j * math.pi / w0) * f.astype(np.complex128)
    first = 1 if name == "integrating" else 0  # the lowest numerator power fitted
    relative = w / np.abs(h)
    denominator = np.ones_like(s)
    alpha = np.zeros(ORDER)
    for _ in range(ITERATIONS):
        beta, new_alpha = _linearised(s, h, relative / np.abs(denominator), first)
        denominator = _monic(new_alpha, s)
        settled = np.allclose(new_alpha, alpha, rtol=1e-12, atol=1e-14)
        alpha = new_alpha
        if settled:
            break
    poles = np.roots(np.concatenate(([1.0], alpha[::-1])))
    if np.any(poles.real >= 0):
        # Reflect the unstable poles, then refit the numerator on that denominator.
        poles = np.where(poles.real >= 0, -np.abs(poles.real) - 1e-9 + 1j * poles.imag, poles)
        alpha = np.real(np.poly(poles))[1:][::-1]
        denominator = _monic(alpha, s)
    beta = _numerator(s, h, denominator, relative / np.abs(denominator), first)
    # Back to s: with s' = s/ω₀,
    # Σ βₖ s'ᵏ / (s'³ + Σ αₖ s'ᵏ) = Σ βₖ ω₀^(3−k) sᵏ / (s³ + Σ αₖ ω₀^(3−k) sᵏ).
    scale = w0 ** (ORDER - np.arange(ORDER + 1))
    num = np.zeros(ORDER + 1)
    num[first:] = beta
    num = num * scale
    den = np.concatenate((alpha, [1.0])) * scale
    return FeedforwardModel(num=tuple(num[::-1]), den=tuple(den[::-1]))


def _monic(alpha: FloatArray, s: ComplexArray) -> ComplexArray:
    """D(s) = s³ + α₂s² + α₁s + α₀ (α ascending)."""
    powers = s[:, np.newaxis] ** np.arange(ORDER)
    result: ComplexArray = s**ORDER + powers @ alpha
    return result


def _linearised(
    s: ComplexArray, h: ComplexArray, weight: FloatArray, first: int
) -> tuple[FloatArray, FloatArray]:
    """Levy's step: N(s) − h·(D(s) − s³) = h·s³ in weighted least squares, N's powers from
    `first` to 3, D monic; returns β and α, ascending powers."""
    n_powers = s[:, np.newaxis] ** np.arange(first, ORDER + 1)
    d_powers = -h[:, np.newaxis] * s[:, np.newaxis] ** np.arange(ORDER)
    matrix = np.hstack([n_powers, d_powers]) * weight[:, np.newaxis]
    rhs = h * s**ORDER * weight
    solution = _real_lstsq(matrix, rhs)
    split = ORDER + 1 - first
    return solution[:split], solution[split:]


def _numerator(
    s: ComplexArray, h: ComplexArray, denominator: ComplexArray, weight: FloatArray, first: int
) -> FloatArray:
    """N's coefficients (ascending, from `first`) for a fixed denominator: N(s) ≈ h·D(s)."""
    matrix = s[:, np.newaxis] ** np.arange(first, ORDER + 1) * weight[:, np.newaxis]
    return _real_lstsq(matrix, h * denominator * weight)


def _real_lstsq(matrix: ComplexArray, rhs: ComplexArray) -> FloatArray:
    """Real x minimising |matrix·x − rhs|: real and imaginary parts stacked, columns scaled to
    unit norm for conditioning."""
    a = np.vstack([matrix.real, matrix.imag])
    b = np.concatenate([rhs.real, rhs.imag])
    norms = np.linalg.norm(a, axis=0)
    norms[norms == 0] = 1.0
    x, *_ = np.linalg.lstsq(a / norms, b, rcond=None)
    result: FloatArray = x / norms
    return result


def response_of(model: FeedforwardModel, frequencies_hz: FloatArray) -> ComplexArray:
    """F(j2πf) of a feedforward model."""
    s = 2j * np.pi * np.asarray(frequencies_hz, dtype=np.float64)
    result: ComplexArray = np.polyval(model.num, s) / np.polyval(model.den, s)
    return result
