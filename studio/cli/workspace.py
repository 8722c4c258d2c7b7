"""`ixi-studio workspace build | report`: the precomputed workspace table (thesis chapter 5)."""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import click

from engine import Geometry
from engine.workspace_table import Grid, WorkspaceTable
from studio import workspace_cache, workspace_report
from studio.cli.common import CliError, emit_json, geometry_of


@click.group()
def workspace() -> None:
    """The precomputed workspace table: build it, report on it (thesis chapter 5)."""


SCHEDULER_TIMEOUT_S = 5
"""How long `--scheduler` waits for the Dask scheduler to answer, s."""

F = TypeVar("F", bound=Callable[..., Any])


def _table_options(command: F) -> F:
    """The options that choose and build the table, shared by `workspace build` and `report`."""
    for option in reversed(
        [
            click.option(
                "--grid",
                "grid_text",
                default="thesis",
                show_default=True,
                metavar="thesis|fine|NxNxNxNxNxN",
                help="The grid over the thesis's box (x, y ±8 mm, z ±12 mm, rotations ±45°): "
                "'thesis' (15 points an axis), 'fine' (21), or six point counts.",
            ),
            click.option(
                "--workers",
                type=click.IntRange(min=0),
                help="Processes for a local build; 0 or none given: one per core.",
            ),
            click.option(
                "--scheduler",
                metavar="ADDR",
                help="Build on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786 "
                "(needs ixi-studio[distributed] here and the studio on the workers).",
            ),
            click.option("--rebuild", is_flag=True, help="Build even if the cache has the table."),
        ]
    ):
        command = option(command)
    return command


@contextmanager
def _local_executor(workers: int | None) -> Iterator[Executor]:
    """The process pool of `workspace_cache.default_executor`, its workers deaf to Ctrl-C.

    Ctrl-C signals every process of the terminal's group. The workers would each die with a
    traceback; this process alone should stop, cancel the queued chunks and save nothing. A
    process started while SIGINT is ignored keeps ignoring it (Python installs its
    KeyboardInterrupt handler only over the default), so SIGINT is ignored while the pool
    starts its workers: one per submitted task until there are ``workers``.
    """
    with workspace_cache.default_executor(workers) as pool:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            for _ in range(workers or os.cpu_count() or 1):
                pool.submit(int)
        finally:
            signal.signal(signal.SIGINT, previous)
        try:
            yield pool
        finally:
            # After Ctrl-C, drop the queued chunks rather than wait for them.
            pool.shutdown(cancel_futures=True)


@contextmanager
def _dask_executor(address: str) -> Iterator[Executor]:
    """The executor of a Dask cluster, through its scheduler at ``address``."""
    try:
        import distributed
        from distributed.comm.addressing import parse_address, parse_host_port
    except ImportError:
        raise CliError(
            "--scheduler needs Dask: install ixi-studio[distributed] (pip install "
            "'ixi-studio[distributed]')"
        ) from None
    try:
        # Checked here: a Client given a malformed address fails and then, collected, prints a
        # traceback of its own.
        parse_host_port(parse_address(address)[1])
    except ValueError as exc:
        raise CliError(f"--scheduler {address!r}: {exc}: give it as tcp://HOST:PORT") from None
    try:
        client = distributed.Client(  # type: ignore[no-untyped-call]
            address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False
        )
    except (OSError, TimeoutError):
        raise CliError(
            f"no Dask scheduler answered at {address} within {SCHEDULER_TIMEOUT_S} s: start one "
            "(`dask scheduler`) or check the address"
        ) from None
    with client:
        yield client.get_executor()  # type: ignore[no-untyped-call]


