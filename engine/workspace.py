"""The reachable workspace: the five feasibility tests of thesis 5.1, with signed margins.

`check(geometry, poses)` tells, for every pose, which tests fail and by how much. Each test gives
a margin that is ≥ 0 exactly when it passes, in mm for the geometric tests and rad for the
angular ones, so that a failure says which part of the robot is at fault and how far off it is.
docs/workspace.md draws each test.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.geometry import N_WHEELS, Geometry
from engine.kinematics import checked_rows, rotated_joints, wheel_equation
from engine.rotations import rotation_entries

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]


class Test(enum.IntFlag):
    """The bits of `Check.failed`, one per test of thesis 5.1."""

    __test__ = False  # not a pytest test class, whatever its name

    SUPPORT = 1
    """A hole edge of the ring meets the bottom support or the top stop."""
    TUBES = 2
    """A support tube leaves its hole: it meets the hole's top or bottom edge."""
    COVERING = 4
    """A rod meets the plastic covering of its wheel axis."""
    LINK_ANGLES = 8
    """A rod's flex-angle or ring-angle at the ring is out of range."""
    WHEEL = 16
    """A wheel angle is out of range, or the rod cannot reach its crank circle at all."""


SUPPORT_TESTS = Test.SUPPORT | Test.TUBES
"""The tests of the support structure: the thesis wants them to bound the workspace."""

MARGIN_COLUMNS = ("support_mm", "tubes_mm", "covering_mm", "link_angles_rad", "wheel_rad")
"""The columns of `Check.margins`, in the order of the `Test` bits."""

_CHUNK = 1 << 13
"""Poses per inner batch: keeps the (chunk, 6) temporaries in cache."""

CHECK_VERSION = 1
"""Bumped whenever the tests change what they compute: stored tables of older versions are
rebuilt even when the robot profile has not changed."""


@dataclass(frozen=True)
class Check:
    """Feasibility of N poses."""

    feasible: BoolArray
    """(N,) True where every test passes."""
    failed: UInt8Array
    """(N,) bitmask of the failed tests (`Test` flags); 0 where feasible."""
    margins: FloatArray
    """(N, 5) signed margin of each test, ≥ 0 where it passes (columns: `MARGIN_COLUMNS`):
    support and tubes and covering clearances in mm, the link angles' and wheel angles' distance
    to their limits in rad (the wheel column turns negative also where a rod cannot reach)."""
    margin: FloatArray
    """(N,) the least margin on a common scale, in mm: angular margins are turned into the
    distance the part's end travels, the rod length for link angles and the crank radius for
    wheel angles. ≥ 0 exactly where feasible."""


def check(geometry: Geometry, poses: FloatArray) -> Check:
    """Run the five tests of thesis 5.1 on poses (N, 6) [x, y, z mm, roll, pitch, yaw rad]."""
    poses = checked_rows("poses", poses)
    n = poses.shape[0]
    margins = np.empty((n, len(MARGIN_COLUMNS)))
    # Far outside the workspace some intermediate values overflow or divide by zero; every
    # margin is still a number there (or NaN, counted as failed), so the warnings are noise.
    with np.errstate(all="ignore"):
        for start in range(0, n, _CHUNK):
            stop = min(start + _CHUNK, n)
            margins[start:stop] = _margins(geometry, poses[start:stop])
    # NaN would mean a test could not be evaluated: count it as failed, never as passed.
    passed = margins >= 0.0
    bits = np.array([int(t) for t in Test], dtype=np.uint8)
    failed = ((~passed) * bits).sum(axis=1, dtype=np.uint8)
    lengths = float(geometry.link_lengths.mean())
    scale = np.array([1.0, 1.0, 1.0, lengths, geometry.wheel_radius])
    return Check(
        feasible=failed == 0,
        failed=failed,
        margins=margins,
        margin=(margins * scale).min(axis=1),
    )


