"""Bezier segments: through the keys, aligned handles C1, time monotonic with wild handles,
exact derivatives, auto-clamped handles that never overshoot, clamping, loops and retiming."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline

from engine import bezier
from engine.bezier import IN, OUT, solve_parameter
from engine.motion import Motion
from tests.poses import box_poses

FloatArray = npt.NDArray[np.float64]
PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))


def left_of(t: float) -> float:
    return float(np.nextafter(t, -math.inf))


def wild_handles(rng: np.random.Generator, count: int, reach: float = 4.0) -> FloatArray:
    """(count, 6, 2, 2) handles on every channel, up to ``reach`` s long (far past their
    segments) and steep, with some left auto (NaN)."""
    handles = np.empty((count, 6, 2, 2))
    handles[:, :, IN, 0] = -rng.uniform(1e-3, reach, (count, 6))
    handles[:, :, OUT, 0] = rng.uniform(1e-3, reach, (count, 6))
    handles[..., 1] = rng.uniform(-20.0, 20.0, (count, 6, 2))
    auto = rng.random((count, 6, 2)) < 0.2
    handles[auto] = np.nan
    return handles


@st.composite
def bezier_motions(draw: st.DrawFn) -> Motion:
    """Random motions of 2 to 7 keyframes, mostly bezier, with wild handles or none."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    count = draw(st.integers(2, 7))
    lengths = rng.uniform(0.05, 2.0, count - 1)
    times = np.concatenate(([0.0], np.cumsum(lengths)))
    kinds = [draw(st.sampled_from(["bezier"] * 4 + ["linear", "minimum-jerk", "cubic"]))]
    kinds += [draw(st.sampled_from(["bezier"] * 4 + ["linear", "hold"])) for _ in range(count - 1)]
    handles = wild_handles(rng, count, draw(st.sampled_from([0.05, 0.5, 5.0])))
    given_handles = None if draw(st.booleans()) and count > 3 else handles
    return Motion.create("b", times, box_poses(count, seed % 1000), kinds, handles=given_handles)


def _bezier_times(motion: Motion, per_segment: int, rng: np.random.Generator) -> FloatArray:
    """Random times inside the motion's bezier segments, away from their ends."""
    starts, lengths = motion.times_s[:-1], np.diff(motion.times_s)
    rows = [i for i, kind in enumerate(motion.segment_interpolations) if kind == "bezier"]
    seg = np.repeat(np.array(rows, dtype=np.intp), per_segment)
    return np.asarray(starts[seg] + rng.uniform(0.02, 0.98, seg.size) * lengths[seg])


# --- through the keys, monotonic time ----------------------------------------------------------


@PROPERTY
@given(motion=bezier_motions())
def test_bezier_segments_pass_through_their_keys(motion: Motion) -> None:
    np.testing.assert_array_equal(motion.at_time(motion.times_s), motion.poses)
    # The left-hand limit at each segment's end is its end key, to rounding.
    ends = [left_of(t) for t in motion.times_s[1:]]
    scale = 1.0 + np.abs(motion.poses).max()
    bez = [kind == "bezier" for kind in motion.segment_interpolations]
    np.testing.assert_allclose(
        motion.at_time(ends)[bez], motion.poses[1:][bez], rtol=0, atol=1e-9 * scale
    )


@PROPERTY
@given(motion=bezier_motions())
def test_time_runs_forward_however_wild_the_handles(motion: Motion) -> None:
    """After clamping, x(u) increases strictly on [0, 1]: x'(u) > 0, and the solver inverts it
    to 2e-15 of the segment; the values are finite everywhere."""
    c1, c2, c3 = motion._segments.bezier[:3]
    bez = np.array([kind == "bezier" for kind in motion.segment_interpolations])
    u = np.linspace(0.0, 1.0, 401)[:, None, None]
    slope = (3.0 * c3 * u + 2.0 * c2) * u + c1
    assert (slope[:, bez] > 0.0).all()
    # The least x'(u), in units of the segment: 3α at the start, 3β at the end, and at
    # least 0.3 in between where the clamps bite.
    x = ((c3 * u + c2) * u + c1) * u
    assert (np.diff(x[:, bez], axis=0) > 0).all()
    tau = np.linspace(0.0, 1.0, 97)
    for i in np.flatnonzero(bez):
        for j in range(6):
            found = solve_parameter(
                np.full(97, c1[i, j]), np.full(97, c2[i, j]), np.full(97, c3[i, j]), tau
            )
            back = ((c3[i, j] * found + c2[i, j]) * found + c1[i, j]) * found
            assert np.abs(back - tau).max() <= bezier.SOLVE_TOLERANCE
            assert (np.diff(found) > 0).all() and found[0] == 0.0
    for k in (0, 1, 2):
        assert np.isfinite(motion.evaluate(motion.sample_times(), k)).all()


