"""`ixi-studio twin`: a simulated IXI-Play controller on a TCP port or a pty, until Ctrl-C."""

from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path
from types import FrameType

import click
import numpy as np

from engine import Geometry, inverse
from engine.control import DEFAULT_PLANT, PLANTS, RobotModel, random_robot
from studio.cli.common import REFERENCE_HINT, CliError, freeze_garbage, geometry_of
from studio.robot.cfirmware import CFirmwareError
from studio.robot.firmware import WATCHDOG_TICKS, FirmwareConfig
from studio.robot.firmware_config import with_robot
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.twin import FIRMWARE_KINDS, FirmwareKind, Twin, TwinConfig
from studio.robot_file import RobotFileError, load_robot_file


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
@click.option(
    "--firmware-id",
    help="The robot's name in INFO, what a calibration is keyed by [default: ixi-twin/1; "
    "with --robot-seed N: ixi-twin-sN; with --robot: the file's identity, if any].",
)
@click.option(
    "--robot",
    "robot_path",
    type=click.Path(dir_okay=False, exists=True, path_type=Path),
    help="The twin's wheels from a robot file (TOML, docs/identification.md): per-wheel gain, "
    "resonance and dead band; a calibration file works too.",
)
@click.option(
    "--robot-seed",
    type=click.IntRange(min=0),
    help="A random robot, reproducible from this seed: gains ±40 %, resonances ±30 %, dead "
    "bands 0-12 % (engine.control.random_robot).",
)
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
    firmware_id: str | None,
    robot_path: Path | None,
    robot_seed: int | None,
    watchdog_ms: int,
) -> None:
    """Run a simulated IXI-Play controller until Ctrl-C: the first line of output is the URL
    (`socket://HOST:PORT`) or device path to give `push --port`."""
    if (tcp is None) == (not use_pty):
        raise CliError("give exactly one of --tcp HOST:PORT and --pty")
    geometry = geometry_of(ctx)
    robot, robot_id = _twin_robot(robot_path, robot_seed, plant)
    firmware_id = firmware_id or robot_id or "ixi-twin/1"
    firmware = FirmwareConfig(
        capacity_setpoints=capacity,
        firmware_id=firmware_id,
        plant=plant,
        timestamping=timestamping,
        watchdog_ticks=max(1, round(watchdog_ms * CONTROL_RATE_HZ / 1000)),
    )
    if robot is not None:
        firmware = with_robot(firmware, robot)
    config = TwinConfig(
        firmware=firmware,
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
    freeze_garbage()
    url = _listen(twin, tcp)
    click.echo(url)
    sys.stdout.flush()
    click.echo(
        f"ixi-studio twin: {geometry.name} (profile {geometry.fingerprint()[:12]}…, "
        f"{firmware_kind} firmware {firmware_id}, {firmware.plant} plant, "
        f"{'nominal wheels' if robot is None else robot.name}) at {url}; Ctrl-C stops it",
        err=True,
    )
    _serve_until_signalled(twin)


def _twin_robot(
    path: Path | None, seed: int | None, plant: str
) -> tuple[RobotModel | None, str | None]:
    """The twin's robot from ``--robot`` or ``--robot-seed`` (not both), and the firmware id
    it goes by (a calibration's identity; ``ixi-twin-sN`` for a seed)."""
    if path is not None and seed is not None:
        raise CliError("give at most one of --robot FILE.toml and --robot-seed N")
    if seed is not None:
        return random_robot(seed, plant), f"ixi-twin-s{seed}"
    if path is None:
        return None, None
    try:
        robot_file = load_robot_file(path)
    except RobotFileError as error:
        raise CliError(str(error)) from None
    identity = robot_file.identity
    return robot_file.robot(), None if identity is None else identity.firmware_id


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
