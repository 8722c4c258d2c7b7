"""The motion library, trajectories/*.json: every motion approved without warnings, canonical,
at rest at its ends, and the issue's motions all there (trajectories/README.md)."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from engine.motion import Interpolation, Motion
from engine.review import Review, review
from studio.motion_file import load_motion, motion_file_text

LIBRARY = Path(__file__).resolve().parents[2] / "trajectories"
FILES = sorted(LIBRARY.glob("*.json"))
REQUIRED = (
    "nod-yes",
    "shake-no",
    "look-around",
    "curious-tilt",
    "happy-bounce",
    "surprised",
    "sleepy",
    "breathing-idle",
    "dance",
    "listening",
    "xy-circle",
)
"""The motions issue 4 asks for."""
MIN_MARGIN_MM = 0.3
"""Every sample stays this far inside the workspace: the review's caution band (0.2 mm) plus
room for a robot that differs from the profile."""
AT_REST = 1e-9
"""Speed (mm/s, rad/s) below which a motion's end counts as at rest."""


@cache
def _motion(name: str) -> Motion:
    return load_motion(LIBRARY / f"{name}.json")


@cache
def _review(name: str) -> Review:
    return review(_motion(name))


def test_the_library_has_the_required_motions() -> None:
    names = {path.stem for path in FILES}
    assert set(REQUIRED) <= names, f"missing: {sorted(set(REQUIRED) - names)}"


@pytest.mark.parametrize("path", FILES, ids=[path.name for path in FILES])
def test_motion_is_approved_without_warnings(path: Path) -> None:
    result = _review(path.stem)
    assert result.approved, result.reason
    assert not result.warnings, "; ".join(result.warnings)
    margin = float(result.check.margin.min())
    assert margin >= MIN_MARGIN_MM, f"{margin:.3f} mm from the workspace's edge"


@pytest.mark.parametrize("path", FILES, ids=[path.name for path in FILES])
def test_motion_file_is_canonical_and_described(path: Path) -> None:
    motion = _motion(path.stem)
    assert motion.name == path.stem, "the file name is the motion's name"
    assert path.read_text("utf-8") == motion_file_text(motion), "write it with save_motion"
    # Say how long it is, in the description: "2.6 s".
    assert f"{motion.duration_s:.1f} s" in motion.description
    assert len(motion.description) >= 80, "say what it expresses and when an app would use it"


@pytest.mark.parametrize("path", FILES, ids=[path.name for path in FILES])
def test_hold_only_pauses(path: Path) -> None:
    motion = _motion(path.stem)
    for i, kind in enumerate(motion.segment_interpolations):
        if kind is Interpolation.HOLD:
            assert np.array_equal(motion.poses[i], motion.poses[i + 1]), (
                f"keyframes[{i}] holds into a different pose: a step"
            )


@pytest.mark.parametrize("path", FILES, ids=[path.name for path in FILES])
def test_motion_starts_and_ends_at_rest(path: Path) -> None:
    """At home and still at both ends, so that an app can chain any two; a loop instead wraps
    without a jump in pose or speed."""
    motion = _motion(path.stem)
    ends = np.array([0.0, motion.duration_s])
    if motion.loop:
        start, end = motion.evaluate([0.0, np.nextafter(motion.duration_s, 0.0)], 1)
        np.testing.assert_allclose(end, start, atol=1e-6)
        return
    np.testing.assert_array_equal(motion.at_time(ends), np.zeros((2, 6)))
    assert np.abs(motion.evaluate(ends, 1)).max() < AT_REST


def test_breathing_idle_loops() -> None:
    motion = _motion("breathing-idle")
    assert motion.loop
    np.testing.assert_array_equal(motion.poses[-1], motion.poses[0])
    # A periodic spline: the same speed and acceleration on both sides of the wrap.
    just_before = np.nextafter(motion.duration_s, 0.0)
    for order in (1, 2):
        before, after = motion.evaluate([just_before, 0.0], order)
        np.testing.assert_allclose(before, after, atol=1e-6)


def test_xy_circle_wheels_follow_1_hz_sinusoids() -> None:
    """Thesis 7.3, figure 7.8: in the steady part (full radius, whole periods) the head moves on
    a circle in the xy-plane without turning, and each wheel's reference is a 1 Hz sinusoid."""
    motion, result = _motion("xy-circle"), _review("xy-circle")
    poses, t = result.poses, result.t_s
    np.testing.assert_array_equal(poses[:, 2:], 0.0)
    radius = np.hypot(poses[:, 0], poses[:, 1])
    steady = np.flatnonzero(radius > radius.max() - 1e-3)
    start = int(steady[0])
    periods = int(np.floor(t[steady[-1]] - t[start] + 1e-9))
    assert periods >= 3
    stop = start + round(periods * result.rate_hz)
    assert radius[start:stop].min() > radius.max() - 1e-3, "the radius stays in the steady part"
    match = re.search(r"radius (?:of )?([0-9.]+) mm", motion.description)
    assert match is not None, "the description says the radius"
    assert float(match.group(1)) == pytest.approx(radius.max(), abs=1e-3)

    references = result.references[start:stop]
    spectrum = np.abs(np.fft.rfft(references - references.mean(axis=0), axis=0)) ** 2
    frequencies = np.fft.rfftfreq(stop - start, 1.0 / result.rate_hz)
    np.testing.assert_allclose(frequencies[np.argmax(spectrum, axis=0)], 1.0)
    # Near-sinusoidal: almost all of each wheel's motion is in the 1 Hz bin.
    share = spectrum.max(axis=0) / spectrum.sum(axis=0)
    assert share.min() > 0.99, share
