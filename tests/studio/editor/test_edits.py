"""The editor's edits: each a pure function of a motion, refusing what it cannot do in words."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.motion import Interpolation, Motion
from studio.editor import edits
from studio.editor.edits import EditError


def _motion(loop: bool = False) -> Motion:
    poses = np.zeros((4, 6))
    poses[1] = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
    poses[2] = [-1.0, 0.5, 0.0, -0.1, 0.0, 0.1]
    kinds = ["minimum-jerk", "linear", "cubic", "cubic"]
    return Motion.create("wave", [0.0, 1.0, 2.0, 3.0], poses, kinds, loop=loop)


def test_set_pose_changes_one_keyframe_and_closes_a_loop() -> None:
    m = edits.set_pose(_motion(), 1, [4.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert m.poses[1, 0] == 4.0 and np.array_equal(m.poses[2], _motion().poses[2])
    looped = edits.set_pose(_motion(loop=True), 0, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert np.array_equal(looped.poses[0], looped.poses[-1])


def test_set_time_keeps_the_order_and_the_start() -> None:
    assert edits.set_time(_motion(), 2, 2.5).times_s[2] == 2.5
    assert edits.set_time(_motion(), 3, 7.0).duration_s == 7.0
    with pytest.raises(EditError, match=r"keyframe 2 can move between 1\.010 s and 2\.990 s"):
        edits.set_time(_motion(), 2, 3.5)
    with pytest.raises(EditError, match="stays at 0 s"):
        edits.set_time(_motion(), 0, 0.5)


def test_add_at_the_playhead_keeps_the_path_and_selects_the_new_keyframe() -> None:
    m, k = edits.add_at(_motion(), 0.5)
    assert k == 1 and len(m.times_s) == 5
    assert np.allclose(m.poses[1], _motion().at_time(0.5)[0])
    assert m.interpolations[1] is Interpolation.MINIMUM_JERK
    end, k_end = edits.add_at(_motion(), 3.0)
    assert k_end == 4 and end.duration_s == 3.0 + edits.APPEND_AFTER_S
    with pytest.raises(EditError, match=r"there is a keyframe at 1\.000 s already"):
        edits.add_at(_motion(), 1.004)
    with pytest.raises(EditError, match="looping motion ends where it starts"):
        edits.add_at(_motion(loop=True), 3.0)


def test_duplicate_delete_and_interpolation() -> None:
    m, k = edits.duplicate(_motion(), 1)
    assert k == 2 and m.times_s[2] == 1.5 and np.array_equal(m.poses[2], m.poses[1])
    shorter = edits.delete(_motion(), 0)
    assert shorter.times_s[0] == 0.0 and len(shorter.times_s) == 3
    assert np.array_equal(shorter.poses[0], _motion().poses[1])
    assert edits.set_interpolation(_motion(), 0, "hold").interpolations[0] is Interpolation.HOLD
    with pytest.raises(EditError, match="at least two keyframes"):
        edits.delete(edits.blank("two"), 0)
    with pytest.raises(EditError, match="keyframe 9 does not exist"):
        edits.delete(_motion(), 9)


def test_mirror_swaps_left_and_right_and_twice_is_the_same_motion() -> None:
    one = edits.mirror(_motion(), 1)
    x, y, z, roll, pitch, yaw = one.poses[1]
    assert (x, y, z, roll, pitch, yaw) == (-1.0, 2.0, 3.0, 0.1, -0.2, -0.3)
    twice = edits.mirror(edits.mirror(_motion()))
    assert twice.sha256() == _motion().sha256()
    assert math.isclose(edits.mirror(_motion()).poses[2, 0], 1.0)


def _with_handles() -> Motion:
    """`_motion` as bezier segments, keyframes 1 and 2 with handles on every channel."""
    m = _motion()
    handles = np.full((4, 6, 2, 2), np.nan)
    handles[1, :, 0] = (-0.2, 0.05)  # in: 0.2 s before, 0.05 lower (mm or rad)
    handles[1, :, 1] = (0.3, -0.05)
    handles[2, :, 0] = (-0.25, 0.02)
    handles[2, :, 1] = (0.25, -0.02)
    return Motion.create("wave", m.times_s, m.poses, ["bezier"] * 4, handles=handles)


def test_edits_that_add_or_remove_keyframes_keep_the_others_handles() -> None:
    m = _with_handles()
    assert m.handles is not None
    copied, k = edits.duplicate(m, 1)
    assert copied.handles is not None and copied.handles.shape == (5, 6, 2, 2)
    assert np.isnan(copied.handles[k]).all()  # the copy's handles are automatic
    np.testing.assert_array_equal(np.delete(copied.handles, k, axis=0), m.handles)
    added, k = edits.add_at(m, 2.5)
    assert added.handles is not None and np.isnan(added.handles[k]).all()
    np.testing.assert_array_equal(np.delete(added.handles, k, axis=0), m.handles)
    shorter = edits.delete(m, 1)
    assert shorter.handles is not None
    np.testing.assert_array_equal(shorter.handles, m.handles[[0, 2, 3]])


def test_mirror_turns_the_handles_with_their_channels() -> None:
    m = _with_handles()
    assert m.handles is not None
    one = edits.mirror(m, 1)
    assert one.handles is not None
    np.testing.assert_array_equal(
        one.handles[1, :, :, 1], m.handles[1, :, :, 1] * edits.MIRROR[:, None]
    )
    np.testing.assert_array_equal(one.handles[1, :, :, 0], m.handles[1, :, :, 0])  # times kept
    np.testing.assert_array_equal(one.handles[2], m.handles[2])
    assert edits.mirror(edits.mirror(m)).sha256() == m.sha256()
    # the mirrored motion's samples are the mirror of the motion's
    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(edits.mirror(m).at_time(t), m.at_time(t) * edits.MIRROR, atol=1e-12)
