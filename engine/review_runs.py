"""Where a motion leaves what the robot can do: its runs of infeasible samples, each run's worst.

A review's infeasible samples come in runs of consecutive samples. `infeasible_runs` finds each
run's worst sample (the furthest outside the workspace, on `Check.margin`'s common mm scale),
names the keyframe at it (numbered from 0, as the editor's keyframe list) or the segment it lies
in, and says in words what fails there by how much. `InfeasibleRun` is the machine-readable form
that the review, `ixi-studio review --json` and the API carry; docs/review.md shows the words.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.geometry import Geometry
from engine.workspace import Check, Finding, Test, explain, transmission

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

KEYFRAME_SNAP_S = 0.005
"""A run's worst sample within this of a keyframe's time is "at" that keyframe (2.5 samples at
500 Hz: a keyframe off the sample grid is still hit); farther, it lies in a segment."""
RUNS_IN_WORDS = 3
"""`in_words` spells out this many runs, the worst first, and counts the rest."""
ASSEMBLY_MODE = "assembly_mode"
"""The test and part of a run whose samples pass the workspace tests but whose simulated head
leaves home's assembly mode (`engine.review`'s own check)."""
_CLEARANCES = Test.SUPPORT | Test.TUBES | Test.COVERING
"""The tests whose parts are clearances in mm: their words carry the overlap."""


@dataclass(frozen=True)
class InfeasibleRun:
    """A run of consecutive infeasible samples, its worst sample and what fails there."""

    start_s: float
    """The run's first infeasible sample, s."""
    end_s: float
    """Its last infeasible sample, s."""
    samples: int
    """How many samples it holds."""
    worst_index: int
    """The index of its worst sample in the review's samples."""
    worst_s: float
    """That sample's time, s."""
    keyframe: int | None
    """The keyframe at the worst sample (within 5 ms), numbered from 0 as the editor lists
    them; null when the worst sample lies inside a segment."""
    segment: int | None
    """k when the worst sample lies between keyframes k and k + 1 (numbered from 0); null when
    it is at a keyframe."""
    nearest_keyframe: int
    """The keyframe nearest the worst sample, numbered from 0: the one to move first."""
    test: str
    """The failing test at the worst sample (`Review.failed_counts`' names), or
    ``assembly_mode``."""
    part: str
    """The part that fails worst there: a column of `engine.workspace_specs.DETAIL_COLUMNS`
    such as ``hole1_top_mm``, or ``assembly_mode``."""
    amount_mm: float | None
    """How far the worst sample lies outside the workspace, mm on `Check.margin`'s common
    scale (for a clearance, its overlap): the largest over the run. Null for an
    ``assembly_mode`` run, which passes the workspace tests."""
    text: str
    """What fails at the worst sample, for a person: "hole 1 of the ring hits the top stop by
    7.01 mm"."""

    @property
    def place(self) -> str:
        """Where it is worst, in the editor's numbers: "keyframe 2 (t = 0.86 s)" or "between
        keyframes 2 and 3 (t = 0.95 s)"."""
        if self.keyframe is not None:
            return f"keyframe {self.keyframe} (t = {self.worst_s:.2f} s)"
        assert self.segment is not None
        return f"between keyframes {self.segment} and {self.segment + 1} (t = {self.worst_s:.2f} s)"

    @property
    def span(self) -> str:
        """When the motion is infeasible: "from 0.61 s to 1.07 s", or "at 0.80 s"."""
        start, end = f"{self.start_s:.2f}", f"{self.end_s:.2f}"
        return f"at {start} s" if start == end else f"from {start} s to {end} s"

    def sentence(self) -> str:
        """In words: "keyframe 2 (t = 0.86 s): hole 1 of the ring hits the top stop by 7.01 mm
        at worst; infeasible from 0.61 s to 1.07 s"."""
        return f"{self.place}: {self.text} at worst; infeasible {self.span}"

    def to_json(self) -> dict[str, object]:
        """Its fields as JSON types."""
        return dataclasses.asdict(self)