def _margins(g: Geometry, p: FloatArray) -> FloatArray:
    """The five margins (n, 5) of one chunk of poses, structure-of-arrays throughout."""
    R = rotation_entries(p[:, 3:])
    x, y, z = p[:, 0:1], p[:, 1:2], p[:, 2:3]

    out = np.empty((p.shape[0], len(MARGIN_COLUMNS)))
    out[:, 0] = _support_margin(g, R[6], R[7], R[8], z)
    out[:, 1] = _tube_margin(g, R, x, y, z)

    # Ring joints T, and d = T − B for the closed-form IK (as in engine.kinematics.inverse).
    qx, qy, qz = rotated_joints(g, R)
    Tx, Ty, Tz = qx + x, qy + y, qz + z
    B, C, U, r = g.wheel_centers, g.crank_dirs, g.crank_ups, g.wheel_radius
    a, b, k = wheel_equation(g, Tx - B[:, 0], Ty - B[:, 1], Tz - B[:, 2])
    disc = a * a + b * b - k * k
    with np.errstate(divide="ignore", invalid="ignore"):
        # Where the sphere misses the circle (disc < 0) this continues the root through the
        # tangency (s = 0), so that the other tests still see a nearby crank position.
        t = (k - a) / (b + np.sqrt(np.maximum(disc, 0.0)))
        # Distance from tangency: sin of half the angle between the two roots, negative beyond.
        reach = np.sign(disc) * np.sqrt(np.abs(disc)) / np.sqrt(a * a + b * b)
    t = np.nan_to_num(t, nan=np.inf)
    theta = 2.0 * np.arctan(t)
    low, high = g.wheel_limits
    out[:, 4] = np.minimum(np.minimum(theta - low, high - theta), reach).min(axis=1)

    # Crank points from tan(θ/2), no trigonometry: cos θ = (1 − t²)/(1 + t²), sin θ = 2t/(1 + t²).
    t = np.clip(t, -1e6, 1e6)
    inv = 1.0 / (1.0 + t * t)
    cos_t, sin_t = (1.0 - t * t) * inv, 2.0 * t * inv
    Px = B[:, 0] + r * (cos_t * C[:, 0] + sin_t * U[:, 0])
    Py = B[:, 1] + r * (cos_t * C[:, 1] + sin_t * U[:, 1])
    Pz = B[:, 2] + r * (cos_t * C[:, 2] + sin_t * U[:, 2])
    out[:, 2] = _covering_margin(g, (Px, Py, Pz), (Tx, Ty, Tz))
    out[:, 3] = _link_angle_margin(g, R, (Px - Tx, Py - Ty, Pz - Tz))
    return out


def _support_margin(
    g: Geometry, R20: FloatArray, R21: FloatArray, R22: FloatArray, z: FloatArray
) -> FloatArray:
    """Clearance (n,) of the holes' bottom edges above the bottom support's face and of their top
    edges below the top stop, mm. Both supports are planes (their faces), so the test is exact:
    a circle of radius ρ with unit normal n reaches ρ·√(1 − n_z²) above and below its centre."""
    s = g.supports
    h = s.hole_centers
    centre_z = R20 * h[:, 0] + R21 * h[:, 1] + R22 * h[:, 2] + z  # (n, 3)
    half = 0.5 * s.ring_thickness * R22  # the edges' centres lie ±t/2 along the normal
    spread = s.hole_radius * np.sqrt(np.maximum(1.0 - R22 * R22, 0.0))
    bottom = (centre_z - half - spread) - s.bottom_z
    top = s.top_z - (centre_z + half + spread)
    margin: FloatArray = np.minimum(bottom, top).min(axis=1)
    return margin


