"""Pull inside over HTTP: the nearest poses that keep the workspace margin, as a preview.

``POST /api/workspace/pull-inside`` pulls the poses of its body, ``POST
/api/motions/{name}/pull-inside`` the keyframes of a saved motion (`engine.workspace.pull_inside`,
docs/workspace.md "Pull inside"). Poses come and go in a motion file's units, mm and degrees. Both
change nothing: the editor shows the moved poses, and a motion changes only when it is saved with
them (PUT), through the same guards as every other save.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
import numpy.typing as npt
from fastapi import APIRouter, Query
from pydantic import BaseModel, ConfigDict, Field

from engine.workspace import TESTS, PullInside, pull_inside
from engine.workspace_pull import LIBRARY_MARGIN_MM
from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute
from studio.api.motions import MotionName

router = APIRouter(tags=["workspace"], route_class=JSONRoute)

MAX_POSES = 500
"""Poses a request pulls at most (a body of 500 is about 60 KB, under the 64 KiB limit)."""
MAX_MARGIN_MM = 20.0
"""The largest margin asked for: more than any pose has (home keeps 7.6 mm)."""
POSITION_LIMIT_MM, ANGLE_LIMIT_DEG = 1000.0, 360.0
"""How far a pose's coordinates may go: far beyond the workspace, which they are pulled into."""
_TEST_OF_PART = {part.column: spec.name for spec in TESTS for part in spec.parts}
_AS_FILE = np.array([1.0, 1.0, 1.0, math.degrees(1.0), math.degrees(1.0), math.degrees(1.0)])
"""A pose's columns in the file's units: mm, and degrees for the rotations."""

FloatArray = npt.NDArray[np.float64]


def _coordinate(description: str, limit: float) -> Any:
    return Field(strict=True, allow_inf_nan=False, ge=-limit, le=limit, description=description)


class Pose(BaseModel):
    """A pose of the ring's centre from home, as in a motion file's keyframes."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    x_mm: float = _coordinate("Along +x (IXI-Play's right), mm.", POSITION_LIMIT_MM)
    y_mm: float = _coordinate("Along +y (where IXI-Play looks), mm.", POSITION_LIMIT_MM)
    z_mm: float = _coordinate("Along +z (up), mm.", POSITION_LIMIT_MM)
    roll_deg: float = _coordinate("About x, degrees: positive nods up.", ANGLE_LIMIT_DEG)
    pitch_deg: float = _coordinate(
        "About y, degrees: positive tilts to the right.", ANGLE_LIMIT_DEG
    )
    yaw_deg: float = _coordinate("About z, degrees: positive turns left.", ANGLE_LIMIT_DEG)

    @classmethod
    def of(cls, row: FloatArray) -> Pose:
        """The pose of an engine row [x, y, z mm, roll, pitch, yaw rad], as it is: a saved
        motion's keyframe may lie beyond the limits that a request's poses keep."""
        x, y, z, roll, pitch, yaw = (float(v) for v in row * _AS_FILE)
        return cls.model_construct(x_mm=x, y_mm=y, z_mm=z, roll_deg=roll, pitch_deg=pitch,
                                   yaw_deg=yaw)  # fmt: skip

    def row(self) -> list[float]:
        """The engine's row: mm and rad."""
        values = (self.x_mm, self.y_mm, self.z_mm, self.roll_deg, self.pitch_deg, self.yaw_deg)
        return [float(v) for v in np.array(values) / _AS_FILE]


_MARGIN = "The least margin to keep from every workspace limit, mm (as a review's margin)."
MarginMm = Annotated[float, Field(ge=0.0, le=MAX_MARGIN_MM, allow_inf_nan=False,
                                  description=_MARGIN)]  # fmt: skip
MarginQuery = Annotated[float, Query(ge=0.0, le=MAX_MARGIN_MM, description=_MARGIN)]


class PullRequest(BaseModel):
    """Poses to pull inside the workspace."""

    model_config = ConfigDict(extra="forbid")

    poses: list[Pose] = Field(min_length=1, max_length=MAX_POSES)
    margin_mm: MarginMm = LIBRARY_MARGIN_MM


