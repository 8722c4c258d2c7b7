"""The thesis's estimators (§6.2) on synthetic linear systems: tfestimate's H1, coherence, RGA."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from engine.errors import IdentificationError
from engine.identification import (
    Experiment,
    experiment_response,
    mimo_response,
    relative_gain_array,
)
from engine.identification.frequency import FRAME, OVERLAP, transfer_estimate, welch_averages

FloatArray = npt.NDArray[np.float64]
RATE = 500.0
SAMPLES = 512 * 41  # 40 Welch averages


def white(seed: int, samples: int = SAMPLES) -> FloatArray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, samples)


@settings(max_examples=25, deadline=None)
@given(
    radius=st.floats(0.3, 0.9),
    angle=st.floats(0.05, 3.0),
    zero=st.floats(-0.9, 0.9),
    gain=st.floats(0.1, 10.0),
    seed=st.integers(1, 10_000),
)
def test_tfestimate_recovers_a_known_filter_driven_by_white_noise(
    radius: float, angle: float, zero: float, gain: float, seed: int
) -> None:
    poles = radius * np.exp(1j * np.array([angle, -angle]))
    b, a = gain * np.poly([zero]), np.real(np.poly(poles))
    d = white(seed)
    y = signal.lfilter(b, a, d)
    f, h, coherence = transfer_estimate(d, y[:, np.newaxis], RATE)
    _, exact = signal.freqz(b, a, worN=f, fs=RATE)
    # A noise-free linear system: coherence 1 and H1 = H, but for the window's leakage of an
    # impulse response that is not all inside a frame (the poles decay within 50 samples),
    # which matters only against the response's peak (near a zero it is all there is). The
    # first bin (0.49 Hz) also shares the window's main lobe with the frame means that Welch
    # removes (a strong low-frequency response: up to 2 % of the peak there).
    error = np.abs(h[:, 0] - exact) / np.abs(exact).max()
    assert np.median(error) < 1e-3 and np.max(error[1:]) < 0.02 and error[0] < 0.05
    assert np.median(coherence) > 0.999


def test_output_noise_lowers_the_coherence_but_does_not_bias_h1() -> None:
    b, a = signal.butter(2, 40.0, fs=RATE)
    samples = 512 * 161  # 160 averages
    d = white(1, samples)
    clean = signal.lfilter(b, a, d)
    noise = 0.2 * np.random.default_rng(2).standard_normal(samples)
    f, h, coherence = transfer_estimate(d, (clean + noise)[:, np.newaxis], RATE)
    _, exact = signal.freqz(b, a, worN=f, fs=RATE)
    passband = f < 20.0
    # No bias: the error averages out over the band, to well under one bin's random error
    # √(1 − γ²)/(γ·√(2K)), which its typical size matches.
    error = h[passband, 0] / exact[passband] - 1
    averages = welch_averages(samples)
    spread = np.sqrt((1 - coherence[passband, 0]) / (2 * averages * coherence[passband, 0]))
    assert abs(np.mean(error)) < 0.5 * np.mean(spread)
    assert 0.5 < np.mean(np.abs(error)) / np.mean(spread) < 2
    # γ² = SNR/(1 + SNR): the noise's density is 2σ²/f_s, the signal's |H|²·2σ_d²/f_s.
    snr = np.abs(exact[passband]) ** 2 * (1 / 3) / 0.2**2
    np.testing.assert_allclose(coherence[passband, 0], snr / (1 + snr), atol=0.05)


def test_the_coherence_is_scipys() -> None:
    d = white(3)
    y = signal.lfilter([0.2, 0.1], [1.0, -0.7], d) + 0.1 * white(4)
    f, _, coherence = transfer_estimate(d, y[:, np.newaxis], RATE)
    f_scipy, expected = signal.coherence(
        d, y, fs=RATE, window="hann", nperseg=FRAME, noverlap=OVERLAP
    )
    np.testing.assert_allclose(f, f_scipy[1:])
    np.testing.assert_allclose(coherence[:, 0], expected[1:], rtol=1e-10)


def closed_loop_experiments(mixing: FloatArray, kp: FloatArray, samples: int) -> list[Experiment]:
    """Figure 6.3 on a coupled linear plant y = M·w, w_i = 0.1/(z − 0.9)·u_i, with a diagonal
    controller u = d·e_j − K·y that is not a multiple of I: the case where the order of
    PS and S⁻¹ matters."""
    experiments = []
    for j in range(6):
        d = 10 * white(10 + j, samples)
        w = np.zeros(6)
        errors, inputs = np.zeros((samples, 6)), np.zeros((samples, 6))
        for k in range(samples):
            y = mixing @ w
            u = -kp * y
            u[j] += d[k]
            errors[k], inputs[k] = -y, u
            w = 0.9 * w + 0.1 * u
        experiments.append(Experiment(j, 1.0, d, errors, inputs))
    return experiments


def test_g_is_ps_times_the_inverse_of_s_for_column_vectors() -> None:
    rng = np.random.default_rng(7)
    mixing = np.eye(6) + 0.3 * rng.uniform(-1, 1, (6, 6))
    kp = np.array([0.2, 0.5, 0.8, 1.1, 1.4, 1.7])
    responses = [experiment_response(e) for e in closed_loop_experiments(mixing, kp, 512 * 21)]
    mimo = mimo_response(responses[::-1])  # any order of experiments
    z = np.exp(2j * np.pi * mimo.frequencies_hz / RATE)
    exact = mixing[np.newaxis] * (0.1 / (z - 0.9))[:, np.newaxis, np.newaxis]
    low = mimo.frequencies_hz < 50
    peak = np.abs(exact[low]).max(axis=(1, 2))[:, np.newaxis, np.newaxis]
    error = np.abs(mimo.plant[low] - exact[low]) / peak
    assert np.median(error) < 0.005 and error.max() < 0.05
    # The thesis's order, S⁻¹·PS, is another matrix when K is not a multiple of I.
    s = np.stack([r.sensitivity for r in responses], axis=-1)
    ps = np.stack([r.process_sensitivity for r in responses], axis=-1)
    other = np.linalg.solve(s, ps)
    wrong = np.abs(other[low] - exact[low]) / peak
    assert wrong.max() > 0.2 and np.median(wrong) > 10 * np.median(error)
    np.testing.assert_allclose(mimo.rga, relative_gain_array(mimo.plant))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 6))
def test_the_rga_s_rows_and_columns_sum_to_one_and_it_ignores_scaling(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(3, n, n)) + 1j * rng.normal(size=(3, n, n)) + 3 * np.eye(n)
    rga = relative_gain_array(g)
    np.testing.assert_allclose(rga.sum(axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(rga.sum(axis=2), 1.0, atol=1e-9)
    left, right = np.diag(rng.uniform(0.5, 2, n)), np.diag(rng.uniform(0.5, 2, n))
    np.testing.assert_allclose(relative_gain_array(left @ g @ right), rga, atol=1e-9)


def test_the_rga_of_two_by_two_and_of_a_diagonal_matrix() -> None:
    g = np.array([[2.0, 0.5], [0.4, 1.0]])
    lam = 1 / (1 - g[0, 1] * g[1, 0] / (g[0, 0] * g[1, 1]))
    np.testing.assert_allclose(relative_gain_array(g), [[lam, 1 - lam], [1 - lam, lam]])
    np.testing.assert_allclose(relative_gain_array(np.diag([1.0, 2.0, 3.0])), np.eye(3))


def test_a_wheel_that_never_moves_has_zero_coherence_and_the_six_by_six_needs_six() -> None:
    d = white(1, 4096)
    u = np.zeros((4096, 6))
    u[:, 0] = d
    response = experiment_response(Experiment(0, 15.0, d, np.zeros((4096, 6)), u))
    assert np.all(response.coherence_input[:, 1:] == 0) and np.all(response.coherence_output == 0)
    assert response.averages == welch_averages(4096) == 7
    with pytest.raises(IdentificationError, match="needs one on each of wheels 0–5"):
        mimo_response([response])
    with pytest.raises(IdentificationError, match="samples = 100: must be >= 1024"):
        experiment_response(Experiment(0, 15.0, d[:100], np.zeros((100, 6)), u[:100]))
    with pytest.raises(IdentificationError, match=r"error_rad has shape \(4096, 5\)"):
        experiment_response(Experiment(0, 15.0, d, np.zeros((4096, 5)), u))
