"""Row-wise work cut into parts, for a caller that runs the parts at once on its own threads.

The engine holds no threads: a function that works row by row (the workspace check, forward
kinematics) is cut here into jobs over consecutive rows, and `Parts.run` is whatever the caller
has to run them: `studio.service.Studio` runs them on a thread pool (the numba kernels release
the GIL). Each row's answer is the same whichever part computed it: only the time changes.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

MIN_ROWS_PER_PART = 2_000
"""Fewer rows than this a part are not worth a job: a job costs tens of µs to hand over."""


@dataclass(frozen=True)
class Parts:
    """How many parts row-wise work may be cut into, and what runs them: ``run(jobs)`` calls
    every job (no arguments) and returns their answers in the jobs' order."""

    count: int
    run: Callable[[Sequence[Callable[[], Any]]], list[Any]]


def in_parts(parts: Parts | None, rows: int, work: Callable[[slice], T]) -> list[T]:
    """``work`` over consecutive slices of ``rows`` rows, one answer a slice, in order: one
    slice (no job) without ``parts``, for a single part or for too few rows."""
    count = 1 if parts is None else min(parts.count, rows // MIN_ROWS_PER_PART)
    if count <= 1 or parts is None:
        return [work(slice(0, rows))]
    bounds = np.linspace(0, rows, count + 1).round().astype(int).tolist()
    jobs = [_job(work, slice(a, b)) for a, b in itertools.pairwise(bounds)]
    answers: list[T] = parts.run(jobs)
    return answers


def _job(work: Callable[[slice], T], rows: slice) -> Callable[[], T]:
    return lambda: work(rows)
