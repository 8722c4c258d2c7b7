"""Row-wise work in parts: the same answers to the bit, whatever the parts and whoever runs them."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest

from engine.geometry import Geometry
from engine.motion import Motion
from engine.parts import MIN_ROWS_PER_PART, Parts, in_parts
from engine.review import review


def _in_order(jobs: Sequence[Callable[[], Any]]) -> list[Any]:
    return [job() for job in jobs]


def _record(seen: list[slice]) -> Callable[[slice], slice]:
    def work(rows: slice) -> slice:
        seen.append(rows)
        return rows

    return work


def test_the_rows_are_cut_in_order_and_whole() -> None:
    seen: list[slice] = []
    parts = Parts(3, _in_order)
    answers = in_parts(parts, 3 * MIN_ROWS_PER_PART + 1, _record(seen))
    assert answers == seen and len(seen) == 3
    assert seen[0].start == 0 and seen[-1].stop == 3 * MIN_ROWS_PER_PART + 1
    assert all(a.stop == b.start for a, b in itertools.pairwise(seen))
    # Too few rows for a second part, or no parts: one slice, run here.
    assert in_parts(parts, MIN_ROWS_PER_PART, lambda rows: rows) == [slice(0, MIN_ROWS_PER_PART)]
    assert in_parts(None, 10, lambda rows: rows) == [slice(0, 10)]


def _wavy(duration_s: float) -> Motion:
    """A motion that is partly outside the workspace (z 14 mm at its peak), 500 Hz rows."""
    times = np.linspace(0.0, duration_s, 9)
    rng = np.random.default_rng(5)
    poses = np.column_stack([rng.uniform(-3, 3, (9, 3)), np.radians(rng.uniform(-8, 8, (9, 3)))])
    poses[0] = poses[-1] = 0.0
    poses[4, 2] = 14.0
    return Motion.create("wavy", times, poses, ["cubic"] * 9)


@pytest.mark.parametrize("count", [2, 3, 7])
def test_a_review_in_parts_on_threads_is_the_same_to_the_bit(
    geometry: Geometry, count: int
) -> None:
    motion = _wavy(12.0)  # 6,001 rows
    whole = review(motion, geometry)
    with ThreadPoolExecutor(4) as pool:
        parts = Parts(count, lambda jobs: list(pool.map(lambda job: job(), jobs)))
        cut = review(motion, geometry, parts=parts)
    assert not whole.approved and whole.feasible.any()  # both kinds of rows are there
    for name in ("poses", "references", "simulated_poses", "assembly_lost", "position_error_mm",
                 "rotation_error_deg", "noise_window_pct"):  # fmt: skip
        np.testing.assert_array_equal(getattr(cut, name), getattr(whole, name), err_msg=name)
    for name in ("feasible", "failed", "margins", "margin", "angles"):
        np.testing.assert_array_equal(getattr(cut.check, name), getattr(whole.check, name))
    assert cut.summary() == whole.summary() and cut.warnings == whole.warnings
