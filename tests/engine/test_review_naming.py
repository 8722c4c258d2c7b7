"""The review names where a motion is worst outside the workspace: the keyframe nearest the
worst sample (or the segment it lies in), the part that fails there and the largest violation
of each run of infeasible samples, in words and as JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from engine import Geometry
from engine.motion import Interpolation, Motion
from engine.review import Review, review
from engine.review_runs import KEYFRAME_SNAP_S, InfeasibleRun
from engine.workspace import explain
from engine.workspace_specs import overlap_text

LIBRARY = Path(__file__).resolve().parents[2] / "trajectories"


def library(name: str) -> Motion:
    """The library's ``name``, read by the engine's own reader of the file's JSON."""
    return Motion.from_dict(json.loads((LIBRARY / f"{name}.json").read_text(encoding="utf-8")))


def _moved(name: str, changes: dict[int, list[float]]) -> Motion:
    """Library motion ``name`` with keyframes moved: keyframe → change (mm and degrees)."""
    motion = library(name)
    poses = motion.poses.copy()
    for k, change in changes.items():
        delta = np.array(change, dtype=float)
        delta[3:] = np.radians(delta[3:])
        poses[k] += delta
    return Motion.create(name, motion.times_s, poses, motion.interpolations)


def _x_path(times: list[float], xs: list[float], kind: str) -> Motion:
    poses = np.zeros((len(times), 6))
    poses[:, 0] = xs
    return Motion("x-path", np.array(times), poses, (Interpolation(kind),) * len(times))


