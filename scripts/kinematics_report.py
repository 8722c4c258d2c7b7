"""Print the kinematic figures quoted in docs/kinematics.md, from the robot profile itself.

Run: .venv/bin/python scripts/kinematics_report.py [--profile PATH] [--samples N]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from engine import THESIS_GRID, Geometry, forward, ik_approx, inverse, jacobian

FloatArray = npt.NDArray[np.float64]

THESIS_EXAMPLE_POSE = np.array([[3.0, 3.0, 3.0, math.pi / 36, math.pi / 36, math.pi / 36]])
"""Thesis 4.3, figure 4.6: [3, 3, 3] mm and [π/36, π/36, π/36] rad."""
THESIS_EXAMPLE_ANGLES = [0.31, 0.17, 0.33, 0.43, 0.19, -0.038]
"""Thesis eq. (4.9): the thesis robot's wheel angles for that pose, rad."""
BOX_HALF = np.array(THESIS_GRID.highs)


def _scaled_condition(g: Geometry, poses: FloatArray) -> FloatArray:
    """cond(J · diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ)), ℓ the mean ring-joint radius: all rad per mm."""
    ell = float(np.linalg.norm(g.ring_joints[:, :2], axis=1).mean())
    J = jacobian(g, poses) * np.r_[1.0, 1.0, 1.0, 3 * [1.0 / ell]]
    condition: FloatArray = np.linalg.cond(J)
    return condition


def _z_reach(g: Geometry) -> tuple[float, float]:
    z = np.linspace(-12, 12, 24001)
    poses = np.zeros((z.size, 6))
    poses[:, 2] = z
    ok = z[inverse(g, poses).reachable.all(axis=1)]
    return float(ok.min()), float(ok.max())


