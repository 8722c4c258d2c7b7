"""Roll-pitch-yaw rotations of the ring, vectorized over N poses (thesis eq. 4.8)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def rotation_matrices(rpy_rad: FloatArray) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for each row of ``rpy_rad`` (N, 3); returns (N, 3, 3).

    Entry by entry as in the thesis's H_trans (4.8), from `rotation_entries`: several times
    faster than composing three stacked matrices; the test suite checks it against scipy.
    """
    R: FloatArray = np.concatenate(rotation_entries(rpy_rad), axis=1).reshape(-1, 3, 3)
    return R


def rotation_entries(rpy_rad: FloatArray) -> tuple[FloatArray, ...]:
    """The nine entries R00, R01, R02, R10, …, R22 of R = Rz(yaw) Ry(pitch) Rx(roll), each (N, 1).

    Columns broadcast against per-wheel constants of shape (6,), so that hot loops work on
    (N, 6) arrays per component, which numpy runs faster than (N, 6, 3) stacks.
    """
    roll, pitch, yaw = rpy_rad[:, 0:1], rpy_rad[:, 1:2], rpy_rad[:, 2:3]
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    spcy, spsy = sp * cy, sp * sy
    return (
        cp * cy, sr * spcy - cr * sy, cr * spcy + sr * sy,
        cp * sy, sr * spsy + cr * cy, cr * spsy - sr * cy,
        -sp, sr * cp, cr * cp,
    )  # fmt: skip


def angular_velocity_map(rpy_rad: FloatArray) -> FloatArray:
    """E (N, 3, 3) with ω_base = E · d(roll, pitch, yaw)/dt for R = Rz(yaw) Ry(pitch) Rx(roll).

    Column 0 is Rz Ry x̂ (roll turns about the twice-rotated x axis), column 1 is Rz ŷ,
    column 2 is ẑ. Singular at pitch = ±π/2, far outside the robot's workspace.
    """
    pitch, yaw = rpy_rad[:, 1], rpy_rad[:, 2]
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    E = np.zeros((rpy_rad.shape[0], 3, 3))
    E[:, 0, 0] = cp * cy
    E[:, 1, 0] = cp * sy
    E[:, 2, 0] = -sp
    E[:, 0, 1] = -sy
    E[:, 1, 1] = cy
    E[:, 2, 2] = 1.0
    return E


def place(points_ring: FloatArray, poses: FloatArray) -> FloatArray:
    """Points fixed in the ring frame (K, 3), in the base frame for poses (N, 6): (N, K, 3).

    p_base = R_base_ring · p_ring + t, with t = poses[:, :3] in mm.
    """
    R_base_ring = rotation_matrices(poses[:, 3:])
    placed: FloatArray = (R_base_ring @ points_ring.T).transpose(0, 2, 1) + poses[:, None, :3]
    return placed
