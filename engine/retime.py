"""The retime: a motion slowed down, phrase by phrase, where its review says it asks too much.

`retime` stretches whole phrases (by default: each run of moving segments between holds) by one
factor, so that the authored rhythm stays, and compares the result with the original: a
`Retime` says whether it is `better` (defined in `is_better`) and only ever recommends a
better motion, the original otherwise. docs/review.md, "The retime".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from engine import control
from engine.duty_noise import NOISE_WARNING_PCT
from engine.geometry import Geometry
from engine.motion import MAX_DURATION_S, Motion
from engine.review import (
    POSITION_WARNING_MM,
    ROTATION_WARNING_DEG,
    SATURATION_WARNING,
    Review,
    review,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

Rhythm = Literal["phrase", "motion", "segment"]
"""What shares one factor: ``phrase`` (the default) each run of moving segments between holds
(segments in which the head stays still, `hold` ones or a rest between two keyframes of the
same pose: those keep their length); ``motion`` every segment, holds included;
``segment`` each troubled segment its own (this changes the rhythm: only when asked)."""


@dataclass(frozen=True)
class Figure:
    """One figure that `is_better` compares, with its warning threshold."""

    name: str
    unit: str
    digits: int
    threshold: float
    """At or below it a figure earns no warning: it counts as at the threshold."""
    value: Callable[[Review], float]

    def of(self, r: Review) -> float:
        value = self.value(r)
        return value if math.isfinite(value) else math.inf  # nothing could be simulated

    def shown(self, value: float) -> str:
        """``value`` for a person: "48.4 %", "6.57 mm", "2.72°", "320"."""
        unit = self.unit if self.unit in ("", "°") else f" {self.unit}"
        return f"{value:.{self.digits}f}{unit}"

    def level(self, r: Review) -> float:
        """The figure as `is_better` compares it: never below its threshold."""
        return max(self.of(r), self.threshold)


FIGURES = (
    Figure("infeasible samples", "", 0, 0.0, lambda r: float(_infeasible(r))),
    Figure(
        "saturation",
        "%",
        1,
        100 * SATURATION_WARNING,
        lambda r: 100 * float(r.saturation_fraction.max()),
    ),
    Figure("position error p95", "mm", 2, POSITION_WARNING_MM, lambda r: r.position_error_p95_mm),
    Figure("rotation error p95", "°", 2, ROTATION_WARNING_DEG, lambda r: r.rotation_error_p95_deg),
    Figure("duty noise", "%", 1, NOISE_WARNING_PCT, lambda r: r.noise_peak_pct),
    Figure(
        "peak wheel speed",
        "rad/s",
        1,
        control.SPEED_LIMIT_RAD_S,
        lambda r: r.peak_wheel_speed_rad_s,
    ),
)
"""What a retime must not make worse, each with the threshold of its warning (docs/review.md)."""


@dataclass(frozen=True)
class Change:
    """One figure before and after a retime."""

    figure: Figure
    before: float
    after: float
    worse: bool
    """Its level (`Figure.level`) rose."""
    better: bool
    """Its level fell."""

    @property
    def text(self) -> str:
        """In words: "saturation 35.8 → 48.4 %"."""
        f = self.figure
        return f"{f.name} {self.before:.{f.digits}f} → {f.shown(self.after)}"


def changes(before: Review, after: Review) -> tuple[Change, ...]:
    """Every figure of `FIGURES` before and after."""
    return tuple(
        Change(
            f,
            f.of(before),
            f.of(after),
            f.level(after) > f.level(before),
            f.level(after) < f.level(before),
        )
        for f in FIGURES
    )


def is_better(before: Review, after: Review) -> bool:
    """Whether ``after`` is better than ``before``: no figure of `FIGURES` got worse, and one
    improved.

    The figures: the number of infeasible samples, the worst wheel's saturated share, the
    position and rotation error p95, the loudest window's duty noise and the peak wheel speed.
    Each is compared at its level, the figure itself or its warning threshold, whichever is
    higher (`Figure.level`): below its threshold a figure earns no warning, so 0.3 → 0.6 mm
    of p95 error is no change, while 1.2 → 1.3 mm is worse. A figure that could not be
    computed (no sample simulated) counts as infinite. So a better motion has no more
    infeasible samples and no figure above its threshold that rose, and at least one that
    fell: fewer infeasible samples, or a figure above its threshold that came down.
    """
    found = changes(before, after)
    return not any(c.worse for c in found) and any(c.better for c in found)


@dataclass(frozen=True)
class Retime:
    """A retime's recommendation, and the best timing it tried with its figures."""

    motion: Motion
    """The recommended motion: the retimed one when it is `better`, else the original."""
    review: Review
    """Its review."""
    factors: FloatArray
    """(K − 1,) how many times longer each segment became in `motion` (all 1 when the
    original is recommended)."""
    rounds: int
    """Review rounds it took."""
    original_duration_s: float
    """The duration before the retime, s."""
    before: Review
    """The original motion's review."""
    attempt: Motion
    """The best timing tried, better or not (the original when nothing was tried)."""
    attempt_review: Review
    """Its review."""
    attempt_factors: FloatArray
    """(K − 1,) its factors."""
    better: bool
    """`is_better(before, attempt_review)`: the attempt is recommended."""

    @property
    def added_s(self) -> float:
        """How much longer the recommended motion became, s (0 when it is the original)."""
        return self.motion.duration_s - self.original_duration_s

    @property
    def cleared(self) -> bool:
        """The recommended motion has no saturation, noise, speed or tracking warning left."""
        return not self.review.warnings

    @property
    def changes(self) -> tuple[Change, ...]:
        """The figures before and after the attempt."""
        return changes(self.before, self.attempt_review)

    @property
    def worse(self) -> tuple[Change, ...]:
        """The figures the attempt made worse: why it is not recommended."""
        return tuple(c for c in self.changes if c.worse)


