"""Rotations against scipy, and the angular-velocity map against finite differences."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from engine.rotations import angular_velocity_map, rotation_matrices
from tests.poses import box_poses


def test_matches_scipy_intrinsic_zyx() -> None:
    rpy = box_poses(2000, seed=1)[:, 3:] * 3  # beyond the box too: up to ±135°
    expected = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    np.testing.assert_allclose(rotation_matrices(rpy), expected, atol=1e-14)


def test_rotation_matrices_are_proper() -> None:
    R = rotation_matrices(box_poses(1000, seed=2)[:, 3:])
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


def test_angular_velocity_map_against_finite_differences() -> None:
    rpy = box_poses(200, seed=3)[:, 3:]
    E = angular_velocity_map(rpy)
    h = 1e-6
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        dR = (rotation_matrices(rpy + step) - rotation_matrices(rpy - step)) / (2 * h)
        # dR Rᵀ = [ω]×, the skew matrix of the spatial angular velocity per unit rate.
        W = dR @ rotation_matrices(rpy).transpose(0, 2, 1)
        omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
        np.testing.assert_allclose(omega, E[:, :, j], atol=1e-8)
