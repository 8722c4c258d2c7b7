"""The wheel model the identification fits: g·P_ρ(s) behind a dead band, sampled as the kernel does.

`engine.control.plant(name, pole_scale=ρ)` is the nominal plant with its resonance (the complex
pole pair, ≈ 35 rad/s) moved by ρ, damping and low-frequency gain kept; a wheel multiplies it
by g and holds where |duty| < db (`engine.control.robot_model`). Sampled at 500 Hz with the duty
held (ZOH, as `engine.control.discrete.design`): the velocity model V = s·P has state z, and the
angle's increment over a sample is Δθ_k = E·z_k + F·v_k, z⁺ = A·z + B·v, v = g·duty where the
drive moves. As a filter, Δθ = H_ρ(q)[v] with H_ρ(z) = E(zI − A)⁻¹B + F; a held sample's
increment is 0 (the velocity state still evolves, with v = 0), so with the held mask m,

    θ_k = θ_0 + g · Σ_{i<k} m_i · H_ρ(q)[m·duty]_i

is linear in g for a given (ρ, db): `angle_regressor` computes the sum with `lfilter`, no loop.
The top-speed clip (30 rad/s) is left out: at 50 % of duty the fastest wheel turns at 1.3 rad/s.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.control import plant
from engine.control.discrete import held_increments
from engine.errors import IdentificationError

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


def checked_scale(name: str, value: float) -> float:
    """`value` as a finite positive float, or an error naming `name`."""
    scale = float(value)
    if not (math.isfinite(scale) and scale > 0):
        raise IdentificationError(f"{name} = {value!r}: must be finite and > 0")
    return scale


def continuous_transfer(name: str, gain: float, pole_scale: float) -> signal.TransferFunction:
    """g·P_ρ(s), duty % in, wheel angle rad out: `engine.control.plant(name, pole_scale=ρ)`'s
    transfer times g, rebuilt here from the nominal plant's zeros and poles (the complex pair
    times ρ, the gain times ρ², as `plant` does) so that a search over ρ does not churn
    `plant`'s cache; the two agree to rounding (tests/engine/test_identification_model.py)."""
    zeros, poles, k = _nominal_zpk(name)
    poles = poles.copy()
    scale = checked_scale("pole_scale", pole_scale)
    pair = np.abs(poles.imag) > 1e-9
    poles[pair] *= scale
    num, den = signal.zpk2tf(zeros, poles, k * scale**2 * checked_scale("gain", gain))
    den = np.real(den)
    if name == "integrating":
        den[-1] = 0.0  # exactly, as the nominal plant's: it integrates
    return signal.TransferFunction(np.real(num), den)


@lru_cache(maxsize=4)
def _nominal_zpk(name: str) -> tuple[ComplexArray, ComplexArray, float]:
    nominal = plant(name).transfer
    zeros, poles, k = signal.tf2zpk(np.ravel(nominal.num), np.ravel(nominal.den))
    if name == "integrating":
        poles[np.argmin(np.abs(poles))] = 0.0
    return zeros.astype(np.complex128), poles.astype(np.complex128), float(k)


