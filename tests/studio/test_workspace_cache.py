"""The workspace cache: rebuilt only when the geometry or the grid changes, written atomically."""

from __future__ import annotations

import io
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import platformdirs
import pytest

from engine import Geometry, workspace
from engine.workspace_table import Grid, WorkspaceError, WorkspaceTable
from studio.workspace_cache import (
    cache_dir,
    default_executor,
    load,
    load_or_build,
    save,
    table_path,
)

TINY = Grid.parse("3x3x3x3x3x3")
OTHER = Grid.parse("3x3x3x3x3x4")


@pytest.fixture(autouse=True)
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    directory = tmp_path / "cache"
    monkeypatch.setenv("IXI_STUDIO_CACHE", str(directory))
    return directory


def _variant() -> Geometry:
    """The reference robot with 1 % larger cranks."""
    text = resources.files("engine.robots").joinpath("ixi_play.toml").read_text("utf-8")
    data: dict[str, Any] = tomllib.loads(text)
    data["wheels"]["radius_mm"] *= 1.01
    return Geometry.from_dict(data)


def _same(a: WorkspaceTable, b: WorkspaceTable) -> bool:
    return (
        a.grid == b.grid and a.fingerprint == b.fingerprint and np.array_equal(a.failed, b.failed)
    )


def test_cache_dir_is_the_override_or_the_user_cache(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert cache_dir() == cache
    monkeypatch.delenv("IXI_STUDIO_CACHE")
    default = cache_dir()
    assert default == Path(platformdirs.user_cache_dir("ixi-studio")) / "workspace"
    repo = Path(__file__).resolve().parents[2]
    assert repo not in default.resolve().parents


def test_second_call_loads_what_the_first_built(geometry: Geometry, cache: Path) -> None:
    first, built = load_or_build(geometry, TINY)
    assert built
    assert table_path(geometry.fingerprint(), TINY).parent == cache
    second, built = load_or_build(geometry, TINY)
    assert not built
    assert _same(first, second)
    assert _same(second, WorkspaceTable.build(geometry, TINY))
    _, built = load_or_build(geometry, TINY, rebuild=True)
    assert built


def test_another_geometry_or_grid_is_built_anew(geometry: Geometry, cache: Path) -> None:
    load_or_build(geometry, TINY)
    variant = _variant()
    assert variant.fingerprint() != geometry.fingerprint()
    table, built = load_or_build(variant, TINY)
    assert built and table.fingerprint == variant.fingerprint()
    table, built = load_or_build(geometry, OTHER)
    assert built and table.grid == OTHER
    assert len(list(cache.iterdir())) == 3
    for g, grid in ((geometry, TINY), (variant, TINY), (geometry, OTHER)):
        assert not load_or_build(g, grid)[1]


def test_a_stale_file_is_not_loaded(geometry: Geometry) -> None:
    # Another table under this table's name (as a fingerprint-prefix clash would give).
    path = table_path(geometry.fingerprint(), TINY)
    path.parent.mkdir(parents=True)
    path.write_bytes(WorkspaceTable.build(_variant(), TINY).to_bytes())
    assert load(geometry, TINY) is None
    path.write_bytes(WorkspaceTable.build(geometry, OTHER).to_bytes())
    assert load(geometry, TINY) is None
    table, built = load_or_build(geometry, TINY)
    assert built and _same(table, WorkspaceTable.build(geometry, TINY))


def test_a_table_of_another_check_version_is_rebuilt(
    geometry: Geometry, monkeypatch: pytest.MonkeyPatch
) -> None:
    table, built = load_or_build(geometry, TINY)
    assert built and table.check_version == workspace.CHECK_VERSION
    # The tests change (and CHECK_VERSION with them): the stored table is stale.
    monkeypatch.setattr(workspace, "CHECK_VERSION", workspace.CHECK_VERSION + 1)
    assert load(geometry, TINY) is None
    rebuilt, built = load_or_build(geometry, TINY)
    assert built and rebuilt.check_version == workspace.CHECK_VERSION
    back = load(geometry, TINY)
    assert back is not None and back.check_version == workspace.CHECK_VERSION
    assert not load_or_build(geometry, TINY)[1]


def test_a_table_without_a_check_version_is_rebuilt(geometry: Geometry) -> None:
    # An archive written before the version was recorded.
    path = save(WorkspaceTable.build(geometry, TINY))
    with np.load(path) as archive:
        arrays = {name: archive[name] for name in archive.files if name != "check_version"}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    path.write_bytes(buffer.getvalue())
    assert WorkspaceTable.from_bytes(path.read_bytes()).check_version == 0
    assert load(geometry, TINY) is None
    table, built = load_or_build(geometry, TINY)
    assert built and table.check_version == workspace.CHECK_VERSION


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "directory"])
def test_a_damaged_file_is_rebuilt(geometry: Geometry, damage: str) -> None:
    table, _ = load_or_build(geometry, TINY)
    path = table_path(geometry.fingerprint(), TINY)
    data = path.read_bytes()
    if damage == "directory":
        path.unlink()
        path.mkdir()
        assert load(geometry, TINY) is None
        path.rmdir()
    else:
        path.write_bytes(
            {"truncate": data[: len(data) // 2], "garbage": b"\x00" * 99}.get(damage, b"")
        )
    assert load(geometry, TINY) is None
    rebuilt, built = load_or_build(geometry, TINY)
    assert built and _same(rebuilt, table)
    assert load(geometry, TINY) is not None


def test_save_is_atomic(geometry: Geometry, cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    table = WorkspaceTable.build(geometry, TINY)
    path = save(table)
    assert sorted(cache.iterdir()) == [path]
    old = path.read_bytes()

    def broken(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr("studio.workspace_cache.os.replace", broken)
    with pytest.raises(OSError, match="disk full"):
        save(WorkspaceTable(TINY, table.fingerprint, np.full(TINY.size, 1, np.uint8)))
    # The failed save leaves the old file, and no temporary file beside it.
    assert sorted(cache.iterdir()) == [path]
    assert path.read_bytes() == old


def test_progress_reaches_the_total(geometry: Geometry) -> None:
    calls: list[tuple[int, int]] = []
    load_or_build(geometry, TINY, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (TINY.size, TINY.size)


def test_default_executor_builds_the_same_table(geometry: Geometry) -> None:
    with default_executor(2) as pool:
        assert vars(pool)["_max_workers"] == 2
        table, built = load_or_build(geometry, TINY, executor=pool)
    assert built and _same(table, WorkspaceTable.build(geometry, TINY))
    with default_executor() as pool:
        assert vars(pool)["_max_workers"] == os.cpu_count()
    with pytest.raises(
        WorkspaceError, match=r"^workers = -1: must be ≥ 1 \(or 0 for one per core\)$"
    ):
        default_executor(-1)
