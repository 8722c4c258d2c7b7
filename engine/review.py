"""The review of a motion: can every sample be reached, will the motors keep up, how well it tracks.

`review(motion)` runs motion → 500 Hz samples → exact IK → the six workspace tests → the wheel
loops' simulation → FK of the simulated wheel angles (which must stay on home's assembly mode),
and sums it up: per-sample feasibility with the reason of the first failure and each infeasible
run's worst, named by its keyframe or segment (`engine.review_runs`), predicted tracking error,
saturation, wheel speeds and the duty noise, and a verdict; `engine.retime` then stretches the
phrases that make trouble. docs/review.md says what each figure means and where
its threshold comes from.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from engine import control, review_runs
from engine import review_stages as stages
from engine.control.robot_margins import robustness_warnings
from engine.duty_noise import (
    NOISE_WARNING_PCT,
    duty_noise,
    noise_warning,
)
from engine.geometry import Geometry
from engine.motion import CONTROL_RATE_HZ, Motion
from engine.parts import Parts, in_parts
from engine.review_runs import InfeasibleRun, in_words, infeasible_runs, lost_reason
from engine.review_summary import ReviewSummary
from engine.workspace import TESTS, Check, check, explain

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

SATURATION_WARNING = 0.01
"""A wheel whose duty saturates in more than this share of the samples earns a warning: the
thesis saw saturated motors slip, track worse and make noise (7.2)."""
POSITION_WARNING_MM = 1.0
"""p95 predicted position error above this earns a warning: the thesis's accuracy budget for
the polynomial IK (4.4), which it found invisible to a spectator."""
ROTATION_WARNING_DEG = 1.4
"""p95 predicted rotation error above this earns a warning (thesis 4.4, as above)."""
LOW_MARGIN_MM = 0.2
"""Feasible samples closer than this to the workspace's edge (on `Check.margin`'s scale) are
flagged for caution: the robot's parts differ from the profile by about this much."""
TEST_NAMES = tuple(spec.name for spec in TESTS)
"""The names of the six workspace tests in `Review.failed_counts` (`TestSpec.name`): support,
tubes, covering, link_angles, wheel, singular."""
ASSEMBLY_MODE = review_runs.ASSEMBLY_MODE
"""The review's own test in `Review.failed_counts`: feasible samples whose simulated wheels put
the head on another assembly mode than home's (or on none)."""


