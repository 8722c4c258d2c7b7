"""Build a workspace table on a Dask cluster.

Shows `engine.WorkspaceTable.build` with a Dask cluster's executor: the grid's poses go out
in chunks, each worker runs the six workspace tests on its chunks, and the table is the same
as a build in this process. A coarse grid (7 points an axis over the thesis's box, 117,649
poses, home among them) keeps it to seconds; `ixi-studio workspace build --scheduler URL`
does the same with the thesis or the fine grid on a real cluster.
docs/workspace.md, "On a Dask cluster".

Run it from the repository root (needs the extra: pip install 'ixi-studio[distributed]')::

    python examples/workspace_dask.py               # two worker threads in this process
    python examples/workspace_dask.py --processes   # two worker processes
"""

from __future__ import annotations

import argparse

import numpy as np
from distributed import Client, LocalCluster

from engine import Geometry, Grid, WorkspaceTable


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default="7x7x7x7x7x7", help="six point counts NxNxNxNxNxN")
    parser.add_argument("--processes", action="store_true", help="workers in processes")
    args = parser.parse_args(argv)

    geometry = Geometry.default()
    grid = Grid.parse(args.grid)  # over the thesis's box, both ends of each axis included
    chunk_poses = -(-grid.size // 8)  # eight tasks
    done_poses: list[int] = []
    # Threads talk in-process; worker processes over loopback TCP. No dashboard either way.
    host = "127.0.0.1" if args.processes else None
    cluster = LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=2,
        threads_per_worker=1,
        processes=args.processes,
        host=host,
        dashboard_address=None,
    )
    with cluster, Client(cluster) as client:  # type: ignore[no-untyped-call]
        print(f"cluster: {len(client.scheduler_info()['workers'])} workers")
        table = WorkspaceTable.build(
            geometry,
            grid,
            executor=client.get_executor(),
            progress=lambda done, total: done_poses.append(done),
            chunk=chunk_poses,
        )
    print(f"grid {args.grid}: {grid.size:,} poses in {len(done_poses)} tasks")
    share_pct = 100 * table.feasible_count / grid.size
    print(f"feasible poses: {table.feasible_count:,} ({share_pct:.1f} %)")
    home_feasible = bool(table.lookup(np.zeros((1, 6)))[0])  # the nearest grid pose's verdict
    print(f"home feasible: {home_feasible}")
    for test, count in table.counts_per_test().items():
        print(f"  failing {test}: {count:,}")

    local = WorkspaceTable.build(geometry, grid)  # the same build in this process
    same = bool(np.array_equal(table.failed, local.failed))
    print(f"same as the build in this process: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