CASES = {
    "a keyframe 15 mm too high": _moved("nod-yes", {2: [0, 0, 15, 0, 0, 0]}),
    "a keyframe 12 mm to the right": _moved("nod-yes", {3: [12, 0, 0, 0, 0, 0]}),
    "a keyframe rolled 40° more": _moved("shake-no", {2: [0, 0, 0, 40, 0, 0]}),
    "two keyframes out": _moved("nod-yes", {2: [0, 0, 9, 0, 0, 0], 4: [9, 0, 0, 0, 0, 0]}),
    "a spline that overshoots between keyframes": _x_path(
        [0, 0.3, 1.0, 1.3], [0, 7.5, 7.5, 0], "cubic"
    ),
    "a line out of the workspace": _x_path([0, 1], [0, 10], "linear"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def reviewed(request: pytest.FixtureRequest) -> tuple[Motion, Review]:
    motion = CASES[request.param]
    return motion, review(motion, Geometry.default())


def test_the_runs_are_exactly_the_infeasible_samples(reviewed: tuple[Motion, Review]) -> None:
    _, r = reviewed
    assert not r.approved and r.infeasible_runs
    covered = np.zeros(r.samples, dtype=bool)
    for run in r.infeasible_runs:
        start = int(np.searchsorted(r.t_s, run.start_s))
        stop = start + run.samples
        assert r.t_s[stop - 1] == run.end_s
        assert not r.feasible[start:stop].any()
        # Maximal: the samples either side are feasible (or the motion's ends).
        assert start == 0 or r.feasible[start - 1]
        assert stop == r.samples or r.feasible[stop]
        assert start <= run.worst_index < stop and r.t_s[run.worst_index] == run.worst_s
        covered[start:stop] = True
    np.testing.assert_array_equal(covered, ~r.feasible)


def test_the_amount_is_the_largest_violation_of_its_run(
    reviewed: tuple[Motion, Review], geometry: Geometry
) -> None:
    _, r = reviewed
    for run in r.infeasible_runs:
        start = int(np.searchsorted(r.t_s, run.start_s))
        margins = r.check.margin[start : start + run.samples]
        assert run.amount_mm is not None
        assert run.amount_mm == pytest.approx(-margins.min(), abs=1e-12)
        assert r.check.margin[run.worst_index] == margins.min()
        # The part named is the worst of `explain` at the worst sample, with its overlap.
        worst = explain(geometry, r.poses[run.worst_index])[0]
        assert run.part == worst.part and run.text.startswith(worst.text)
        assert worst.margin_mm == pytest.approx(-run.amount_mm, abs=1e-9)
        if run.part.endswith("_mm"):  # a clearance: its words carry the amount
            assert overlap_text(-run.amount_mm) in run.text


def test_the_named_keyframe_is_the_one_nearest_the_worst_sample(
    reviewed: tuple[Motion, Review],
) -> None:
    motion, r = reviewed
    times = motion.times_s
    for run in r.infeasible_runs:
        nearest = int(np.argmin(np.abs(times - run.worst_s)))
        assert run.nearest_keyframe == nearest
        if abs(times[nearest] - run.worst_s) <= KEYFRAME_SNAP_S:
            assert (run.keyframe, run.segment) == (nearest, None)
            assert run.place == f"keyframe {nearest} (t = {run.worst_s:.2f} s)"
        else:
            k = run.segment
            assert run.keyframe is None and k is not None
            assert times[k] < run.worst_s < times[k + 1]
            assert run.place.startswith(f"between keyframes {k} and {k + 1} ")


def test_the_worst_run_comes_first_in_words_and_order(reviewed: tuple[Motion, Review]) -> None:
    _, r = reviewed
    amounts = [run.amount_mm for run in r.infeasible_runs if run.amount_mm is not None]
    assert len(amounts) == len(r.infeasible_runs)  # all outside the workspace, none lost
    assert amounts == sorted(amounts, reverse=True)
    assert r.worst_reason is not None
    assert r.worst_reason.startswith(r.infeasible_runs[0].sentence())
    for run in r.infeasible_runs[1:]:
        assert f"; also {run.sentence()}" in r.worst_reason


def test_the_first_touch_keeps_its_own_field(reviewed: tuple[Motion, Review]) -> None:
    _, r = reviewed
    first = min(run.start_s for run in r.infeasible_runs)
    assert r.first_infeasible_s == first
    assert r.reason is not None and r.reason.startswith(f"t = {first:.3f} s: ")


def test_the_keyframe_15_mm_too_high_is_named_with_its_worst_overlap() -> None:
    r = review(CASES["a keyframe 15 mm too high"])
    (run,) = r.infeasible_runs
    assert (run.keyframe, run.segment) == (2, None)
    assert r.worst_reason == (
        "keyframe 2 (t = 0.86 s): rod 5 cannot reach the crank circle of wheel 5 (hole 1 of "
        "the ring hits the top stop by 7.01 mm) at worst; infeasible from 0.61 s to 1.07 s"
    )
    # The first touch, which the review used to report alone, is a few µm.
    assert r.reason == "t = 0.606 s: hole 1 of the ring hits the top stop by 0.02 mm"


def test_a_worst_sample_inside_a_segment_names_the_segment() -> None:
    r = review(CASES["a spline that overshoots between keyframes"])
    (run,) = r.infeasible_runs
    assert run.keyframe is None and run.segment == 1
    assert r.worst_reason is not None
    assert r.worst_reason.startswith("between keyframes 1 and 2 (t = 0.65 s): support tube")


def test_a_feasible_motion_has_no_run() -> None:
    r = review(library("nod-yes"))
    assert r.infeasible_runs == () and r.worst_reason is None
    summary = r.summary().to_json()
    assert summary["infeasible_runs"] == [] and summary["worst_reason"] is None


def test_the_summary_carries_the_runs_as_plain_json() -> None:
    r = review(CASES["two keyframes out"])
    summary = json.loads(json.dumps(r.summary().to_json(), allow_nan=False))
    assert summary["worst_reason"] == r.worst_reason
    runs = summary["infeasible_runs"]
    assert len(runs) == len(r.infeasible_runs) == 2
    fields = {
        "start_s", "end_s", "samples", "worst_index", "worst_s", "keyframe", "segment",
        "nearest_keyframe", "test", "part", "amount_mm", "text",
    }  # fmt: skip
    for got, run in zip(runs, r.infeasible_runs, strict=True):
        assert set(got) == fields
        assert InfeasibleRun(**got) == run
    # The fields that were there keep their meaning: the first touch.
    assert summary["first_infeasible_s"] == r.first_infeasible_s
    assert summary["reason"] == r.reason
