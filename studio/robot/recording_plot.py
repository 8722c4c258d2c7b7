"""A recording's figure, laid out as the thesis's figure 6.1: a column per wheel, a row a signal."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display on CI machines or servers

import matplotlib.pyplot as plt
import numpy as np

from engine import control
from studio.robot.recording import Recording


def plot_recording(recording: Recording, path: Path) -> Path:
    """Write a PNG: per wheel, measured against commanded angle, their difference, the duty."""
    path.parent.mkdir(parents=True, exist_ok=True)
    t = recording.t_s
    fig, axes = plt.subplots(
        3, 6, figsize=(16, 7), sharex=True, sharey="row", layout="constrained", squeeze=False
    )
    for wheel in range(6):
        angle, error, duty = axes[0, wheel], axes[1, wheel], axes[2, wheel]
        angle.plot(t, np.degrees(recording.commanded_rad[:, wheel]), lw=1.0, label="commanded")
        angle.plot(t, np.degrees(recording.measured_rad[:, wheel]), lw=0.8, label="measured")
        error.plot(t, 1e3 * recording.tracking_error_rad[:, wheel], lw=0.8, color="#d62728")
        duty.plot(t, recording.duty_pct[:, wheel], lw=0.7, color="#2ca02c")
        saturated = recording.saturated[:, wheel]
        if saturated.any():
            duty.plot(t[saturated], recording.duty_pct[saturated, wheel], "k.", ms=2)
        angle.set_title(f"wheel {wheel}")
        duty.set_xlabel("t (s)")
        for edge in (-control.DUTY_LIMIT_PCT, control.DUTY_LIMIT_PCT):
            duty.axhline(edge, color="#d62728", lw=0.8, ls=":")
    axes[0, 0].set_ylabel("angle (deg)")
    axes[1, 0].set_ylabel("measured − commanded (mrad)")
    axes[2, 0].set_ylabel("duty (%)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"{recording.motion}: {recording.result}"
        + (f" ({recording.error})" if recording.error else "")
        + f", firmware {recording.firmware_id}"
    )
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
