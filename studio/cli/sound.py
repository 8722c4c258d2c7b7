"""`ixi-studio sound`: import a WAV file as a motion's soundtrack, estimate a sound's tempo."""

from __future__ import annotations

from pathlib import Path

import click

from engine.tempo import TempoEstimate
from studio.cli.common import emit_json, library_option
from studio.service import Studio
from studio.soundtrack import MIN_CONFIDENCE, estimate_or_none, import_sound, read_sound

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.group()
def sound() -> None:
    """A motion's soundtrack: WAV files (PCM 8/16/24/32-bit or float, mono or stereo)."""


@sound.command("import")
@click.argument("motion")
@click.argument("file", type=_FILE)
@click.option(
    "--tempo",
    "tempo_bpm",
    type=click.FloatRange(20.0, 400.0),
    help="The motion's tempo, beats a minute (default: estimated from the sound).",
)
@click.option(
    "--offset",
    "offset_s",
    type=click.FloatRange(-3600.0, 3600.0),
    default=0.0,
    show_default=True,
    help="Where the motion starts in the sound, s.",
)
@library_option
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def import_command(motion: str, file: Path, tempo_bpm: float | None, offset_s: float,
                   library: Path, as_json: bool) -> None:  # fmt: skip
    """Copy FILE into the library as MOTION's soundtrack (MOTION.wav) and save MOTION with it."""
    done = import_sound(Studio(library), motion, file.name, file.read_bytes(), tempo_bpm,
                        offset_s, origin="cli")  # fmt: skip
    estimate = done.estimate
    if as_json:
        emit_json({"name": motion, "sha256": done.stored.sha256,
                   "soundtrack": done.soundtrack.to_dict(),
                   "estimate": None if estimate is None else _estimate(estimate)})  # fmt: skip
        return
    click.echo(f"{motion}: soundtrack {done.soundtrack.file} ({done.sound.encoding}, "
               f"{done.sound.rate_hz} Hz, {done.sound.duration_s:.2f} s)")  # fmt: skip
    if done.soundtrack.tempo_bpm is not None:
        how = "given" if estimate is None else f"estimated, confidence {estimate.confidence:.2f}"
        click.echo(f"tempo {done.soundtrack.tempo_bpm:.2f} BPM ({how})")
    elif estimate is not None:
        click.echo(f"no tempo written: the estimate {estimate.tempo_bpm:.2f} BPM has confidence "
                   f"{estimate.confidence:.2f} < {MIN_CONFIDENCE}; give --tempo")  # fmt: skip
    else:
        click.echo("no tempo written: the sound has no beat to find; give --tempo")


@sound.command("tempo")
@click.argument("file", type=_FILE)
@click.option("--json", "as_json", is_flag=True, help='Print {"tempo_bpm", "offset_s", ...}.')
def tempo_command(file: Path, as_json: bool) -> None:
    """Estimate FILE's tempo (60 to 200 BPM), its first beat and the confidence."""
    decoded = read_sound(file.read_bytes(), file.name)
    estimate = estimate_or_none(decoded)
    if as_json:
        emit_json({"file": file.name, "duration_s": decoded.duration_s,
                   "estimate": None if estimate is None else _estimate(estimate)})  # fmt: skip
    elif estimate is None:
        click.echo(f"{file.name}: no beat found (silent or steady)")
    else:
        click.echo(f"{file.name}: {estimate.tempo_bpm:.2f} BPM, first beat at "
                   f"{estimate.offset_s:.3f} s, confidence {estimate.confidence:.2f}")  # fmt: skip


def _estimate(estimate: TempoEstimate) -> dict[str, float]:
    return {"tempo_bpm": estimate.tempo_bpm, "offset_s": estimate.offset_s,
            "confidence": estimate.confidence}  # fmt: skip