def infeasible_runs(
    geometry: Geometry,
    keyframe_times_s: FloatArray,
    t_s: FloatArray,
    poses: FloatArray,
    check: Check,
    feasible: BoolArray,
    simulated: FloatArray,
) -> tuple[InfeasibleRun, ...]:
    """Each run of samples where ``feasible`` (the review's: workspace and assembly mode) is
    False, the worst first: by `InfeasibleRun.amount_mm`, largest first, then the
    assembly-mode runs, each group in time order. ``simulated`` are the review's simulated
    poses (for the assembly-mode words)."""
    bad = ~np.asarray(feasible, dtype=bool)
    if not bad.any():
        return ()
    edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(np.int8), [0]))))
    runs = [
        _run(geometry, keyframe_times_s, t_s, poses, check, simulated, int(a), int(b))
        for a, b in zip(edges[::2], edges[1::2], strict=True)
    ]
    return tuple(
        sorted(runs, key=lambda r: (r.amount_mm is None, -(r.amount_mm or 0.0), r.start_s))
    )


def _run(
    geometry: Geometry,
    keyframe_times_s: FloatArray,
    t_s: FloatArray,
    poses: FloatArray,
    check: Check,
    simulated: FloatArray,
    start: int,
    stop: int,
) -> InfeasibleRun:
    """The run of samples [start, stop)."""
    index = np.arange(start, stop)
    outside = index[~check.feasible[start:stop]]
    amount: float | None = None
    if outside.size:
        margins = check.margin[outside]
        worst = int(outside[np.nanargmin(margins)] if np.isfinite(margins).any() else outside[0])
        if np.isfinite(check.margin[worst]):
            amount = -float(check.margin[worst])
        test, part, text = _words(explain(geometry, poses[worst]))
    else:
        # Every sample passes the workspace tests; the simulated head leaves home's assembly
        # mode: the worst is where no pose is found, else the lowest transmission.
        found = ~np.isnan(simulated[index]).any(axis=1)
        if found.all():
            worst = int(index[np.argmin(transmission(geometry, simulated[index]))])
        else:
            worst = int(index[np.argmin(found)])
        test, part, text = ASSEMBLY_MODE, ASSEMBLY_MODE, lost_reason(geometry, simulated[worst])
    at = float(t_s[worst])
    nearest = int(np.argmin(np.abs(keyframe_times_s - at)))
    snapped = abs(float(keyframe_times_s[nearest]) - at) <= KEYFRAME_SNAP_S
    segment = int(np.searchsorted(keyframe_times_s, at, side="right")) - 1
    segment = min(max(segment, 0), len(keyframe_times_s) - 2)
    return InfeasibleRun(
        start_s=float(t_s[start]),
        end_s=float(t_s[stop - 1]),
        samples=stop - start,
        worst_index=worst,
        worst_s=at,
        keyframe=nearest if snapped else None,
        segment=None if snapped else segment,
        nearest_keyframe=nearest,
        test=test,
        part=part,
        amount_mm=amount,
        text=text,
    )


def _words(findings: Sequence[Finding]) -> tuple[str, str, str]:
    """The test, part and words of the worst finding; where its words carry no overlap (an
    angle, a reach, the transmission), the worst clearance's overlap follows in brackets:
    "rod 5 cannot reach the crank circle of wheel 5 (hole 1 of the ring hits the top stop by
    7.01 mm)"."""
    if not findings:  # far outside, some margin is NaN: counted as failed, nothing to name
        return "workspace", "", "the pose is outside the workspace"
    worst = findings[0]
    name = str(worst.test.name).lower()
    if worst.test & _CLEARANCES:
        return name, worst.part, worst.text
    overlap = next((f for f in findings if f.test & _CLEARANCES), None)
    text = worst.text if overlap is None else f"{worst.text} ({overlap.text})"
    return name, worst.part, text


def in_words(runs: Sequence[InfeasibleRun]) -> str | None:
    """The runs in one sentence, the worst first: `RUNS_IN_WORDS` of them spelled out and the
    rest counted; None when there is none."""
    if not runs:
        return None
    shown = [run.sentence() for run in runs[:RUNS_IN_WORDS]]
    text = shown[0] + "".join(f"; also {s}" for s in shown[1:])
    rest = len(runs) - len(shown)
    if rest:
        text += f"; and {rest} more infeasible stretch{'es' if rest > 1 else ''}"
    return text


def lost_reason(geometry: Geometry, simulated: FloatArray) -> str:
    """Why the simulated head left home's assembly mode at one sample, for a person."""
    if np.isnan(simulated).any():
        return (
            "the simulated wheels hold the head on no pose of home's assembly mode "
            "(their angles leave the wheel range, or forward kinematics finds no pose)"
        )
    value = float(transmission(geometry, simulated[None])[0])
    return (
        "the simulated wheels carry the head past a parallel singularity, onto another "
        f"assembly mode (transmission {value:.4f}): the robot would lose hold of the head"
    )
