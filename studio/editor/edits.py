"""The editor's edits of a motion as pure functions: each returns a new `Motion` or raises.

Every function checks what the editor would otherwise get wrong and raises `EditError` with a
sentence that says how to fix it; the `Motion` constructor checks the rest (`MotionError`).
A looping motion's first and last keyframes are one pose: editing either edits both.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from engine.errors import IxiError
from engine.motion import Interpolation, Motion

FloatArray = npt.NDArray[np.float64]

MIN_GAP_S = 0.01
"""Two keyframes closer than this in time are refused: a 10 ms segment is 5 samples at 500 Hz,
shorter than any motion the motors can follow."""
APPEND_AFTER_S = 1.0
"""Adding or duplicating at the end puts the new keyframe this long after the last one."""
MIRROR = np.array([-1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
"""Mirroring left and right (x → −x) keeps y, z and roll (a nod) and turns pitch and yaw the
other way: M R M with M = diag(−1, 1, 1) maps Rz(ψ) Ry(θ) Rx(φ) to Rz(−ψ) Ry(−θ) Rx(φ)."""


class EditError(IxiError):
    """An edit the motion cannot take, in words that say what to do instead."""


def _with(
    motion: Motion,
    times: FloatArray,
    poses: FloatArray,
    kinds: list[Interpolation],
    handles: FloatArray | None = None,
) -> Motion:
    """``motion`` with these keyframes; ``handles`` (K, 6, 2, 2) its bezier handles, or None to
    keep the motion's (the keyframes' count unchanged)."""
    kept = motion.handles if handles is None else handles
    return dataclasses.replace(
        motion, times_s=times, poses=poses, interpolations=tuple(kinds), handles=kept
    )


def _handles_inserted(motion: Motion, k: int) -> FloatArray | None:
    """The motion's handles with an automatic (NaN) keyframe's inserted at k; None if it has
    none."""
    if motion.handles is None:
        return None
    return np.insert(np.array(motion.handles), k, np.nan, axis=0)


def _index(motion: Motion, k: int) -> int:
    count = len(motion.times_s)
    if not 0 <= k < count:
        raise EditError(f"keyframe {k} does not exist: the motion has keyframes 0 to {count - 1}")
    return k


def _closed(motion: Motion, poses: FloatArray, k: int) -> FloatArray:
    """A looping motion's ends are one pose: copy keyframe k's pose to the other end."""
    last = len(poses) - 1
    if motion.loop and k in (0, last):
        poses[last - k] = poses[k]
    return poses


def set_pose(motion: Motion, k: int, pose: npt.ArrayLike) -> Motion:
    """Keyframe k at ``pose`` (6,) [x, y, z mm, roll, pitch, yaw rad]."""
    k = _index(motion, k)
    poses = np.array(motion.poses)
    poses[k] = np.asarray(pose, dtype=np.float64).reshape(6)
    return _with(
        motion, motion.times_s.copy(), _closed(motion, poses, k), list(motion.interpolations)
    )


def set_component(motion: Motion, k: int, j: int, value: float) -> Motion:
    """Keyframe k with pose component j (0–5: x, y, z mm, roll, pitch, yaw rad) at ``value``."""
    pose = np.array(motion.poses[_index(motion, k)])
    pose[j] = value
    return set_pose(motion, k, pose)


def set_time(motion: Motion, k: int, t_s: float) -> Motion:
    """Keyframe k moved to ``t_s``, between its neighbours (its order does not change)."""
    k = _index(motion, k)
    times = np.array(motion.times_s)
    if k == 0:
        if t_s != 0.0:
            raise EditError("keyframe 0 is the start of the motion and stays at 0 s")
        return motion
    low = times[k - 1] + MIN_GAP_S
    high = times[k + 1] - MIN_GAP_S if k + 1 < len(times) else math.inf
    if not (math.isfinite(t_s) and low <= t_s <= high):
        upper = f"{high:.3f} s" if math.isfinite(high) else "the end"
        raise EditError(
            f"keyframe {k} can move between {low:.3f} s and {upper} (its neighbours keep "
            f"{MIN_GAP_S * 1000:.0f} ms away); {t_s:.3f} s is outside"
        )
    times[k] = t_s
    return _with(motion, times, np.array(motion.poses), list(motion.interpolations))


def set_interpolation(motion: Motion, k: int, kind: Interpolation | str) -> Motion:
    """The segment that starts at keyframe k interpolated as ``kind``."""
    k = _index(motion, k)
    kinds = list(motion.interpolations)
    kinds[k] = Interpolation(kind)
    return _with(motion, motion.times_s.copy(), np.array(motion.poses), kinds)


def add_at(motion: Motion, t_s: float) -> tuple[Motion, int]:
    """A keyframe at ``t_s`` on the motion as it is (the path does not change shape, except in
    a cubic run, whose spline gets one more knot), and its index. At or past the end the new
    keyframe comes `APPEND_AFTER_S` after the last, at the last pose, as a pause."""
    times, poses, kinds = (
        np.array(motion.times_s),
        np.array(motion.poses),
        list(motion.interpolations),
    )
    if t_s >= times[-1] - MIN_GAP_S:
        if motion.loop:
            raise EditError(
                "a looping motion ends where it starts: add keyframes before its end, or turn "
                "the loop off first"
            )
        t_new, pose, k = times[-1] + APPEND_AFTER_S, poses[-1], len(times)
        kind = kinds[-1]
    else:
        t_new = max(float(t_s), 0.0)
        k = int(np.searchsorted(times, t_new, side="right"))
        nearest = int(np.argmin(np.abs(times - t_new)))
        if abs(times[nearest] - t_new) < MIN_GAP_S:
            raise EditError(
                f"there is a keyframe at {times[nearest]:.3f} s already: move the playhead at "
                f"least {MIN_GAP_S * 1000:.0f} ms away from it to add one"
            )
        pose, kind = motion.at_time(t_new)[0], kinds[k - 1]
    times = np.insert(times, k, t_new)
    poses = np.insert(poses, k, pose, axis=0)
    kinds.insert(k, kind)
    return _with(motion, times, poses, kinds, _handles_inserted(motion, k)), k


def duplicate(motion: Motion, k: int) -> tuple[Motion, int]:
    """A copy of keyframe k halfway to the next one (a pause there), and the copy's index."""
    k = _index(motion, k)
    times = motion.times_s
    if k + 1 < len(times):
        t_new = 0.5 * (times[k] + times[k + 1])
        if times[k + 1] - times[k] < 2 * MIN_GAP_S:
            raise EditError(f"segment {k} is too short to hold one more keyframe")
    elif motion.loop:
        raise EditError("the last keyframe of a loop is its first: duplicate another one")
    else:
        t_new = times[k] + APPEND_AFTER_S
    new_times = np.insert(np.array(times), k + 1, t_new)
    poses = np.insert(np.array(motion.poses), k + 1, motion.poses[k], axis=0)
    kinds = list(motion.interpolations)
    kinds.insert(k + 1, kinds[k])
    return _with(motion, new_times, poses, kinds, _handles_inserted(motion, k + 1)), k + 1


