"""`ixi-studio twin` and `ixi-studio push`: a simulated robot, and playing a motion on a robot."""

from __future__ import annotations

import gc
import signal
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

import click
import numpy as np

from engine import Geometry, inverse
from engine.control import DEFAULT_PLANT, PLANTS
from engine.review import review
from studio.cli.common import REFERENCE_HINT, CliError, emit_json, geometry_of
from studio.motion_file import load_motion
from studio.robot.cfirmware import CFirmwareError
from studio.robot.errors import HandshakeError, LinkLostError, NoRobotError, RefusedError
from studio.robot.firmware import WATCHDOG_TICKS, FirmwareConfig
from studio.robot.link import LINK_TIMEOUT_S, RobotLink
from studio.robot.playback import Playback
from studio.robot.ports import available_ports
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.recording import recording_path, save_recording
from studio.robot.stream import Outcome, PlayResult
from studio.robot.twin import FIRMWARE_KINDS, FirmwareKind, Twin, TwinConfig

EXIT_REFUSED = 1
"""Not approved, changed since its review, another robot profile or protocol, no safe approach."""
EXIT_NOT_COMPLETED = 3
"""The run began but did not complete: stopped by the robot, link lost, a fault."""
EXIT_INTERRUPTED = 130
"""Stopped with Ctrl-C (smoothly)."""
POLL_S = 0.05


@click.command("twin")
@click.option("--tcp", "tcp", metavar="HOST:PORT", help="Listen on TCP (port 0: a free one).")
@click.option("--pty", "use_pty", is_flag=True, help="Open a pseudo-terminal; prints its path.")
@click.option(
    "--drop",
    type=click.FloatRange(0, 1),
    default=0.0,
    show_default=True,
    help="Probability that a frame, either way, is lost.",
)
@click.option(
    "--corrupt",
    type=click.FloatRange(0, 1),
    default=0.0,
    show_default=True,
    help="Probability that a frame, either way, gets a byte changed.",
)
@click.option(
    "--stall-ms",
    type=click.IntRange(0, 999),
    default=0,
    show_default=True,
    help="Once a second the link side freezes this long (the loop runs on).",
)
@click.option(
    "--disconnect-after",
    "disconnect_after_s",
    type=click.FloatRange(min=0, min_open=True),
    help="Cut the link this many seconds after the host's first frame.",
)
@click.option(
    "--log",
    "log_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the JSON-lines log of what the twin executed here.",
)
@click.option(
    "--baud",
    type=click.IntRange(min=0),
    default=921_600,
    show_default=True,
    help="Pace both directions at this UART rate; 0: unpaced.",
)
@click.option(
    "--capacity",
    type=click.IntRange(16, 65535),
    default=512,
    show_default=True,
    help="Setpoints the robot's queue holds.",
)
@click.option(
    "--plant",
    type=click.Choice(PLANTS),
    default=DEFAULT_PLANT,
    show_default=True,
    help="The wheels' plant model (docs/control.md).",
)
@click.option("--timestamping", is_flag=True, help="Feed back the chapter-8 estimate.")
@click.option(
    "--start-pose",
    nargs=6,
    type=float,
    metavar="X Y Z ROLL PITCH YAW",
    help="Where the head is at power-up: mm and degrees (default: home).",
)
@click.option("--seed", type=int, help="Seed of the fault injection.")
@click.option(
    "--firmware",
    "firmware_kind",
    type=click.Choice(FIRMWARE_KINDS),
    default="c",
    show_default=True,
    help="Run the C core (firmware/, built on first use) or the Python reference firmware.",
)
@click.option("--firmware-id", default="ixi-twin/1", show_default=True)
@click.option(
    "--watchdog-ms",
    type=click.IntRange(10, 10_000),
    default=round(1000 * WATCHDOG_TICKS / CONTROL_RATE_HZ),
    show_default=True,
    help="Hold when no valid frame arrives for this long (the robot's is 100 ms).",
)
@click.pass_context
def twin_command(
    ctx: click.Context,
    tcp: str | None,
    use_pty: bool,
    drop: float,
    corrupt: float,
    stall_ms: int,
    disconnect_after_s: float | None,
    log_path: Path | None,
    baud: int,
    capacity: int,
    plant: str,
    timestamping: bool,
    start_pose: tuple[float, ...] | None,
    seed: int | None,
    firmware_kind: FirmwareKind,
    firmware_id: str,
    watchdog_ms: int,
) -> None:
    """Run a simulated IXI-Play controller until Ctrl-C: the first line of output is the URL
    (`socket://HOST:PORT`) or device path to give `push --port`."""
    if (tcp is None) == (not use_pty):
        raise CliError("give exactly one of --tcp HOST:PORT and --pty")
    geometry = geometry_of(ctx)
    config = TwinConfig(
        firmware=FirmwareConfig(
            capacity_setpoints=capacity,
            firmware_id=firmware_id,
            plant=plant,
            timestamping=timestamping,
            watchdog_ticks=max(1, round(watchdog_ms * CONTROL_RATE_HZ / 1000)),
        ),
        firmware_kind=firmware_kind,
        initial_angles_rad=_start_angles(geometry, start_pose),
        baud=baud,
        drop=drop,
        corrupt=corrupt,
        stall_ms=stall_ms,
        disconnect_after_s=disconnect_after_s,
        seed=seed,
        log_path=log_path,
    )
    try:
        twin = Twin(geometry, config)
    except CFirmwareError as error:
        raise CliError(f"{error}; {REFERENCE_HINT}") from None
    _freeze_garbage()
    url = _listen(twin, tcp)
    click.echo(url)
    sys.stdout.flush()
    click.echo(
        f"ixi-studio twin: {geometry.name} (profile {geometry.fingerprint()[:12]}…, "
        f"{firmware_kind} firmware {firmware_id}, {plant} plant) at {url}; Ctrl-C stops it",
        err=True,
    )
    _serve_until_signalled(twin)


