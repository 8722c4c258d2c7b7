"""`ixi-studio twin` and `ixi-studio push`: a simulated robot, and playing a motion on a robot."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import click

from engine.review import review
from studio.cli.common import CliError, emit_json, freeze_garbage, geometry_of
from studio.motion_file import load_motion
from studio.robot.errors import HandshakeError, LinkLostError, NoRobotError, RefusedError
from studio.robot.link import LINK_TIMEOUT_S, RobotLink
from studio.robot.playback import Playback
from studio.robot.ports import available_ports
from studio.robot.recording import recording_path, save_recording
from studio.robot.stream import Outcome, PlayResult

EXIT_REFUSED = 1
"""Not approved, changed since its review, another robot profile or protocol, no safe approach."""
EXIT_NOT_COMPLETED = 3
"""The run began but did not complete: stopped by the robot, link lost, a fault."""
EXIT_INTERRUPTED = 130
"""Stopped with Ctrl-C (smoothly)."""
POLL_S = 0.05


link_timeout_option = click.option(
    "--link-timeout",
    "link_timeout_s",
    type=click.FloatRange(0.05, 10.0),
    default=LINK_TIMEOUT_S,
    show_default=True,
    help="Seconds without a frame from the robot before the link counts as lost; raise it for "
    "a serial bridge over a network.",
)
"""The ``--link-timeout`` option of every command on a robot link."""


@click.command("push")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--port",
    "url",
    required=True,
    metavar="URL",
    help="A device path, socket://HOST:PORT, loop://, or 'auto': the one serial port.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the run's figures as JSON.")
@click.option(
    "--recording",
    "recording_out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Save the telemetry here (default: FILE's folder/recordings/NAME.json).",
)
@click.option("--no-recording", is_flag=True, help="Do not save the telemetry.")
@link_timeout_option
@click.option(
    "--plot",
    "plot_out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Draw the recording (measured against commanded) as a PNG here.",
)
@click.pass_context
def push_command(
    ctx: click.Context,
    file: Path,
    url: str,
    as_json: bool,
    recording_out: Path | None,
    no_recording: bool,
    link_timeout_s: float,
    plot_out: Path | None,
) -> None:
    """Review FILE and play it on the robot at --port; Ctrl-C stops the robot smoothly.

    Exit status: 0 completed; 1 refused (not approved, changed since its review, another robot
    profile, no safe approach); 2 bad input; 3 the run did not complete; 130 Ctrl-C.
    """
    geometry = geometry_of(ctx)
    try:
        motion = load_motion(file)
    except OSError as error:
        raise CliError(f"{file}: {error.strerror or error}") from None
    motion_review = review(motion, geometry)
    freeze_garbage()
    link = RobotLink(resolved_port(url), geometry, link_timeout_s=link_timeout_s)
    try:
        if not motion_review.approved:
            raise RefusedError(
                f"motion {motion.name!r} is not approved: {motion_review.reason or 'infeasible'}"
            )
        link.connect()
        playback = link.play(motion, motion_review)
        result, interrupted = _follow(playback, as_json)
    except NoRobotError:
        raise  # a port with no robot on it is bad input: exit 2, like one that cannot open
    except (RefusedError, HandshakeError) as error:
        _report_refusal(ctx, str(error), as_json)
        return
    except LinkLostError as error:
        if as_json:
            emit_json({"result": str(Outcome.LINK_LOST), "error": str(error)})
        click.echo(f"ixi-studio: {error}", err=True)
        ctx.exit(EXIT_NOT_COMPLETED)
        return
    finally:
        link.close()
    entry: dict[str, Any] = {"file": str(file), "port": url, **result.summary()}
    if not no_recording:
        recording = playback.recording()
        target = recording_out or recording_path(file)
        entry["recording"] = str(save_recording(recording, target))
        if plot_out is not None:
            from studio.robot.recording_plot import plot_recording  # matplotlib only when asked

            entry["plot"] = str(plot_recording(recording, plot_out))
    if as_json:
        emit_json(entry)
    else:
        click.echo(_line(entry))
    if interrupted:
        ctx.exit(EXIT_INTERRUPTED)
    ctx.exit(0 if result.outcome == Outcome.COMPLETED else EXIT_NOT_COMPLETED)


def resolved_port(url: str) -> str:
    """``auto`` → the one serial port of this machine."""
    if url != "auto":
        return url
    ports = available_ports()
    if len(ports) != 1:
        found = ", ".join(p.device for p in ports) or "none"
        raise CliError(f"--port auto needs exactly one serial port, found {len(ports)}: {found}")
    return ports[0].device


def _follow(playback: Playback, quiet: bool) -> tuple[PlayResult, bool]:
    """Show a progress bar until the run ends; the first Ctrl-C stops smoothly, a second
    e-stops. Returns the result and whether Ctrl-C was pressed."""
    interrupts = 0
    shown = 0
    with click.progressbar(
        length=playback.plan_total, label="playing", file=sys.stderr, show_percent=True
    ) as bar:
        while not playback.done:
            try:
                time.sleep(POLL_S)
                executed = playback.status().executed
                if not quiet:
                    bar.update(executed - shown)
                    shown = executed
            except KeyboardInterrupt:
                interrupts += 1
                if interrupts == 1:
                    click.echo("\nstopping (Ctrl-C again: e-stop)", err=True)
                    playback.stop()
                else:
                    playback.estop()
    return playback.wait(0), interrupts > 0


def _report_refusal(ctx: click.Context, reason: str, as_json: bool) -> None:
    if as_json:
        emit_json({"result": "refused", "error": reason})
    click.echo(f"ixi-studio: refused: {reason}", err=True)
    ctx.exit(EXIT_REFUSED)


def _line(entry: dict[str, Any]) -> str:
    result = str(entry["result"]).upper()
    text = (
        f"{result:9} {entry['file']} on {entry['port']}: {entry['executed']} of "
        f"{entry['setpoints']} setpoints in {entry['duration_s']:.2f} s "
        f"({entry['approach_setpoints']} of approach), {entry['retransmits']} retransmits, "
        f"{entry['underruns']} underruns, {entry['crc_errors']} CRC errors, max tracking error "
        f"{1e3 * entry['max_tracking_error_rad']:.1f} mrad"
    )
    lines = [text]
    if entry.get("error"):
        lines.append(f"  {entry['error']}")
    if "recording" in entry:
        lines.append(f"  recording: {entry['recording']}")
    if "plot" in entry:
        lines.append(f"  plot: {entry['plot']}")
    return "\n".join(lines)
