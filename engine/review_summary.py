"""A review's verdict and figures as one typed value: what the API returns and the CLI prints.

`ReviewSummary.of(review)` computes the figures once; `to_json()` is the object that
`ixi-studio review --json` prints per file and `GET /api/motions/{name}/review` returns, in this
field order. The service's response model and the CLI's line both read these fields, so a new
figure is one field here (and its sentence in docs/review.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from engine.duty_noise import NOISE_WARNING_PCT
from engine.review_runs import InfeasibleRun

FloatArray = npt.NDArray[np.float64]


class Reviewed(Protocol):
    """What a summary reads of `engine.review.Review` (a protocol: the review imports this
    module, not the reverse)."""

    @property
    def name(self) -> str: ...
    @property
    def sha256(self) -> str: ...
    @property
    def geometry_fingerprint(self) -> str: ...
    @property
    def plant(self) -> str: ...
    @property
    def timestamping(self) -> bool: ...
    @property
    def warnings(self) -> tuple[str, ...]: ...
    @property
    def first_infeasible_s(self) -> float | None: ...
    @property
    def reason(self) -> str | None: ...
    @property
    def worst_reason(self) -> str | None: ...
    @property
    def infeasible_runs(self) -> tuple[InfeasibleRun, ...]: ...
    @property
    def approved(self) -> bool: ...
    @property
    def samples(self) -> int: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def failed_counts(self) -> dict[str, int]: ...
    @property
    def position_error_p95_mm(self) -> float: ...
    @property
    def position_error_max_mm(self) -> float: ...
    @property
    def rotation_error_p95_deg(self) -> float: ...
    @property
    def rotation_error_max_deg(self) -> float: ...
    @property
    def saturation_fraction(self) -> FloatArray: ...
    @property
    def wheel_error_max_rad(self) -> float: ...
    @property
    def wheel_error_p95_rad(self) -> float: ...
    @property
    def robot(self) -> str: ...
    @property
    def peak_wheel_speed_rad_s(self) -> float: ...
    @property
    def peak_wheel_acceleration_rad_s2(self) -> float: ...
    @property
    def noise_duty_pct(self) -> FloatArray: ...
    @property
    def noise_peak_pct(self) -> float: ...


@dataclass(frozen=True)
class ReviewSummary:
    """The review of a motion in plain values: its verdict, its first failure and its figures."""

    name: str
    """The motion's name."""
    approved: bool
    """Every sample is feasible: the motion may be pushed to a robot."""
    samples: int
    """500 Hz samples reviewed, both ends included."""
    duration_s: float
    """The motion's duration, s."""
    first_infeasible_s: float | None
    """The time of the first infeasible sample, s; null when every sample is feasible."""
    reason: str | None
    """In words, that sample's worst failure (which support, wheel or limit, and by how much)."""
    worst_reason: str | None
    """In words, where the motion is worst outside the workspace: the keyframe (numbered from
    0, as the editor lists them) or the segment between two, what fails there by how much,
    and when the motion is infeasible; then the other runs of infeasible samples. Null when
    every sample is feasible."""
    infeasible_runs: tuple[InfeasibleRun, ...]
    """Each run of consecutive infeasible samples, the worst first: its span, its worst sample
    (index, time, keyframe or segment), the part that fails there and by how much (mm)."""
    failed_counts: dict[str, int]
    """Samples failing each workspace test, by name, and `assembly_mode`: feasible samples whose
    simulated wheels put the head on another assembly mode than home's."""
    pos_err_p95_mm: float | None
    """95th percentile of the predicted position error of the ring's centre, mm (null when no
    sample could be simulated)."""
    pos_err_max_mm: float | None
    """Its largest value, mm."""
    rot_err_p95_deg: float | None
    """95th percentile of the predicted rotation error, degrees."""
    rot_err_max_deg: float | None
    """Its largest value, degrees."""
    wheel_err_max_rad: float
    """The largest predicted |measured − reference| of any wheel, rad: the quantity `push
    --json` reports from the robot as `max_tracking_error_rad`."""
    wheel_err_p95_rad: float | None
    """95th percentile of the worst wheel's predicted |true − reference|, rad."""
    saturation_fraction: float
    """The share of samples in which the worst wheel's duty saturates at ±50 %."""
    saturation_fraction_per_wheel: tuple[float, ...]
    """The same per wheel, (6,)."""
    peak_wheel_speed_rad_s: float
    """The fastest any wheel must turn, rad/s."""
    peak_wheel_acceleration_rad_s2: float
    """The largest wheel acceleration, rad/s²."""
    noise_duty_rms_pct: float
    """Duty noise of the worst wheel over the whole motion: RMS of the duty above 20 Hz, % of
    the PWM period."""
    noise_duty_rms_pct_per_wheel: tuple[float, ...]
    """The same, per wheel, %."""
    noise_peak_duty_rms_pct: float
    """The loudest 0.25 s window's duty noise over all wheels, %: what the noise warning compares
    with its threshold."""
    noise_warning_duty_rms_pct: float
    """The threshold above which the review warns of noise, %."""
    sha256: str
    """SHA-256 of the motion's canonical JSON: an approval holds for exactly this motion."""
    geometry_fingerprint: str
    """The robot profile it was reviewed against."""
    plant: str
    """The plant model of the simulated wheel loops."""
    robot: str
    """Whose wheels: "nominal", or the calibrated robot's name."""
    timestamping: bool
    """Whether the simulated loops fed back the time-stamped estimate."""
    warnings: tuple[str, ...]
    """What will not stop the motion but will show: saturation, tracking, speed, noise."""

    @classmethod
    def of(cls, review: Reviewed) -> ReviewSummary:
        """The figures of ``review``, each computed once."""
        return cls(
            name=review.name,
            approved=review.approved,
            samples=review.samples,
            duration_s=review.duration_s,
            first_infeasible_s=review.first_infeasible_s,
            reason=review.reason,
            worst_reason=review.worst_reason,
            infeasible_runs=review.infeasible_runs,
            failed_counts=review.failed_counts,
            pos_err_p95_mm=_finite_or_none(review.position_error_p95_mm),
            pos_err_max_mm=_finite_or_none(review.position_error_max_mm),
            rot_err_p95_deg=_finite_or_none(review.rotation_error_p95_deg),
            rot_err_max_deg=_finite_or_none(review.rotation_error_max_deg),
            wheel_err_max_rad=review.wheel_error_max_rad,
            wheel_err_p95_rad=_finite_or_none(review.wheel_error_p95_rad),
            saturation_fraction=float(review.saturation_fraction.max()),
            saturation_fraction_per_wheel=tuple(float(v) for v in review.saturation_fraction),
            peak_wheel_speed_rad_s=review.peak_wheel_speed_rad_s,
            peak_wheel_acceleration_rad_s2=review.peak_wheel_acceleration_rad_s2,
            noise_duty_rms_pct=float(review.noise_duty_pct.max()),
            noise_duty_rms_pct_per_wheel=tuple(float(v) for v in review.noise_duty_pct),
            noise_peak_duty_rms_pct=review.noise_peak_pct,
            noise_warning_duty_rms_pct=NOISE_WARNING_PCT,
            sha256=review.sha256,
            geometry_fingerprint=review.geometry_fingerprint,
            plant=review.plant,
            robot=review.robot,
            timestamping=review.timestamping,
            warnings=review.warnings,
        )

    def to_json(self) -> dict[str, object]:
        """The summary as JSON types (tuples as lists), a fresh object each call."""
        out: dict[str, object] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = (
                [v.to_json() if isinstance(v, InfeasibleRun) else v for v in value]
                if isinstance(value, tuple)
                else dict(value)
                if isinstance(value, dict)
                else value
            )
        return out


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None