RETIME_STEP = 1.25
"""Each round stretches a troubled phrase at least this much more."""
RETIME_ROUNDS = 24
"""Rounds before `retime` gives up."""
RETIME_PATIENCE = 3
"""Rounds in a row that reduce neither the warnings nor the share of troubled samples below
the earlier rounds' (or that add infeasible samples) before `retime` gives up."""


def retime(
    motion: Motion,
    first: Review | None = None,
    geometry: Geometry | None = None,
    plant: str = control.DEFAULT_PLANT,
    timestamping: bool = False,
    rhythm: Rhythm = "phrase",
    robot: control.RobotModel | None = None,
) -> Retime:
    """Slow down the phrases that saturate a wheel, make one noisy, ask more than the motor's
    speed or track worse than the warning thresholds, round by round, until the warnings clear;
    recommend the result only where it `is_better` than ``motion``.

    Each round a troubled phrase (`Rhythm`: by default a run of moving segments between holds)
    becomes longer by one factor for all its segments, so that the ratio of their durations,
    the rhythm, stays: at least `RETIME_STEP`, and enough to bring its fastest wheel under the
    motor's limit (speed scales as 1/stretch). Phrases without trouble, and holds, keep their
    timing. Gives up after `RETIME_PATIENCE` rounds in a row that reduce neither the warnings
    nor the share of troubled samples (a `hold` step, say, which no stretch smooths), or before
    the motion would pass 600 s. Of the timings tried the best is the attempt: better than the
    original first, then the fewest warnings, the smallest share of troubled samples, the
    shortest. It is recommended (`Retime.motion`) only if it is better. ``first`` is
    ``motion``'s review if known; ``plant``, ``timestamping``, ``robot``: the review's.
    """
    groups = phrases(motion, rhythm)
    geometry = geometry or Geometry.default()
    before = (
        first
        if first is not None
        else review(motion, geometry, plant=plant, timestamping=timestamping, robot=robot)
    )
    durations = np.diff(motion.times_s)
    factors = np.ones_like(durations)
    current = before
    stretch, trouble = _segment_stretch(motion, current)
    best = (_rank(before, current, trouble), factors, current)
    progress: tuple[int, int, float] | None = None
    rounds = stale = 0
    while current.warnings and rounds < RETIME_ROUNDS and stale < RETIME_PATIENCE:
        step = _per_phrase(stretch, groups)
        longer = factors * step
        if not (step > 1.0).any() or float(longer @ durations) > MAX_DURATION_S:
            break
        factors = longer
        current = review(
            motion.stretched(factors),
            geometry,
            plant=plant,
            timestamping=timestamping,
            rate_hz=current.rate_hz,
            robot=robot,
        )
        rounds += 1
        stretch, trouble = _segment_stretch(motion.stretched(factors), current)
        rank = _rank(before, current, trouble)
        if rank < best[0]:
            best = (rank, factors, current)
        # Patience counts rounds that do not beat the earlier attempts (not the original: a
        # first stretch can saturate a larger share before a longer one clears it), with no
        # more infeasible samples (a stretch only lengthens what lies outside the workspace).
        step_key = (_infeasible(current), *rank[1:3])
        if progress is None or step_key < progress:
            progress, stale = step_key, 0
        else:
            stale += 1
    rank, tried, tried_review = best
    not_better = rank[0]
    ones = np.ones_like(tried)
    return Retime(
        motion=motion if not_better else motion.stretched(tried),
        review=before if not_better else tried_review,
        factors=ones if not_better else tried,
        rounds=rounds,
        original_duration_s=motion.duration_s,
        before=before,
        attempt=motion.stretched(tried),
        attempt_review=tried_review,
        attempt_factors=tried,
        better=not not_better,
    )