def test_the_solver_handles_the_clamps_extremes_and_stays_in_its_bracket() -> None:
    # α = 1, β = ½ (the span limit): the slowest interior time speed the clamps allow.
    for alpha, beta in ((1.0, 0.5), (0.75, 0.75), (1e-7, 1.0), (1.0, 1e-7), (1 / 3, 1 / 3)):
        c1, c2, c3 = 3 * alpha, 3 - 3 * beta - 6 * alpha, 3 * (alpha + beta) - 2
        tau = np.linspace(0.0, 1.0, 10_001)
        u = solve_parameter(
            np.full_like(tau, c1), np.full_like(tau, c2), np.full_like(tau, c3), tau
        )
        assert ((u >= 0.0) & (u <= 1.0)).all()
        np.testing.assert_allclose(((c3 * u + c2) * u + c1) * u, tau, rtol=0, atol=2e-15)


# --- derivatives -------------------------------------------------------------------------------


@PROPERTY
@given(motion=bezier_motions())
def test_derivatives_match_finite_differences(motion: Motion) -> None:
    rng = np.random.default_rng(len(motion.times_s))
    t = _bezier_times(motion, 20, rng)
    if t.size == 0:
        return
    h = 1e-7 * max(1.0, motion.duration_s)
    velocity, acceleration = motion.evaluate(t, 1), motion.evaluate(t, 2)
    fd_velocity = (motion.at_time(t + h) - motion.at_time(t - h)) / (2 * h)
    fd_acceleration = (motion.evaluate(t + h, 1) - motion.evaluate(t - h, 1)) / (2 * h)
    # Relative to the channel's size: the clamps allow steep, strongly curved segments.
    v_scale = 1.0 + np.abs(velocity).max(axis=0)
    a_scale = 1.0 + np.abs(acceleration).max(axis=0)
    assert (np.abs(velocity - fd_velocity) <= 1e-5 * v_scale).all()
    assert (np.abs(acceleration - fd_acceleration) <= 1e-4 * a_scale).all()


