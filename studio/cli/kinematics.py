"""`ixi-studio ik` and `ixi-studio fk`: one pose through the kinematics, and the C header."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import click
import numpy as np

from engine import forward, ik_approx, ik_export, inverse
from studio.cli.common import emit_json, geometry_of, six_numbers

THESIS_P95_POSITION_MM = 1.0
"""Thesis 4.4: 95 % of position errors of the polynomial IK are below 1 mm."""
THESIS_P95_ROTATION_DEG = 1.4
"""Thesis 4.4: 95 % of rotation errors are below 0.025 rad = 1.4°."""


class _PoseFirstGroup(click.Group):
    """`ik POSE...` solves a pose; `ik export ...` and `ik validate` are subcommands."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["solve", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_PoseFirstGroup)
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
    values = six_numbers(pose, f"x y z mm, roll pitch yaw {rot_unit}")
    if deg:
        values[3:] = [math.radians(v) for v in values[3:]]
    result = inverse(geometry_of(ctx), np.array([values]))
    angles, reachable = result.angles[0], result.reachable[0]
    if as_json:
        emit_json(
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
@click.option(
    "--float",
    "single",
    is_flag=True,
    help="Single precision: float literals and math, for an FPU-less Cortex-M3 (the LPC1768); "
    "`ik validate` reports its error against the double header.",
)
@click.pass_context
def ik_export_command(
    ctx: click.Context, c_path: Path, method: ik_approx.Method, single: bool
) -> None:
    """Fit the thesis's polynomial IK (eq. 4.6) and write it as a C header for the firmware."""
    g = geometry_of(ctx)
    approx = ik_approx.fit(g, method)
    precision: ik_export.Precision = "float" if single else "double"
    guard = "IXI_" + "".join(ch if ch.isalnum() else "_" for ch in c_path.stem.upper()) + "_H"
    c_path.write_text(ik_export.c_header(approx, precision, guard=guard), encoding="utf-8")
    click.echo(
        f"wrote {c_path}: {method} fit, {precision}, 6 × 30 coefficients, "
        f"profile {g.fingerprint()[:12]}"
    )
    total = ik_export.operation_count(approx)
    click.echo(
        f"per call (six motors): {total.multiplications} multiplications, "
        f"{total.additions} additions, {total.calls} sin/cos"
    )
    parts: tuple[tuple[ik_export.Part, str], ...] = (
        ("rotation", "R of eq. (4.8)"),
        ("joints", "the ring joints' offsets"),
        ("polynomial", "eq. (4.6)"),
    )
    for part, what in parts:
        n = ik_export.operation_count(approx, part)
        click.echo(f"  {what + ':':<26} {n.multiplications:>3} ×, {n.additions:>3} +")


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
    g = geometry_of(ctx)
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
            single = ik_export.precision_error(g, approx, poses)
            row["float_vs_double"] = {
                k: (val if math.isfinite(val) else None) if isinstance(val, float) else val
                for k, val in dataclasses.asdict(single).items()
            }
            report.append(row)
    if as_json:
        emit_json(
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

    def sci(value: float | None, unit: str) -> str:
        return f"{value:8.1e} {unit}" if value is not None else f"{'-':>8} {unit}"

    click.echo("")
    click.echo("`ik export --float` against the double header, same poses (pose error by exact FK)")
    click.echo(
        f"{'fit':<10} {'population':<10} {'p95 |Δθ|':>12} {'max |Δθ|':>12} "
        f"{'p95 position':>12} {'max position':>12} {'max rotation':>12}"
    )
    for row in report:
        e = row["float_vs_double"]
        click.echo(
            f"{row['method']:<10} {row['population']:<10} "
            f"{sci(e['angle_p95_rad'], 'rad'):>12} {sci(e['angle_max_rad'], 'rad'):>12} "
            f"{sci(e['position_p95_mm'], 'mm'):>12} {sci(e['position_max_mm'], 'mm'):>12} "
            f"{sci(e['rotation_max_deg'], '°'):>12}"
        )


@click.command(context_settings={"ignore_unknown_options": True})
@click.argument("angles", nargs=-1, type=click.UNPROCESSED)
@click.option("--deg", is_flag=True, help="Wheel angles in, and rotations out, in degrees.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.pass_context
def fk(ctx: click.Context, angles: tuple[str, ...], deg: bool, as_json: bool) -> None:
    """The pose for six wheel angles A0 .. A5 (rad, or degrees with --deg).

    Exit status 1 when Newton does not converge.
    """
    unit = "deg" if deg else "rad"
    values = six_numbers(angles, f"six wheel angles in {unit}")
    if deg:
        values = [math.radians(v) for v in values]
    result = forward(geometry_of(ctx), np.array([values]))
    pose = result.poses[0]
    rotations = [math.degrees(v) for v in pose[3:]] if deg else [float(v) for v in pose[3:]]
    names = ("x_mm", "y_mm", "z_mm", f"roll_{unit}", f"pitch_{unit}", f"yaw_{unit}")
    data: dict[str, Any] = dict(zip(names, [float(v) for v in pose[:3]] + rotations, strict=True))
    data["converged"] = bool(result.converged[0])
    data["iterations"] = result.iterations
    if as_json:
        emit_json(data)
    else:
        for name in names:
            # round(…) + 0.0 prints a tiny negative as 0.000000, not -0.000000.
            click.echo(f"{name:<10} {round(data[name], 6) + 0.0:12.6f}")
        if not result.converged[0]:
            click.echo(f"did not converge in {result.iterations} Newton steps", err=True)
    if not result.converged[0]:
        ctx.exit(1)