def phrases(motion: Motion, rhythm: Rhythm = "phrase") -> tuple[npt.NDArray[np.intp], ...]:
    """The segments that share a factor under ``rhythm``, each group as segment indices."""
    count = len(motion.times_s) - 1
    if rhythm == "motion":
        return (np.arange(count),)
    if rhythm == "segment":
        return tuple(np.array([i]) for i in range(count))
    if rhythm != "phrase":
        raise ValueError(f"rhythm = {rhythm!r} must be 'phrase', 'motion' or 'segment'")
    moving = ~_holds(motion)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], moving.astype(np.int8), [0]))))
    return tuple(np.arange(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True))


HOLD_PROBES = 16
"""Points inside each segment at which `_holds` looks whether the head moves."""


def _holds(motion: Motion) -> BoolArray:
    """(K − 1,) the segments in which the head stays still: a `hold`, or a segment between two
    keyframes of the same pose that does not move in between (one of a cubic spline does).
    Looked at, not inferred from the interpolation's name: at `HOLD_PROBES` points inside."""
    start, end = motion.times_s[:-1], motion.times_s[1:]
    fractions = np.arange(1, HOLD_PROBES + 1) / (HOLD_PROBES + 1)
    t = start[:, None] + (end - start)[:, None] * fractions[None, :]
    poses = motion.at_time(t.ravel()).reshape(len(start), HOLD_PROBES, 6)
    held: BoolArray = np.all(np.abs(poses - motion.poses[:-1, None, :]) <= 1e-12, axis=(1, 2))
    return held


def _infeasible(r: Review) -> int:
    return int(np.count_nonzero(~r.feasible))


def _per_phrase(stretch: FloatArray, groups: tuple[npt.NDArray[np.intp], ...]) -> FloatArray:
    """(K − 1,) each group's largest stretch for all its segments; 1 outside every group."""
    out = np.ones_like(stretch)
    for group in groups:
        if group.size:
            out[group] = stretch[group].max()
    return out


def _rank(before: Review, r: Review, trouble: int) -> tuple[bool, int, float, float]:
    """How a timing ranks among those tried, lowest best: better than the original first,
    then fewer warnings, a smaller share of troubled samples, a shorter motion."""
    return (not is_better(before, r), len(r.warnings), trouble / r.samples, r.duration_s)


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