class PulledPose(BaseModel):
    """One pose after the pull."""

    pose: Pose = Field(description="The nearest pose that keeps the margin, or the pose as it "
                       "came where it kept it already or the pull failed.")  # fmt: skip
    moved: bool = Field(description="It kept less than the margin and was pulled inside.")
    succeeded: bool = Field(description="The pose answered keeps the margin.")
    distance_mm: float | None = Field(
        description="How far it moved, mm, with a radian of rotation counted as `mm_per_rad` "
        "mm; null where the pull failed."
    )
    margin_mm: float | None = Field(
        description="The least workspace margin of the pose answered, mm; null where it is not "
        "a number (far outside, the mechanism has none)."
    )
    part: str | None = Field(
        description="The part nearest its limit where the pose moved (where the pull stopped), "
        "or the part that blocks where it failed, as the review names parts: hole0_top_mm."
    )
    test: str | None = Field(description="The workspace test of that part: support, tubes, ...")


class PullAnswer(BaseModel):
    """Poses pulled inside the workspace; nothing is saved."""

    margin_mm: float
    mm_per_rad: float = Field(description="The mm a radian of rotation counts in distance_mm: "
                              "the ring joints' mean radius (docs/workspace.md).")  # fmt: skip
    mm_per_deg: float = Field(description="The same for a degree.")
    moved: int = Field(description="Poses pulled inside.")
    failed: int = Field(description="Poses no pull could bring to the margin.")
    poses: list[PulledPose]


class MotionPullAnswer(PullAnswer):
    """A saved motion's keyframes pulled inside the workspace: a preview, nothing is saved."""

    name: str
    sha256: str = Field(description="The version of the motion pulled: base a save on it.")
    times_s: list[float] = Field(description="Each keyframe's time, s, in the order of poses.")


@router.post("/api/workspace/pull-inside")
def pull_poses(body: PullRequest, studio: StudioDep) -> PullAnswer:
    """The nearest pose that keeps ``margin_mm`` from every workspace limit, for each pose that
    keeps less; the others as they came."""
    rows = np.array([pose.row() for pose in body.poses])
    return PullAnswer(**_answer(pull_inside(studio.geometry, rows, body.margin_mm)))


@router.post("/api/motions/{name}/pull-inside", tags=["motions"], responses={404: {}})
def pull_motion(
    name: MotionName, studio: StudioDep, margin_mm: MarginQuery = LIBRARY_MARGIN_MM
) -> MotionPullAnswer:
    """The saved motion's keyframe poses pulled inside the workspace (a preview: saving them
    is a PUT of the motion with these poses)."""
    stored = studio.store.get(name)
    times = [float(t) for t in stored.motion.times_s]
    result = pull_inside(studio.geometry, stored.motion.poses, margin_mm)
    return MotionPullAnswer(name=name, sha256=stored.sha256, times_s=times, **_answer(result))


def _answer(result: PullInside) -> dict[str, Any]:
    """`PullAnswer`'s fields from the engine's result."""
    names = [
        moved or failed for moved, failed in zip(result.limiting, result.blocking, strict=True)
    ]
    poses = [
        PulledPose(
            pose=Pose.of(row),
            moved=bool(moved),
            succeeded=bool(ok),
            distance_mm=float(distance) if ok else None,
            margin_mm=float(margin) if math.isfinite(margin) else None,
            part=name,
            test=None if name is None else _TEST_OF_PART[name],
        )
        for row, moved, ok, distance, margin, name in zip(
            result.poses, result.moved, result.succeeded, result.distance_mm, result.margin_mm,
            names, strict=True,
        )
    ]  # fmt: skip
    return {"margin_mm": result.target_mm, "mm_per_rad": result.mm_per_rad,
            "mm_per_deg": math.radians(result.mm_per_rad), "moved": int(result.moved.sum()),
            "failed": int((~result.succeeded).sum()), "poses": poses}  # fmt: skip