@dataclass(frozen=True)
class Review:
    """What the studio tells an author about a motion before it reaches a robot."""

    name: str
    sha256: str
    """SHA-256 of the motion's canonical JSON: an approval holds for exactly this motion."""
    geometry_fingerprint: str
    """The robot profile it was reviewed against."""
    plant: str
    """The plant model of the simulation (`engine.control.plant`)."""
    timestamping: bool
    """Whether the simulated loops fed back the chapter-8 time-stamped estimate, not the count."""
    rate_hz: float
    t_s: FloatArray
    """(M,) sample times, s."""
    poses: FloatArray
    """(M, 6) commanded poses [x, y, z mm, roll, pitch, yaw rad]."""
    check: Check
    """The six workspace tests at every sample (feasible, failed bits, margins, margin)."""
    references: FloatArray
    """(M, 6) wheel-angle references from the exact IK, rad. Where a sample is unreachable the
    last reachable reference is held (the first reachable one before it), so that the
    simulation still runs."""
    simulation: control.Simulation
    """The wheel loops on those references: true and measured angles, duty, saturation."""
    simulated_poses: FloatArray
    """(M, 6) FK of the simulated wheel angles: where the head would be. NaN where the sample
    is infeasible or FK does not converge."""
    assembly_lost: BoolArray
    """(M,) feasible samples whose simulated wheels hold the head on no pose of home's assembly
    mode: FK lands past a parallel singularity (its transmission < 0), or finds no pose."""
    position_error_mm: FloatArray
    """(M,) |simulated − commanded| of the ring centre, mm (NaN where `simulated_poses` is)."""
    rotation_error_deg: FloatArray
    """(M,) angle of the rotation from the commanded to the simulated orientation, deg."""
    wheel_speed_rad_s: FloatArray
    """(M, 6) the references' rates, rad/s (central differences)."""
    wheel_acceleration_rad_s2: FloatArray
    """(M, 6) their rates, rad/s²."""
    noise_duty_pct: FloatArray
    """(6,) duty noise: the RMS of each wheel's duty above `NOISE_CUTOFF_HZ` over the whole
    motion, % of the PWM period."""
    noise_window_pct: FloatArray
    """(M, 6) the same over the `NOISE_WINDOW_S` centred on each sample, %."""
    warnings: tuple[str, ...] = field(default=())
    first_infeasible_s: float | None = None
    reason: str | None = None
    """In words, the first infeasible sample's worst failure: "t = 1.236 s: support tube 2
    leaves its hole in the ring by 0.31 mm"; None when every sample is feasible."""
    infeasible_runs: tuple[InfeasibleRun, ...] = ()
    """Each run of consecutive infeasible samples with its worst sample, the keyframe or
    segment there and what fails by how much (`engine.review_runs`), the worst run first."""
    worst_reason: str | None = None
    """The runs in words, the worst first: "keyframe 2 (t = 0.86 s): hole 1 of the ring hits
    the top stop by 7.01 mm at worst; infeasible from 0.61 s to 1.07 s"; None when feasible.
    What the editor and the CLI show."""
    robot: str = "nominal"
    """Whose wheels the loops ran on: "nominal" (the thesis's plant with the default gain
    spread), or a calibrated robot's name (`engine.control.RobotModel.name`)."""

    @functools.cached_property
    def feasible(self) -> BoolArray:
        """(M,) samples the robot can take: every workspace test passes and the simulated head
        stays on home's assembly mode."""
        ok: BoolArray = self.check.feasible & ~self.assembly_lost
        return _read_only(ok)

    @property
    def approved(self) -> bool:
        """Every sample is feasible. Warnings do not block a motion: they say how it will look."""
        return bool(self.feasible.all())

    @property
    def samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def failed_counts(self) -> dict[str, int]:
        """Samples failing each test, by name (`TEST_NAMES`)."""
        failed = self.check.failed
        counts = {spec.name: int(np.count_nonzero(failed & int(spec.test))) for spec in TESTS}
        counts[ASSEMBLY_MODE] = int(np.count_nonzero(self.assembly_lost))
        return counts

    @functools.cached_property
    def caution(self) -> BoolArray:
        """(M,) feasible samples that deserve a second look: a saturated wheel, a noisy one, or
        within `LOW_MARGIN_MM` of the workspace's edge. The editor draws them amber."""
        near = self.check.margin < LOW_MARGIN_MM
        return _read_only(
            self.feasible & (near | self.simulation.saturated.any(axis=1) | self.noisy)
        )

    @functools.cached_property
    def noisy(self) -> BoolArray:
        """(M,) samples where some wheel's windowed duty noise exceeds `NOISE_WARNING_PCT`."""
        loud: BoolArray = np.any(self.noise_window_pct > NOISE_WARNING_PCT, axis=1)
        return _read_only(loud)

    @functools.cached_property
    def noise_peak_pct(self) -> float:
        """The loudest window's duty noise over all wheels, %."""
        return float(self.noise_window_pct.max(initial=0.0))

    @functools.cached_property
    def saturation_fraction(self) -> FloatArray:
        """(6,) share of the samples in which each wheel's duty saturates."""
        fraction: FloatArray = self.simulation.saturated.mean(axis=0)
        return _read_only(fraction)

    @functools.cached_property
    def position_error_p95_mm(self) -> float:
        return _percentile(self.position_error_mm, 95)

    @functools.cached_property
    def position_error_max_mm(self) -> float:
        return _percentile(self.position_error_mm, 100)

    @functools.cached_property
    def rotation_error_p95_deg(self) -> float:
        return _percentile(self.rotation_error_deg, 95)

    @functools.cached_property
    def rotation_error_max_deg(self) -> float:
        return _percentile(self.rotation_error_deg, 100)

    @functools.cached_property
    def wheel_error_max_rad(self) -> float:
        """The largest |measured − reference| of any wheel, rad: what `push --json` reports
        from the robot as `max_tracking_error_rad` (the count, so up to half a step more)."""
        return float(np.abs(self.simulation.measured - self.references).max(initial=0.0))

    @functools.cached_property
    def wheel_error_p95_rad(self) -> float:
        """95th percentile over the samples of the worst wheel's |true − reference|, rad."""
        worst = np.abs(self.simulation.angles - self.references).max(axis=1)
        return _percentile(worst, 95)

    @functools.cached_property
    def peak_wheel_speed_rad_s(self) -> float:
        return float(np.abs(self.wheel_speed_rad_s).max())

    @functools.cached_property
    def peak_wheel_acceleration_rad_s2(self) -> float:
        return float(np.abs(self.wheel_acceleration_rad_s2).max())

    def summary(self) -> ReviewSummary:
        """The verdict and figures as one typed value (`to_json()` for the API and ``--json``),
        computed once."""
        return self._summary

    @functools.cached_property
    def _summary(self) -> ReviewSummary:
        return ReviewSummary.of(self)


