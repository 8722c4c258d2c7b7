"""The studio's pool for the engine's row-wise parts: answers in order, the first part here."""

from __future__ import annotations

import threading

import pytest

from studio import row_pool


def test_the_answers_come_in_the_jobs_order_and_the_first_runs_here() -> None:
    here = threading.get_ident()
    ran: dict[int, int] = {}

    def job(k: int) -> int:
        ran[k] = threading.get_ident()
        return k * k

    answers = row_pool.run([lambda k=k: job(k) for k in range(5)])  # type: ignore[misc]
    assert answers == [0, 1, 4, 9, 16]
    assert ran[0] == here and all(ran[k] != here for k in range(1, 5))


def test_one_part_a_core_and_none_on_one_core(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(row_pool, "cores", lambda: 4)
    parts = row_pool.parts()
    assert parts is not None and parts.count == 4 and parts.run is row_pool.run
    monkeypatch.setattr(row_pool, "cores", lambda: 1)
    assert row_pool.parts() is None
