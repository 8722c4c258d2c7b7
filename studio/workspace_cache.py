"""The workspace tables on disk: one compressed file per geometry and grid, in the user's cache."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import platformdirs

from engine import workspace
from engine.geometry import Geometry
from engine.workspace_table import THESIS_GRID, Grid, WorkspaceError, WorkspaceTable
from studio.atomic import write_atomic

CACHE_ENV = "IXI_STUDIO_CACHE"
"""Environment variable naming the directory for the tables, in place of the user cache."""


def cache_dir() -> Path:
    """Where the tables live: ``$IXI_STUDIO_CACHE`` if set, else the user cache directory's
    ``ixi-studio/workspace`` (e.g. ~/.cache/ixi-studio/workspace): never inside the repo."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override).expanduser()
    return Path(platformdirs.user_cache_dir("ixi-studio")) / "workspace"


def table_path(fingerprint: str, grid: Grid) -> Path:
    """The file of the table for a geometry fingerprint and a grid."""
    # 16 hex digits of the fingerprint name the file; the table inside carries all 64, which
    # `load` compares.
    return cache_dir() / f"{fingerprint[:16]}-{grid.key()}.npz"


def load(geometry: Geometry, grid: Grid) -> WorkspaceTable | None:
    """The cached table of ``geometry`` on ``grid``; None when it is missing, unreadable, or
    was built for another geometry or grid or by another version of the tests
    (`engine.workspace.CHECK_VERSION`): the caller rebuilds it."""
    fingerprint = geometry.fingerprint()
    try:
        data = table_path(fingerprint, grid).read_bytes()
        table = WorkspaceTable.from_bytes(data)
    except (OSError, WorkspaceError):
        return None
    if (
        table.fingerprint != fingerprint
        or table.grid != grid
        or table.check_version != workspace.CHECK_VERSION
    ):
        return None
    return table


def save(table: WorkspaceTable) -> Path:
    """Write ``table`` to its file atomically (a temporary file beside it, fsync, rename):
    a reader sees the old file or the new one, never a part."""
    path = table_path(table.fingerprint, table.grid)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, table.to_bytes())


def load_or_build(
    geometry: Geometry,
    grid: Grid = THESIS_GRID,
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    rebuild: bool = False,
) -> tuple[WorkspaceTable, bool]:
    """The table of ``geometry`` on ``grid``, and whether it was built now.

    It comes from the cache unless ``rebuild`` is set or the cached one is missing, stale or
    damaged; then it is built through ``executor`` (None: in this process, serially; pass
    `default_executor()` for every core) and saved.
    """
    if not rebuild and (table := load(geometry, grid)) is not None:
        return table, False
    table = WorkspaceTable.build(geometry, grid, executor=executor, progress=progress)
    save(table)
    return table, True


def default_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes (default: one per core) for the build.

    Its processes are spawned, not forked: a fork would copy the parent's threads' locks
    (the web server's, the editor's) in whatever state they are.
    """
    if workers is not None and workers < 0:
        raise WorkspaceError(f"workers = {workers}: must be ≥ 1 (or 0 for one per core)")
    context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=context)
