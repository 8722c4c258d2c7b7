"""`Experiment`: one identification experiment's signals, as the robot recorded them at 500 Hz."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Experiment:
    """Thesis figure 6.3 for one wheel: every reference 0, a proportional controller on each
    wheel, noise injected after the controller on wheel `wheel` only; every sample recorded.

    Rows are control samples 1/`rate_hz` apart; columns of (M, 6) arrays are wheels 0–5.
    """

    wheel: int
    """The wheel the noise is injected on, 0–5."""
    kp_pct_per_rad: float
    """The proportional controller's gain (thesis: 15)."""
    noise_pct: FloatArray
    """(M,) the injected noise n, duty %."""
    error_rad: FloatArray
    """(M, 6) the error e = 0 − measured count of every wheel, rad."""
    input_pct: FloatArray
    """(M, 6) the plant input u = saturate(kp·e + n) of every wheel, duty %."""
    rate_hz: float = 500.0
    """Control rate."""
