"""What the benchmarks share: timing by medians, the machine's description, the JSON output.

Each benchmark sets the BLAS/OpenMP thread variables itself, before it imports numpy.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from engine.workspace_table import THESIS_GRID

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
BOX = np.array(THESIS_GRID.highs)
"""Half-widths of the thesis's pose box: x, y ±8 mm, z ±12 mm, roll/pitch/yaw ±π/4 rad."""


def timed(
    name: str, fn: Callable[[], object], count: int, repeats: int, unit: str
) -> dict[str, Any]:
    """Call ``fn`` ``repeats`` times; the median and min-max of ``count`` / seconds."""
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        rates.append(count / (time.perf_counter() - start))
    median = statistics.median(rates)
    return {"name": name, "unit": unit, "count": count, "median": median, "min": min(rates),
            "max": max(rates), "all": rates}  # fmt: skip


def figures(values_ms: list[float]) -> dict[str, Any]:
    """Median, p90, min, max and count of latencies in ms (NaN left out; NaN figures if none)."""
    ms = sorted(v for v in values_ms if v == v)
    if not ms:
        nan = float("nan")
        return {"median_ms": nan, "p90_ms": nan, "min_ms": nan, "max_ms": nan, "count": 0}
    return {
        "median_ms": statistics.median(ms),
        "p90_ms": ms[int(0.9 * (len(ms) - 1))],
        "min_ms": ms[0],
        "max_ms": ms[-1],
        "count": len(ms),
    }


def machine() -> dict[str, Any]:
    """The processor, cores, numpy and Python versions, and the thread variables in force."""
    return {"processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "numpy": np.__version__,
            "python": platform.python_version(),
            "threads": {var: os.environ.get(var, "") for var in THREAD_VARS}}  # fmt: skip


def write_json(report: dict[str, Any], path: str | None) -> None:
    """Write ``report`` to ``path`` as indented JSON, if a path was given, and say so."""
    if not path:
        return
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(report, handle, indent=2)
        handle.write("\n")
    print(f"JSON written to {path}")
