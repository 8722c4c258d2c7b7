"""The retime keeps the rhythm (one factor a phrase) and never recommends a worse motion: on the
library's motions, sped-up and deliberately saturating ones, and ones a retime cannot fix."""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import cache, partial
from pathlib import Path

import numpy as np
import pytest

from engine import Geometry
from engine.motion import Interpolation, Motion
from engine.retime import FIGURES, Retime, is_better, phrases, retime
from engine.review import Review, review

LIBRARY = Path(__file__).resolve().parents[2] / "trajectories"
NAMES = sorted(p.stem for p in LIBRARY.glob("*.json"))


def library(name: str) -> Motion:
    """The library's ``name``, read by the engine's own reader of the file's JSON."""
    return Motion.from_dict(json.loads((LIBRARY / f"{name}.json").read_text(encoding="utf-8")))


def too_high(name: str, k: int) -> Motion:
    """``name`` with keyframe ``k`` 15 mm higher: out of the workspace, and it saturates."""
    motion = library(name)
    poses = motion.poses.copy()
    poses[k, 2] += 15.0
    return Motion.create(name, motion.times_s, poses, motion.interpolations)


def with_a_rest() -> Motion:
    """A quick nod, a 0.5 s rest (the same pose twice), a quick shake: two phrases."""
    nod = [[0, 0, 0, 0, 0, 0], [0, 0.5, 1, 12, 0, 0], [0, 0, 0, 0, 0, 0]]
    shake = [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, -15], [0, 0, 0, 0, 0, 15], [0, 0, 0, 0, 0, 0]]
    poses = np.array([*nod, *shake], dtype=float)
    poses[:, 3:] = np.radians(poses[:, 3:])
    times = [0.0, 0.25, 0.5, 1.0, 1.15, 1.45, 1.6]
    return Motion.create("rest", times, poses, ["minimum-jerk"] * len(times))


def sped_up(name: str, factor: float) -> Motion:
    return library(name).stretched(factor)


MOTIONS: dict[str, Callable[[], Motion]] = {
    **{name: partial(library, name) for name in NAMES},
    **{f"{name} ×0.35": partial(sped_up, name, 0.35) for name in NAMES},
    "nod-yes ×0.5": partial(sped_up, "nod-yes", 0.5),
    "xy-circle ×0.3": partial(sped_up, "xy-circle", 0.3),
    "nod-yes, keyframe 2 too high": partial(too_high, "nod-yes", 2),
    "shake-no, keyframe 3 too high": partial(too_high, "shake-no", 3),
    "a rest between two quick phrases": with_a_rest,
}
"""The library as it is (nothing to retime), sped up until it saturates, out of the
workspace (a retime makes those worse), and two phrases with a rest between them."""


@cache
def retimed(key: str) -> tuple[Motion, Review, Retime]:
    motion = MOTIONS[key]()
    first = review(motion, Geometry.default())
    return motion, first, retime(motion, first)


@pytest.mark.parametrize("key", sorted(MOTIONS))
def test_the_recommended_motion_is_never_worse(key: str) -> None:
    motion, before, done = retimed(key)
    assert done.before is before
    if done.better:
        assert is_better(before, done.review)
        np.testing.assert_array_equal(done.motion.poses, motion.poses)
        assert done.motion.interpolations == motion.interpolations
    else:
        # The original is recommended, untouched.
        assert done.motion.sha256() == motion.sha256() and done.review is before
        assert done.added_s == 0.0 and np.all(done.factors == 1.0)
    # Reviewed afresh, no figure is above its threshold by more than before.
    again = review(done.motion)
    for figure in FIGURES:
        assert figure.level(again) <= figure.level(before), figure.name


@pytest.mark.parametrize("key", sorted(MOTIONS))
def test_one_factor_a_phrase_keeps_the_ratio_of_any_two_segments(key: str) -> None:
    motion, _, done = retimed(key)
    original = np.diff(motion.times_s)
    for attempt in (done.motion, done.attempt):
        ratio = np.diff(attempt.times_s) / original
        for group in phrases(motion):
            np.testing.assert_allclose(ratio[group], ratio[group[0]], rtol=1e-12)
        still = np.setdiff1d(np.arange(len(original)), np.concatenate(phrases(motion)))
        np.testing.assert_allclose(ratio[still], 1.0, rtol=1e-12)  # holds keep their length


def test_the_library_needs_no_retime_and_gets_none() -> None:
    for name in NAMES:
        motion, before, done = retimed(name)
        assert before.warnings == () and not done.better and done.rounds == 0
        assert done.attempt.sha256() == motion.sha256()


def test_a_sped_up_motion_is_slowed_with_one_factor_and_clears() -> None:
    motion, before, done = retimed("nod-yes ×0.35")
    assert any("saturates" in w for w in before.warnings)
    assert done.better and done.cleared and done.added_s > 0
    assert len(phrases(motion)) == 1
    assert np.unique(done.factors).size == 1 and done.factors[0] > 1


def test_a_retime_that_makes_things_worse_is_not_recommended() -> None:
    motion, before, done = retimed("nod-yes, keyframe 2 too high")
    assert not before.approved and before.warnings
    assert not done.better and done.worse
    # It was tried: the attempt is slower, and worse somewhere (more samples outside).
    assert done.attempt.duration_s > motion.duration_s
    names = {c.figure.name for c in done.worse}
    assert "infeasible samples" in names
    for c in done.worse:
        assert c.figure.level(done.attempt_review) > c.figure.level(before)
        assert " → " in c.text


def test_a_rest_separates_two_phrases_that_keep_their_own_tempo() -> None:
    motion, before, done = retimed("a rest between two quick phrases")
    groups = phrases(motion)
    assert [list(g) for g in groups] == [[0, 1], [3, 4, 5]]
    assert done.attempt_factors[2] == 1.0  # the rest
    assert before.warnings and done.better


def test_per_segment_factors_only_when_asked() -> None:
    motion = library("nod-yes").stretched(0.4)
    first = review(motion)
    per_segment = retime(motion, first, rhythm="segment")
    assert np.unique(np.round(per_segment.attempt_factors, 9)).size > 1
    whole = retime(motion, first, rhythm="motion")
    assert np.unique(whole.attempt_factors).size == 1
    with pytest.raises(ValueError, match="rhythm"):
        retime(motion, first, rhythm="bar")  # type: ignore[arg-type]


def test_better_means_no_figure_worse_and_one_improved() -> None:
    _, fast, done = retimed("nod-yes ×0.35")
    slow = done.review
    assert is_better(fast, slow) and not is_better(slow, fast)
    assert not is_better(fast, fast)  # nothing improved
    # Figures at or below their thresholds count as at the threshold: a gentle motion and a
    # gentler one are the same.
    gentle = review(library("nod-yes"))
    gentler = review(library("nod-yes").stretched(1.5))
    assert not is_better(gentle, gentler) and not is_better(gentler, gentle)


def test_a_hold_is_a_phrase_boundary_only_where_the_head_is_still() -> None:
    poses = np.zeros((4, 6))
    poses[1, 0] = poses[2, 0] = 3.0
    for kind, expected in (("minimum-jerk", [[0], [2]]), ("cubic", [[0, 1, 2]])):
        motion = Motion("m", np.array([0.0, 1.0, 2.0, 3.0]), poses, (Interpolation(kind),) * 4)
        assert [list(g) for g in phrases(motion)] == expected
