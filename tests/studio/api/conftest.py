"""A real uvicorn server on a free loopback port, over a copy of part of the library."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI

from engine.workspace_table import WorkspaceTable
from studio import workspace_cache
from studio.api import create_app
from studio.service import Studio
from studio.wiring import TableStart, build_studio
from tests.support.servers import serve

LIBRARY = Path(__file__).parents[3] / "trajectories"
COPIED = ("nod-yes", "shake-no", "breathing-idle")


@dataclass
class Served:
    url: str
    studio: Studio
    app: FastAPI


def library_copy(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in COPIED:
        shutil.copy(LIBRARY / f"{name}.json", folder / f"{name}.json")
    return folder


def studio_on_copy(tmp_path: Path, table: TableStart = "none") -> Studio:
    """A studio on a copy of part of the library, wired as `ixi-studio serve` wires one; no
    workspace table unless ``table`` asks (the workspace routes answer 503 without one)."""
    return build_studio(library_copy(tmp_path / "library"), table=table).studio


@pytest.fixture
def served(tmp_path: Path) -> Iterator[Served]:
    studio = studio_on_copy(tmp_path)
    app = create_app(studio)
    with serve(app) as url:
        yield Served(url, studio, app)


def make_app(tmp_path: Path, **options: Any) -> FastAPI:
    return create_app(studio_on_copy(tmp_path), **options)


@pytest.fixture(scope="session")
def table_cache(
    tmp_path_factory: pytest.TempPathFactory, thesis_table: WorkspaceTable
) -> Iterator[Path]:
    """A user cache holding the thesis-grid table (the session's, built once: ~10 s on two
    cores): the workspace routes answer 503 until a table is ready."""
    folder = tmp_path_factory.mktemp("workspace-cache")
    before = os.environ.get(workspace_cache.CACHE_ENV)
    os.environ[workspace_cache.CACHE_ENV] = str(folder)
    workspace_cache.save(thesis_table)
    yield folder
    if before is None:
        os.environ.pop(workspace_cache.CACHE_ENV, None)
    else:
        os.environ[workspace_cache.CACHE_ENV] = before


@pytest.fixture
def served_with_table(tmp_path: Path, table_cache: Path) -> Iterator[Served]:
    studio = studio_on_copy(tmp_path, table="load")
    app = create_app(studio)
    with serve(app) as url:
        yield Served(url, studio, app)