def feasibility(
    motion: Motion,
    geometry: Geometry | None = None,
    rate_hz: float = CONTROL_RATE_HZ,
    parts: Parts | None = None,
) -> tuple[FloatArray, FloatArray, Check]:
    """Samples (M,), poses (M, 6) and the six workspace tests with the wheel angles
    (`Check.angles`), no simulation: the review's first stage. ``parts``: cut the check into
    parts that the caller runs at once (`engine.parts`)."""
    geometry = geometry or Geometry.default()
    t, poses = motion.sample(rate_hz)
    found = in_parts(parts, len(poses), lambda rows: check(geometry, poses[rows], True))
    return t, poses, stages.joined(found)


def review(
    motion: Motion,
    geometry: Geometry | None = None,
    plant: str = control.DEFAULT_PLANT,
    timestamping: bool = False,
    rate_hz: float = CONTROL_RATE_HZ,
    dead_band_pct: float = 0.0,
    parts: Parts | None = None,
    robot: control.RobotModel | None = None,
) -> Review:
    """Review ``motion`` against ``geometry`` (the reference robot if None) with the ``plant``
    model of `engine.control` (`integrating`, the default, or `identified`), the loop fed back
    the count or (``timestamping``) the chapter-8 estimate, and the drive's ``dead_band_pct``
    (0, the default: none; docs/control.md weighs `control.THESIS_DEAD_BAND_PCT`).
    ``parts``: cut the row-wise stages (the workspace check, FK of the simulated wheels, the
    side of the singularity) into parts that the caller runs at once (`engine.parts`); the
    review is the same to the bit. ``robot``: run the loops on that robot's own wheels (a
    calibration's: its plant, gains, resonances, dead bands and feedforwards) instead of
    ``plant`` and ``dead_band_pct``."""
    geometry = geometry or Geometry.default()
    t, poses, result = feasibility(motion, geometry, rate_hz, parts)
    assert result.angles is not None
    references = stages.held(result.angles)
    options = _loop_options(plant, timestamping, rate_hz, dead_band_pct, robot)
    plant = options.plant
    simulation = control.simulate(references, options)
    simulated = stages.simulated_poses(geometry, simulation.angles, poses, result.feasible, parts)
    lost = stages.assembly_lost(geometry, simulated, simulation.angles, result.feasible, parts)
    position_error = np.linalg.norm(simulated[:, :3] - poses[:, :3], axis=1)
    rotation_error = stages.rotation_angle_deg(poses, simulated)
    speed = np.gradient(references, t, axis=0) if t.size > 1 else np.zeros_like(references)
    acceleration = np.gradient(speed, t, axis=0) if t.size > 1 else np.zeros_like(speed)
    noise, noise_window = duty_noise(simulation.duty, rate_hz)

    first, reason = None, None
    ok = result.feasible & ~lost
    if not ok.all():
        index = int(np.argmin(ok))
        first = float(t[index])
        if result.feasible[index]:
            reason = f"t = {first:.3f} s: {lost_reason(geometry, simulated[index])}"
        else:
            reason = f"t = {first:.3f} s: {explain(geometry, poses[index])[0].text}"
    runs = infeasible_runs(geometry, motion.times_s, t, poses, result, ok, simulated)

    draft = Review(
        name=motion.name,
        sha256=motion.sha256(),
        geometry_fingerprint=geometry.fingerprint(),
        plant=plant,
        timestamping=bool(timestamping),
        rate_hz=float(rate_hz),
        t_s=t,
        poses=poses,
        check=result,
        references=references,
        simulation=simulation,
        simulated_poses=simulated,
        assembly_lost=lost,
        position_error_mm=position_error,
        rotation_error_deg=rotation_error,
        wheel_speed_rad_s=speed,
        wheel_acceleration_rad_s2=acceleration,
        noise_duty_pct=noise,
        noise_window_pct=noise_window,
        first_infeasible_s=first,
        reason=reason,
        infeasible_runs=runs,
        worst_reason=in_words(runs),
        robot="nominal" if robot is None else robot.name,
    )
    return _with_warnings(draft, () if robot is None else robustness_warnings(robot, rate_hz))


