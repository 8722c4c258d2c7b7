"""Benchmark the exact IK and FK of engine.kinematics against plain per-pose Python loops.

Run from the repository root: ``python benchmarks/bench_kinematics.py [--json PATH]``. All
figures come from the same run, side by side, on one core: the BLAS/OpenMP pools are set to one
thread before numpy is imported. A rate is the median of ``--repeats`` time.perf_counter timings.
"""

from __future__ import annotations

import os

# One core: the thread pools read these when numpy is imported, so set them first.
os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse
import math
import time
from typing import Any

import numpy as np
import numpy.typing as npt
from common import BOX, THREAD_VARS, machine, timed, write_json

from engine.geometry import Geometry
from engine.kinematics import (
    FK_MAX_ITERATIONS,
    FK_MAX_STEP_MM,
    FK_MAX_STEP_RAD,
    FK_TOLERANCE_MM,
    _start_from_home,
    forward,
    inverse,
)
from engine.workspace import check

FloatArray = npt.NDArray[np.float64]
IK_TARGET = 2_000_000.0
FK_TARGET = 150_000.0
WARM_POSES = 15_000
"""Poses of the warm-start figure: a review's 30 s motion at the 500 Hz control rate."""
WARM_TARGET = WARM_POSES / 0.010
"""The review's share of its 100 ms budget: FK of its 15,000 samples in 10 ms."""
WARM_LAG_S = 0.1
"""The simulated wheels of the warm-start figure trail the commanded motion by this: up to 3° of
wheel angle, as far as the review's simulated angles lie from its commanded ones."""


def review_motion(t: FloatArray) -> FloatArray:
    """A smooth motion through the feasible workspace, poses (N, 6) at times ``t`` (N,) s: each
    axis a sine, of ±4 mm in x and y, ±3 mm in z and ±0.12 to 0.15 rad in rotation."""
    w = 2 * np.pi * t
    return np.column_stack([4 * np.sin(0.21 * w), 4 * np.cos(0.17 * w), 3 * np.sin(0.13 * w + 1),
                            0.12 * np.sin(0.11 * w), 0.12 * np.sin(0.19 * w + 2),
                            0.15 * np.sin(0.07 * w)])  # fmt: skip


def reachable_poses(geometry: Geometry, rng: np.random.Generator, n: int) -> FloatArray:
    """``n`` poses drawn uniformly in the box whose six wheels are all reachable."""
    kept: list[FloatArray] = []
    while sum(len(k) for k in kept) < n:
        poses = rng.uniform(-BOX, BOX, size=(max(n, 1024), 6))
        kept.append(poses[inverse(geometry, poses).reachable.all(axis=1)])
    return np.concatenate(kept)[:n]


def rpy_matrix(roll: float, pitch: float, yaw: float) -> list[list[float]]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) with `math`, as nested lists."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cw, sw = math.cos(yaw), math.sin(yaw)
    return [
        [cp * cw, sr * sp * cw - cr * sw, cr * sp * cw + sr * sw],
        [cp * sw, sr * sp * sw + cr * cw, cr * sp * sw - sr * cw],
        [-sp, sr * cp, cr * cp],
    ]


