"""The `ixi-studio` command line: robot info, kinematics, firmware export, the workspace."""

from __future__ import annotations

import json
import math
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
import numpy as np

from engine import Geometry, IxiError, forward, ik_approx, inverse, jacobian
from engine.ik_export import c_header
from engine.workspace_table import Grid, WorkspaceTable
from studio import workspace_cache, workspace_report

THESIS_P95_POSITION_MM = 1.0
"""Thesis 4.4: 95 % of position errors of the polynomial IK are below 1 mm."""
THESIS_P95_ROTATION_DEG = 1.4
"""Thesis 4.4: 95 % of rotation errors are below 0.025 rad = 1.4°."""


class CliError(Exception):
    """A problem with the command line's input, reported on one line with exit status 2."""


def _geometry(ctx: click.Context) -> Geometry:
    profile: Path | None = ctx.find_root().params.get("profile")
    return Geometry.default() if profile is None else Geometry.from_toml(profile)


def _numbers(values: tuple[str, ...], what: str) -> list[float]:
    """Six floats from the command line (negative numbers arrive as unknown options)."""
    if len(values) != 6:
        raise CliError(f"expected 6 numbers ({what}), got {len(values)}")
    out = []
    for i, text in enumerate(values):
        try:
            out.append(float(text))
        except ValueError:
            raise CliError(f"argument {i + 1} = {text!r} is not a number ({what})") from None
    return out


def _emit_json(data: dict[str, Any]) -> None:
    click.echo(json.dumps(data, allow_nan=False))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--profile",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Robot profile TOML (default: the reference IXI-Play, engine/robots/ixi_play.toml).",
)
def cli(profile: Path | None) -> None:
    """IXI Motion Studio: author, check and play motions for the IXI-Play robot."""


@cli.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.pass_context
def info(ctx: click.Context, as_json: bool) -> None:
    """Show the robot profile: geometry, fingerprint, conditioning at home."""
    g = _geometry(ctx)
    home_jacobian = jacobian(g, np.zeros((1, 6)))[0]
    ring_radius_mm = float(np.linalg.norm(g.ring_joints[:, :2], axis=1).mean())
    scaled = home_jacobian * np.r_[1.0, 1.0, 1.0, 3 * [1.0 / ring_radius_mm]]
    condition = float(np.linalg.cond(scaled))
    data = {
        "name": g.name,
        "fingerprint": g.fingerprint(),
        "wheel_radius_mm": g.wheel_radius,
        "link_lengths_mm": g.link_lengths.round(6).tolist(),
        "wheel_limits_deg": [math.degrees(v) for v in g.wheel_limits],
        "ring_joint_radius_mm": round(ring_radius_mm, 3),
        "home_jacobian_condition": round(condition, 3),
    }
    if as_json:
        _emit_json(data)
        return
    click.echo(f"robot profile   {g.name}")
    click.echo(f"fingerprint     {data['fingerprint']}")
    click.echo(
        f"wheel radius    {g.wheel_radius:g} mm, range {g.wheel_limits[0]:.4f} .. "
        f"{g.wheel_limits[1]:.4f} rad"
    )
    click.echo(f"rod lengths     {', '.join(f'{v:.2f}' for v in g.link_lengths)} mm")
    click.echo(f"ring joints     mean radius {ring_radius_mm:.2f} mm")
    click.echo(f"cond J(home)    {condition:.2f}  (rotations scaled by the ring joint radius)")