def _tube_margin(
    g: Geometry, R: tuple[FloatArray, ...], x: FloatArray, y: FloatArray, z: FloatArray
) -> FloatArray:
    """Clearance (n,) of each tube inside its hole, mm: the hole radius less the farthest reach
    of the tube's section from the hole's centre, in the planes of the hole's top and bottom
    edges (ring frame).

    A vertical tube of radius ρ_t cuts a plane tilted by the ring in an ellipse with semi-axes
    ρ_t and ρ_t / |v_z| (v = Rᵀẑ, the tube's direction in the ring frame). The tube clears the
    edge circle exactly when that ellipse lies inside it. The farthest point of the ellipse from
    the hole's centre is found by Newton's method on its parameter (two steps from the
    direction of the offset, then compared with the ends of the major axis).
    """
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    s = g.supports
    gx, gy = s.tube_centers[:, 0], s.tube_centers[:, 1]  # (3,)
    # The tube's foot (gx, gy, 0) and direction ẑ in the ring frame: Rᵀ(g − p) and Rᵀẑ.
    ux, uy, uz = gx - x, gy - y, -z
    ax = R00 * ux + R10 * uy + R20 * uz
    ay = R01 * ux + R11 * uy + R21 * uz
    az = R02 * ux + R12 * uy + R22 * uz
    vx, vy, vz = R20, R21, R22
    tilt = np.sqrt(vx * vx + vy * vy)
    safe = tilt > 1e-12
    qx = np.where(safe, vx / np.where(safe, tilt, 1.0), 1.0)  # major axis of the section
    qy = np.where(safe, vy / np.where(safe, tilt, 1.0), 0.0)
    minor = s.tube_radius
    major = s.tube_radius / vz
    hx, hy = s.hole_centers[:, 0], s.hole_centers[:, 1]
    worst = None
    for edge_z in (-0.5 * s.ring_thickness, 0.5 * s.ring_thickness):
        lam = (edge_z - az) / vz
        ox, oy = ax + lam * vx - hx, ay + lam * vy - hy  # section centre from the hole centre
        d_q = ox * qx + oy * qy
        d_p = oy * qx - ox * qy  # along p = ẑ × q
        reach2 = _farthest_squared(d_p, d_q, minor, major)
        worst = reach2 if worst is None else np.maximum(worst, reach2)
    assert worst is not None
    margin: FloatArray = (s.hole_radius - np.sqrt(worst)).min(axis=1)
    return margin


def _farthest_squared(d_p: FloatArray, d_q: FloatArray, a: float, b: FloatArray) -> FloatArray:
    """max over τ of (d_p + a cos τ)² + (d_q + b sin τ)²: the farthest point of an ellipse
    (semi-axes a along p, b ≥ a along q, centred at (d_p, d_q)) from the origin, squared.

    Newton's method on τ, carried as the unit vector (cos τ, sin τ) and turned by
    (1, δ)/√(1 + δ²) each step (no trigonometric calls). Two steps from the offset's direction
    reach machine precision once the offset is large against the ellipse's flattening
    (|d| ≥ 8 (b − a), nearly every case: the sections of a tube through a ring tilted by 25° are
    within 10 % of a circle). Closer to the centre F can have two maxima: there the search also
    starts from the end of the major axis on the offset's side and takes six steps from each.
    """
    b = np.broadcast_to(b, d_p.shape)
    best = _farthest_from(d_p, d_q, a, b, _direction_start(d_p, d_q, a, b), steps=2)
    hard = np.hypot(d_p, d_q) < 8.0 * (b - a)
    if hard.any():
        p, q, bh = d_p[hard], d_q[hard], b[hard]
        from_direction = _farthest_from(p, q, a, bh, _direction_start(p, q, a, bh), steps=6)
        end = (np.zeros_like(q), np.where(q < 0.0, -1.0, 1.0))
        best[hard] = np.maximum(from_direction, _farthest_from(p, q, a, bh, end, steps=6))
    return best


