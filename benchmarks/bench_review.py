"""Benchmark the review of a 30 s motion: each stage, the whole review, and the editor's fast path.

Run from the repository root: ``python benchmarks/bench_review.py [--json PATH]``. One core: the
BLAS/OpenMP pools are set to one thread before numpy is imported, and numba's kernels are
serial; the last row is the review as the studio runs it, its row-wise stages cut into one part
a core (`engine.parts`, `studio.row_pool`). The motion is a 30 s cubic spline through 31
seeded random keyframes of a gentle head motion (15,001 samples at 500 Hz); a figure is the
median of ``--repeats`` time.perf_counter timings after one warm-up call (which loads or
compiles the numba kernels; its time is printed too, as the first-call cost a fresh process
pays).
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from common import machine, write_json

from engine import control
from engine.geometry import Geometry
from engine.kinematics import forward, inverse
from engine.motion import Interpolation, Motion
from engine.review import feasibility, review
from engine.workspace import check
from studio import row_pool

REVIEW_TARGET_MS = 100.0
"""The issue's budget for the whole review of a 30 s motion: ≥ 300× faster than it plays."""
FAST_PATH_TARGET_MS = 15.0
"""The issue's budget for IK plus checks of the same samples: the editor's path while dragging."""
DURATION_S = 30.0


def motion_30s(seed: int) -> Motion:
    """31 keyframes a second apart: ±3 mm, ±8° about the home pose, a cubic spline through them
    (the first and last at home)."""
    rng = np.random.default_rng(seed)
    count = int(DURATION_S) + 1
    poses = rng.uniform(-1.0, 1.0, (count, 6)) * [3.0, 3.0, 2.0, *np.radians([8.0, 8.0, 8.0])]
    poses[0] = poses[-1] = 0.0
    times = np.linspace(0.0, DURATION_S, count)
    return Motion("bench-30s", times, poses, (Interpolation.CUBIC,) * count)


def median_ms(fn: Callable[[], object], repeats: int) -> dict[str, Any]:
    first = time.perf_counter()
    fn()
    first_ms = 1e3 * (time.perf_counter() - first)
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        runs.append(1e3 * (time.perf_counter() - start))
    return {"median_ms": statistics.median(runs), "min_ms": min(runs), "max_ms": max(runs),
            "first_call_ms": first_ms}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    g = Geometry.default()
    motion = motion_30s(args.seed)
    t, poses = motion.sample()
    result = review(motion, g)
    assert result.approved, result.reason
    references = result.references
    load_before = os.getloadavg()

    stages = {
        "sample (500 Hz)": lambda: motion.sample(),
        "inverse kinematics": lambda: inverse(g, poses),
        "workspace check with IK": lambda: check(g, poses, with_angles=True),
        "control simulation (6 wheels)": lambda: control.simulate(references),
        "forward kinematics (warm start)": lambda: forward(
            g, result.simulation.angles, initial=poses
        ),
    }
    figures = {name: median_ms(fn, args.repeats) for name, fn in stages.items()}
    whole = median_ms(lambda: review(motion, g), args.repeats)
    parts = row_pool.parts()
    in_parts = median_ms(lambda: review(motion, g, parts=parts), args.repeats) if parts else None
    fast = median_ms(lambda: feasibility(motion, g), args.repeats)
    load_after = os.getloadavg()

    report: dict[str, Any] = {
        "machine": machine() | {"load_average_1_5_15_min": [load_before, load_after]},
        "args": vars(args),
        "samples": int(t.size),
        "stages": figures,
        "review": whole | {"target_ms": REVIEW_TARGET_MS,
                           "pass": whole["median_ms"] <= REVIEW_TARGET_MS,
                           "realtime_factor": 1e3 * DURATION_S / whole["median_ms"]},
        "fast_path": fast | {"target_ms": FAST_PATH_TARGET_MS,
                             "pass": fast["median_ms"] <= FAST_PATH_TARGET_MS},
        "review_in_parts": in_parts and in_parts | {"cores": row_pool.cores()},
    }  # fmt: skip
    print("IXI-Play review benchmark (one core)")
    print(f"  motion: {DURATION_S:.0f} s cubic, {t.size:,} samples; seed {args.seed}; "
          f"median of {args.repeats} after one warm-up call")  # fmt: skip
    print(f"  load average before {load_before[0]:.2f}, after {load_after[0]:.2f}")
    print(f"{'stage':<40}{'median ms':>11}{'min-max ms':>17}{'first call ms':>15}")
    for name, f in figures.items():
        print(f"{name:<40}{f['median_ms']:>11.2f}{f['min_ms']:>8.2f}-{f['max_ms']:<8.2f}"
              f"{f['first_call_ms']:>15.1f}")  # fmt: skip
    for name, key in (("full review", "review"), ("fast path: sample, check with IK", "fast_path")):
        f = report[key]
        verdict = "PASS" if f["pass"] else "FAIL"
        print(f"{name:<40}{f['median_ms']:>11.2f}{f['min_ms']:>8.2f}-{f['max_ms']:<8.2f}"
              f"{f['first_call_ms']:>15.1f}  ≤ {f['target_ms']:.0f} ms  {verdict}")  # fmt: skip
    print(f"  the review runs {report['review']['realtime_factor']:.0f}× faster than the robot "
          f"plays the motion (target ≥ 300×)")  # fmt: skip
    if in_parts is not None:
        f, ratio = in_parts, whole["median_ms"] / in_parts["median_ms"]
        name = f"full review, row-wise on {row_pool.cores()} cores"
        print(f"{name:<40}{f['median_ms']:>11.2f}{f['min_ms']:>8.2f}-{f['max_ms']:<8.2f}"
              f"{f['first_call_ms']:>15.1f}  the studio's: {ratio:.2f}× as fast")  # fmt: skip
    write_json(report, args.json)


if __name__ == "__main__":
    main()
