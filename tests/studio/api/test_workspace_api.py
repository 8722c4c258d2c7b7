"""The workspace routes: the report and the slices of figure 5.5, from the cached table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.workspace import check
from studio import workspace_cache
from tests.studio import http
from tests.studio.api.conftest import Served, make_app
from tests.support.servers import serve


def test_the_summary_is_the_workspace_report(served_with_table: Served) -> None:
    summary = http.get(f"{served_with_table.url}/api/workspace").json()
    assert 150_000 <= summary["feasible"] <= 220_000
    assert summary["fingerprint"] == served_with_table.studio.geometry.fingerprint()


def test_positions_at_an_orientation_are_feasible(served_with_table: Served) -> None:
    answer = http.get(f"{served_with_table.url}/api/workspace/positions",
                       params={"roll": 5.0, "pitch": 0.0, "yaw": -10.0}).json()  # fmt: skip
    points = np.array(answer["positions_mm"])
    assert answer["count"] == len(points) > 100
    # The grid orientation nearest (5°, 0°, −10°) is (0°, 0°, −11.25°) on the 15-point grid.
    poses = np.column_stack([points, np.zeros((len(points), 2)), np.full(len(points),
                             np.radians(-11.25))])  # fmt: skip
    geometry = served_with_table.studio.geometry
    assert check(geometry, poses).feasible.all()


def test_rotations_at_a_position_carry_the_ring_normals(served_with_table: Served) -> None:
    answer = http.get(f"{served_with_table.url}/api/workspace/rotations",
                       params={"x": 0, "y": 0, "z": 0}).json()  # fmt: skip
    normals = np.array(answer["normals"])
    assert answer["count"] == len(normals) > 100
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    assert (normals[:, 2] > 0.5).all()


def test_out_of_range_slices_are_422(served_with_table: Served) -> None:
    url = served_with_table.url
    assert http.get(f"{url}/api/workspace/positions", params={"roll": 50}).status_code == 422
    assert http.get(f"{url}/api/workspace/rotations", params={"z": 13}).status_code == 422


def test_without_a_table_the_routes_say_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(workspace_cache.CACHE_ENV, str(tmp_path / "empty-cache"))
    app = make_app(tmp_path)
    monkeypatch.setattr(app.state.studio, "ensure_table", lambda build=True: None)  # no build
    with serve(app) as url:
        answer = http.get(f"{url}/api/workspace")
    assert answer.status_code == 503 and answer.headers["retry-after"] == "5"
    assert "workspace table is absent" in answer.json()["detail"]
