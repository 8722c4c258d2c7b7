"""The retime: a motion stretched in time where its review says it asks too much of the motors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine import control
from engine.geometry import Geometry
from engine.motion import MAX_DURATION_S, Motion
from engine.review import POSITION_WARNING_MM, ROTATION_WARNING_DEG, Review, review

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Retime:
    """A motion stretched in time where it asked too much of the motors."""

    motion: Motion
    """The retimed motion: the same keyframe poses, order and interpolations."""
    review: Review
    """Its review."""
    factors: FloatArray
    """(K − 1,) how many times longer each segment became (1 where untouched)."""
    rounds: int
    """Review rounds it took."""
    original_duration_s: float
    """The duration before the retime, s."""

    @property
    def added_s(self) -> float:
        """How much longer the motion became, s."""
        return self.motion.duration_s - self.original_duration_s

    @property
    def cleared(self) -> bool:
        """No saturation, noise, speed or tracking warning is left."""
        return not self.review.warnings


RETIME_STEP = 1.25
"""Each round stretches a troubled segment at least this much more."""
RETIME_ROUNDS = 24
"""Rounds before `retime` gives up."""
RETIME_PATIENCE = 3
"""Rounds in a row without fewer warnings or troubled samples before `retime` gives up."""


def retime(
    motion: Motion,
    first: Review | None = None,
    geometry: Geometry | None = None,
    plant: str = control.DEFAULT_PLANT,
    timestamping: bool = False,
) -> Retime:
    """Stretch the segments that saturate a wheel, make one noisy, ask more than the motor's
    speed or track worse than the warning thresholds, round by round, until the warnings clear.

    A segment's new length follows from its trouble: at least `RETIME_STEP` longer, and long
    enough to bring its peak wheel speed under the motor's limit (speed scales as 1/stretch).
    Segments without trouble keep their timing, so the authored rhythm stays where it can.
    Gives up after `RETIME_PATIENCE` rounds in a row that help nothing (a `hold` step, say,
    which no stretch smooths), returning the best timing it found. ``plant`` and
    ``timestamping`` are the review's (`review`).
    """
    geometry = geometry or Geometry.default()
    current = (
        first
        if first is not None
        else review(motion, geometry, plant=plant, timestamping=timestamping)
    )
    factors = np.ones(len(motion.times_s) - 1)
    stretch, trouble = _segment_stretch(motion, current)
    best = (len(current.warnings), trouble, factors, current)
    rounds = stale = 0
    while current.warnings and rounds < RETIME_ROUNDS and stale < RETIME_PATIENCE:
        longer = factors * stretch
        if not (stretch > 1.0).any() or motion.stretched(longer).duration_s > MAX_DURATION_S:
            break
        factors = longer
        current = review(
            motion.stretched(factors),
            geometry,
            plant=plant,
            timestamping=timestamping,
            rate_hz=current.rate_hz,
        )
        rounds += 1
        stretch, trouble = _segment_stretch(motion.stretched(factors), current)
        # A step (a `hold` into another pose) troubles the same samples however long the
        # segments around it: give up after a few rounds that help nothing, keeping the best.
        if (len(current.warnings), trouble) < best[:2]:
            best, stale = (len(current.warnings), trouble, factors, current), 0
        else:
            stale += 1
    _, _, factors, current = best
    return Retime(
        motion=motion.stretched(factors),
        review=current,
        factors=factors,
        rounds=rounds,
        original_duration_s=motion.duration_s,
    )


def _segment_stretch(motion: Motion, r: Review) -> tuple[FloatArray, int]:
    """(K − 1,) the stretch each segment needs this round (1 where it is fine), and the number
    of troubled samples."""
    segment = np.clip(np.searchsorted(motion.times_s, r.t_s, side="right") - 1, 0, None)
    segment = np.minimum(segment, len(motion.times_s) - 2)
    count = len(motion.times_s) - 1
    speed = np.abs(r.wheel_speed_rad_s).max(axis=1)
    trouble = r.simulation.saturated.any(axis=1) | (speed > control.SPEED_LIMIT_RAD_S) | r.noisy
    if r.position_error_p95_mm > POSITION_WARNING_MM:
        trouble |= r.position_error_mm > POSITION_WARNING_MM
    if r.rotation_error_p95_deg > ROTATION_WARNING_DEG:
        trouble |= r.rotation_error_deg > ROTATION_WARNING_DEG
    troubled = np.bincount(segment[trouble], minlength=count) > 0
    peak = np.zeros(count)
    np.maximum.at(peak, segment, speed)
    needed = np.maximum(RETIME_STEP, 1.05 * peak / control.SPEED_LIMIT_RAD_S)
    stretch: FloatArray = np.where(troubled, needed, 1.0)
    return stretch, int(np.count_nonzero(trouble))