class _PoseFirstGroup(click.Group):
    """`ik POSE...` solves a pose; `ik export ...` and `ik validate` are subcommands."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["solve", *args]
        return super().parse_args(ctx, args)


@cli.group(cls=_PoseFirstGroup)
def ik() -> None:
    """Wheel angles for a pose: `ixi-studio ik X Y Z ROLL PITCH YAW`.

    X, Y, Z in mm and ROLL, PITCH, YAW in rad (or degrees with --deg), of the ring's centre
    relative to home. Exit status 1 when a wheel cannot reach the pose.
    """


@ik.command("solve", context_settings={"ignore_unknown_options": True})
@click.argument("pose", nargs=-1, type=click.UNPROCESSED)
@click.option("--deg", is_flag=True, help="ROLL, PITCH, YAW are in degrees.")
@click.option(
    "--json", "as_json", is_flag=True, help='Print {"angles_rad": [...], "reachable": [...]}.'
)
@click.pass_context
def ik_solve(ctx: click.Context, pose: tuple[str, ...], deg: bool, as_json: bool) -> None:
    """Wheel angles (rad) for one pose X Y Z ROLL PITCH YAW."""
    rot_unit = "deg" if deg else "rad"
    values = _numbers(pose, f"x y z mm, roll pitch yaw {rot_unit}")
    if deg:
        values[3:] = [math.radians(v) for v in values[3:]]
    result = inverse(_geometry(ctx), np.array([values]))
    angles, reachable = result.angles[0], result.reachable[0]
    if as_json:
        _emit_json(
            {
                "angles_rad": [
                    float(a) if ok else None for a, ok in zip(angles, reachable, strict=True)
                ],
                "reachable": [bool(ok) for ok in reachable],
            }
        )
    else:
        click.echo("wheel  angle_rad  angle_deg  reachable")
        for i, (a, ok) in enumerate(zip(angles, reachable, strict=True)):
            text = f"{a:9.5f}  {math.degrees(a):9.3f}" if ok else f"{'-':>9}  {'-':>9}"
            click.echo(f"{i:>5}  {text}  {'yes' if ok else 'NO'}")
    if not reachable.all():
        ctx.exit(1)


@ik.command("export")
@click.option(
    "--c",
    "c_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the C header here.",
)
@click.option(
    "--method",
    type=click.Choice(["two-stage", "direct"]),
    default="direct",
    show_default=True,
    help="A direct least-squares fit (the more accurate, docs/kinematics.md) or the thesis's "
    "two-stage fit (4.3).",
)
@click.pass_context
def ik_export(ctx: click.Context, c_path: Path, method: ik_approx.Method) -> None:
    """Fit the thesis's polynomial IK (eq. 4.6) and write it as a C header for the firmware."""
    g = _geometry(ctx)
    approx = ik_approx.fit(g, method)
    guard = "IXI_" + "".join(ch if ch.isalnum() else "_" for ch in c_path.stem.upper()) + "_H"
    c_path.write_text(c_header(approx, guard=guard), encoding="utf-8")
    click.echo(f"wrote {c_path}: {method} fit, 6 × 30 coefficients, profile {g.fingerprint()[:12]}")


