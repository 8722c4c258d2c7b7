"""`ixi-studio review`: review motion files, plot them, retime the ones that ask too much."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from engine import IxiError
from engine.control import DEFAULT_PLANT, PLANTS, RobotModel
from engine.motion import Motion
from engine.retime import Change, retime
from engine.review import Review, review
from engine.review_summary import ReviewSummary
from studio.cli.common import CliError, emit_json, geometry_of
from studio.motion_file import load_motion, save_motion
from studio.robot_file import RobotFileError, load_robot_file

EXIT_NOT_APPROVED = 1
"""Some motion has an infeasible sample."""
EXIT_INVALID = 2
"""Some file is not a valid ixi-motion/1 file (this wins over EXIT_NOT_APPROVED)."""


@click.command("review")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="One JSON list, an object per file.")
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write a PNG per motion here: wheel angles, duty, tracking error, feasibility.",
)
@click.option(
    "--retime",
    "retime_out",
    type=click.Path(path_type=Path),
    help="Write each motion with warnings, retimed, here: a .json path for one file, else a "
    "folder (NAME.json inside). A retime that does not help is reported, not written.",
)
@click.option(
    "--plant",
    type=click.Choice(PLANTS),
    default=DEFAULT_PLANT,
    show_default=True,
    help="The wheels' plant model of the simulation (docs/control.md).",
)
@click.option(
    "--timestamping",
    is_flag=True,
    help="Feed the simulated loops the chapter-8 time-stamped estimate instead of the raw "
    "encoder count (docs/control.md).",
)
@click.option(
    "--calibration",
    "calibration_path",
    type=click.Path(dir_okay=False, exists=True, path_type=Path),
    help="Simulate that robot's own wheels: a calibration from `ixi-studio identify` (or any "
    "robot file, docs/identification.md); its plant model replaces --plant.",
)
@click.pass_context
def review_command(
    ctx: click.Context,
    files: tuple[Path, ...],
    as_json: bool,
    plot_dir: Path | None,
    retime_out: Path | None,
    plant: str,
    timestamping: bool,
    calibration_path: Path | None,
) -> None:
    """Review motion FILEs: exit 0 when all are approved, 1 when one is not, 2 on a bad file."""
    geometry = geometry_of(ctx)
    robot = None
    if calibration_path is not None:
        try:
            robot = load_robot_file(calibration_path).robot()
        except RobotFileError as exc:
            raise CliError(str(exc)) from None
        plant = robot.plant
    results: list[_Reviewed | _Invalid] = []
    code = 0
    with click.progressbar(
        files, label="reviewing", file=sys.stderr, show_pos=True, item_show_func=_name
    ) as bar:
        for path in bar:
            try:
                motion = load_motion(path)
            except (IxiError, OSError) as exc:
                results.append(_Invalid(path, str(exc)))
                code = EXIT_INVALID
                continue
            result = review(motion, geometry, plant=plant, timestamping=timestamping, robot=robot)
            entry = _Reviewed(path, result.summary())
            if not result.approved:
                code = max(code, EXIT_NOT_APPROVED)
            if plot_dir is not None:
                from studio.review_plots import plot_review  # matplotlib only when asked

                entry.plot = plot_review(result, plot_dir)
            if retime_out is not None and result.warnings:
                entry.retime = _retime(result, motion, retime_out, len(files), plant, ctx, robot)
            results.append(entry)
    if as_json:
        emit_json([item.to_json() for item in results])
    else:
        for item in results:
            click.echo(item.line())
    ctx.exit(code)


def _retime(
    result: Review,
    motion: Motion,
    out: Path,
    count: int,
    plant: str,
    ctx: click.Context,
    robot: RobotModel | None,
) -> _Retimed:
    # The retimed rounds are reviewed with the same feedback and wheels as the first.
    done = retime(
        motion,
        result,
        geometry_of(ctx),
        plant=plant,
        timestamping=result.timestamping,
        robot=robot,
    )
    target: Path | None = None
    if done.better:  # a retime that does not help is reported, not written
        target = out if count == 1 and out.suffix == ".json" else out / f"{motion.name}.json"
        target.parent.mkdir(parents=True, exist_ok=True)
        save_motion(done.motion, target)
    return _Retimed(
        target,
        done.added_s,
        done.motion.duration_s,
        done.cleared,
        done.review.warnings,
        done.better,
        tuple(done.changes),
    )


def _name(path: Path | None) -> str | None:
    return None if path is None else path.name


@dataclass(frozen=True)
class _Invalid:
    """A file that is not a motion."""

    path: Path
    error: str

    def to_json(self) -> dict[str, Any]:
        return {"file": str(self.path), "error": self.error}

    def line(self) -> str:
        return f"INVALID   {self.path}: {self.error}"


@dataclass(frozen=True)
class _Retimed:
    """Where the retimed motion went and what the stretch did."""

    path: Path | None
    """None when the retime does not help: nothing is written."""
    added_s: float
    duration_s: float
    cleared: bool
    warnings: tuple[str, ...]
    better: bool
    changes: tuple[Change, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "file": None if self.path is None else str(self.path),
            "added_s": self.added_s,
            "duration_s": self.duration_s,
            "cleared": self.cleared,
            "warnings": list(self.warnings),
            "better": self.better,
            "changes": [
                {
                    "figure": c.figure.name,
                    "before": _finite(c.before),
                    "after": _finite(c.after),
                    "worse": c.worse,
                }
                for c in self.changes
            ],
        }

    def line(self) -> str:
        if self.path is None:
            worse = ", ".join(c.text for c in self.changes if c.worse)
            return "  not retimed: retiming does not help" + (f": {worse}" if worse else "")
        state = "clears the warnings" if self.cleared else "does not clear every warning"
        return f"  retimed: {self.path} (+{self.added_s:.2f} s, {state})"


@dataclass
class _Reviewed:
    """A reviewed file: its summary, and the plot and retimed copy when asked for."""

    path: Path
    summary: ReviewSummary
    plot: Path | None = None
    retime: _Retimed | None = None

    def to_json(self) -> dict[str, Any]:
        """``review --json``'s object: the file, the summary's fields, then the extras."""
        out: dict[str, Any] = {"file": str(self.path), **self.summary.to_json()}
        if self.plot is not None:
            out["plot"] = str(self.plot)
        if self.retime is not None:
            out["retime"] = self.retime.to_json()
        return out

    def line(self) -> str:
        """The verdict for people, with its warnings indented below it."""
        s = self.summary
        verdict = verdict_word(s.approved, len(s.warnings))
        figures = (
            f"{s.duration_s:.2f} s, {s.samples} samples, "
            f"p95 error {_num(s.pos_err_p95_mm)} mm / {_num(s.rot_err_p95_deg)}°, "
            f"saturation {100 * s.saturation_fraction:.1f} %, "
            f"noise {s.noise_peak_duty_rms_pct:.1f} % duty RMS, "
            f"peak wheel speed {s.peak_wheel_speed_rad_s:.1f} rad/s"
        )
        lines = [f"{verdict:9} {self.path}  ({figures})"]
        if s.worst_reason:
            lines.append(f"  infeasible: {s.worst_reason}")
        lines += [f"  warning: {w}" for w in s.warnings]
        if self.retime is not None:
            lines.append(self.retime.line())
        if self.plot is not None:
            lines.append(f"  plot: {self.plot}")
        return "\n".join(lines)


def verdict_word(approved: bool, warnings: int) -> str:
    """APPROVED only without a warning; "APPROVED with N warnings" with some (the editor's
    "Approved with N warnings"); REJECTED when a sample is infeasible."""
    if not approved:
        return "REJECTED"
    if not warnings:
        return "APPROVED"
    return f"APPROVED with {warnings} warning{'s' if warnings > 1 else ''}"


def _finite(value: float) -> float | None:
    """JSON has no infinity: a figure that could not be computed is null."""
    return value if math.isfinite(value) else None


def _num(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"
