"""Fixtures of the editor's tests: a library in a temporary folder, a studio on it, a started
editor and a headless client of it; and the ``browser`` marker."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from studio.editor import Editor
from studio.service import Studio
from studio.wiring import build_studio
from tests.studio.patience import HANG_S
from tests.support.headless import HeadlessClient, State
from tests.support.servers import free_port

LIBRARY = Path(__file__).resolve().parents[3] / "trajectories"
MOTIONS = ("nod-yes", "shake-no", "xy-circle")
"""Copied from the repository's library: the tests edit copies, never trajectories/."""


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "browser: drives the editor in Debian's headless chromium with Playwright "
        "(skipped when /usr/bin/chromium is missing)",
    )
    # A tab whose browser has just gone may still assign a handle or two before viser runs
    # the disconnect callback: viser warns, and the messages are dropped, as they should be.
    config.addinivalue_line(
        "filterwarnings", "ignore:Queued a .* on a closed connection:UserWarning"
    )


@pytest.fixture
def library(tmp_path: Path) -> Path:
    folder = tmp_path / "library"
    folder.mkdir()
    for name in MOTIONS:
        shutil.copy(LIBRARY / f"{name}.json", folder)
    return folder


@pytest.fixture
def studio(library: Path) -> Studio:
    # No table yet: `Editor.start` loads one from the user cache if there is one.
    return build_studio(library, table="none").studio


@pytest.fixture
def editor(studio: Studio) -> Iterator[Editor]:
    started = Editor(studio, port=free_port(), motion="nod-yes")
    started.start()
    yield started
    started.stop()


class PatientClient(HeadlessClient):
    """A headless client whose waits bound a hang, not a pace: a review on a loaded two-core
    machine can take longer than `HeadlessClient.wait`'s 10 s."""

    def wait(self, predicate: Callable[[State], bool], timeout_s: float = HANG_S) -> State:
        return super().wait(predicate, timeout_s)


def connected(editor: Editor) -> HeadlessClient:
    """A headless client of ``editor`` once its tab has drawn the path."""
    client = PatientClient(editor.url)
    client.wait(lambda s: "/path" in s.nodes and s.nodes["/path"].props["points"].size > 6)
    return client


@pytest.fixture
def client(editor: Editor) -> Iterator[HeadlessClient]:
    with connected(editor) as c:
        yield c