def _loop_options(
    plant: str,
    timestamping: bool,
    rate_hz: float,
    dead_band_pct: float,
    robot: control.RobotModel | None,
) -> control.LoopOptions:
    """The review's loop: on ``plant`` with ``dead_band_pct``, or on ``robot``'s own wheels."""
    if robot is not None:
        return robot.loop_options(feedforward=True, timestamping=timestamping, rate_hz=rate_hz)
    return control.LoopOptions(
        plant=plant,
        feedforward=True,
        timestamping=timestamping,
        rate_hz=rate_hz,
        dead_band_pct=dead_band_pct,
    )


ArrayT = TypeVar("ArrayT", bound=np.ndarray)


def _read_only(array: ArrayT) -> ArrayT:
    """``array``, made read-only: a cached figure is shared by every caller."""
    array.flags.writeable = False
    return array


def _percentile(values: FloatArray, q: float) -> float:
    finite = values[np.isfinite(values)]
    return float(np.percentile(finite, q)) if finite.size else math.nan


def _with_warnings(r: Review, robot_warnings: tuple[str, ...]) -> Review:
    warnings = list(robot_warnings)
    worst = int(np.argmax(r.saturation_fraction))
    if r.saturation_fraction[worst] > SATURATION_WARNING:
        warnings.append(
            f"wheel {worst} saturates in {100 * r.saturation_fraction[worst]:.1f} % of the "
            f"samples (more than {100 * SATURATION_WARNING:.0f} %): it will lag and be noisy"
        )
    speed = np.abs(r.wheel_speed_rad_s)
    if speed.max() > control.SPEED_LIMIT_RAD_S:
        index, wheel = np.unravel_index(int(np.argmax(speed)), speed.shape)
        warnings.append(
            f"wheel {wheel} must turn at {speed.max():.1f} rad/s at t = {r.t_s[index]:.3f} s; "
            f"its motor gives at most {control.SPEED_LIMIT_RAD_S:.0f} rad/s"
        )
    if r.noise_peak_pct > NOISE_WARNING_PCT:
        warnings.append(noise_warning(r.noise_window_pct, r.t_s))
    if r.position_error_p95_mm > POSITION_WARNING_MM:
        warnings.append(
            f"predicted position error p95 {r.position_error_p95_mm:.2f} mm is above "
            f"{POSITION_WARNING_MM:.1f} mm"
        )
    if r.rotation_error_p95_deg > ROTATION_WARNING_DEG:
        warnings.append(
            f"predicted rotation error p95 {r.rotation_error_p95_deg:.2f}° is above "
            f"{ROTATION_WARNING_DEG:.1f}°"
        )
    return dataclasses.replace(r, warnings=tuple(warnings))