def ik_loop(geometry: Geometry, poses: list[list[float]]) -> list[list[float]]:
    """The closed-form IK of `inverse`, one pose and one wheel at a time, with `math`."""
    r, (low, high) = geometry.wheel_radius, geometry.wheel_limits
    arrays = (geometry.ring_joints, geometry.wheel_centers, geometry.crank_dirs, geometry.crank_ups)
    wheels = list(zip(*(a.tolist() for a in arrays), geometry.link_lengths.tolist(), strict=True))
    out = []
    for x, y, z, roll, pitch, yaw in poses:
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rpy_matrix(roll, pitch, yaw)
        row = []
        for (jx, jy, jz), (bx, by, bz), (cx, cy, cz), (ux, uy, uz), length in wheels:
            # d = T − B with T = R·J + p.
            dx = r00 * jx + r01 * jy + r02 * jz + x - bx
            dy = r10 * jx + r11 * jy + r12 * jz + y - by
            dz = r20 * jx + r21 * jy + r22 * jz + z - bz
            a = 2 * r * (dx * cx + dy * cy + dz * cz)
            b = 2 * r * (dx * ux + dy * uy + dz * uz)
            k = dx * dx + dy * dy + dz * dz + r * r - length * length
            disc = a * a + b * b - k * k
            theta = math.nan
            if disc >= 0.0 and (denominator := b + math.sqrt(disc)) != 0.0:
                theta = 2 * math.atan((k - a) / denominator)
                if not low <= theta <= high:
                    theta = math.nan
            row.append(theta)
        out.append(row)
    return out


def fk_loop(geometry: Geometry, angles: FloatArray) -> tuple[FloatArray, int]:
    """The damped Newton of `forward`, one pose at a time, one 6×6 np.linalg.solve per step.

    Returns the poses (NaN rows where not converged) and the most steps any pose took.
    """
    J, L2, r = geometry.ring_joints, geometry.link_lengths**2, geometry.wheel_radius
    B, C, U = geometry.wheel_centers, geometry.crank_dirs, geometry.crank_ups
    # The test of `forward`: |residual| = ||n|² − L²|/2 ≈ L·||n| − L| below L_min·FK_TOLERANCE_MM.
    tolerance = FK_TOLERANCE_MM * float(geometry.link_lengths.min())
    # The start of `forward` (home moved by the second-order Taylor inverse), computed for all
    # poses at once: it costs a few ms, and a per-pose caller would precompute it the same way.
    starts = _start_from_home(geometry, angles)
    out = np.full_like(angles, np.nan)
    most = 0
    for i, theta in enumerate(angles):
        P = B + r * (np.cos(theta)[:, None] * C + np.sin(theta)[:, None] * U)
        p = starts[i].copy()
        for steps in range(FK_MAX_ITERATIONS + 1):
            q = J @ np.array(rpy_matrix(p[3], p[4], p[5])).T
            n = q + (p[:3] - P)
            residual = 0.5 * ((n * n).sum(axis=1) - L2)
            done = bool(np.abs(residual).max() < tolerance)
            if done or steps == FK_MAX_ITERATIONS:
                out[i] = p if done else np.nan
                most = max(most, steps)
                break
            cp, sp, cw, sw = math.cos(p[4]), math.sin(p[4]), math.cos(p[5]), math.sin(p[5])
            E = np.array([[cp * cw, -sw, 0.0], [cp * sw, cw, 0.0], [-sp, 0.0, 1.0]])
            try:
                step = np.linalg.solve(np.hstack((n, np.cross(q, n) @ E)), residual)
            except np.linalg.LinAlgError:
                break
            scale = min(
                FK_MAX_STEP_MM / max(float(np.abs(step[:3]).max()), 1e-300),
                FK_MAX_STEP_RAD / max(float(np.abs(step[3:]).max()), 1e-300),
                1.0,
            )
            p = p - scale * step
    return out, most


