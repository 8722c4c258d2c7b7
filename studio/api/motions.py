"""The motion library over HTTP: list, read, save, delete, review and retime motions.

A motion's version is its `Motion.sha256`, sent as the ETag. A save or delete may name the
version it started from (an ``If-Match`` header, or ``base_sha256``); when another save came
first it gets 409 with the current version's hash, instead of overwriting it.
"""

from __future__ import annotations

import re
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Header, HTTPException, Path, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, Field, ValidationError
from starlette.concurrency import run_in_threadpool

import engine.review_summary
from engine.motion import Motion
from studio.api.dataclass_models import model_of
from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute, read_json
from studio.motion_file import MotionModel
from studio.store import EXISTING, NAME_RE

router = APIRouter(prefix="/api/motions", tags=["motions"], route_class=JSONRoute)

_VERSION = re.compile(r'^(?:W/)?"?([0-9a-f]{64})"?$')
"""An If-Match value: a motion's hash, as the ETag sends it (quoted), or bare."""

MotionName = Annotated[
    str,
    Path(
        pattern=NAME_RE.pattern,
        max_length=64,
        description="The motion's name: 1 to 64 letters, digits, '-' or '_'.",
    ),
]
IfMatch = Annotated[
    str | None,
    Header(
        description="Save or delete only if the saved version is this one: its ETag (the "
        "motion's sha256 in quotes), or * for any saved version."
    ),
]
BaseSha = Annotated[
    str | None,
    Query(
        pattern=r"^[0-9a-f]{64}$|^$",
        description="Like If-Match; an empty value means the motion must not exist yet.",
    ),
]


class MotionEntry(BaseModel):
    """One motion of the library."""

    name: str
    description: str
    duration_s: float
    keyframes: int
    loop: bool
    sha256: str
    approved: bool
    warnings: int = Field(description="Warnings of its review (saturation, tracking, speed).")
    reviewed_at_s: float | None = Field(description="When it was reviewed, Unix time.")


class Saved(BaseModel):
    name: str
    sha256: str
    created: bool


ReviewSummary = model_of(engine.review_summary.ReviewSummary)
"""The review of a motion: the same fields as `ixi-studio review --json`, from the engine's
`ReviewSummary` (its docstrings are the descriptions)."""


class RetimeResult(BaseModel):
    motion: dict[str, Any] = Field(description="The retimed ixi-motion/2 document.")
    sha256: str
    added_s: float
    duration_s: float
    cleared: bool
    warnings: list[str]
    factors: list[float] = Field(description="How many times longer each segment became.")
    applied: bool


@router.get("")
def list_motions(studio: StudioDep) -> list[MotionEntry]:
    """Every motion with its verdict (reviewed on first listing, then from the cache)."""
    entries = []
    for name in studio.store.names():
        stored = studio.store.get(name)
        review = studio.review(stored.motion)
        m = stored.motion
        entries.append(
            MotionEntry(
                name=name,
                description=m.description,
                duration_s=m.duration_s,
                keyframes=len(m.times_s),
                loop=m.loop,
                sha256=stored.sha256,
                approved=review.approved,
                warnings=len(review.warnings),
                reviewed_at_s=studio.reviewed_at(stored.sha256),
            )
        )
    return entries


@router.get("/{name}", responses={404: {"description": "No such motion."}})
def get_motion(name: MotionName, studio: StudioDep, response: Response) -> dict[str, Any]:
    """The ixi-motion/2 document; its hash in the ETag header."""
    stored = studio.store.get(name)
    response.headers["ETag"] = f'"{stored.sha256}"'
    return stored.motion.to_dict()


async def motion_body(request: Request) -> Motion:
    """The body as a motion, parsed and checked in a worker thread: a 10,000-keyframe motion
    takes about 0.2 s to check, which the event loop must not wait for."""
    data = await read_json(request)
    try:
        return await run_in_threadpool(_motion_of, data)
    except ValidationError as exc:
        raise RequestValidationError(
            [{**error, "loc": ("body", *error["loc"])} for error in exc.errors()]
        ) from None


def _motion_of(data: Any) -> Motion:
    # Not `parse_motion`: that keeps only the first message, and the 422 lists the problems.
    return MotionModel.model_validate(data).to_motion()


MOTION_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/MotionModel"}}},
    }
}
"""The save's body in OpenAPI: it is read by `motion_body`, not declared as a parameter."""


@router.put(
    "/{name}",
    responses={409: {"description": "The motion changed since the given version."}},
    openapi_extra=MOTION_BODY,
)
def put_motion(
    name: MotionName,
    motion: Annotated[Motion, Depends(motion_body)],
    studio: StudioDep,
    response: Response,
    if_match: IfMatch = None,
    base_sha256: BaseSha = None,
) -> Saved:
    """Save the ixi-motion/2 document (or an ixi-motion/1 one, migrated) as ``name`` (its
    ``name`` field is replaced by the path's)."""
    base = _base(if_match, base_sha256)
    existed = studio.store.current_sha256(name) is not None
    saved = studio.save(name, motion, base_sha256=base, origin="api")
    response.headers["ETag"] = f'"{saved.sha256}"'
    response.status_code = 200 if existed else 201
    return Saved(name=name, sha256=saved.sha256, created=not existed)


@router.delete("/{name}", status_code=204, responses={404: {}, 409: {}})
def delete_motion(
    name: MotionName, studio: StudioDep, if_match: IfMatch = None, base_sha256: BaseSha = None
) -> Response:
    studio.delete(name, base_sha256=_base(if_match, base_sha256), origin="api")
    return Response(status_code=204)


Timestamping = Annotated[
    bool | None,
    Query(
        description="Feed the simulated loops the chapter-8 time-stamped estimate instead of "
        "the raw encoder count (docs/control.md); unset: the studio's default."
    ),
]


@router.post("/{name}/review", response_model=ReviewSummary, responses={404: {}})
def review_motion(
    name: MotionName, studio: StudioDep, timestamping: Timestamping = None
) -> dict[str, object]:
    """Review the saved motion (from the cache when this version was reviewed the same way)."""
    review = studio.review(studio.store.get(name).motion, timestamping=timestamping)
    return review.summary().to_json()


@router.post("/{name}/retime", responses={404: {}, 409: {}})
def retime_motion(
    name: MotionName,
    studio: StudioDep,
    apply: Annotated[bool, Query(description="Save the retimed motion over this one.")] = False,
) -> RetimeResult:
    """Stretch the segments that saturate or track badly until the warnings clear."""
    stored = studio.store.get(name)
    done = studio.retime(stored.motion)
    if apply:
        studio.save(name, done.motion, base_sha256=stored.sha256, origin="api")
    return RetimeResult(
        motion=done.motion.to_dict(),
        sha256=done.motion.sha256(),
        added_s=done.added_s,
        duration_s=done.motion.duration_s,
        cleared=done.cleared,
        warnings=list(done.review.warnings),
        factors=[float(f) for f in done.factors],
        applied=apply,
    )


def _base(if_match: str | None, base_sha256: str | None) -> str | None:
    """The version a save or delete starts from: If-Match's, else ``base_sha256``'s."""
    if if_match is None:
        return base_sha256
    text = if_match.strip()
    if text == EXISTING:
        return EXISTING
    found = _VERSION.match(text)
    if found is None:
        shown = text if len(text) <= 80 else text[:79] + "…"
        raise HTTPException(
            422,
            f"If-Match = {shown!r} is not a motion version: send the ETag of the version the "
            'change starts from (its sha256 in quotes, "…64 hex digits…"), or * for any saved one',
        )
    return found.group(1)