def _table(
    g: Geometry,
    grid_text: str,
    workers: int | None,
    scheduler: str | None,
    rebuild: bool,
    note: Callable[[str], None],
) -> tuple[WorkspaceTable, Path]:
    """Load the table from the cache, or build and save it with a progress bar on stderr; tell
    ``note`` how it went. Ctrl-C stops the build and leaves the cache as it was: `save` writes
    a temporary file and renames it, and only once the table is complete."""
    grid = Grid.parse(grid_text)
    if workers is not None and scheduler is not None:
        raise CliError(
            "--workers sets the processes of a local build: with --scheduler the cluster's "
            "workers build the table"
        )
    start = time.perf_counter()
    table = None if rebuild else workspace_cache.load(g, grid)
    path = workspace_cache.table_path(g.fingerprint(), grid)
    if table is not None:
        note(f"loaded the table from the cache in {time.perf_counter() - start:.2f} s")
        return table, path
    if scheduler is not None:
        executor, where = _dask_executor(scheduler), f"on the Dask cluster at {scheduler}"
    else:
        count = workers or os.cpu_count() or 1
        executor = _local_executor(workers)
        where = f"with {count} worker process{'es' if count > 1 else ''}"
    start = time.perf_counter()
    with (
        executor as pool,
        click.progressbar(
            length=grid.size,
            label=f"checking {grid.size:,} poses {where}",
            file=sys.stderr,
            show_eta=True,
        ) as bar,
    ):

        def progress(done: int, total: int) -> None:
            bar.update(done - bar.pos)

        table = WorkspaceTable.build(g, grid, executor=pool, progress=progress)
    path = workspace_cache.save(table)
    note(f"built the table {where} in {time.perf_counter() - start:.1f} s")
    return table, path


def _table_lines(table: WorkspaceTable, path: Path) -> list[str]:
    """Where the table is, its size and grid."""
    grid = table.grid
    name = workspace_report.grid_name(grid)
    counts = "x".join(map(str, grid.counts))
    return [
        f"table     {path} ({path.stat().st_size / 1e6:.2f} MB)",
        f"grid      {name if name == counts else f'{name}, {counts}'} ({grid.size:,} poses)",
    ]


@workspace.command("build")
@_table_options
@click.pass_context
def workspace_build(
    ctx: click.Context, grid_text: str, workers: int | None, scheduler: str | None, rebuild: bool
) -> None:
    """Build the workspace table, or load it from the cache (IXI_STUDIO_CACHE overrides where)."""
    table, path = _table(geometry_of(ctx), grid_text, workers, scheduler, rebuild, click.echo)
    share = 100 * table.feasible_count / table.grid.size
    for line in [*_table_lines(table, path), f"feasible  {table.feasible_count:,} ({share:.3f} %)"]:
        click.echo(line)


@workspace.command("report")
@_table_options
@click.option("--json", "as_json", is_flag=True, help="Print the report as one JSON object.")
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write positions.png, orientations.png and tests.png into this directory.",
)
@click.pass_context
def workspace_report_command(
    ctx: click.Context,
    grid_text: str,
    workers: int | None,
    scheduler: str | None,
    rebuild: bool,
    as_json: bool,
    plot_dir: Path | None,
) -> None:
    """The workspace beside thesis 5.2: counts per test, travel and rotations from home.

    The travel and rotations come from the exact check, bisected along each axis from home;
    the counts from the table of the chosen grid, built first if the cache lacks it.
    """
    g = geometry_of(ctx)
    table, path = _table(
        g, grid_text, workers, scheduler, rebuild, lambda text: click.echo(text, err=True)
    )
    summary = workspace_report.report(g, table)
    plots: list[Path] = []
    if plot_dir is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise CliError("--plot needs matplotlib: install ixi-studio[docs]") from None
        plots = workspace_report.write_plots(table, summary, plot_dir)
    if as_json:
        data = summary.to_json()
        data["table"] = {"path": str(path), "bytes": path.stat().st_size}
        data["plots"] = [str(p) for p in plots]
        emit_json(data)
        return
    for line in [*_table_lines(table, path), "", *summary.text_lines()]:
        click.echo(line)
    for p in plots:
        click.echo(f"wrote {p}")