def _start_angles(geometry: Geometry, start_pose: tuple[float, ...] | None) -> tuple[float, ...]:
    """The wheel angles of ``--start-pose`` (mm and degrees), home's zeros without one."""
    if not start_pose:
        return (0.0,) * 6
    pose = np.array(start_pose, dtype=float)
    pose[3:] = np.radians(pose[3:])
    result = inverse(geometry, pose[np.newaxis])
    if not result.reachable.all():
        raise CliError(f"--start-pose {' '.join(map(str, start_pose))}: a wheel cannot reach it")
    return tuple(float(a) for a in result.angles[0])


def _listen(twin: Twin, tcp: str | None) -> str:
    """Open the twin's TCP port (``--tcp HOST:PORT``) or a pty; the URL to give ``push``."""
    if tcp is None:
        return twin.start_pty()
    host, _, port_text = tcp.rpartition(":")
    if not host or not port_text.isdigit() or int(port_text) > 65535:
        raise CliError(f"--tcp {tcp!r}: expected HOST:PORT, e.g. 127.0.0.1:5760")
    try:
        return twin.start_tcp(host, int(port_text))
    except OSError as error:
        raise CliError(f"--tcp {tcp}: cannot listen: {error.strerror or error}") from None


def _serve_until_signalled(twin: Twin) -> None:
    """Run until SIGINT or SIGTERM, or until the twin stops by itself; then stop it."""
    stopping = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stopping.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        while not stopping.is_set() and twin.running:
            stopping.wait(0.2)
    finally:
        twin.stop()
    twin.wait(0)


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
@click.option(
    "--link-timeout",
    "link_timeout_s",
    type=click.FloatRange(0.05, 10.0),
    default=LINK_TIMEOUT_S,
    show_default=True,
    help="Seconds without a frame from the robot before the link counts as lost; raise it for "
    "a serial bridge over a network.",
)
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
    _freeze_garbage()
    link = RobotLink(_resolved(url), geometry, link_timeout_s=link_timeout_s)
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


def _freeze_garbage() -> None:
    """Exempt what the imports made from the cyclic garbage collector: its full passes over
    them take ~60 ms, long enough to silence a 100 Hz telemetry stream or a 20 ms send beat."""
    gc.collect()
    gc.freeze()


def _resolved(url: str) -> str:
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
