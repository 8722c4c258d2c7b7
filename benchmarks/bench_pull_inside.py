"""Benchmark pull inside: how far typical pulls move, and how long N poses take.

Run from the repository root: ``python benchmarks/bench_pull_inside.py [--json PATH]``. On one
core (the BLAS/OpenMP pools set to one thread before numpy is imported), `pull_inside` with the
library's 0.3 mm margin pulls three sets of ``--poses`` poses: keyframes a little outside (poses
that keep the margin, pushed 10 to 30 % further from home), poses drawn uniformly in the thesis
grid's box (nearly all far outside), and poses inside (nothing to pull: the cost of the check);
then one pose a call, and two named keyframes (15 mm too high, a roll of 35°). A time is the
median of ``--repeats`` time.perf_counter timings after a warm-up call (numba compiles, or loads
its cache, on the first); a distance is in the pull's weighted mm (a radian of rotation counts
as the ring joints' mean radius, docs/workspace.md "Pull inside").
"""

from __future__ import annotations

import os

# One core: the thread pools read these when numpy is imported, so set them first.
os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
from common import BOX, THREAD_VARS, machine, write_json

from engine.geometry import Geometry
from engine.workspace import check, pull_inside
from engine.workspace_pull import LIBRARY_MARGIN_MM, PullInside

FloatArray = npt.NDArray[np.float64]
TOP_Z_MM = 9.5
"""Where the holes' top edges meet the top stop with the ring level."""


def inside(geometry: Geometry, rng: np.random.Generator, n: int) -> FloatArray:
    """``n`` box poses that keep the library's margin."""
    kept: list[FloatArray] = []
    while sum(len(k) for k in kept) < n:
        poses = rng.uniform(-BOX, BOX, size=(100 * n, 6))
        kept.append(poses[check(geometry, poses).margin >= LIBRARY_MARGIN_MM])
    return np.concatenate(kept)[:n]


def slightly_outside(geometry: Geometry, rng: np.random.Generator, n: int) -> FloatArray:
    """``n`` poses a little outside: poses inside pushed 10 to 30 % further from home."""
    kept: list[FloatArray] = []
    while sum(len(k) for k in kept) < n:
        poses = inside(geometry, rng, n) * rng.uniform(1.1, 1.3, (n, 1))
        kept.append(poses[check(geometry, poses).margin < LIBRARY_MARGIN_MM])
    return np.concatenate(kept)[:n]


def median_s(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """The median and all of ``repeats`` timings of ``fn``, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def figures(geometry: Geometry, name: str, poses: FloatArray, repeats: int) -> dict[str, Any]:
    """Time one `pull_inside` call on ``poses``; what it moved and how far."""
    seconds, times = median_s(lambda: pull_inside(geometry, poses), repeats)
    result = pull_inside(geometry, poses)
    after = check(geometry, result.poses).margin
    moved = result.distance_mm[result.moved]
    spread = (
        {f"p{q}_mm": float(np.percentile(moved, q)) for q in (50, 90, 99)} if moved.size else {}
    )
    return {
        "name": name,
        "poses": len(poses),
        "moved": int(result.moved.sum()),
        "failed": int((~result.succeeded).sum()),
        "least_margin_after_mm": float(after.min()),
        "median_s": seconds,
        "all_s": times,
        "ms_per_pose": 1000 * seconds / len(poses),
        "distance_mm": spread | ({"max_mm": float(moved.max())} if moved.size else {}),
    }


def named(geometry: Geometry) -> list[dict[str, Any]]:
    """Two keyframes a motion author makes: one 15 mm too high, one rolled too far."""
    cases = {
        "15 mm too high": [0.0, 0.0, TOP_Z_MM + 15.0, 0.0, 0.0, 0.0],
        "roll 35 deg": [0.0, 0.0, 0.0, math.radians(35.0), 0.0, 0.0],
    }
    found = []
    for name, pose in cases.items():
        result: PullInside = pull_inside(geometry, np.array([pose]))
        to = result.poses[0].copy()
        to[3:] = np.degrees(to[3:])
        found.append({"name": name, "to_mm_deg": [round(float(v), 4) for v in to],
                      "distance_mm": float(result.distance_mm[0]),
                      "stopped_by": result.limiting[0]})  # fmt: skip
    return found


def main() -> None:
    """Measure every figure, print them, optionally write the JSON."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--poses", type=int, default=1000, help="poses of each set")
    parser.add_argument("--single", type=int, default=50, help="one-pose calls timed")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    geometry, rng = Geometry.default(), np.random.default_rng(args.seed)
    load_before = os.getloadavg()  # the machine is shared: other processes skew the figures
    sets = {
        "a little outside": slightly_outside(geometry, rng, args.poses),
        "uniform in the box": rng.uniform(-BOX, BOX, size=(args.poses, 6)),
        "inside": inside(geometry, rng, args.poses),
    }
    rows = [figures(geometry, name, poses, args.repeats) for name, poses in sets.items()]
    singles = [row[None] for row in sets["a little outside"][: args.single]]
    one_s, _ = median_s(lambda: [pull_inside(geometry, pose) for pose in singles], args.repeats)
    single = {"calls": len(singles), "ms_per_call": 1000 * one_s / len(singles)}
    load = {"load_average_1_5_15_min": {"before": load_before, "after": os.getloadavg()}}
    report: dict[str, Any] = {"machine": machine() | load, "args": vars(args), "sets": rows,
                              "single_pose": single, "named": named(geometry)}  # fmt: skip
    print("IXI-Play pull inside benchmark (margin 0.3 mm, weighted mm)")
    print(f"  {', '.join(f'{v}=1' for v in THREAD_VARS)}; cpu_count={os.cpu_count()}; "
          f"load average before {', '.join(f'{v:.2f}' for v in load_before)}")  # fmt: skip
    print(f"{'set':<22}{'poses':>7}{'moved':>7}{'failed':>7}{'time s':>9}{'ms/pose':>9}"
          f"{'p50 mm':>9}{'p90 mm':>9}{'max mm':>9}{'least after':>13}")  # fmt: skip
    for row in rows:
        d = row["distance_mm"]
        print(f"{row['name']:<22}{row['poses']:>7}{row['moved']:>7}{row['failed']:>7}"
              f"{row['median_s']:>9.3f}{row['ms_per_pose']:>9.3f}"
              f"{d.get('p50_mm', 0.0):>9.2f}{d.get('p90_mm', 0.0):>9.2f}"
              f"{d.get('max_mm', 0.0):>9.2f}{row['least_margin_after_mm']:>13.6f}")  # fmt: skip
    print(f"one pose a call: {single['ms_per_call']:.2f} ms (median of {args.repeats} rounds of "
          f"{single['calls']} calls)")  # fmt: skip
    for case in report["named"]:
        print(f"{case['name']}: to {case['to_mm_deg']} (mm, deg), {case['distance_mm']:.3f} mm, "
              f"stopped by {case['stopped_by']}")  # fmt: skip
    write_json(report, args.json)


if __name__ == "__main__":
    main()
