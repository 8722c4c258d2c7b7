"""The workspace clouds come from the table: positions at an orientation, orientations at a
position, recomputed only when the pose moves to another grid cell."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import viser

from engine.geometry import Geometry
from engine.workspace_table import Grid, WorkspaceTable
from studio.editor.handles import set_value
from studio.editor.workspace_view import NORMAL_LENGTH_MM, WorkspaceView
from tests.support.servers import free_port


@pytest.fixture(scope="module")
def table(geometry: Geometry) -> WorkspaceTable:
    quarter = np.pi / 4
    grid = Grid(
        (-8.0, -8.0, -12.0, -quarter, -quarter, -quarter),
        (8.0, 8.0, 12.0, quarter, quarter, quarter),
        (5, 5, 5, 5, 5, 5),
    )
    return WorkspaceTable.build(geometry, grid)


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    started = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield started
    started.stop()


def test_the_clouds_show_the_tables_slices(
    server: viser.ViserServer, table: WorkspaceTable
) -> None:
    view = WorkspaceView(server.scene, server.gui)
    pose = np.zeros(6)
    view.show(table, pose, "ready")
    assert not view.positions.visible and not view.orientations.visible
    set_value(view.show_positions, True)
    set_value(view.show_orientations, True)
    view.show(table, pose, "ready")
    assert view.positions.visible and view.orientations.visible
    expected = table.slice_positions(pose[3:])
    assert np.allclose(np.sort(view.positions.points, axis=0), np.sort(expected, axis=0), atol=1e-2)
    normals = view.orientations.points / NORMAL_LENGTH_MM
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-2)
    assert (normals[:, 2] > 0).all()  # the ring's up direction never points down
    moved = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    view.show(table, moved, "ready")
    assert np.allclose(view.orientations.position, moved[:3])


def test_without_a_table_the_view_says_why(server: viser.ViserServer) -> None:
    view = WorkspaceView(server.scene, server.gui)
    set_value(view.show_positions, True)
    view.show(None, np.zeros(6), "building… 40 %")
    assert not view.positions.visible
    assert "building… 40 %" in view.status.content