def delete(motion: Motion, k: int) -> Motion:
    """The motion without keyframe k. Deleting the first makes the second the start (the times
    shift so that it is at 0 s)."""
    k = _index(motion, k)
    count = len(motion.times_s)
    if count <= 2:
        raise EditError("a motion needs at least two keyframes: add one before deleting this")
    if motion.loop and k in (0, count - 1):
        raise EditError("the first and last keyframes of a loop are one pose: delete another")
    times = np.delete(np.array(motion.times_s), k)
    if k == 0:
        times -= times[0]
    poses = np.delete(np.array(motion.poses), k, axis=0)
    kinds = list(motion.interpolations)
    del kinds[k]
    handles = None if motion.handles is None else np.delete(np.array(motion.handles), k, axis=0)
    return _with(motion, times, poses, kinds, handles)


def mirror(motion: Motion, k: int | None = None) -> Motion:
    """Left and right swapped (`MIRROR`) for keyframe k, or for every keyframe when k is None."""
    poses = np.array(motion.poses)
    handles = None if motion.handles is None else np.array(motion.handles)
    rows = slice(None) if k is None else _index(motion, k)
    poses[rows] *= MIRROR
    if handles is not None:
        handles[rows, :, :, 1] *= MIRROR[:, None]  # a handle's rise turns with its channel
    if k is not None:
        poses = _closed(motion, poses, k)
    return _with(motion, motion.times_s.copy(), poses, list(motion.interpolations), handles)


def blank(name: str, duration_s: float = 2.0) -> Motion:
    """A new motion: two keyframes at home, `duration_s` apart, minimum-jerk."""
    return Motion.create(
        name, [0.0, duration_s], np.zeros((2, 6)), [Interpolation.MINIMUM_JERK] * 2
    )