def test_auto_bezier_segments_are_the_hermite_of_their_auto_slopes() -> None:
    """Both handles auto: time runs uniformly and the segment is the cubic Hermite with the
    auto-clamped slopes: the mean of the neighbouring secants, limited to 3·min(|s₋|, |s₊|),
    0 at extremes and at the motion's ends."""
    times = np.array([0.0, 1.0, 1.5, 3.0, 3.5])
    values = np.array([0.0, 1.0, 3.0, 4.0, 2.0])
    poses = np.zeros((5, 6))
    poses[:, 0] = values
    motion = Motion.create("auto", times, poses, ["bezier"] * 5)
    secants = np.diff(values) / np.diff(times)  # 1, 4, 2/3, -4
    # At the ends and at the extremum (keyframe 3) 0; between, the limited mean.
    slopes = [0.0, 0.0, 0.0, 0.0, 0.0]
    slopes[1] = min((secants[0] + secants[1]) / 2, 3 * min(secants[0], secants[1]))
    slopes[2] = min((secants[1] + secants[2]) / 2, 3 * min(secants[1], secants[2]))
    spline = CubicHermiteSpline(times, values, slopes)
    t = np.linspace(0.0, left_of(times[-1]), 777)
    np.testing.assert_allclose(motion.at_time(t)[:, 0], spline(t), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(motion.evaluate(t, 1)[:, 0], spline(t, 1), rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(motion.evaluate(t, 2)[:, 0], spline(t, 2), rtol=1e-9, atol=1e-9)
    assert slopes[1] == 2.5 and slopes[2] == 2.0  # the second limited to 3 · 2/3
    # Segment 1 leaves keyframe 1 along a handle a third of its 0.5 s long, at slope 2.5.
    np.testing.assert_allclose(motion.segment_handles()[1, 0, OUT], [0.5 / 3, 2.5 * 0.5 / 3])
    np.testing.assert_allclose(motion.segment_handles()[1, 0, IN], [-0.5 / 3, -2.0 * 0.5 / 3])


# --- continuity, no overshoot --------------------------------------------------------------------


@PROPERTY
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(3, 8))
def test_aligned_handles_make_the_velocity_continuous(seed: int, count: int) -> None:
    """At each interior key, given in- and out-handles with one slope (any lengths, even past
    their segments) give the same velocity on both sides: clamping keeps slopes."""
    rng = np.random.default_rng(seed)
    times = np.concatenate(([0.0], np.cumsum(rng.uniform(0.1, 1.5, count - 1))))
    slopes = rng.uniform(-30.0, 30.0, (count, 6))
    handles = np.empty((count, 6, 2, 2))
    handles[:, :, IN, 0] = -rng.uniform(0.01, 3.0, (count, 6))
    handles[:, :, OUT, 0] = rng.uniform(0.01, 3.0, (count, 6))
    handles[..., 1] = slopes[:, :, None] * handles[..., 0]
    if rng.random() < 0.5:  # absent handles align with the given one on the key's other side
        handles[1:-1:2, :, IN] = np.nan
    motion = Motion.create(
        "c1", times, box_poses(count, seed % 997), ["bezier"] * count, handles=handles
    )
    inner = motion.times_s[1:-1]
    before = motion.evaluate([left_of(t) for t in inner], 1)
    after = motion.evaluate(inner, 1)
    np.testing.assert_allclose(before, slopes[1:-1], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(after, slopes[1:-1], rtol=1e-9, atol=1e-9)


@PROPERTY
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 9), loop=st.booleans())
def test_auto_handles_never_overshoot_and_keep_the_velocity(
    seed: int, count: int, loop: bool
) -> None:
    """All handles auto: every segment stays between its keys in every channel, velocity is
    continuous at every key (and across a loop's wrap), zero at extremes and at the ends."""
    rng = np.random.default_rng(seed)
    times = np.concatenate(([0.0], np.cumsum(rng.uniform(0.05, 2.0, count - 1))))
    poses = box_poses(count, seed % 991)
    poses[rng.random((count, 6)) < 0.2] = 0.0  # plateaus
    if loop:
        poses[-1] = poses[0]
    motion = Motion.create("auto", times, poses, ["bezier"] * count, loop=loop)
    t = np.linspace(0.0, motion.duration_s, 4001)
    seg = np.minimum(np.searchsorted(times, t, side="right") - 1, count - 2)
    values = motion.at_time(t)
    low = np.minimum(poses[seg], poses[seg + 1])
    high = np.maximum(poses[seg], poses[seg + 1])
    assert ((values >= low - 1e-12) & (values <= high + 1e-12)).all()
    keys = motion.times_s[1:-1]
    np.testing.assert_allclose(
        motion.evaluate([left_of(k) for k in keys], 1), motion.evaluate(keys, 1), atol=1e-9
    )
    start, end = motion.evaluate(0.0, 1)[0], motion.evaluate(left_of(motion.duration_s), 1)[0]
    if loop:
        np.testing.assert_allclose(start, end, atol=1e-9)
    else:
        np.testing.assert_array_equal(start, 0.0)
        np.testing.assert_allclose(end, 0.0, atol=1e-9)


def test_auto_handles_rest_where_the_other_side_rests() -> None:
    """Beside minimum-jerk, hold, cartoon and cubic the auto slope is 0, so the velocity stays
    continuous (at rest); beside linear it is the auto-clamped mean."""
    times = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    poses = np.zeros((7, 6))
    poses[:, 2] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    kinds = ["minimum-jerk", "bezier", "cartoon", "bezier", "linear", "bezier", "hold"]
    motion = Motion.create("mixed", times, poses, kinds)
    velocity = motion.evaluate([1.0, left_of(2.0), 3.0, left_of(4.0), 5.0, left_of(6.0)], 1)[:, 2]
    np.testing.assert_allclose(velocity, [0.0, 0.0, 0.0, 1.0, 1.0, 0.0], atol=1e-12)


# --- clamping, loops, retiming -------------------------------------------------------------------


def test_a_handle_past_its_segment_is_the_one_shortened_to_it() -> None:
    """Blender's rule: a handle longer than its segment counts as the one along it that
    reaches the other key; the pair is then limited to 1.5 segments together."""
    poses = np.zeros((2, 6))
    poses[1, 1] = 2.0
    long_ = np.full((2, 6, 2, 2), np.nan)
    long_[0, :, OUT] = [3.0, 6.0]  # slope 2, three segments long
    long_[1, :, IN] = [-0.25, 0.5]
    short = long_.copy()
    short[0, :, OUT] = [1.0, 2.0]
    first = Motion.create("a", [0.0, 1.0], poses, ["bezier"] * 2, handles=long_)
    second = Motion.create("a", [0.0, 1.0], poses, ["bezier"] * 2, handles=short)
    t = np.linspace(0.0, 0.999, 200)
    np.testing.assert_allclose(first.at_time(t), second.at_time(t), rtol=0, atol=1e-14)
    used = first.segment_handles()[0, 1]
    np.testing.assert_allclose(used, [[-0.25, 0.5], [1.0, 2.0]])
    both = long_.copy()
    both[1, :, IN] = [-5.0, -5.0]  # slope 1, clamped to 1 s, then both by 1.5 / 2
    used = Motion.create("a", [0.0, 1.0], poses, ["bezier"] * 2, handles=both).segment_handles()
    np.testing.assert_allclose(used[0, 1], [[-0.75, -0.75], [0.75, 1.5]])


