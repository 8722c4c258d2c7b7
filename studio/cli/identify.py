"""`ixi-studio identify`: measure a connected robot's wheels and write its calibration."""

from __future__ import annotations

import datetime
import math
import signal
import sys
import threading
from pathlib import Path
from types import FrameType
from typing import Any

import click
import numpy as np

from engine.control import DEFAULT_PLANT, ENCODER_STEP_RAD, PLANTS, RobotModel
from engine.control.robot_margins import robot_margins
from engine.errors import IdentificationError
from engine.identification.design import DEFAULT_AVERAGES, ExperimentDesign, design_experiment
from engine.identification.identify import Identification, identify
from engine.identification.record import Experiment
from engine.interpolation import Interpolation
from engine.motion import Motion
from engine.review import review
from studio.cli.common import CliError, emit_json, freeze_garbage, geometry_of
from studio.cli.robot import (
    EXIT_INTERRUPTED,
    EXIT_NOT_COMPLETED,
    link_timeout_option,
    resolved_port,
)
from studio.robot.errors import IdentifyError, LinkLostError
from studio.robot.feedforward import FeedforwardError, installable
from studio.robot.link import RobotLink
from studio.robot.stream import Outcome
from studio.robot_file import (
    Identity,
    RobotFile,
    calibration_path,
    default_calibrations,
    save_robot_file,
)

HOME_HOLD_S = 0.2
"""The home motion played before the experiments: its approach brings the head home."""
RGA_BAND_HZ = 10.0
"""The RGA's deviation is reported up to the loop's bandwidth, where the decoupling matters."""