def main() -> None:
    """Measure every figure side by side, print the table, optionally write the JSON."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--ik-poses", type=int, default=1_000_000)
    parser.add_argument("--fk-solves", type=int, default=100_000)
    parser.add_argument("--loop-poses", type=int, default=20_000, help="plain-Python IK poses")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    geometry, rng, repeats = Geometry.default(), np.random.default_rng(args.seed), args.repeats

    # 1-2. IK: batched, then the per-pose loop on the first --loop-poses of the same poses.
    poses = rng.uniform(-BOX, BOX, size=(args.ik_poses, 6))
    inverse(geometry, poses[:10_000])  # warm-up
    ik = timed("IK engine.kinematics.inverse", lambda: inverse(geometry, poses),
               args.ik_poses, repeats, "poses/s")  # fmt: skip
    n_loop = min(args.loop_poses, args.ik_poses)
    loop_input = poses[:n_loop].tolist()  # Python floats, as a per-pose caller would hold
    ik_base = timed("IK plain-Python loop (math)", lambda: ik_loop(geometry, loop_input),
                    n_loop, repeats, "poses/s")  # fmt: skip
    expected = inverse(geometry, poses[:n_loop])
    ik_error = np.abs(np.array(ik_loop(geometry, loop_input)) - expected.angles)[expected.reachable]
    assert np.all(ik_error <= 1e-12), f"IK loop differs from inverse by {ik_error.max():.3g} rad"

    # 3-4. FK on the wheel angles of reachable poses (the population: uniform in the
    # thesis box, every wheel in range): from home, then the per-pose loop.
    truth = reachable_poses(geometry, rng, args.fk_solves)
    angles = inverse(geometry, truth).angles
    start = time.perf_counter()
    forward(geometry, angles[:1000])  # warm-up: loads the compiled kernel (or compiles it)
    first_call_s = time.perf_counter() - start
    results = []
    fk = timed("FK forward, home start, reachable",
               lambda: results.append(forward(geometry, angles)),
               args.fk_solves, repeats, "solves/s")  # fmt: skip
    result = results[-1]
    error = np.abs(result.poses - truth).max(axis=1)
    n_fk = min(2000, args.fk_solves)
    fk_base = timed("FK plain-Python loop (6x6 solve)", lambda: fk_loop(geometry, angles[:n_fk]),
                    n_fk, repeats, "solves/s")  # fmt: skip
    loop_poses, loop_most = fk_loop(geometry, angles[:n_fk])
    both = result.converged[:n_fk] & np.isfinite(loop_poses).all(axis=1)
    fk_gap = float(np.abs(loop_poses[both] - result.poses[:n_fk][both]).max(initial=0.0))
    assert fk_gap <= 1e-9, f"FK loop differs from forward by {fk_gap:.3g}"

    # 5. Targets, machine, report.
    ik |= {"target": IK_TARGET, "pass": ik["median"] >= IK_TARGET}
    fk |= {"target": FK_TARGET, "pass": fk["median"] >= FK_TARGET}
    # The robot's own population: feasible poses (the workspace check), where reviews run FK.
    box = rng.uniform(-BOX, BOX, size=(60 * args.fk_solves, 6))
    feasible_angles = inverse(geometry, box[check(geometry, box).feasible][: args.fk_solves]).angles
    fk_feasible = timed("FK forward, home start, feasible",
                        lambda: forward(geometry, feasible_angles),
                        len(feasible_angles), repeats, "solves/s")  # fmt: skip
    fk_feasible |= {"target": FK_TARGET, "pass": fk_feasible["median"] >= FK_TARGET}
    # The review's call: the simulated wheel angles of a motion, started from its commanded
    # poses. Here the simulation is the commanded motion, late by WARM_LAG_S.
    t = np.arange(WARM_POSES) / 500.0
    commanded = review_motion(t)
    simulated = inverse(geometry, review_motion(t - WARM_LAG_S)).angles
    off_deg = float(np.degrees(np.abs(simulated - inverse(geometry, commanded).angles).max()))
    warm_result = forward(geometry, simulated, initial=commanded)
    fk_warm = timed("FK forward, warm start, motion",
                    lambda: forward(geometry, simulated, initial=commanded),
                    WARM_POSES, repeats, "solves/s")  # fmt: skip
    fk_warm |= {"target": WARM_TARGET, "pass": fk_warm["median"] >= WARM_TARGET,
                "ms": WARM_POSES / fk_warm["median"] * 1e3, "iterations": warm_result.iterations,
                "converged_fraction": float(warm_result.converged.mean()),
                "max_wheel_offset_deg": off_deg}  # fmt: skip
    ik_base["max_abs_error_rad"] = float(ik_error.max(initial=0.0))
    fk_base |= {"max_abs_gap": fk_gap, "max_iterations": loop_most}
    round_trip = {f"p{q}": float(np.percentile(error, q)) for q in (50, 99, 100)}
    round_trip["fraction_above_1e-6"] = float((error > 1e-6).mean())
    machine_info = machine()
    report: dict[str, Any] = {
        "machine": machine_info,
        "args": vars(args),
        "ik": ik,
        "ik_baseline": ik_base,
        "ik_speedup": ik["median"] / ik_base["median"],
        "fk": fk,
        "fk_feasible": fk_feasible,
        "fk_warm": fk_warm,
        "fk_first_call_s": first_call_s,
        "fk_baseline": fk_base,
        "fk_speedup": fk["median"] / fk_base["median"],
        "fk_converged_fraction": float(result.converged.mean()),
        "fk_max_iterations": result.iterations,
        "fk_round_trip_error": round_trip,
    }
    lines = [
        "IXI-Play kinematics benchmark, one core",
        f"  {', '.join(f'{v}=1' for v in THREAD_VARS)}, set in os.environ before importing numpy",
        f"  machine: processor={machine_info['processor']!r}, "
        f"cpu_count={machine_info['cpu_count']}, "
        f"numpy {machine_info['numpy']}, python {machine_info['python']}",
        f"  seed {args.seed}; rate = median of {repeats} repeats, spread = their min-max",
        "",
        f"{'figure':<34}{'n':>10}{'median':>12}{'spread (min-max)':>24}{'target':>14}  result",
    ]
    for fig in (ik, ik_base, fk, fk_feasible, fk_warm, fk_base):
        goal = f">= {fig['target']:,.0f}" if "target" in fig else ""
        verdict = ("PASS" if fig["pass"] else "FAIL") if "target" in fig else "-"
        spread = f"{fig['min']:,.0f}-{fig['max']:,.0f}"
        lines.append(f"{fig['name']:<34}{fig['count']:>10,}{fig['median']:>12,.0f}{spread:>24}"
                     f"{goal:>14}  {verdict:<6} {fig['unit']}")  # fmt: skip
    lines += [
        "",
        f"IK speed-up (median / median): {report['ik_speedup']:,.1f}x; the loop matches inverse "
        f"to {ik_base['max_abs_error_rad']:.2e} rad",
        f"  on {ik_error.size:,} reachable wheels (asserted <= 1e-12)",
        f"FK speed-up (median / median): {report['fk_speedup']:,.1f}x; the loop matches forward "
        f"to {fk_gap:.2e}",
        f"  on {int(both.sum()):,} poses (asserted <= 1e-9); loop took at most {loop_most} steps",
        f"FK converged: {report['fk_converged_fraction']:.6f} of {args.fk_solves:,} solves; "
        f"max iterations {result.iterations}",
        f"FK warm start: {fk_warm['ms']:.2f} ms for {WARM_POSES:,} poses (median; target <= "
        f"{WARM_POSES / WARM_TARGET * 1e3:.0f} ms), {fk_warm['iterations']} iterations, converged "
        f"{fk_warm['converged_fraction']:.6f}; wheels up to {off_deg:.1f} deg off the start's",
        f"FK first call (kernel loaded from numba's cache, or compiled): {first_call_s:.2f} s",
        "FK round trip, per-pose max |pose - original| over the 6 components (mm or rad):",
        f"  p50 {round_trip['p50']:.2e}, p99 {round_trip['p99']:.2e}, max {round_trip['p100']:.2e}"
        f"; fraction off by > 1e-6: {round_trip['fraction_above_1e-6']:.6f}",
    ]
    print("\n".join(lines))
    write_json(report, args.json)


if __name__ == "__main__":
    main()
