"""An identification's figures: Bode plots per wheel and of all six (thesis figure 6.4), the RGA."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on CI machines or servers

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from engine.identification import Identification, WheelIdentification
from engine.identification.model import discrete_response
from engine.identification.quality import model_plant_estimate

ComplexArray = npt.NDArray[np.complex128]

COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
"""One colour a wheel, the same in every figure."""


def _db(values: ComplexArray) -> npt.NDArray[np.float64]:
    result: npt.NDArray[np.float64] = 20.0 * np.log10(np.abs(values))
    return result


def _phase_deg(values: ComplexArray) -> npt.NDArray[np.float64]:
    result: npt.NDArray[np.float64] = np.degrees(np.unwrap(np.angle(values)))
    return result


def plot_identification(identification: Identification, directory: Path) -> list[Path]:
    """Write the PNGs into `directory`: `wheel_<j>.png` for each identified wheel, `wheels.png`
    (every identified wheel in one Bode plot), and `rga.png` when all six were identified.
    Returns their paths in that order."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = [
        _plot_wheel(item, directory / f"wheel_{item.wheel}.png") for item in identification.wheels
    ]
    paths.append(_plot_wheels(identification, directory / "wheels.png"))
    if identification.mimo is not None:
        paths.append(_plot_rga(identification, directory / "rga.png"))
    return paths


def _plot_wheel(item: WheelIdentification, path: Path) -> Path:
    """One wheel: measured G_jj against the fitted model, magnitude, phase and coherence."""
    fit, response = item.fit, item.response
    f = response.frequencies_hz
    linear = discrete_response(fit.plant, fit.gain, fit.pole_scale, f, response.rate_hz)
    as_measured = model_plant_estimate(
        item.experiment, fit.plant, fit.gain, fit.pole_scale, fit.dead_band_pct, fit.offset_rad
    )
    fig, (mag, phase, coherence) = plt.subplots(
        3, 1, figsize=(8, 9), sharex=True, height_ratios=(3, 3, 2)
    )
    colour = COLOURS[fit.wheel]
    mag.semilogx(f, _db(response.plant), color=colour, lw=1.0, label="measured G = PS/S")
    mag.semilogx(f, _db(linear), "k-", lw=1.0, label="fitted g·P_ρ (sampled)")
    mag.semilogx(f, _db(as_measured), "k--", lw=0.8, label="fitted model, as measured")
    phase.semilogx(f, _phase_deg(response.plant), color=colour, lw=1.0)
    phase.semilogx(f, _phase_deg(linear), "k-", lw=1.0)
    phase.semilogx(f, _phase_deg(as_measured), "k--", lw=0.8)
    coherence.semilogx(f, response.coherence, color=colour, lw=1.0, label="γ² of G")
    coherence.axhline(fit.coherence_threshold, color="#888888", lw=0.8, ls=":")
    if fit.trusted_band_hz is not None:
        for axis in (mag, phase, coherence):
            axis.axvspan(*fit.trusted_band_hz, color="#2ca02c", alpha=0.08, lw=0)
    mag.set_ylabel("|G| (dB rad/%)")
    phase.set_ylabel("phase (deg)")
    coherence.set_ylabel("coherence")
    coherence.set_ylim(0.0, 1.02)
    coherence.set_xlabel("frequency (Hz)")
    mag.legend(fontsize=8)
    for axis in (mag, phase, coherence):
        axis.grid(True, which="both", lw=0.3)
    band = (
        "none" if fit.trusted_band_hz is None else "{:.2g}–{:.3g} Hz".format(*fit.trusted_band_hz)
    )
    mag.set_title(
        f"wheel {fit.wheel}: g = {fit.gain:.3f}, ρ = {fit.pole_scale:.3f},"
        f" db = {fit.dead_band_pct:.2f} %, NRMSE {fit.nrmse:.3f}, trusted {band}"
    )
    # Fixed margins: the constrained layout measures every log axis's ticks, half the time.
    fig.subplots_adjust(left=0.11, right=0.97, top=0.94, bottom=0.07, hspace=0.12)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_wheels(identification: Identification, path: Path) -> Path:
    """Every identified wheel's measured G_jj in one Bode plot (thesis figure 6.4), with the
    nominal plant's for reference."""
    fig, (mag, phase) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    f = identification.wheels[0].response.frequencies_hz
    rate = identification.wheels[0].response.rate_hz
    nominal = discrete_response(identification.plant, 1.0, 1.0, f, rate)
    for item in identification.wheels:
        g = item.response.plant
        colour = COLOURS[item.wheel]
        mag.semilogx(item.response.frequencies_hz, _db(g), color=colour, lw=0.9,
                     label=f"wheel {item.wheel}")  # fmt: skip
        phase.semilogx(item.response.frequencies_hz, _phase_deg(g), color=colour, lw=0.9)
    mag.semilogx(f, _db(nominal), "k--", lw=1.0, label=f"nominal ({identification.plant})")
    phase.semilogx(f, _phase_deg(nominal), "k--", lw=1.0)
    return _saved(fig, mag, phase, "|G| (dB rad/%)", "the wheels' frequency responses, G = PS/S",
                  2, path)  # fmt: skip


def _plot_rga(identification: Identification, path: Path) -> Path:
    """The RGA's diagonal Λ_ii(f), magnitude and phase: 1 where the wheels are decoupled."""
    mimo = identification.mimo
    assert mimo is not None
    fig, (mag, phase) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i in range(mimo.rga.shape[1]):
        diagonal = mimo.rga[:, i, i]
        mag.semilogx(mimo.frequencies_hz, np.abs(diagonal), color=COLOURS[i], lw=0.9,
                     label=f"Λ_{i}{i}")  # fmt: skip
        phase.semilogx(mimo.frequencies_hz, np.degrees(np.angle(diagonal)), color=COLOURS[i],
                       lw=0.9)  # fmt: skip
    mag.axhline(1.0, color="k", lw=0.8, ls=":")
    # At least ±10 % and ±10°: a decoupled robot's Λ_ii is 1 to rounding, not worth a zoom.
    diagonals = np.diagonal(mimo.rga, axis1=1, axis2=2)
    mag.set_ylim(
        min(0.9, float(np.min(np.abs(diagonals)))), max(1.1, float(np.max(np.abs(diagonals))))
    )
    angles = np.degrees(np.angle(diagonals))
    phase.set_ylim(min(-10.0, float(np.min(angles))), max(10.0, float(np.max(angles))))
    return _saved(fig, mag, phase, "|Λ_ii|", "RGA diagonal, Λ = G ∘ (G⁻¹)ᵀ (thesis 6.3)", 3, path)


def _saved(fig: Any, mag: Any, phase: Any, ylabel: str, title: str, ncols: int, path: Path) -> Path:
    """A magnitude-over-phase figure labelled, gridded and written to `path`."""
    mag.set_ylabel(ylabel)
    phase.set_ylabel("phase (deg)")
    phase.set_xlabel("frequency (Hz)")
    mag.legend(fontsize=8, ncols=ncols)
    for axis in (mag, phase):
        axis.grid(True, which="both", lw=0.3)
    mag.set_title(title)
    # Fixed margins: the constrained layout measures every log axis's ticks, half the time.
    fig.subplots_adjust(left=0.11, right=0.97, top=0.94, bottom=0.07, hspace=0.12)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
