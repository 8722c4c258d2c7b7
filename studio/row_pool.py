"""The threads that run the engine's row-wise parts at once (`engine.parts`): one pool a process.

The workspace check and forward kinematics are numba kernels that release the GIL, so a 30 s
motion's 15,001 rows cut into one part a core run that much sooner; the calling thread runs
the first part itself, and waits for the others.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from engine.parts import Parts

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None


def cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _executor() -> ThreadPoolExecutor:
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max(1, cores() - 1), thread_name_prefix="ixi-rows")
        return _pool


def run(jobs: Sequence[Callable[[], Any]]) -> list[Any]:
    """Every job's answer in order: the first in this thread, the others on the pool."""
    if len(jobs) <= 1:
        return [job() for job in jobs]
    others = [_executor().submit(job) for job in jobs[1:]]
    first = jobs[0]()
    return [first, *(future.result() for future in others)]


def parts() -> Parts | None:
    """One part a core, run here and on the pool; None on a single core."""
    count = cores()
    return Parts(count, run) if count > 1 else None
