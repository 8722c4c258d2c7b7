"""Benchmark the workspace: the thesis-grid table build, `check`, `lookup` and `contains`.

Run from the repository root: ``python benchmarks/bench_workspace.py [--json PATH]``. The BLAS/
OpenMP pools are set to one thread before numpy is imported, here and (by inheritance) in the
build's worker processes. Each build runs in a fresh subprocess, in memory (the user's table
cache is neither read nor written), so that its peak memory is the build's alone; its time runs
from creating the process pool to shutting it down. ``check``, ``lookup`` and ``contains`` run
here, on one core. A rate is the median of ``--repeats`` time.perf_counter timings, a build time
the median of ``--build-repeats`` builds. MB = 10⁶ bytes.
"""

from __future__ import annotations

import os

# One core: the thread pools read these when numpy is imported, so set them first.
os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["MKL_NUM_THREADS"] = "1"

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from common import BOX, THREAD_VARS, machine, timed, write_json

from engine.geometry import Geometry
from engine.workspace import check
from engine.workspace_table import THESIS_GRID, WorkspaceTable
from studio.workspace_cache import default_executor

FloatArray = npt.NDArray[np.float64]
MB = 1e6
BUILD_TARGET_S = 20.0
MEMORY_TARGET_MB = 2000.0
CHECK_TARGET = 1_000_000.0
LOOKUP_TARGET = 10_000_000.0
TABLE_TARGET_MB = 5.0
FEASIBLE_RANGE = (150_000, 220_000)
THESIS_FEASIBLE = 185_000
OTHERS_TARGET = 0.02
"""At most this share of the infeasible poses may fail no support test (thesis 5.2)."""


def build_child(mode: str, out: str) -> None:
    """In a fresh process: build the thesis table (``mode`` "parallel" or "serial"), write it to
    ``out`` and print the time and peak memory as one JSON line."""
    geometry = Geometry.default()
    start = time.perf_counter()
    if mode == "parallel":
        workers = os.cpu_count() or 1  # default_executor's pool size
        with default_executor() as executor:
            table = WorkspaceTable.build(geometry, THESIS_GRID, executor=executor)
    else:
        workers = 0
        table = WorkspaceTable.build(geometry, THESIS_GRID, executor=None)
    seconds = time.perf_counter() - start
    # ru_maxrss is in KiB on Linux; RUSAGE_CHILDREN gives the largest of the reaped workers.
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / MB
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 / MB
    Path(out).write_bytes(table.to_bytes())
    print(json.dumps({"seconds": seconds, "parent_mb": own, "child_mb": child,
                      "workers": workers}))  # fmt: skip