def test_a_looping_bezier_motion_is_c1_across_the_wrap() -> None:
    poses = box_poses(5, 3)
    poses[-1] = poses[0]
    motion = Motion.create("loop", [0.0, 0.7, 1.1, 2.0, 2.6], poses, ["bezier"] * 5, loop=True)
    before, after = motion.evaluate([left_of(2.6), 0.0], 1)
    np.testing.assert_allclose(before, after, atol=1e-9)
    assert np.abs(after).max() > 0.1  # it passes the wrap moving
    # A given out-handle at the start aligns the end's in-handle with it.
    handles = np.full((5, 6, 2, 2), np.nan)
    handles[0, :, OUT] = [0.2, 0.4]
    aligned = Motion.create(
        "loop", motion.times_s, poses, ["bezier"] * 5, loop=True, handles=handles
    )
    before, after = aligned.evaluate([left_of(2.6), 0.0], 1)
    np.testing.assert_allclose(before, 2.0, rtol=1e-6)
    np.testing.assert_allclose(after, 2.0, rtol=1e-12)


def test_stretched_keeps_a_bezier_segments_shape_in_tau() -> None:
    """With its handles given, a segment keeps its shape in τ (auto and aligned handles follow
    the new slopes, as a cubic run is refitted); a uniform factor keeps every shape."""
    rng = np.random.default_rng(4)
    handles = wild_handles(rng, 4, 0.6)
    handles[np.isnan(handles)] = 0.3
    handles[:, :, IN, 0] = -np.abs(handles[:, :, IN, 0])
    motion = Motion.create(
        "s", [0.0, 0.5, 1.25, 2.0], box_poses(4, 4), ["bezier"] * 4, handles=handles
    )
    factors = np.array([1.0, 2.5, 0.5])
    slow = motion.stretched(factors)
    tau = np.linspace(0.0, 0.99, 50)
    for i in range(3):
        old = motion.times_s[i] + tau * (motion.times_s[i + 1] - motion.times_s[i])
        new = slow.times_s[i] + tau * (slow.times_s[i + 1] - slow.times_s[i])
        np.testing.assert_allclose(slow.at_time(new), motion.at_time(old), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            slow.evaluate(new, 1) * factors[i], motion.evaluate(old, 1), rtol=1e-9, atol=1e-9
        )
    assert motion.stretched(1.0).sha256() == motion.sha256()
    auto = Motion.create("s", motion.times_s, motion.poses, ["bezier"] * 4)
    t = np.linspace(0.0, auto.duration_s, 301)
    np.testing.assert_allclose(auto.stretched(2.0).at_time(2.0 * t), auto.at_time(t), atol=1e-12)


def test_handles_only_shape_bezier_segments() -> None:
    rng = np.random.default_rng(5)
    kinds = ["linear", "cubic", "minimum-jerk", "cartoon", "hold"]
    plain = Motion.create("h", [0.0, 1.0, 2.0, 3.0, 4.0], box_poses(5, 5), kinds)
    handled = Motion.create(
        "h", plain.times_s, plain.poses, kinds, handles=wild_handles(rng, 5, 0.5)
    )
    t = plain.sample_times()
    for k in (0, 1, 2):
        np.testing.assert_array_equal(handled.evaluate(t, k), plain.evaluate(t, k))
    assert handled.sha256() != plain.sha256()


@pytest.mark.parametrize("kind", ["bezier", "cartoon"])
def test_sampling_a_new_kind_hits_every_keyframe_exactly(kind: str) -> None:
    times = np.array([0.0, 0.3, 0.75, 1.2])
    motion = Motion.create("k", times, box_poses(4, 6), [kind] * 4)
    t, poses = motion.sample(500.0)
    for i, t_i in enumerate(times):
        np.testing.assert_array_equal(poses[np.flatnonzero(t == t_i)[0]], motion.poses[i])
