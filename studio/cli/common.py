"""What the `ixi-studio` commands share: the one-line error, the robot profile, JSON output."""

from __future__ import annotations

import gc
import json
from pathlib import Path
from typing import Any

import click

from engine import Geometry

DEFAULT_LIBRARY = Path("trajectories")
"""The motion library the commands use unless told otherwise: the repository's."""

library_option = click.option(
    "--library",
    type=click.Path(file_okay=False, path_type=Path),
    default=DEFAULT_LIBRARY,
    show_default=True,
    help="The motion library folder.",
)
"""The ``--library`` option of every command that reads or writes the library."""

REFERENCE_HINT = "or run the Python reference firmware instead: --firmware python"
"""What a command that cannot run the C firmware core adds to the reason (`CFirmwareError`)."""


class CliError(Exception):
    """A problem with the command line's input, reported on one line with exit status 2."""


def geometry_of(ctx: click.Context) -> Geometry:
    profile: Path | None = ctx.find_root().params.get("profile")
    return Geometry.default() if profile is None else Geometry.from_toml(profile)


def six_numbers(values: tuple[str, ...], what: str) -> list[float]:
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


def emit_json(data: dict[str, Any] | list[dict[str, Any]]) -> None:
    click.echo(json.dumps(data, allow_nan=False))


def freeze_garbage() -> None:
    """Exempt what the imports made from the cyclic garbage collector: its full passes over
    them take ~60 ms, long enough to silence a 100 Hz telemetry stream or a 20 ms send beat."""
    gc.collect()
    gc.freeze()