@click.command("identify")
@click.option("--port", "url", required=True, metavar="URL", help="The robot (as push's).")
@click.option(
    "--wheels",
    default="0,1,2,3,4,5",
    show_default=True,
    help="The wheels to identify, comma-separated; the others keep the nominal model.",
)
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the calibration here (default: the calibrations folder, named by the robot).",
)
@click.option(
    "--calibrations",
    "calibrations_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="The calibrations folder the studio looks robots up in [default: the user's data "
    "folder, ixi-studio/calibrations].",
)
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write Bode plots (measured against fitted, with coherence) as PNGs here.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.option(
    "--no-install",
    is_flag=True,
    help="Do not send the refitted feedforwards to the robot (it keeps the nominal ones).",
)
@click.option(
    "--averages",
    type=click.IntRange(1, 1000),
    default=DEFAULT_AVERAGES,
    show_default=True,
    help="Welch averages per wheel: 1,024-sample frames, half overlapping (59: 61 s a wheel).",
)
@click.option(
    "--amplitude",
    "amplitude_pct",
    type=click.FloatRange(0, 50, min_open=True),
    help="The noise's amplitude, duty % (default: designed, docs/identification.md).",
)
@click.option("--seed", type=click.IntRange(1, 2**31), default=1, show_default=True)
@click.option(
    "--plant",
    type=click.Choice(PLANTS),
    default=DEFAULT_PLANT,
    show_default=True,
    help="The model form the wheels are fitted in (docs/control.md).",
)
@link_timeout_option
@click.pass_context
def identify_command(
    ctx: click.Context,
    url: str,
    wheels: str,
    out_path: Path | None,
    calibrations_dir: Path | None,
    plot_dir: Path | None,
    as_json: bool,
    no_install: bool,
    averages: int,
    amplitude_pct: float | None,
    seed: int,
    plant: str,
    link_timeout_s: float,
) -> None:
    """Identify the robot at --port (thesis chapter 6): per wheel, noise after a proportional
    controller with the head at home, its frequency response and a fit of its plant, a
    feedforward refitted to it (7.3); write the robot's calibration. Ctrl-C stops the robot.

    Exit status: 0 done; 2 bad input or no robot; 3 an experiment did not complete; 130 Ctrl-C.
    """
    chosen = _wheels(wheels)
    try:
        design = design_experiment(averages, plant=plant, amplitude_pct=amplitude_pct, seed=seed)
    except IdentificationError as error:
        raise CliError(str(error)) from None
    geometry = geometry_of(ctx)
    freeze_garbage()
    link = RobotLink(resolved_port(url), geometry, link_timeout_s=link_timeout_s)
    interrupted = threading.Event()
    try:
        info = link.connect()
        identity = Identity(firmware_id=info.firmware_id, fingerprint=info.fingerprint)
        with _StoppingOnInterrupt(link, interrupted):
            _go_home(link, geometry)
            experiments = _experiments(link, design, chosen, quiet=as_json)
        result = identify(experiments, plant)
        robot = result.robot_model(name=identity.firmware_id)
        installed: list[str] = ["not sent (--no-install)"]
        if not no_install:
            ready, refused = installable(robot)
            link.install_calibration(ready)
            own = sum(w.feedforward is not None for w in ready.wheels)
            installed = [f"the robot runs its own feedforward on {own} of 6 wheels", *refused]
    except (IdentifyError, LinkLostError, FeedforwardError) as error:
        if interrupted.is_set():
            click.echo("ixi-studio: stopped", err=True)
            ctx.exit(EXIT_INTERRUPTED)
        click.echo(f"ixi-studio: {error}", err=True)
        ctx.exit(EXIT_NOT_COMPLETED)
        return
    finally:
        link.close()
    entry = _calibrated(result, robot, identity, design, chosen, out_path, calibrations_dir)
    entry["feedforward"] = installed
    if plot_dir is not None:
        from studio.identification_plot import plot_identification  # matplotlib when asked

        entry["plots"] = [str(p) for p in plot_identification(result, plot_dir)]
    if as_json:
        emit_json(_json_safe(entry))
    else:
        _print(entry)


def _calibrated(
    result: Identification,
    robot: RobotModel,
    identity: Identity,
    design: ExperimentDesign,
    chosen: list[int],
    out_path: Path | None,
    calibrations_dir: Path | None,
) -> dict[str, Any]:
    """Write the calibration of `result` (its `robot`); what the command reports of it."""
    margins = robot_margins(robot)
    fits = [_figures(result, w, margins[w].margins) for w in range(6)]
    now = datetime.datetime.now(datetime.UTC).replace(microsecond=0).isoformat()
    robot_file = RobotFile.of(robot, identity=identity, date=now, fits=fits)
    target = out_path or calibration_path(calibrations_dir or default_calibrations(), identity)
    save_robot_file(robot_file, target)
    entry: dict[str, Any] = {
        "robot": identity.firmware_id,
        "fingerprint": identity.fingerprint,
        "calibration": str(target),
        "design": _design(design),
        "wheels": [
            {
                "wheel": w,
                "gain": robot.wheels[w].gain,
                "pole_scale": robot.wheels[w].pole_scale,
                "dead_band_pct": robot.wheels[w].dead_band_pct,
                **(fits[w] or {}),
            }
            for w in chosen
        ],
        "warnings": [s for m in margins for s in m.shortfalls],
    }
    if result.mimo is not None:
        # The interaction (thesis 6.2): how far the RGA's diagonal is from 1 up to 10 Hz.
        mimo = result.mimo
        band = (mimo.frequencies_hz > 0) & (mimo.frequencies_hz <= RGA_BAND_HZ)
        diagonal = np.abs(np.diagonal(mimo.rga[band], axis1=1, axis2=2))
        entry["rga_diagonal_deviation_max"] = float(np.max(np.abs(diagonal - 1.0)))
    return entry


def _json_safe(value: Any) -> Any:
    """``value`` with NaN and infinities as null: JSON has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def _wheels(text: str) -> list[int]:
    try:
        chosen = sorted({int(part) for part in text.split(",") if part.strip()})
    except ValueError:
        raise CliError(f"--wheels {text!r}: must be wheel numbers 0-5, comma-separated") from None
    if not chosen or any(not 0 <= w <= 5 for w in chosen):
        raise CliError(f"--wheels {text!r}: must be wheel numbers 0-5, comma-separated")
    return chosen


def _go_home(link: RobotLink, geometry: Any) -> None:
    """Bring the head home (the experiment's reference) unless it is there within a count."""
    sample = link.telemetry()
    if sample is not None and np.all(np.abs(sample.measured_rad) < ENCODER_STEP_RAD / 2):
        return
    home = Motion(
        "home", np.array([0.0, HOME_HOLD_S]), np.zeros((2, 6)), (Interpolation("hold"),) * 2
    )
    result = link.play(home, review(home, geometry)).wait(None)
    if result.outcome != Outcome.COMPLETED:
        raise IdentifyError(
            f"the head did not reach home before the experiments: {result.status.error}"
        )


def _experiments(
    link: RobotLink, design: ExperimentDesign, wheels: list[int], quiet: bool
) -> list[Experiment]:
    total = design.samples * len(wheels)
    experiments = []
    with click.progressbar(
        length=total, label="identifying", file=sys.stderr, show_pos=True
    ) as bar:
        for wheel in wheels:
            progress = _Progress(bar, quiet)

            experiments.append(
                link.identify(
                    wheel,
                    kp_pct_per_rad=design.kp_pct_per_rad,
                    amplitude_pct=design.amplitude_pct,
                    samples=design.samples,
                    seed=design.seed + wheel,
                    progress=progress,
                )
            )
    return experiments


class _Progress:
    """Moves the bar by the samples received since the last call."""

    def __init__(self, bar: Any, quiet: bool) -> None:
        self.bar, self.quiet, self.seen = bar, quiet, 0

    def __call__(self, received: int, _samples: int) -> None:
        if not self.quiet:
            self.bar.update(received - self.seen)
        self.seen = received


class _StoppingOnInterrupt:
    """Ctrl-C (or SIGTERM) stops the robot, smoothly; the experiment then raises."""

    def __init__(self, link: RobotLink, flag: threading.Event) -> None:
        self.link, self.flag = link, flag
        self.previous: list[Any] = []

    def __enter__(self) -> None:
        def handler(_signum: int, _frame: FrameType | None) -> None:
            # The first stops the robot smoothly, a second e-stops it (as push's).
            if self.flag.is_set():
                self.link.estop()
            self.flag.set()
            self.link.stop()

        if threading.current_thread() is threading.main_thread():
            self.previous = [signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)]

    def __exit__(self, *_: object) -> None:
        for sig, old in zip((signal.SIGINT, signal.SIGTERM), self.previous, strict=False):
            signal.signal(sig, old)


def _figures(result: Identification, wheel: int, margins: Any) -> dict[str, Any] | None:
    """A wheel's fit figures for the calibration file (None for a wheel not identified)."""
    try:
        item = result.wheel(wheel)
    except IdentificationError:
        return None
    fit = item.fit
    band = fit.trusted_band_hz
    figures: dict[str, Any] = {
        "dc_gain": fit.dc_gain,
        "dc_gain_unit": fit.dc_gain_unit,
        "dead_band_bound_pct": fit.dead_band_bound_pct,
        "residual_rms_rad": fit.residual_rms_rad,
        "nrmse": fit.nrmse,
        "coherence_threshold": fit.coherence_threshold,
        "frf_misfit": fit.frf_misfit,
        "phase_margin_deg": margins.phase_margin_deg,
        "gain_margin_db": margins.gain_margin_db,
        "modulus_margin_db": margins.modulus_margin_db,
        "crossover_hz": margins.crossover_hz,
    }
    if band is not None:
        figures["trusted_band_hz"] = [float(band[0]), float(band[1])]
    return figures


def _design(design: ExperimentDesign) -> dict[str, Any]:
    return {
        "kp_pct_per_rad": design.kp_pct_per_rad,
        "amplitude_pct": design.amplitude_pct,
        "samples": design.samples,
        "duration_s": design.duration_s,
        "averages": design.averages,
        "resolution_hz": design.resolution_hz,
        "seed": design.seed,
    }


def _print(entry: dict[str, Any]) -> None:
    d = entry["design"]
    click.echo(
        f"identified {entry['robot']}: {len(entry['wheels'])} wheel(s), noise ±"
        f"{d['amplitude_pct']:g} % for {d['duration_s']:.1f} s each, kp {d['kp_pct_per_rad']:g}"
    )
    click.echo("wheel  gain   pole   dead band  trusted band     PM      GM      MM")
    for w in entry["wheels"]:
        band = w.get("trusted_band_hz")
        band_text = f"{band[0]:.1f}-{band[1]:.1f} Hz" if band else "none"
        click.echo(
            f"  {w['wheel']}   {w['gain']:.3f}  {w['pole_scale']:.3f}  {w['dead_band_pct']:6.2f} %"
            f"  {band_text:>14}  {w['phase_margin_deg']:5.1f}°  {w['gain_margin_db']:5.1f} dB"
            f"  {w['modulus_margin_db']:4.1f} dB"
        )
    for warning in entry["warnings"]:
        click.echo(f"  warning: {warning}")
    for line in entry["feedforward"]:
        click.echo(f"feedforward: {line}")
    click.echo(f"calibration: {entry['calibration']}")
