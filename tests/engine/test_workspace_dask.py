"""The workspace build on a Dask cluster: the same table as the build in this process."""

from __future__ import annotations

import os

import numpy as np
from distributed import Client, LocalCluster

from engine import Geometry
from engine.workspace_table import Grid, WorkspaceTable


def test_a_dask_cluster_builds_the_same_table(geometry: Geometry) -> None:
    grid = Grid.parse("5x4x5x4x5x4")
    local = WorkspaceTable.build(geometry, grid)
    calls: list[int] = []
    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        # Two worker processes, neither of them this one.
        pids = client.run(os.getpid)
        assert len(pids) == 2 and os.getpid() not in pids.values()
        executor = client.get_executor()
        remote = WorkspaceTable.build(
            geometry, grid, executor=executor, progress=lambda d, t: calls.append(d), chunk=700
        )
    assert remote.fingerprint == local.fingerprint and remote.grid == local.grid
    np.testing.assert_array_equal(remote.failed, local.failed)
    assert calls[-1] == grid.size and len(calls) == -(-grid.size // 700)