def increment_system(
    name: str, pole_scale: float, rate_hz: float
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """(A, B, E, F) of the unit-gain wheel P_ρ sampled with the duty held, as
    `engine.control.discrete.design` builds them: the velocity model V = s·P in controllable
    form, its integral appended as a last state, the pair discretised exactly (ZOH)."""
    return held_increments(continuous_transfer(name, 1.0, pole_scale), 1.0 / rate_hz)


def increment_filter(name: str, pole_scale: float, rate_hz: float) -> tuple[FloatArray, FloatArray]:
    """H_ρ(z) = E(zI − A)⁻¹B + F as `lfilter`'s (b, a): the angle's increment per unit v."""
    A, B, E, F = increment_system(name, pole_scale, rate_hz)
    b, a = signal.ss2tf(A, B[:, np.newaxis], E[np.newaxis, :], np.array([[F]]))
    return np.asarray(b[0], dtype=np.float64), np.asarray(a, dtype=np.float64)


def free_increments(name: str, pole_scale: float, rate_hz: float, samples: int) -> FloatArray:
    """(M,) the increments E·Aᵏ·z₀ of a wheel left at rest at 1 rad with no input: z₀ the state
    that held it there (`WheelPlant.rest`: hold % per rad times the state at rest under a unit
    input). All 0 for the integrating plant, which needs no duty to hold."""
    hold = plant(name).hold_pct_per_rad
    if hold == 0.0 or samples == 0:
        return np.zeros(samples)
    A, B, E, _ = increment_system(name, pole_scale, rate_hz)
    z0 = hold * np.linalg.solve(np.eye(A.shape[0]) - A, B)
    # E·Aᵏ·z₀ is the impulse response, one sample on, of the system (A, z₀, E, 0).
    b, a = signal.ss2tf(A, z0[:, np.newaxis], E[np.newaxis, :], np.zeros((1, 1)))
    impulse = np.zeros(samples + 1)
    impulse[0] = 1.0
    result: FloatArray = signal.lfilter(b[0], a, impulse)[1:]
    return result


def held_mask(duty_pct: FloatArray, dead_band_pct: float | FloatArray) -> FloatArray:
    """1.0 where the drive moves the wheel (|duty| ≥ db, the kernel's test negated), else 0.0."""
    result: FloatArray = (np.abs(duty_pct) >= dead_band_pct).astype(np.float64)
    return result


def angle_regressor(
    b: FloatArray, a: FloatArray, duty_pct: FloatArray, masks: FloatArray
) -> FloatArray:
    """φ_k = Σ_{i<k} m_i·H[m·duty]_i for each mask column (M, K) (or one mask (M,)): the angle a
    unit-gain wheel gains from sample 0, so that θ = θ₀ + g·φ. Each column its own filter run."""
    drive = masks * (duty_pct[:, np.newaxis] if masks.ndim == 2 else duty_pct)
    increments: FloatArray = masks * signal.lfilter(b, a, drive, axis=0)
    phi = np.zeros_like(increments)
    phi[1:] = np.cumsum(increments[:-1], axis=0)
    return phi


def predicted_angle(
    name: str,
    gain: float,
    pole_scale: float,
    dead_band_pct: float,
    offset_rad: float,
    duty_pct: FloatArray,
    rate_hz: float,
) -> FloatArray:
    """(M,) the model's angle under the recorded duty, from rest at `offset_rad`:
    θ = θ₀·(1 + ψ) + g·φ (module docstring), the held samples masked as the kernel holds them."""
    duty = np.asarray(duty_pct, dtype=np.float64)
    mask = held_mask(duty, dead_band_pct)
    b, a = increment_filter(name, pole_scale, rate_hz)
    phi = angle_regressor(b, a, duty, mask)
    free = free_increments(name, pole_scale, rate_hz, duty.size)
    relax = angle_regressor(np.array([1.0]), np.array([1.0]), free, mask)
    result: FloatArray = offset_rad * (1.0 + relax) + gain * phi
    return result


def discrete_response(
    name: str, gain: float, pole_scale: float, frequencies_hz: FloatArray, rate_hz: float
) -> ComplexArray:
    """g·P_ρ sampled with the duty held, from duty to angle at the samples: H_ρ(z)/(z − 1) at
    z = e^{j2πf/rate} (f > 0). What the experiment measures, sample-and-hold delay included."""
    b, a = increment_filter(name, pole_scale, rate_hz)
    z = np.exp(2j * np.pi * np.asarray(frequencies_hz, dtype=np.float64) / rate_hz)
    result: ComplexArray = gain * np.polyval(b, z) / np.polyval(a, z) / (z - 1.0)
    return result


def continuous_response(
    name: str, gain: float, pole_scale: float, frequencies_hz: FloatArray
) -> ComplexArray:
    """g·P_ρ(j2πf), the continuous model."""
    transfer = continuous_transfer(name, gain, pole_scale)
    s = 2j * np.pi * np.asarray(frequencies_hz, dtype=np.float64)
    result: ComplexArray = np.polyval(np.ravel(transfer.num), s) / np.polyval(
        np.ravel(transfer.den), s
    )
    return result