@ik.command("validate")
@click.option(
    "--method",
    type=click.Choice(["two-stage", "direct", "both"]),
    default="both",
    show_default=True,
)
@click.option(
    "--population",
    type=click.Choice(["reachable", "feasible", "both"]),
    default="both",
    show_default=True,
    help="Random box poses the exact IK reaches, or that pass the workspace check (the thesis's).",
)
@click.option(
    "--poses",
    "count",
    type=click.IntRange(min=10),
    default=ik_approx.VALIDATION_POSES,
    show_default=True,
    help="Random poses in the thesis grid's box, per population.",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--json", "as_json", is_flag=True)
@click.pass_context
def ik_validate(
    ctx: click.Context, method: str, population: str, count: int, seed: int, as_json: bool
) -> None:
    """Validate the polynomial IK as thesis 4.4 did: drive exact FK with its angles."""
    g = _geometry(ctx)
    methods = ["two-stage", "direct"] if method == "both" else [method]
    populations = ["reachable", "feasible"] if population == "both" else [population]
    fits = {m: ik_approx.fit(g, m) for m in methods}  # type: ignore[arg-type]
    report = []
    for pop in populations:
        poses = ik_approx.validation_poses(g, count, seed, pop)  # type: ignore[arg-type]
        for m, approx in fits.items():
            v = ik_approx.validate(g, approx, poses)
            row: dict[str, Any] = {
                "method": m,
                "population": pop,
                "poses": count,
                "out_of_range": v.out_of_range,
                "unconverged": v.unconverged,
            }
            for q in (50, 95, 99):
                pos, rot = v.percentile(q)
                row[f"p{q}_position_mm"] = pos if math.isfinite(pos) else None
                row[f"p{q}_rotation_deg"] = rot if math.isfinite(rot) else None
            report.append(row)
    if as_json:
        _emit_json(
            {
                "thesis_p95_position_mm": THESIS_P95_POSITION_MM,
                "thesis_p95_rotation_deg": THESIS_P95_ROTATION_DEG,
                "fits": report,
            }
        )
        return

    def fmt(value: float | None, unit: str) -> str:
        return f"{value:8.3f} {unit}" if value is not None else f"{'inf':>8} {unit}"

    click.echo(f"{count} random poses per population in the thesis box (seed {seed})")
    click.echo(
        f"{'fit':<10} {'population':<10} {'p50 position':>14} {'p95 position':>14} "
        f"{'p50 rotation':>14} {'p95 rotation':>14}  not evaluable"
    )
    for row in report:
        click.echo(
            f"{row['method']:<10} {row['population']:<10} "
            f"{fmt(row['p50_position_mm'], 'mm'):>14} {fmt(row['p95_position_mm'], 'mm'):>14} "
            f"{fmt(row['p50_rotation_deg'], '°'):>14} {fmt(row['p95_rotation_deg'], '°'):>14}  "
            f"{row['out_of_range'] + row['unconverged']}"
        )
    click.echo(
        f"{'thesis 4.4':<10} {'feasible':<10} {'':>14} {fmt(THESIS_P95_POSITION_MM, 'mm'):>14} "
        f"{'':>14} {fmt(THESIS_P95_ROTATION_DEG, '°'):>14}"
    )


@cli.command(context_settings={"ignore_unknown_options": True})
@click.argument("angles", nargs=-1, type=click.UNPROCESSED)
@click.option("--deg", is_flag=True, help="Wheel angles in, and rotations out, in degrees.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.pass_context
def fk(ctx: click.Context, angles: tuple[str, ...], deg: bool, as_json: bool) -> None:
    """The pose for six wheel angles A0 .. A5 (rad, or degrees with --deg).

    Exit status 1 when Newton does not converge.
    """
    unit = "deg" if deg else "rad"
    values = _numbers(angles, f"six wheel angles in {unit}")
    if deg:
        values = [math.radians(v) for v in values]
    result = forward(_geometry(ctx), np.array([values]))
    pose = result.poses[0]
    rotations = [math.degrees(v) for v in pose[3:]] if deg else [float(v) for v in pose[3:]]
    names = ("x_mm", "y_mm", "z_mm", f"roll_{unit}", f"pitch_{unit}", f"yaw_{unit}")
    data: dict[str, Any] = dict(zip(names, [float(v) for v in pose[:3]] + rotations, strict=True))
    data["converged"] = bool(result.converged[0])
    data["iterations"] = result.iterations
    if as_json:
        _emit_json(data)
    else:
        for name in names:
            # round(…) + 0.0 prints a tiny negative as 0.000000, not -0.000000.
            click.echo(f"{name:<10} {round(data[name], 6) + 0.0:12.6f}")
        if not result.converged[0]:
            click.echo(f"did not converge in {result.iterations} Newton steps", err=True)
    if not result.converged[0]:
        ctx.exit(1)


@cli.group()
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
    table, path = _table(_geometry(ctx), grid_text, workers, scheduler, rebuild, click.echo)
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
    g = _geometry(ctx)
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
        _emit_json(data)
        return
    for line in [*_table_lines(table, path), "", *summary.text_lines()]:
        click.echo(line)
    for p in plots:
        click.echo(f"wrote {p}")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `ixi-studio` console script: every error is one line, exit status 2."""
    try:
        code = cli.main(args=argv, prog_name="ixi-studio", standalone_mode=False)
    except (CliError, IxiError, click.UsageError, click.FileError) as exc:
        message = exc.format_message() if isinstance(exc, click.ClickException) else str(exc)
        click.echo(f"ixi-studio: error: {message}", err=True)
        sys.exit(2)
    except click.Abort:
        click.echo("ixi-studio: aborted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)
