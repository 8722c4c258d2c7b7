"""`WheelProblem`: the least squares behind `fit_wheel`, and its search over ρ and the dead band.

For a resonance factor ρ and a dead-band threshold t, the model's angle is θ = θ₀(1 + ψ) + g·φ
(`engine.identification.model`): linear in g. The fit does not take it over the whole record,
though, but over two-second segments, each with an offset of its own. Over the whole record a
single sample that the threshold classes wrongly (the drive moved it, the model holds it, or the
reverse) leaves a step in the modelled angle that never goes away on an integrating wheel, and
the fit bends g and ρ to hide the steps: each threshold then has its own narrow valley in ρ,
a few per cent apart, and a search lands in the wrong one. Within segments the step is absorbed
by the next segment's offset once the drive's resonance has rung out (ζ = 0.35 at 35 rad/s: a
decay time of 0.08 s, a 25th of a segment); every threshold's valley is then at the true ρ,
the wrong thresholds simply cost more, and ρ and t can be searched one after the other. What
it costs: one offset every 2 s, and the slow part of the angle's motion, which only g shapes;
over 120 random wheels (19 averages each) the largest error in g grew from 0.3 % to 0.6 %,
and the wrong valleys (up to 8 % in g) were gone. One-second segments cost a little more
(1.0 %), four-second ones no less (0.6 %).

The offsets also take θ₀'s constant part; ψ (the identified plant's relaxation from a start at
rest away from 0) stays a regressor of its own. The search:

1. ρ on a log grid (`POLE_SCALE_GRID` points over `POLE_SCALE_SEARCH`) at the data's bound on
   db, then Brent's method on log ρ between the best point's neighbours;
2. every duty level within `DEAD_BAND_REFINE_PCT` below the bound scored at that ρ (a db
   anywhere between two neighbouring levels holds the same samples), all in one pass;
3. if the best threshold moved, ρ again by Brent around the last, and step 2, until it stays.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy import optimize

from engine.errors import IdentificationError
from engine.identification.model import (
    angle_regressor,
    free_increments,
    held_mask,
    increment_filter,
)

FloatArray = npt.NDArray[np.float64]

SEGMENT_S = 2.0
"""Length of the segments that each get their own offset (module docstring)."""
POLE_SCALE_SEARCH = (0.4, 2.5)
"""The resonance factors searched: beyond random_robot's ±30 %, a worn or odd drive."""
POLE_SCALE_GRID = 17
"""Log-spaced grid points over `POLE_SCALE_SEARCH` (12 % apart) that bracket the minimum."""
DEAD_BAND_REFINE_PCT = 2.0
"""How far below the data's bound the thresholds are scored: the bound is rarely one level
above db, but a wheel that seldom crosses a count at small duties leaves it higher."""
CHUNK = 32
"""Thresholds scored in one pass: (M, 32) arrays, 8 MB each at 30,720 samples."""
REFINE_ROUNDS = 4
"""Rounds of rescoring the thresholds, each then searching ρ again, at most."""


