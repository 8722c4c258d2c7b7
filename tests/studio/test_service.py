"""The studio's shared state: reviews cached by hash, change events, the table's state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.motion import Motion
from studio import workspace_cache
from studio.service import Change, Studio


def _motion(x_mm: float) -> Motion:
    poses = np.zeros((3, 6))
    poses[1, 0] = x_mm
    return Motion.create("wave", [0.0, 1.0, 2.0], poses, ["minimum-jerk"] * 3)


def test_a_review_is_computed_once_per_motion_version(tmp_path: Path) -> None:
    studio = Studio(tmp_path)
    first = studio.review(_motion(2.0))
    assert studio.review(_motion(2.0)) is first
    assert studio.cached_review(_motion(2.0).sha256()) is first
    assert studio.review(_motion(3.0)) is not first
    assert studio.cached_review(_motion(4.0).sha256()) is None


def test_saves_and_deletes_reach_every_listener_until_it_leaves(tmp_path: Path) -> None:
    studio = Studio(tmp_path)
    heard: list[Change] = []
    leave = studio.subscribe(heard.append)
    saved = studio.save("wave", _motion(2.0), origin="tab-1")
    studio.delete("wave", base_sha256=saved.sha256, origin="api")
    leave()
    studio.save("wave", _motion(3.0))
    assert heard == [Change("wave", saved.sha256, "tab-1"), Change("wave", None, "api")]


def test_the_table_state_comes_from_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(workspace_cache.CACHE_ENV, str(tmp_path / "cache"))
    studio = Studio(tmp_path / "library")
    studio.ensure_table(build=False)
    assert studio.table_state() == ("absent", 0.0, "") and studio.table() is None
