"""What the editor derives from one version of a motion: its samples, each sample's class, and
the review: the fast path while dragging, the full review on release."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.geometry import Geometry
from engine.motion import CONTROL_RATE_HZ, Motion
from engine.review import LOW_MARGIN_MM, Review, feasibility
from engine.workspace import Check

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
    review: Review | None
    """The full review; None on the fast path (while dragging, or until the review is done)."""
    received_s: float
    """`time.perf_counter()` when the edit that led here arrived: latency is measured from it."""

    def at(self, t_s: float) -> int:
        """The index of the sample nearest ``t_s``."""
        return int(
            np.clip(np.searchsorted(self.t_s, t_s - 0.5 / CONTROL_RATE_HZ), 0, len(self.t_s) - 1)
        )


def classes_of_check(result: Check) -> UInt8Array:
    """Red where a test fails, amber where feasible but within `LOW_MARGIN_MM` of the edge: what
    the fast path can tell without the control simulation."""
    classes = np.zeros(result.feasible.shape, dtype=np.uint8)
    classes[result.feasible & (result.margin < LOW_MARGIN_MM)] = CAUTION
    classes[~result.feasible] = INFEASIBLE
    return classes


def classes_of_review(review: Review) -> UInt8Array:
    """Red where infeasible (`Review.feasible`), amber where `Review.caution` (a saturated wheel,
    or a low margin)."""
    classes = np.zeros(review.samples, dtype=np.uint8)
    classes[review.caution] = CAUTION
    classes[~review.feasible] = INFEASIBLE
    return classes


def fast(
    motion: Motion, version: int, geometry: Geometry, received_s: float | None = None
) -> Derived:
    """The fast path: sample, IK and the six workspace tests (`engine.review.feasibility`)."""
    t, poses, result = feasibility(motion, geometry)
    received = time.perf_counter() if received_s is None else received_s
    return Derived(version, motion, t, poses, classes_of_check(result), None, received)


def full(motion: Motion, version: int, review: Review, received_s: float) -> Derived:
    """The derived data of a finished review."""
    return Derived(
        version, motion, review.t_s, review.poses, classes_of_review(review), review, received_s
    )