class WheelProblem:
    """One wheel's measured duty and angle, and the segmented least squares on them."""

    def __init__(self, name: str, rate_hz: float, duty: FloatArray, angle: FloatArray) -> None:
        self.name, self.rate_hz, self.duty, self.angle = name, rate_hz, duty, angle
        length = max(1, round(SEGMENT_S * rate_hz))
        self.starts = np.arange(0, duty.size, length)
        self.counts = np.diff(np.append(self.starts, duty.size))
        self.centred_angle = self.centred(angle[:, np.newaxis])[:, 0]

    def centred(self, columns: FloatArray) -> FloatArray:
        """Each column (M, K) less its mean over each segment."""
        means = np.add.reduceat(columns, self.starts, axis=0) / self.counts[:, np.newaxis]
        result: FloatArray = columns - np.repeat(means, self.counts, axis=0)
        return result

    def solve(self, pole_scale: float, thresholds: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The SSE and g (each (K,)) of the best segmented fit at ρ for each threshold (K,)."""
        masks = held_mask(self.duty[:, np.newaxis], thresholds[np.newaxis, :])
        b, a = increment_filter(self.name, pole_scale, self.rate_hz)
        phi = self.centred(angle_regressor(b, a, self.duty, masks))
        y = self.centred_angle[:, np.newaxis]
        free = free_increments(self.name, pole_scale, self.rate_hz, self.duty.size)
        s_pp = np.sum(phi * phi, axis=0)
        if np.any(s_pp <= 0.0):
            raise IdentificationError(
                f"the wheel's modelled motion is zero at pole_scale = {pole_scale:.4g}: the"
                " dead band holds every sample"
            )
        s_py = np.sum(phi * y, axis=0)
        if not free.any():
            gain = s_py / s_pp
            residual = y - gain * phi
        else:
            # The identified plant's relaxation from θ₀: a second regressor, 2×2 normal equations
            # for every column at once.
            psi = self.centred(angle_regressor(np.ones(1), np.ones(1), free, masks))
            s_ss, s_sp, s_sy = (np.sum(psi * v, axis=0) for v in (psi, phi, y))
            det = s_ss * s_pp - s_sp**2
            det = np.where(det > 0.0, det, np.inf)  # ψ ≈ 0: the relaxation takes no part
            relax = np.where(np.isfinite(det), (s_pp * s_sy - s_sp * s_py) / det, 0.0)
            gain = np.where(np.isfinite(det), (s_ss * s_py - s_sp * s_sy) / det, s_py / s_pp)
            residual = y - gain * phi - relax * psi
        return np.sum(residual * residual, axis=0), gain

    def sse(self, log_scale: float, threshold: float) -> float:
        return float(self.solve(math.exp(log_scale), np.array([threshold]))[0][0])

    def search(self, window: FloatArray) -> tuple[float, float]:
        """(ρ, threshold) of least SSE, thresholds among `window` (duty levels ascending, the
        data's bound last): the module docstring's steps."""
        bound = float(window[-1])
        lo, hi = (math.log(v) for v in POLE_SCALE_SEARCH)
        grid = np.linspace(lo, hi, POLE_SCALE_GRID)
        step = float(grid[1] - grid[0])
        best = int(np.argmin([self.sse(float(x), bound) for x in grid]))
        if best in (0, grid.size - 1):
            raise IdentificationError(
                f"pole_scale: the best fit lies at the search's edge {math.exp(grid[best]):.3g}"
                f" (searched {POLE_SCALE_SEARCH[0]:g}–{POLE_SCALE_SEARCH[1]:g}): is the plant"
                " model right?"
            )
        log_rho = self.brent(bound, float(grid[best]), step)
        threshold = bound
        for _ in range(REFINE_ROUNDS):
            scored = self.scores(math.exp(log_rho), window)
            chosen = float(window[int(np.argmin(scored))])
            if chosen == threshold:
                break
            threshold = chosen
            log_rho = self.brent(threshold, log_rho, step / 4)
        return math.exp(log_rho), threshold

    def scores(self, pole_scale: float, thresholds: FloatArray) -> FloatArray:
        """The SSE of each threshold at ρ, `CHUNK` columns of (M, K) arrays at a time."""
        pieces = -(-thresholds.size // CHUNK)
        return np.concatenate(
            [self.solve(pole_scale, part)[0] for part in np.array_split(thresholds, pieces)]
        )

    def brent(self, threshold: float, centre: float, half_width: float) -> float:
        """log ρ of least SSE at `threshold` within `half_width` of `centre` (log ρ)."""
        lo, hi = (math.log(v) for v in POLE_SCALE_SEARCH)
        result = optimize.minimize_scalar(
            lambda x: self.sse(float(x), threshold),
            bounds=(max(centre - half_width, lo), min(centre + half_width, hi)),
            method="bounded",
            options={"xatol": 1e-5},
        )
        return float(result.x)