def build(mode: str, repeats: int, folder: Path) -> tuple[dict[str, Any], WorkspaceTable]:
    """Run ``repeats`` builds, each in a fresh subprocess; the figures and the last table."""
    runs, path = [], folder / f"{mode}.npz"
    for _ in range(repeats):
        done = subprocess.run(
            [sys.executable, __file__, "--build-child", mode, str(path)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    times = [r["seconds"] for r in runs]
    peaks = [max(r["parent_mb"], r["child_mb"]) for r in runs]
    figures = {"name": f"build, {mode}", "repeats": repeats, "median_s": statistics.median(times),
               "min_s": min(times), "max_s": max(times), "all_s": times,
               "workers": runs[0]["workers"], "peak_mb": max(peaks),
               "parent_mb": max(r["parent_mb"] for r in runs),
               "child_mb": max(r["child_mb"] for r in runs)}  # fmt: skip
    return figures, WorkspaceTable.from_bytes(path.read_bytes())


def bench_check(
    geometry: Geometry, rng: np.random.Generator, n: int, repeats: int
) -> dict[str, Any]:
    """`check` on ``n`` uniform box poses."""
    poses = rng.uniform(-BOX, BOX, size=(n, 6))
    check(geometry, poses[:10_000])  # warm-up
    return timed("check", lambda: check(geometry, poses), n, repeats, "poses/s")


def bench_queries(
    table: WorkspaceTable, rng: np.random.Generator, n: int, repeats: int
) -> tuple[dict[str, Any], dict[str, Any], float, float]:
    """`lookup` and `contains` on ``n`` uniform box poses; the share each calls feasible."""
    poses = rng.uniform(-BOX, BOX, size=(n, 6))
    table.lookup(poses[:10_000])  # warm-up: caches the feasibility array
    table.contains(poses[:10_000])  # and the cell table
    look = timed("lookup", lambda: table.lookup(poses), n, repeats, "poses/s")
    cont = timed("contains", lambda: table.contains(poses), n, repeats, "poses/s")
    return look, cont, float(table.lookup(poses).mean()), float(table.contains(poses).mean())


def fmt_load(load: tuple[float, float, float]) -> str:
    return ", ".join(f"{v:.2f}" for v in load)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def row(name: str, n: str, value: str, spread: str, goal: str, result: str, unit: str) -> str:
    """One line of the printed table."""
    return f"{name:<40}{n:>12}{value:>13}{spread:>25}{goal:>15}  {result:<6} {unit}"


def main() -> None:
    """Measure every figure, print the table, optionally write the JSON."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--build-repeats", type=int, default=1, help="builds per mode (~13 s)")
    parser.add_argument("--check-poses", type=int, default=1_000_000)
    parser.add_argument("--lookup-poses", type=int, default=10_000_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--build-child", nargs=2, metavar=("MODE", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.build_child:
        build_child(*args.build_child)
        return
    geometry, rng, repeats = Geometry.default(), np.random.default_rng(args.seed), args.repeats
    load_before = os.getloadavg()  # the machine is shared: other processes skew the figures

    # 1. The builds, each in a fresh subprocess; both must give the same table.
    with tempfile.TemporaryDirectory(prefix="bench-workspace-") as folder:
        par, table = build("parallel", args.build_repeats, Path(folder))
        ser, serial_table = build("serial", args.build_repeats, Path(folder))
    assert np.array_equal(table.failed, serial_table.failed), "parallel and serial tables differ"
    par |= {"target_s": BUILD_TARGET_S, "pass": par["median_s"] <= BUILD_TARGET_S}
    par["memory_pass"] = par["peak_mb"] <= MEMORY_TARGET_MB
    table_mb = len(table.to_bytes()) / MB

    # 2. check, lookup, contains on uniform poses in the box, one core.
    chk = bench_check(geometry, rng, args.check_poses, repeats)
    look, cont, lookup_share, contains_share = bench_queries(table, rng, args.lookup_poses, repeats)
    chk |= {"target": CHECK_TARGET, "pass": chk["median"] >= CHECK_TARGET}
    look |= {"target": LOOKUP_TARGET, "pass": look["median"] >= LOOKUP_TARGET}

    # 3. What the table holds.
    load_after = os.getloadavg()
    total = THESIS_GRID.size
    feasible = table.feasible_count
    others = table.infeasible_without_support_failure()
    others_share = others / (total - feasible)
    feasible_ok = FEASIBLE_RANGE[0] <= feasible <= FEASIBLE_RANGE[1]
    machine_info = machine() | {
        "load_average_1_5_15_min": {"before": load_before, "after": load_after}
    }
    report: dict[str, Any] = {
        "machine": machine_info,
        "args": {k: v for k, v in vars(args).items() if k != "build_child"},
        "build_parallel": par,
        "build_serial": ser,
        "build_speedup": ser["median_s"] / par["median_s"],
        "check": chk,
        "lookup": look,
        "contains": cont,
        "lookup_feasible_share": lookup_share,
        "contains_feasible_share": contains_share,
        "table_bytes": len(table.to_bytes()),
        "table_pass": table_mb <= TABLE_TARGET_MB,
        "grid_poses": total,
        "feasible": feasible,
        "feasible_pass": feasible_ok,
        "failed_per_test": table.counts_per_test(),
        "infeasible_failing_no_support_test": others,
        "infeasible_failing_no_support_test_share": others_share,
        "others_pass": others_share <= OTHERS_TARGET,
    }
    lines = [
        "IXI-Play workspace benchmark",
        f"  {', '.join(f'{v}=1' for v in THREAD_VARS)}, set in os.environ before importing numpy",
        f"  machine: processor={machine_info['processor']!r}, "
        f"cpu_count={machine_info['cpu_count']}, "
        f"numpy {machine_info['numpy']}, python {machine_info['python']}",
        f"  load average (1, 5, 15 min) before {fmt_load(load_before)}, after "
        f"{fmt_load(load_after)}",
        f"  seed {args.seed}; rate = median of {repeats} repeats, build = median of "
        f"{args.build_repeats}, spread = their min-max; MB = 10^6 bytes",
        "",
        row("figure", "n", "median", "spread (min-max)", "target", "result", "unit"),
    ]
    n_grid = f"{total:,}"
    for fig, how in ((par, f"{par['workers']} processes"), (ser, "serial, 1 core")):
        goal = f"<= {BUILD_TARGET_S:g}" if fig is par else ""
        result = verdict(fig["pass"]) if fig is par else "-"
        spread = f"{fig['min_s']:.2f}-{fig['max_s']:.2f}"
        lines.append(row(f"thesis build, {how}", n_grid, f"{fig['median_s']:.2f}", spread, goal,
                         result, "s"))  # fmt: skip
    for fig, how in ((par, "parallel"), (ser, "serial")):
        goal = f"<= {MEMORY_TARGET_MB:,.0f}" if fig is par else ""
        result = verdict(fig["memory_pass"]) if fig is par else "-"
        lines.append(row(f"build peak memory, {how}", "", f"{fig['peak_mb']:,.0f}", "max of runs",
                         goal, result, "MB"))  # fmt: skip
    for fig in (chk, look, cont):
        goal = f">= {fig['target']:,.0f}" if "target" in fig else ""
        result = verdict(fig["pass"]) if "target" in fig else "-"
        spread = f"{fig['min']:,.0f}-{fig['max']:,.0f}"
        lines.append(row(f"{fig['name']}, one core", f"{fig['count']:,}", f"{fig['median']:,.0f}",
                         spread, goal, result, fig["unit"]))  # fmt: skip
    lines += [
        row("table to_bytes()", "", f"{table_mb:.2f}", f"{report['table_bytes']:,} bytes",
            f"<= {TABLE_TARGET_MB:g}", verdict(report["table_pass"]), "MB"),
        row("feasible grid poses", n_grid, f"{feasible:,}", "",
            f"{FEASIBLE_RANGE[0] // 1000}k-{FEASIBLE_RANGE[1] // 1000}k", verdict(feasible_ok),
            "poses"),
        row("infeasible failing no support test", f"{total - feasible:,}",
            f"{100 * others_share:.3f}", f"{others:,} poses", f"<= {100 * OTHERS_TARGET:g}",
            verdict(report["others_pass"]), "%"),
    ]  # fmt: skip
    lines += [
        "",
        f"build: {par['workers']} processes {report['build_speedup']:.2f}x faster than serial; "
        f"tables identical; peak memory parent {par['parent_mb']:,.0f} MB, largest worker "
        f"{par['child_mb']:,.0f} MB (serial: {ser['parent_mb']:,.0f} MB)",
        f"feasible: {feasible:,} of {total:,} grid poses ({100 * feasible / total:.3f} %); "
        f"thesis 5.2: about {THESIS_FEASIBLE:,}",
        "grid poses failing each test (a pose may fail several): "
        + ", ".join(f"{k} {v:,}" for k, v in report["failed_per_test"].items()),
        f"uniform box poses feasible: lookup {100 * lookup_share:.3f} %, contains "
        f"{100 * contains_share:.3f} %",
    ]
    print("\n".join(lines))
    write_json(report, args.json)


if __name__ == "__main__":
    main()
