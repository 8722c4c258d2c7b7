"""Motions: sampling, the interpolations and their derivatives, the rules, retiming, the hash."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from scipy.interpolate import CubicSpline

from engine.motion import MAX_KEYFRAMES, MOTION_FORMAT, SHAPES, Interpolation, Motion, MotionError
from tests.poses import box_poses

FloatArray = npt.NDArray[np.float64]

KINDS = [kind.value for kind in Interpolation]
MIXED = ["linear", "cubic", "cubic", "minimum-jerk", "ease-in-out", "hold", "cubic", "linear"]
"""Every type, with a run of two cubic segments and a single cubic one between others."""


def make(
    kinds: Sequence[str],
    seed: int = 0,
    loop: bool = False,
    grid_hz: float | None = None,
) -> Motion:
    """A motion of len(kinds) + 1 keyframes (the last keyframe's interpolation "linear"),
    random segment durations (on the ``grid_hz`` grid if given) and random box poses."""
    rng = np.random.default_rng(seed)
    count = len(kinds) + 1
    lengths = rng.uniform(0.2, 1.0, count - 1)
    if grid_hz is not None:
        lengths = np.round(lengths * grid_hz)
    times = np.concatenate(([0.0], np.cumsum(lengths)))
    if grid_hz is not None:
        # k / rate, as sample_times computes them.
        times = times / grid_hz
    poses = box_poses(count, seed)
    if loop:
        poses[-1] = poses[0]
    return Motion.create("test", times, poses, [*kinds, "linear"], loop=loop)


def left_of(t: float) -> float:
    """The float just below ``t``: evaluates the segment that ends at t."""
    return float(np.nextafter(t, -math.inf))


# --- sampling ------------------------------------------------------------------------------


def test_every_interpolation_has_its_shape_function() -> None:
    """A new `Interpolation` without an entry in SHAPES would sample as a straight line."""
    assert set(SHAPES) == set(Interpolation)
    tau = np.linspace(0.0, 1.0, 11)
    for kind, shape in SHAPES.items():
        if shape is None:
            continue
        s, ds, dds = shape(tau)
        ends = (0.0, 0.0) if kind is Interpolation.HOLD else (0.0, 1.0)
        assert (s[0], s[-1]) == pytest.approx(ends), kind
        assert ds.shape == dds.shape == tau.shape


@pytest.mark.parametrize("kinds", [[kind] * 4 for kind in KINDS] + [MIXED])
def test_sampling_hits_every_keyframe_exactly(kinds: list[str]) -> None:
    motion = make(kinds, seed=1, grid_hz=500.0)
    t, poses = motion.sample(500.0)
    for i, t_i in enumerate(motion.times_s):
        (rows,) = np.nonzero(t == t_i)
        assert rows.size == 1, f"keyframe {i} at {t_i} s is not a sample time"
        np.testing.assert_array_equal(poses[rows[0]], motion.poses[i])
    # Off the grid too, at_time is exact at every keyframe.
    off_grid = make(kinds, seed=2)
    np.testing.assert_array_equal(off_grid.at_time(off_grid.times_s), off_grid.poses)
    np.testing.assert_array_equal(off_grid.sample(500.0)[1][-1], off_grid.poses[-1])


@pytest.mark.parametrize(
    ("duration_s", "rate_hz", "count"),
    [(1.2, 500.0, 601), (30.0, 500.0, 15_001), (0.3, 500.0, 151), (1.2345, 500.0, 619),
     (0.001, 500.0, 2), (2.0, 3.0, 7), (2.1, 3.0, 8)],
)  # fmt: skip
def test_sample_count_and_spacing(duration_s: float, rate_hz: float, count: int) -> None:
    motion = Motion.create("m", [0.0, duration_s], np.zeros((2, 6)), ["linear", "linear"])
    t = motion.sample_times(rate_hz)
    assert t.shape == (count,)
    assert t[0] == 0.0 and t[-1] == duration_s
    # Every sample but the last is on the grid k / rate_hz; the last is the duration.
    np.testing.assert_array_equal(t[:-1], np.arange(count - 1) / rate_hz)
    steps = np.diff(t)
    assert np.all(steps > 0)
    assert np.all(steps <= 1.0 / rate_hz * (1 + 1e-9))
    samples = motion.sample_derivatives(rate_hz)
    assert samples.t_s.shape == (count,)
    assert samples.poses.shape == samples.velocities.shape == samples.accelerations.shape
    assert samples.poses.shape == (count, 6)


def test_sample_rejects_a_bad_rate() -> None:
    motion = make(["linear"])
    for rate in (0.0, -500.0, math.nan, math.inf):
        with pytest.raises(MotionError, match=r"rate_hz = .* must be a finite number > 0"):
            motion.sample(rate)
    with pytest.raises(MotionError, match=r"gives 600,000,001 samples over 600 s: at most"):
        Motion.create("m", [0.0, 600.0], np.zeros((2, 6)), ["linear"] * 2).sample(1e6)


def test_at_time_shapes_and_bad_times() -> None:
    motion = make(["cubic", "linear"])
    assert motion.at_time(0.3).shape == (1, 6)
    assert motion.at_time([0.1, 0.2, 0.3]).shape == (3, 6)
    np.testing.assert_array_equal(motion.at_time(0.3)[0], motion.at_time([0.1, 0.3])[1])
    with pytest.raises(MotionError, match=r"^t_s\[1\] = nan is not a finite number$"):
        motion.at_time([0.0, math.nan])
    with pytest.raises(MotionError, match=r"t_s must be a number or have shape \(N,\)"):
        motion.at_time(np.zeros((2, 2)))
    with pytest.raises(MotionError, match=r"^derivative = 3 must be 0, 1 or 2$"):
        motion.evaluate(0.0, derivative=3)


# --- the interpolations --------------------------------------------------------------------


def test_linear_is_a_straight_line_at_constant_speed() -> None:
    motion = make(["linear"] * 3, seed=3)
    t0, t1 = motion.times_s[1], motion.times_s[2]
    p0, p1 = motion.poses[1], motion.poses[2]
    tau = np.linspace(0.0, 0.9, 10)
    np.testing.assert_allclose(motion.at_time(t0 + tau * (t1 - t0)), p0 + np.outer(tau, p1 - p0))
    velocity = motion.evaluate(t0 + tau * (t1 - t0), derivative=1)
    np.testing.assert_allclose(velocity, np.broadcast_to((p1 - p0) / (t1 - t0), (10, 6)))
    np.testing.assert_array_equal(motion.evaluate(t0 + tau * (t1 - t0), derivative=2), 0.0)


@pytest.mark.parametrize("kind", ["minimum-jerk", "ease-in-out"])
def test_rest_to_rest_profiles_stop_at_both_ends(kind: str) -> None:
    motion = make([kind] * 4, seed=4)
    times = motion.times_s
    starts, ends = times[:-1], [left_of(t) for t in times[1:]]
    scale = np.abs(np.diff(motion.poses, axis=0)).max()
    for at in (starts, ends):
        np.testing.assert_allclose(motion.evaluate(at, 1), 0.0, atol=1e-9 * scale)
    lengths = np.diff(times)[:, None]
    accelerations = motion.evaluate(starts, 2)
    if kind == "minimum-jerk":
        # 10τ³ − 15τ⁴ + 6τ⁵ also starts and stops without acceleration.
        np.testing.assert_allclose(accelerations, 0.0, atol=1e-12)
        np.testing.assert_allclose(motion.evaluate(ends, 2), 0.0, atol=1e-6 * scale)
    else:
        # (1 − cos πτ)/2 starts with acceleration π²/2 · (p1 − p0)/h².
        expected = math.pi**2 / 2 * np.diff(motion.poses, axis=0) / lengths**2
        np.testing.assert_allclose(accelerations, expected, rtol=1e-12)
    # Halfway, both are at the midpoint.
    middle = motion.at_time(starts + lengths[:, 0] / 2)
    np.testing.assert_allclose(middle, (motion.poses[:-1] + motion.poses[1:]) / 2, atol=1e-12)


@pytest.mark.parametrize("kinds", [[kind] * 3 for kind in KINDS] + [MIXED])
def test_derivatives_match_finite_differences(kinds: list[str]) -> None:
    motion = make(kinds, seed=5)
    rng = np.random.default_rng(5)
    starts, lengths = motion.times_s[:-1], np.diff(motion.times_s)
    seg = rng.integers(0, len(lengths), 200)
    # Away from the knots, where the derivatives of hold and linear segments jump.
    t = starts[seg] + rng.uniform(0.05, 0.95, 200) * lengths[seg]
    h = 1e-6
    poses, velocities, accelerations = (motion.evaluate(t, k) for k in (0, 1, 2))
    fd_velocities = (motion.at_time(t + h) - motion.at_time(t - h)) / (2 * h)
    fd_accelerations = (motion.evaluate(t + h, 1) - motion.evaluate(t - h, 1)) / (2 * h)
    np.testing.assert_allclose(velocities, fd_velocities, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(accelerations, fd_accelerations, rtol=1e-6, atol=1e-5)
    samples = motion.sample_derivatives(500.0)
    np.testing.assert_array_equal(samples.poses, motion.at_time(samples.t_s))
    np.testing.assert_array_equal(samples.velocities, motion.evaluate(samples.t_s, 1))
    np.testing.assert_array_equal(samples.accelerations, motion.evaluate(samples.t_s, 2))
    np.testing.assert_array_equal(poses, motion.at_time(t))


def test_cubic_runs_are_c2_at_interior_knots_and_rest_at_their_ends() -> None:
    motion = make(MIXED, seed=6)
    knots = motion.times_s
    # MIXED's cubic segments 1 and 2 form one run: knot 2 is interior; knots 1 and 3 end it.
    for i in (2,):
        for k in (0, 1, 2):
            left, right = motion.evaluate(left_of(knots[i]), k), motion.evaluate(knots[i], k)
            np.testing.assert_allclose(left, right, rtol=1e-9, atol=1e-9)
    for t in (knots[1], left_of(knots[3]), knots[6], left_of(knots[7])):
        np.testing.assert_allclose(motion.evaluate(t, 1), 0.0, atol=1e-9)
    # The run is scipy's clamped spline through its keyframes.
    spline = CubicSpline(knots[1:4], motion.poses[1:4], axis=0, bc_type="clamped")
    t = np.linspace(knots[1], knots[3], 50, endpoint=False)
    np.testing.assert_allclose(motion.at_time(t), spline(t), rtol=1e-13, atol=1e-13)


def test_an_all_cubic_motion_is_one_clamped_spline_c2_everywhere() -> None:
    motion = make(["cubic"] * 8, seed=7)
    knots = motion.times_s
    for i in range(1, len(knots) - 1):
        for k in (0, 1, 2):
            left, right = motion.evaluate(left_of(knots[i]), k), motion.evaluate(knots[i], k)
            np.testing.assert_allclose(left, right, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(motion.evaluate([0.0, motion.duration_s], 1), 0.0, atol=1e-12)


def test_a_looping_all_cubic_motion_is_periodic_c2() -> None:
    motion = make(["cubic"] * 6, seed=8, loop=True)
    duration = motion.duration_s
    for k in (0, 1, 2):
        start, end = motion.evaluate(0.0, k), motion.evaluate(left_of(duration), k)
        np.testing.assert_allclose(start, end, rtol=1e-9, atol=1e-9)
    # Periodic, not clamped: it passes the start moving.
    assert np.abs(motion.evaluate(0.0, 1)).max() > 0.1


def test_hold_holds_then_steps() -> None:
    motion = make(["linear", "hold", "linear"], seed=9)
    t0, t1 = motion.times_s[1], motion.times_s[2]
    t = np.linspace(t0, left_of(t1), 25)
    np.testing.assert_array_equal(motion.at_time(t), np.broadcast_to(motion.poses[1], (25, 6)))
    np.testing.assert_array_equal(motion.evaluate(t, 1), 0.0)
    np.testing.assert_array_equal(motion.evaluate(t, 2), 0.0)
    np.testing.assert_array_equal(motion.at_time(t1)[0], motion.poses[2])
    # A hold as the last segment steps at the very end.
    last = make(["linear", "hold"], seed=9)
    np.testing.assert_array_equal(last.at_time(left_of(last.duration_s))[0], last.poses[1])
    np.testing.assert_array_equal(last.at_time(last.duration_s)[0], last.poses[2])


def test_the_last_keyframes_interpolation_is_ignored() -> None:
    motion = make(MIXED, seed=10)
    other = Motion.create(
        motion.name, motion.times_s, motion.poses, [*motion.interpolations[:-1], "hold"]
    )
    t = motion.sample_times()
    for k in (0, 1, 2):
        np.testing.assert_array_equal(motion.evaluate(t, k), other.evaluate(t, k))
    assert motion.segment_interpolations == other.segment_interpolations
    assert motion.sha256() != other.sha256()


def test_loops_wrap_and_other_motions_clamp() -> None:
    loop = make(MIXED, seed=11, loop=True)
    duration = loop.duration_s
    t = np.random.default_rng(11).uniform(0.0, duration, 100)
    for cycles in (1, 3, -1, -4):
        np.testing.assert_allclose(
            loop.at_time(t + cycles * duration), loop.at_time(t), rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(
            loop.evaluate(t + cycles * duration, 1), loop.evaluate(t, 1), rtol=1e-7, atol=1e-7
        )
    once = make(MIXED, seed=11)
    duration = once.duration_s
    np.testing.assert_array_equal(once.at_time([-5.0, -1e-9]), once.poses[[0, 0]])
    np.testing.assert_array_equal(once.at_time([duration + 1e-9, 1e6]), once.poses[[-1, -1]])
    for k in (1, 2):
        np.testing.assert_array_equal(once.evaluate([-1.0, duration + 1.0], k), 0.0)


# --- the rules ---------------------------------------------------------------------------


def _base() -> dict[str, Any]:
    poses = np.zeros((3, 6))
    poses[1] = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
    return {
        "name": "nod",
        "times_s": [0.0, 0.5, 1.2],
        "poses": poses,
        "interpolations": ["linear", "cubic", "hold"],
    }


def _with_pose(row: int, column: int, value: float) -> FloatArray:
    poses: FloatArray = _base()["poses"].copy()
    poses[row, column] = value
    return poses


NEED_TWO = (
    "keyframes: 1 given, at least 2 are needed: a motion is made of the segments between "
    "keyframes, and a single keyframe makes no segment"
)
FILE_NAMES = "(names become file names in the library)"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"times_s": [0.0, 1.5, 1.2]},
            "keyframes[2].t_s = 1.2 is not after keyframes[1].t_s = 1.5: "
            "times must increase strictly",
        ),
        (
            {"times_s": [0.0, 0.5, 0.5]},
            "keyframes[2].t_s = 0.5 is not after keyframes[1].t_s = 0.5: "
            "times must increase strictly",
        ),
        (
            {"times_s": [0.1, 0.5, 1.2]},
            "keyframes[0].t_s = 0.1: the first keyframe must be at t_s = 0",
        ),
        ({"times_s": [0.0, math.nan, 1.2]}, "keyframes[1].t_s = nan is not a finite number"),
        (
            {"poses": _with_pose(1, 3, math.inf)},
            "keyframes[1].roll_deg = inf at t_s = 0.5 is not a finite number",
        ),
        (
            {"poses": _with_pose(2, 0, -math.nan)},
            "keyframes[2].x_mm = nan at t_s = 1.2 is not a finite number",
        ),
        (
            {"times_s": [0.0, 0.5, 600.5]},
            "keyframes[2].t_s = 600.5: the motion would last 600.5 s, at most 600 s are allowed",
        ),
        (
            {"times_s": [0.0], "poses": np.zeros((1, 6)), "interpolations": ["linear"]},
            NEED_TWO,
        ),
        (
            {
                "times_s": np.arange(MAX_KEYFRAMES + 1) * 0.01,
                "poses": np.zeros((MAX_KEYFRAMES + 1, 6)),
                "interpolations": ["linear"] * (MAX_KEYFRAMES + 1),
            },
            "keyframes: 10,001 given, at most 10,000 are allowed",
        ),
        (
            {"name": ""},
            f"name is empty: give 1 to 64 letters, digits, '-' or '_' {FILE_NAMES}",
        ),
        (
            {"name": "../nod"},
            "name = \"../nod\" contains \".\": use only ASCII letters, digits, '-' and '_' "
            f"{FILE_NAMES}",
        ),
        (
            {"name": "kopfnicken-ä"},
            "name = \"kopfnicken-ä\" contains \"ä\": use only ASCII letters, digits, '-' and '_' "
            f"{FILE_NAMES}",
        ),
        ({"name": "n" * 65}, f'name = "{"n" * 65}" has 65 characters: at most 64 {FILE_NAMES}'),
        ({"name": 7}, "name = 7 must be a string"),
        ({"description": None}, "description = null must be a string"),
        ({"loop": "yes"}, 'loop = "yes" must be true or false'),
        (
            {"interpolations": ["linear", "spline", "hold"]},
            'keyframes[1].interpolation = "spline" at t_s = 0.5 must be one of linear, cubic, '
            "minimum-jerk, ease-in-out, hold, bezier, cartoon",
        ),
        (
            {"interpolations": ["linear", "cubic"]},
            "interpolations: 2 given for 3 keyframes: give one per keyframe "
            "(the last one's is ignored)",
        ),
        (
            {"poses": np.zeros((3, 5))},
            "poses must have shape (K, 6) with K = 3 keyframe times, got (3, 5)",
        ),
        ({"times_s": [[0.0, 1.0]]}, "times_s must have shape (K,), got (1, 2)"),
        ({"times_s": ["a", "b", "c"]}, "times_s must be an array of numbers"),
        (
            {"loop": True},
            "loop is true, but keyframes[2].x_mm = 0 differs from keyframes[0].x_mm = 0: "
            "a looping motion must end where it starts",
        ),
    ],
)
def test_each_rule_raises_with_its_message(change: dict[str, Any], message: str) -> None:
    arguments = _base() | change
    if message.startswith("loop is true"):
        poses = arguments["poses"].copy()
        poses[2] = [0.0, 0.0, 0.0, 0.0, math.radians(5.0), 0.0]
        arguments["poses"] = poses
        message = (
            "loop is true, but keyframes[2].pitch_deg = 5 differs from keyframes[0].pitch_deg = 0:"
            " a looping motion must end where it starts (within 1e-09 mm or rad) so that playback"
            " wraps without a jump"
        )
    for build in (Motion, Motion.create):
        with pytest.raises(MotionError) as info:
            build(**arguments)
        assert str(info.value) == message


def test_a_loop_closes_within_the_tolerance() -> None:
    poses = _base()["poses"].copy()
    poses[2] = 5e-10
    motion = Motion.create("loop", [0.0, 0.5, 1.2], poses, ["cubic"] * 3, loop=True)
    assert motion.loop
    poses[2, 5] = 2e-9
    with pytest.raises(MotionError, match=r"keyframes\[2\]\.yaw_deg = 1.14591559026e-07 differs"):
        Motion.create("loop", [0.0, 0.5, 1.2], poses, ["cubic"] * 3, loop=True)


def test_a_motion_is_immutable() -> None:
    motion = Motion(**_base())
    with pytest.raises(ValueError, match="read-only"):
        motion.poses[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        motion.times_s[0] = 1.0
    assert motion.interpolations[1] is Interpolation.CUBIC


# --- retiming ----------------------------------------------------------------------------


def test_stretched_scales_each_segment() -> None:
    motion = make(MIXED, seed=12)
    factors = np.linspace(1.0, 2.5, len(MIXED))
    slow = motion.stretched(factors)
    np.testing.assert_allclose(np.diff(slow.times_s), np.diff(motion.times_s) * factors)
    np.testing.assert_array_equal(slow.poses, motion.poses)
    assert slow.interpolations == motion.interpolations
    assert (slow.name, slow.description, slow.loop) == (motion.name, motion.description, False)
    # Segments that are not cubic keep their shape in τ: the same poses at the same fraction.
    tau = np.linspace(0.0, 0.95, 7)
    for i, kind in enumerate(MIXED):
        if kind == "cubic":
            continue
        old = motion.times_s[i] + tau * (motion.times_s[i + 1] - motion.times_s[i])
        new = slow.times_s[i] + tau * (slow.times_s[i + 1] - slow.times_s[i])
        np.testing.assert_allclose(slow.at_time(new), motion.at_time(old), atol=1e-12)


def test_stretched_by_one_is_the_same_motion() -> None:
    motion = Motion.create("m", [0.0, 0.1, 0.3, 0.7], box_poses(4, 16), ["cubic"] * 4)
    same = motion.stretched(np.ones(3))
    np.testing.assert_array_equal(same.times_s, motion.times_s)
    assert same.sha256() == motion.sha256()
    later = motion.stretched([1.0, 1.0, 2.0])
    np.testing.assert_array_equal(later.times_s[:3], motion.times_s[:3])
    assert later.duration_s == pytest.approx(1.1)


def test_stretched_uniformly_is_the_same_motion_slower() -> None:
    motion = make(MIXED, seed=13, loop=True)
    slow = motion.stretched(2.0)
    t = np.linspace(0.0, motion.duration_s, 301)
    np.testing.assert_allclose(slow.at_time(2.0 * t), motion.at_time(t), atol=1e-9)
    np.testing.assert_allclose(2.0 * slow.evaluate(2.0 * t, 1), motion.evaluate(t, 1), atol=1e-7)


def test_stretched_rejects_bad_factors() -> None:
    motion = make(["linear"] * 3)
    with pytest.raises(MotionError, match=r"^factors must have shape \(3,\), one per segment"):
        motion.stretched([1.0, 2.0])
    with pytest.raises(MotionError, match=r"^factors\[1\] = 0 must be a finite number > 0$"):
        motion.stretched([1.0, 0.0, 1.0])
    with pytest.raises(MotionError, match=r"^factors\[2\] = nan must be a finite number > 0$"):
        motion.stretched([1.0, 1.0, math.nan])
    with pytest.raises(MotionError, match="at most 600 s are allowed"):
        motion.stretched(1e6)


# --- the file's object and the hash --------------------------------------------------------


def test_to_dict_has_the_documented_fields_in_order() -> None:
    motion = Motion(**_base(), description="a nod")
    data = motion.to_dict()
    assert list(data) == ["format", "name", "description", "loop", "keyframes"]
    assert data["format"] == MOTION_FORMAT
    first, second = data["keyframes"][0], data["keyframes"][1]
    assert list(first) == [
        "t_s", "x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg", "interpolation",
    ]  # fmt: skip
    assert second == {
        "t_s": 0.5,
        "x_mm": 1.0,
        "y_mm": 2.0,
        "z_mm": 3.0,
        "roll_deg": 5.72957795131,
        "pitch_deg": 11.4591559026,
        "yaw_deg": 17.1887338539,
        "interpolation": "cubic",
    }


def test_dict_round_trip_is_exact_for_random_motions() -> None:
    for seed in range(20):
        motion = make(MIXED, seed=seed)
        data = motion.to_dict()
        again = Motion.from_dict(json.loads(json.dumps(data)))
        assert again.to_dict() == data
        assert again.sha256() == motion.sha256()
        np.testing.assert_allclose(again.poses, motion.poses, rtol=1e-11, atol=1e-14)
        np.testing.assert_array_equal(again.times_s, motion.times_s)


def test_canonical_json_and_sha256() -> None:
    motion = make(MIXED, seed=14)
    text = motion.canonical_json()
    # The format in the hash is the oldest that holds the motion: /1 for this one.
    assert motion.oldest_format == "ixi-motion/1"
    oldest = motion.to_dict() | {"format": "ixi-motion/1"}
    assert text == json.dumps(oldest, sort_keys=True, separators=(",", ":"))
    assert " " not in text.replace(" ", "") and "\n" not in text
    assert motion.sha256() == hashlib.sha256(text.encode("utf-8")).hexdigest()
    # Key order in the input does not matter.
    data = motion.to_dict()
    shuffled = {key: data[key] for key in reversed(list(data))}
    shuffled["keyframes"] = [{key: k[key] for key in reversed(list(k))} for k in data["keyframes"]]
    assert Motion.from_dict(shuffled).sha256() == motion.sha256()
    # -0.0 and 0.0 are one number.
    negative_zero = dict(data, keyframes=[dict(data["keyframes"][0], x_mm=-0.0)])
    positive_zero = dict(data, keyframes=[dict(data["keyframes"][0], x_mm=0.0)])
    negative_zero["keyframes"] += data["keyframes"][1:]
    positive_zero["keyframes"] += data["keyframes"][1:]
    assert Motion.from_dict(negative_zero).sha256() == Motion.from_dict(positive_zero).sha256()


def test_every_field_changes_the_hash() -> None:
    poses = box_poses(3, 15)
    poses[-1] = poses[0]
    motion = Motion.create("wave", [0.0, 0.4, 1.0], poses, ["cubic", "linear", "hold"], "hi")
    data = motion.to_dict()
    variants: list[dict[str, Any]] = [
        dict(data, name="wave2"),
        dict(data, description="hi!"),
        dict(data, loop=True),
    ]
    for i, keyframe in enumerate(data["keyframes"]):
        for field, value in keyframe.items():
            if i == 0 and field == "t_s":
                continue
            keyframes = [dict(k) for k in data["keyframes"]]
            if field == "interpolation":
                keyframes[i][field] = "ease-in-out"
            else:
                # 1e-9 relative: far below what matters, above the angles' 12 digits.
                keyframes[i][field] = value + 1e-9 * max(1.0, abs(value))
            variants.append(dict(data, keyframes=keyframes))
    assert len(variants) == 3 + 3 * 8 - 1
    hashes = {motion.sha256()} | {Motion.from_dict(v).sha256() for v in variants}
    assert len(hashes) == 1 + len(variants)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"speed": 2}, "speed: unknown field; a motion has only format, name, description, "
         "loop, soundtrack, keyframes"),
        ({"format": "ixi-motion/3"}, 'format = "ixi-motion/3" is not supported: it must be '
         '"ixi-motion/2" or "ixi-motion/1"'),
        ({"keyframes": {"t_s": 0}}, "keyframes must be a list, not an object"),
        ({"keyframes": [1, 2]}, "keyframes[0] must be an object, not a number"),
    ],
)  # fmt: skip
def test_from_dict_checks_the_structure(change: dict[str, Any], message: str) -> None:
    data = Motion(**_base()).to_dict() | change
    with pytest.raises(MotionError) as info:
        Motion.from_dict(data)
    assert str(info.value) == message


def test_from_dict_checks_each_keyframe() -> None:
    data = Motion(**_base()).to_dict()
    keyframes = data["keyframes"]
    cases = [
        ({**keyframes[1], "x_mm": "1.0"}, 'keyframes[1].x_mm = "1.0" at t_s = 0.5 must be a '
         "number, not a string"),
        ({**keyframes[1], "yaw_deg": True}, "keyframes[1].yaw_deg = true at t_s = 0.5 must be a "
         "number, not a boolean"),
        ({**keyframes[1], "speed": 1}, "keyframes[1].speed: unknown field; a keyframe has only "
         "t_s, x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg, interpolation, handles"),
        ({k: v for k, v in keyframes[1].items() if k != "z_mm"}, "keyframes[1].z_mm is missing"),
    ]  # fmt: skip
    for keyframe, message in cases:
        with pytest.raises(MotionError) as info:
            Motion.from_dict(dict(data, keyframes=[keyframes[0], keyframe, keyframes[2]]))
        assert str(info.value) == message
