"""The cartoon ease: ends, rest, the documented anticipation and overshoot, exact derivatives."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from engine.interpolation import CARTOON_BACK, SHAPES, Interpolation
from engine.motion import Motion

C = CARTOON_BACK
FloatArray = npt.NDArray[np.float64]


def cartoon(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    shape = SHAPES[Interpolation.CARTOON]
    assert shape is not None
    return shape(tau)


def test_the_constant_is_the_sdks() -> None:
    assert pytest.approx(2.5949095, abs=1e-15) == C


def test_ends_middle_and_symmetry() -> None:
    s, ds, dds = cartoon(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_array_equal(s, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(ds[[0, 2]], 0.0)  # rest to rest
    assert ds[1] == pytest.approx(C + 3.0)  # the peak speed, 5.59 δ/h
    np.testing.assert_allclose(dds[[0, 2]], [-4.0 * C, 4.0 * C])
    tau = np.linspace(0.0, 1.0, 1001)
    forward, backward = cartoon(tau)[0], cartoon(1.0 - tau)[0]
    np.testing.assert_allclose(forward + backward, 1.0, rtol=0, atol=1e-15)


def test_the_documented_anticipation_and_overshoot() -> None:
    """Least s −2c³/(27(c + 1)²) = −0.1002 at τ = c/(3(c + 1)) = 0.2406, largest 1.1002 at
    0.7594: 10 % of the move backwards first, 10 % past the end."""
    tau = np.linspace(0.0, 1.0, 2_000_001)
    s = cartoon(tau)[0]
    low, high = int(np.argmin(s)), int(np.argmax(s))
    depth = 2.0 * C**3 / (27.0 * (C + 1.0) ** 2)
    assert s[low] == pytest.approx(-depth, abs=1e-12)
    assert s[high] == pytest.approx(1.0 + depth, abs=1e-12)
    assert tau[low] == pytest.approx(C / (3.0 * (C + 1.0)), abs=1e-6)
    assert tau[high] == pytest.approx(1.0 - C / (3.0 * (C + 1.0)), abs=1e-6)
    assert round(depth, 4) == 0.1002 and round(tau[low], 4) == 0.2406


def test_derivatives_are_exact_and_the_acceleration_jumps_in_the_middle() -> None:
    tau = np.concatenate((np.linspace(0.01, 0.49, 200), np.linspace(0.51, 0.99, 200)))
    h = 1e-6
    _, ds, dds = cartoon(tau)
    np.testing.assert_allclose(ds, (cartoon(tau + h)[0] - cartoon(tau - h)[0]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(
        dds, (cartoon(tau + h)[1] - cartoon(tau - h)[1]) / (2 * h), atol=1e-6
    )
    speeds, accelerations = cartoon(np.array([np.nextafter(0.5, 0.0), 0.5]))[1:]
    np.testing.assert_allclose(speeds, [C + 3.0, C + 3.0])  # continuous in the middle
    np.testing.assert_allclose(accelerations, [8.0 * C + 12.0, -(8.0 * C + 12.0)], rtol=1e-9)


def test_a_cartoon_segment_in_a_motion() -> None:
    poses = np.zeros((3, 6))
    poses[1] = [2.0, 0.0, 0.0, math.radians(10.0), 0.0, 0.0]
    motion = Motion.create("toon", [0.0, 0.8, 1.6], poses, ["cartoon", "cartoon", "hold"])
    t = motion.sample_times()
    roll = motion.at_time(t)[:, 3]
    assert math.degrees(roll.max()) == pytest.approx(11.0, abs=0.01)  # 10 % past 10°
    assert math.degrees(roll.min()) == pytest.approx(-1.0, abs=0.01)  # 10 % back, twice
    np.testing.assert_allclose(motion.evaluate([0.0, 0.8], 1), 0.0, atol=1e-12)
    accelerations = motion.evaluate([0.0], 2)[0]
    np.testing.assert_allclose(accelerations, -4.0 * C * poses[1] / 0.8**2, rtol=1e-12)
    assert motion.oldest_format == "ixi-motion/2"
