"""What the editor derives from one version of a motion: its samples, each sample's class and
its whole review, for every version: a drag's previews as much as a committed edit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.motion import CONTROL_RATE_HZ, Motion
from engine.review import Review

FloatArray = npt.NDArray[np.float64]
UInt8Array = npt.NDArray[np.uint8]

FEASIBLE, CAUTION, INFEASIBLE = 0, 1, 2
"""A sample's class: the path draws them green, amber and red."""


@dataclass(frozen=True, eq=False)
class Derived:
    """Samples of one motion version and what is known about them."""

    version: int
    """The session's version of the motion these were computed for."""
    motion: Motion
    t_s: FloatArray
    """(M,) sample times at 500 Hz, s."""
    poses: FloatArray
    """(M, 6) sampled poses [x, y, z mm, roll, pitch, yaw rad]."""
    classes: UInt8Array
    """(M,) `FEASIBLE`, `CAUTION` or `INFEASIBLE` per sample."""
    review: Review
    """The whole review: classes, ghost, plots and warnings all read it."""
    received_s: float
    """`time.perf_counter()` when the edit that led here arrived: latency is measured from it."""
    preview: bool = False
    """A drag's preview, not a committed version."""

    def at(self, t_s: float) -> int:
        """The index of the sample nearest ``t_s``."""
        return int(
            np.clip(np.searchsorted(self.t_s, t_s - 0.5 / CONTROL_RATE_HZ), 0, len(self.t_s) - 1)
        )


def classes_of_review(review: Review) -> UInt8Array:
    """Red where infeasible (`Review.feasible`), amber where `Review.caution` (a saturated wheel,
    or a low margin)."""
    classes = np.zeros(review.samples, dtype=np.uint8)
    classes[review.caution] = CAUTION
    classes[~review.feasible] = INFEASIBLE
    return classes


def full(
    motion: Motion, version: int, review: Review, received_s: float, preview: bool = False
) -> Derived:
    """The derived data of a finished review (``preview``: of a drag's preview)."""
    classes = classes_of_review(review)
    return Derived(version, motion, review.t_s, review.poses, classes, review, received_s, preview)