def _direction_start(
    d_p: FloatArray, d_q: FloatArray, a: float, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(cos τ, sin τ) of the ellipse point whose normal points along the offset, roughly."""
    A, Bq = a * d_p, b * d_q
    norm = np.sqrt(A * A + Bq * Bq)
    flat = norm == 0.0
    safe = np.where(flat, 1.0, norm)
    return np.where(flat, 0.0, A / safe), np.where(flat, 1.0, Bq / safe)


def _farthest_from(
    d_p: FloatArray,
    d_q: FloatArray,
    a: float,
    b: FloatArray,
    start: tuple[FloatArray, FloatArray],
    steps: int,
) -> FloatArray:
    """F at the local maximum Newton reaches from ``start``, or at the ends of the major axis
    if those are larger."""
    A, Bq, k = a * d_p, b * d_q, b * b - a * a
    c, s = start
    for _ in range(steps):
        # F'(τ)/2 and F''(τ)/2 of F(τ) = (d_p + a c)² + (d_q + b s)².
        first = Bq * c - A * s + k * s * c
        second = -A * c - Bq * s + k * (c * c - s * s)
        # Newton towards the maximum where F is concave; else a capped step uphill.
        concave = second < 0.0
        delta = np.where(concave, -first / np.where(concave, second, -1.0), first)
        delta = np.clip(delta, -0.5, 0.5)
        scale = 1.0 / np.sqrt(1.0 + delta * delta)
        c, s = (c - delta * s) * scale, (s + delta * c) * scale
    value = (d_p + a * c) ** 2 + (d_q + b * s) ** 2
    ends = np.maximum((d_q + b) ** 2, (d_q - b) ** 2) + d_p * d_p
    result: FloatArray = np.maximum(value, ends)
    return result


def _covering_margin(
    g: Geometry,
    P: tuple[FloatArray, FloatArray, FloatArray],
    T: tuple[FloatArray, FloatArray, FloatArray],
) -> FloatArray:
    """Clearance (n,) between each rod and its axis covering, mm: the shortest distance between
    the rod's segment P–T and the covering's segment, less the rod's and covering's radii
    (Ericson, Real-Time Collision Detection, 5.1.9)."""
    s = g.supports
    Q = np.repeat(s.covering_segments, 2, axis=0)  # (6, 2, 3): pair k covers wheels 2k, 2k+1
    q0, d2 = Q[:, 0, :], Q[:, 1, :] - Q[:, 0, :]
    e = np.sum(d2 * d2, axis=1)
    d1 = [T[i] - P[i] for i in range(3)]
    r0 = [P[i] - q0[:, i] for i in range(3)]
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    b = d1[0] * d2[:, 0] + d1[1] * d2[:, 1] + d1[2] * d2[:, 2]
    c = d1[0] * r0[0] + d1[1] * r0[1] + d1[2] * r0[2]
    f = r0[0] * d2[:, 0] + r0[1] * d2[:, 1] + r0[2] * d2[:, 2]
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        sc = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        tc = (b * sc + f) / e
        below, above = tc < 0.0, tc > 1.0
        sc = np.where(
            below, np.clip(-c / a, 0.0, 1.0), np.where(above, np.clip((b - c) / a, 0.0, 1.0), sc)
        )
        tc = np.clip(tc, 0.0, 1.0)
    gap2 = sum((r0[i] + d1[i] * sc - d2[:, i] * tc) ** 2 for i in range(3))
    margin: FloatArray = (np.sqrt(gap2) - (s.rod_radius + s.covering_radius)).min(axis=1)
    return margin


def joint_frames(g: Geometry) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each ring joint's frame (W0, C, A), three (6, 3) unit-vector arrays in the ring frame.

    W0 is the rod's direction at home, from the ring joint down to the crank. A is the
    rotational joint's axis: horizontal and square to the plane in which the rod leans, so that
    the ring-angle α swings the rod in that plane; C = W0 × A completes the frame. The flexible
    hinge bends the rod out of that plane by the flex-angle β:
    w = cos β (cos α W0 + sin α C) + sin β A (thesis figure 5.4a).
    """
    w0 = g.crank_points(np.zeros((1, N_WHEELS)))[0] - g.ring_joints
    w0 /= np.linalg.norm(w0, axis=1, keepdims=True)
    axis = np.cross(np.array([0.0, 0.0, 1.0]), w0)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return w0, np.cross(w0, axis), axis


def _link_angle_margin(
    g: Geometry, R: tuple[FloatArray, ...], rod: tuple[FloatArray, FloatArray, FloatArray]
) -> FloatArray:
    """Least distance (n,) of the rods' flex- and ring-angles to their limits, rad."""
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    w0, c_axis, a_axis = joint_frames(g)
    bx, by, bz = rod  # P − T in the base frame
    norm = np.sqrt(bx * bx + by * by + bz * bz)
    # Rᵀ(P − T)/|P − T|: the rod's direction in the ring frame.
    wx = (R00 * bx + R10 * by + R20 * bz) / norm
    wy = (R01 * bx + R11 * by + R21 * bz) / norm
    wz = (R02 * bx + R12 * by + R22 * bz) / norm

    def along(frame: FloatArray) -> FloatArray:
        return wx * frame[:, 0] + wy * frame[:, 1] + wz * frame[:, 2]

    flex = np.arcsin(np.clip(along(a_axis), -1.0, 1.0))
    swing = np.arctan2(along(c_axis), along(w0))
    s = g.supports
    flex_margin = np.minimum(flex - s.flex_limits[0], s.flex_limits[1] - flex)
    ring_margin = np.minimum(swing - s.ring_angle_limits[0], s.ring_angle_limits[1] - swing)
    margin: FloatArray = np.minimum(flex_margin, ring_margin).min(axis=1)
    return margin