def _xy_disc_reach(g: Geometry) -> float:
    """The largest |z| (0.1 mm steps) up to which the whole 8 mm disc in x, y is reachable."""
    xy = np.linspace(-8, 8, 65)
    X, Y = np.meshgrid(xy, xy)
    disc = np.column_stack([X.ravel(), Y.ravel()])
    disc = disc[np.hypot(disc[:, 0], disc[:, 1]) <= 8.0]
    best = 0.0
    for z in np.arange(0.0, 10.01, 0.1):
        poses = np.zeros((2 * len(disc), 6))
        poses[:, :2] = np.vstack([disc, disc])
        poses[:, 2] = np.r_[np.full(len(disc), z), np.full(len(disc), -z)]
        if not inverse(g, poses).reachable.all():
            break
        best = float(z)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", type=Path, default=None, help="robot profile TOML")
    parser.add_argument("--samples", type=int, default=2_000_000, help="random box poses")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    g = Geometry.default() if args.profile is None else Geometry.from_toml(args.profile)
    rng = np.random.default_rng(args.seed)

    print(f"profile {g.name}, fingerprint {g.fingerprint()[:16]}")
    rods = g.ring_joints - g.crank_points(np.zeros((1, 6)))[0]
    tilt = np.degrees(np.arccos(rods[:, 2] / np.linalg.norm(rods, axis=1)))
    print(f"rod length {g.link_lengths[0]:.3f} mm, tilt from vertical {tilt.mean():.2f}°")
    low, high = _z_reach(g)
    print(f"pure-z reach at zero rotation: {low:.3f} .. {high:.3f} mm ({high - low:.3f} mm)")
    print(f"8 mm x/y disc fully reachable for |z| <= {_xy_disc_reach(g):.1f} mm")
    home_condition = _scaled_condition(g, np.zeros((1, 6)))[0]
    print(f"cond J at home (rotations scaled by ring radius): {home_condition:.2f}")

    poses = rng.uniform(-BOX_HALF, BOX_HALF, size=(args.samples, 6))
    reach = inverse(g, poses).reachable.all(axis=1)
    reachable = poses[reach]
    print(f"\n{args.samples:,} uniform poses in the thesis box: {reach.mean():.2%} reachable")
    cond = _scaled_condition(g, reachable)
    q = np.percentile(cond, [50, 90, 99])
    print(f"cond J over reachable poses: median {q[0]:.1f}, p90 {q[1]:.1f}, p99 {q[2]:.1f}")
    mild = reachable[
        (np.hypot(reachable[:, 0], reachable[:, 1]) <= 8)
        & (np.abs(reachable[:, 2]) <= 9)
        & (np.abs(reachable[:, 3:]).max(axis=1) <= math.radians(15))
    ]
    cm = _scaled_condition(g, mild)
    qm = np.percentile(cm, [50, 90, 99])
    print(
        f"  of them within the supports' likely envelope (x/y disc 8 mm, |z| <= 9 mm, rotations"
        f" <= 15°, {len(mild):,} poses): median {qm[0]:.1f}, p90 {qm[1]:.1f}, p99 {qm[2]:.1f},"
        f" max {cm.max():.1f}"
    )
    det_home = np.linalg.det(jacobian(g, np.zeros((1, 6)))[0])
    ratio = np.linalg.det(jacobian(g, reachable)) / det_home
    print(
        f"parallel singularities: det J changes sign for {np.mean(ratio < 0):.3%} of reachable"
        f" poses; |det J| < 5 % of home's for {np.mean((ratio >= 0) & (ratio < 0.05)):.3%}"
    )
    ik = inverse(g, reachable)
    d = g.ring_points(reachable) - g.wheel_centers
    a, b = np.sum(d * g.crank_dirs, axis=2), np.sum(d * g.crank_ups, axis=2)
    other = np.angle(np.exp(1j * (2 * np.arctan2(b, a) - ik.angles)))
    print(
        f"second root also in the wheel range: {np.mean(np.abs(other) <= math.pi / 2):.1%} of"
        " wheels (IK keeps home's branch)"
    )
    sample = reachable[:100_000]
    fk = forward(g, inverse(g, sample).angles)
    err = np.abs(fk.poses - sample).max(axis=1)
    print(
        f"FK from home on {len(sample):,} of them: {fk.converged.mean():.4%} converged in <="
        f" {fk.iterations} steps, {np.mean(err <= 1e-9):.4%} back to the pose within 1e-9"
    )

    ours = inverse(g, THESIS_EXAMPLE_POSE).angles[0]
    print("\nthesis example (4.9), pose [3, 3, 3] mm, [π/36, π/36, π/36] rad:")
    print("  ours   " + "  ".join(f"{v:7.3f}" for v in ours))
    print("  thesis " + "  ".join(f"{v:7.3f}" for v in THESIS_EXAMPLE_ANGLES))

    print("\npolynomial IK (eq. 4.6), validated as in thesis 4.4 (inf: not evaluable):")
    val_poses = ik_approx.validation_poses(g, ik_approx.VALIDATION_POSES, seed=args.seed)
    home = g.ring_points(np.zeros((1, 6)))[0]
    in_grid = np.all(
        np.abs(g.ring_points(val_poses) - home)
        <= [ik_approx.FIT_GRID_XY_MM, ik_approx.FIT_GRID_XY_MM, ik_approx.FIT_GRID_Z_MM],
        axis=(1, 2),
    )
    theta_max = np.abs(inverse(g, val_poses).angles).max(axis=1)
    print(
        f"  {len(val_poses)} reachable box poses; {in_grid.sum()} keep all six joints inside the"
        f" fit grid; median max|θ| {np.median(theta_max):.2f} rad,"
        f" {np.mean(theta_max > 1.1):.0%} have a wheel beyond 1.1 rad"
    )
    header = f"  {'fit':<10} {'set':<9} {'p50 mm':>8} {'p95 mm':>8} {'p50 °':>8} {'p95 °':>8}  lost"
    print(header)
    feasible = ik_approx.validation_poses(g, ik_approx.VALIDATION_POSES, args.seed, "feasible")
    for method in ("two-stage", "direct"):
        approx = ik_approx.fit(g, method)
        v = ik_approx.validate(g, approx, val_poses)
        vf = ik_approx.validate(g, approx, feasible)
        sets = (
            ("all", v, np.ones(len(val_poses), bool)),
            ("in-grid", v, in_grid),
            ("feasible", vf, np.ones(len(feasible), bool)),
        )
        for name, report, subset in sets:
            pos = np.nan_to_num(report.position_error_mm[subset], nan=np.inf)
            rot = np.nan_to_num(report.rotation_error_deg[subset], nan=np.inf)
            p = [np.percentile(x, k, method="inverted_cdf") for x in (pos, rot) for k in (50, 95)]
            lost = int(np.isinf(pos).sum())
            print(
                f"  {method:<10} {name:<9} {p[0]:8.3f} {p[1]:8.3f} {p[2]:8.3f} {p[3]:8.3f}  {lost}"
            )
    print(f"  {'thesis':<10} {'feasible':<9} {'':>8} {1.0:8.3f} {'':>8} {1.4:8.3f}")


if __name__ == "__main__":
    main()
