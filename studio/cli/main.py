"""The `ixi-studio` group: `info` here, the other commands from the modules beside it; `main`."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click
import numpy as np

from engine import IxiError, jacobian
from studio.cli.common import CliError, emit_json, geometry_of
from studio.cli.identify import identify_command
from studio.cli.kinematics import fk, ik
from studio.cli.review import review_command
from studio.cli.robot import push_command
from studio.cli.serve import serve
from studio.cli.sound import sound
from studio.cli.twin import twin_command
from studio.cli.workspace import workspace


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
    g = geometry_of(ctx)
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
        emit_json(data)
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


cli.add_command(ik)
cli.add_command(fk)
cli.add_command(workspace)
cli.add_command(review_command)
cli.add_command(twin_command)
cli.add_command(push_command)
cli.add_command(identify_command)
cli.add_command(serve)
cli.add_command(sound)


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
