"""The curve editor's page (``/curves?motion=NAME``) and the per-sample data it draws.

The page itself is plain HTML, CSS and JavaScript in ``static/`` (``curves.html``,
``curves.js``, ``curves.css``); it reads and saves motions through the motions router, and
draws each channel from ``GET /api/motions/{name}/samples``: the 500 Hz samples in the file's
units (mm, degrees) and a class per sample, computed here by the engine.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import numpy.typing as npt
from fastapi import APIRouter, HTTPException, Query, Response
from fastapi.responses import FileResponse

from engine.geometry import Geometry
from engine.motion import CONTROL_RATE_HZ, Motion
from engine.review import LOW_MARGIN_MM, Review, feasibility
from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute
from studio.api.motions import MotionName
from studio.service import Studio

router = APIRouter(tags=["curves"], route_class=JSONRoute)

PAGE = Path(__file__).resolve().parents[2] / "static" / "curves.html"
"""The page's HTML; its script and style sheet are served by the app's static mount."""
CHANNELS = ("x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg")
"""The six channels, as the file names them: positions in mm, angles in degrees."""
FEASIBLE, CAUTION, INFEASIBLE = 0, 1, 2
"""A sample's class, as the 3D path colours it: green, amber, red."""
DEFAULT_POINTS = 4000
"""How many points a long motion is cut down to for drawing by default."""
CACHE_SIZE = 32
"""Motion versions whose samples are kept (the page asks again after every save)."""

UInt8Array = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]

MaxPoints = Annotated[
    int,
    Query(
        ge=2,
        le=300_001,
        description="At most this many points: a longer motion is thinned to every k-th "
        "sample, each point carrying the worst class of the samples it stands for.",
    ),
]
WithReview = Annotated[
    bool,
    Query(
        description="Class the samples by the full review (saturation and the control loop "
        "too, cached per version), not only by the six workspace tests (the fast path)."
    ),
]


@router.get("/curves", include_in_schema=False)
def curves_page() -> FileResponse:
    """The curve editor and dope sheet (the motion is named by ``?motion=NAME``)."""
    if not PAGE.is_file():
        raise HTTPException(404, "the curve editor's page is not installed (static/curves.html)")
    return FileResponse(PAGE, media_type="text/html", headers={"Cache-Control": "no-cache"})


@dataclass(frozen=True)
class _Sampled:
    t_s: FloatArray
    values: FloatArray
    """(M, 6) in the file's units."""
    classes: UInt8Array


_cache: OrderedDict[tuple[str, str, bool], _Sampled] = OrderedDict()
_cache_lock = threading.Lock()


def classes_of(motion: Motion, geometry: Geometry, review: Review | None = None) -> _Sampled:
    """The motion's 500 Hz samples in file units and their classes: from ``review`` when given
    (red where infeasible, amber where cautioned), else from the six workspace tests (red where
    one fails, amber within `LOW_MARGIN_MM` of the edge), as the 3D editor classes them."""
    if review is not None:
        t, poses = review.t_s, review.poses
        classes = np.zeros(review.samples, dtype=np.uint8)
        classes[review.caution] = CAUTION
        classes[~review.feasible] = INFEASIBLE
    else:
        t, poses, result = feasibility(motion, geometry)
        classes = np.zeros(result.feasible.shape, dtype=np.uint8)
        classes[result.feasible & (result.margin < LOW_MARGIN_MM)] = CAUTION
        classes[~result.feasible] = INFEASIBLE
    values = np.array(poses, dtype=np.float64)
    values[:, 3:] = np.degrees(values[:, 3:])
    return _Sampled(np.asarray(t, dtype=np.float64), values, classes)


def thinned(sampled: _Sampled, max_points: int) -> tuple[_Sampled, int]:
    """Every k-th sample (and the last), so that at most ``max_points`` remain; each kept
    point takes the worst class of the k samples from it on, so no red sample is lost."""
    count = len(sampled.t_s)
    step = max(1, -(-(count - 1) // (max_points - 1)))
    if step == 1:
        return sampled, 1
    keep = np.arange(0, count, step)
    if keep[-1] != count - 1:
        keep = np.append(keep, count - 1)
    worst = np.maximum.reduceat(sampled.classes, keep).astype(np.uint8)
    return _Sampled(sampled.t_s[keep], sampled.values[keep], worst), step


def _sampled(studio: Studio, name: str, with_review: bool) -> tuple[str, _Sampled]:
    stored = studio.store.get(name)
    key = (name, stored.sha256, with_review)
    with _cache_lock:
        found = _cache.get(key)
        if found is not None:
            _cache.move_to_end(key)
            return stored.sha256, found
    review = studio.review(stored.motion) if with_review else None
    result = classes_of(stored.motion, studio.geometry, review)
    with _cache_lock:
        _cache[key] = result
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    return stored.sha256, result


@router.get("/api/motions/{name}/samples", responses={404: {"description": "No such motion."}})
def motion_samples(
    name: MotionName,
    studio: StudioDep,
    response: Response,
    max_points: MaxPoints = DEFAULT_POINTS,
    review: WithReview = False,
) -> dict[str, Any]:
    """The saved motion's samples for drawing: times (s), the six channels in the file's units
    (mm, degrees), and a class per point (0 feasible, 1 caution, 2 infeasible)."""
    sha256, full = _sampled(studio, name, review)
    shown, step = thinned(full, max_points)
    response.headers["ETag"] = f'"{sha256}"'
    counts = np.bincount(full.classes, minlength=3)
    return {
        "name": name,
        "sha256": sha256,
        "rate_hz": CONTROL_RATE_HZ,
        "samples": len(full.t_s),
        "step": step,
        "source": "review" if review else "workspace",
        "counts": dict(
            zip(("feasible", "caution", "infeasible"), map(int, counts[:3]), strict=True)
        ),
        "t_s": shown.t_s.tolist(),
        "channels": {ch: shown.values[:, i].tolist() for i, ch in enumerate(CHANNELS)},
        "classes": shown.classes.tolist(),
    }
