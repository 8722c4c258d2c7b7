"""The thesis's frequency-response estimates (§6.2): S, PS, G = PS·S⁻¹, coherence and the RGA.

With noise d on wheel j and every reference 0 (figure 6.3), u = S·d and y = −e = PS·d, and
Matlab's `tfestimate` (the thesis's tool) gives each element as H1 = P_dx / P_dd: the cross
spectrum of the noise with the signal over the noise's spectrum, Welch-averaged over Hann
frames of 1024 samples with 512 of overlap (500/1024 = 0.49 Hz resolution). Noise the robot
does not see (the encoder's quantisation, anything the loop adds) is uncorrelated with d, so
it averages out of P_dx: H1 stays unbiased in the closed loop, where u/y directly would not.

Order of G = PS·S⁻¹ (the thesis writes (6.2) G = S⁻¹·PS): for column vectors y = G·u, the six
experiments stacked as columns give Y = PS·D and U = S·D (D the noises, diagonal), so
PS·D = G·S·D and G = PS·S⁻¹. The thesis's order gives the same matrix only where S and PS
commute: exactly, in fact, with the identification's controller kp·I (S = (I + kp·G)⁻¹ is a
function of G), but not for the estimates, whose errors do not commute.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.errors import IdentificationError
from engine.geometry import N_WHEELS
from engine.identification.record import Experiment

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

FRAME = 1024
"""Welch frame, samples (thesis §6.2): 0.49 Hz resolution at 500 Hz."""
OVERLAP = 512
"""Welch overlap, samples: half a frame (thesis §6.2)."""
WINDOW = "hann"
"""The thesis's Hanning window (scipy's periodic Hann, the DFT-even form Welch uses)."""


@dataclass(frozen=True, eq=False)
class ExperimentResponse:
    """One experiment's estimates, noise on wheel `wheel`: the column j of S and PS, and the
    SISO plant G_jj = PS_jj / S_jj. Frequencies from the first bin above 0 Hz (the Welch
    frames' means are removed, so there is nothing at 0) to Nyquist."""

    wheel: int
    frequencies_hz: FloatArray
    """(F,) the Welch bins, Hz."""
    sensitivity: ComplexArray
    """(F, 6) S_ij = u_i / d, dimensionless."""
    process_sensitivity: ComplexArray
    """(F, 6) PS_ij = −e_i / d, rad per duty %."""
    coherence_input: FloatArray
    """(F, 6) the coherence of d with u_i (0 where u_i is identically 0)."""
    coherence_output: FloatArray
    """(F, 6) the coherence of d with −e_i (0 where e_i is identically 0)."""
    averages: int
    """Welch frames averaged."""
    rate_hz: float
    """The experiment's sample rate."""

    @property
    def plant(self) -> ComplexArray:
        """(F,) the SISO G_jj = PS_jj / S_jj, rad per duty %."""
        j = self.wheel
        result: ComplexArray = self.process_sensitivity[:, j] / self.sensitivity[:, j]
        return result

    @property
    def coherence(self) -> FloatArray:
        """(F,) the weaker of the two coherences on the excited wheel: G_jj is as good as both
        of its estimates, S_jj and PS_jj, are."""
        j = self.wheel
        result: FloatArray = np.minimum(self.coherence_input[:, j], self.coherence_output[:, j])
        return result


@dataclass(frozen=True, eq=False)
class MimoResponse:
    """The full 6×6 estimate from six experiments, one a wheel (thesis (6.2), (6.3))."""

    frequencies_hz: FloatArray
    """(F,) Hz."""
    plant: ComplexArray
    """(F, 6, 6) G(f) = PS(f)·S(f)⁻¹: G[f, i, j] from the input of wheel j to the angle of i."""
    rga: ComplexArray
    """(F, 6, 6) Λ = G ∘ (G⁻¹)ᵀ per frequency: 1 on the diagonal when the wheels are
    decoupled; each row and each column sums to 1."""


def spectra(
    noise: FloatArray, signals: FloatArray, rate_hz: float
) -> tuple[FloatArray, ComplexArray, FloatArray, FloatArray]:
    """Welch's P_dd (F,), P_dx (F, K) and P_xx (F, K) of the noise and each column of `signals`
    (M, K), from the first bin above 0 Hz, with their frequencies (F,). One-sided densities;
    only their ratios are used, so the scaling cancels. Each frame's mean is removed: an
    integrating wheel's offset would otherwise leak into the first bins through the window."""
    options = {"fs": rate_hz, "window": WINDOW, "nperseg": FRAME, "noverlap": OVERLAP}
    frequencies, p_dd = signal.welch(noise, **options)
    _, p_dx = signal.csd(noise[:, np.newaxis], signals, axis=0, **options)
    _, p_xx = signal.welch(signals, axis=0, **options)
    return frequencies[1:], p_dd[1:], p_dx[1:], p_xx[1:]


def transfer_estimate(
    noise: FloatArray, signals: FloatArray, rate_hz: float
) -> tuple[FloatArray, ComplexArray, FloatArray]:
    """tfestimate's H1 = P_dx / P_dd of each column of `signals` (M, K) against `noise` (M,),
    with the coherence |P_dx|² / (P_dd·P_xx) (`scipy.signal.coherence`'s, from the same
    spectra; 0 where a signal is identically 0), and the frequencies, Hz."""
    frequencies, p_dd, p_dx, p_xx = spectra(noise, signals, rate_hz)
    if not np.all(p_dd > 0):
        raise IdentificationError("noise: its spectrum must be > 0 at every frequency (is it 0?)")
    transfer: ComplexArray = p_dx / p_dd[:, np.newaxis]
    denominator = p_dd[:, np.newaxis] * p_xx
    coherence = np.divide(
        np.abs(p_dx) ** 2, denominator, out=np.zeros_like(p_xx), where=denominator > 0
    )
    return frequencies, transfer, np.minimum(coherence, 1.0)


def experiment_response(experiment: Experiment) -> ExperimentResponse:
    """S and PS of every wheel against the experiment's noise (thesis §6.2, figure 6.3)."""
    noise = np.asarray(experiment.noise_pct, dtype=np.float64)
    samples = noise.shape[0]
    if samples < FRAME:
        raise IdentificationError(
            f"experiment on wheel {experiment.wheel}: samples = {samples}: must be >= {FRAME}"
            " (one Welch frame)"
        )
    for name, value in (("error_rad", experiment.error_rad), ("input_pct", experiment.input_pct)):
        if np.shape(value) != (samples, N_WHEELS):
            raise IdentificationError(
                f"experiment on wheel {experiment.wheel}: {name} has shape {np.shape(value)}:"
                f" must be ({samples}, {N_WHEELS}), as the noise"
            )
    rate = float(experiment.rate_hz)
    frequencies, s, coh_u = transfer_estimate(noise, np.asarray(experiment.input_pct), rate)
    _, ps, coh_y = transfer_estimate(noise, -np.asarray(experiment.error_rad), rate)
    return ExperimentResponse(
        wheel=int(experiment.wheel),
        frequencies_hz=frequencies,
        sensitivity=s,
        process_sensitivity=ps,
        coherence_input=coh_u,
        coherence_output=coh_y,
        averages=welch_averages(samples),
        rate_hz=rate,
    )


def welch_averages(samples: int) -> int:
    """Frames Welch averages over `samples`: ⌊(M − 1024)/512⌋ + 1 (0 below one frame)."""
    return 0 if samples < FRAME else (samples - FRAME) // (FRAME - OVERLAP) + 1


def mimo_response(responses: Sequence[ExperimentResponse]) -> MimoResponse:
    """G = PS·S⁻¹ and its RGA from six experiments, one on each wheel (any order)."""
    by_wheel = {r.wheel: r for r in responses}
    if sorted(by_wheel) != list(range(N_WHEELS)) or len(responses) != N_WHEELS:
        raise IdentificationError(
            f"experiments on wheels {sorted(r.wheel for r in responses)}: the 6×6 estimate"
            f" needs one on each of wheels 0–{N_WHEELS - 1}"
        )
    frequencies = by_wheel[0].frequencies_hz
    if any(r.frequencies_hz.shape != frequencies.shape for r in responses) or not all(
        np.allclose(r.frequencies_hz, frequencies) for r in responses
    ):
        raise IdentificationError("experiments: their frequency grids differ (rate or length)")
    # Column j of S and PS from the experiment on wheel j.
    s = np.stack([by_wheel[j].sensitivity for j in range(N_WHEELS)], axis=-1)
    ps = np.stack([by_wheel[j].process_sensitivity for j in range(N_WHEELS)], axis=-1)
    # G = PS·S⁻¹, i.e. G·S = PS: solve Sᵀ·Gᵀ = PSᵀ, batched over frequency, rather than invert.
    g = np.swapaxes(np.linalg.solve(np.swapaxes(s, 1, 2), np.swapaxes(ps, 1, 2)), 1, 2)
    return MimoResponse(frequencies_hz=frequencies, plant=g, rga=relative_gain_array(g))


def relative_gain_array(g: npt.ArrayLike) -> ComplexArray:
    """Λ = G ∘ (G⁻¹)ᵀ (thesis (6.3)), for each square matrix of the stack `g` (..., n, n)."""
    matrices = np.asarray(g, dtype=np.complex128)
    inverse = np.linalg.inv(matrices)
    result: ComplexArray = matrices * np.swapaxes(inverse, -1, -2)
    return result
