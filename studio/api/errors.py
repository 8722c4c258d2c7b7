"""The API's errors as HTTP answers: each names the field and the limit, and none echoes the input.

FastAPI's own 422 repeats every input it refused: a 2 MB body of a million numbers came back
as 4.7 MB, and a NaN in it made the answer itself fail (500), since JSON has no NaN. The
studio's 422 says the first problem in one sentence, lists at most `ERRORS_SHOWN` problems
without their inputs, and counts the rest, so it stays a few KB whatever was sent.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from engine.errors import IxiError
from engine.motion_rules import json_type
from studio.store import MotionNotFoundError, NameCollisionError, StoreConflictError

ERRORS_SHOWN = 10
"""Problems listed in a 422; the rest are counted."""
MESSAGE_CHARS = 300
"""A problem's message is cut to this many characters."""
_SOURCES = {"body", "query", "path", "header", "cookie"}


def add_error_handlers(app: FastAPI) -> None:
    """Map the studio's errors and FastAPI's validation errors onto bounded JSON answers."""

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError) -> JSONResponse:
        return validation_response(exc.errors())

    @app.exception_handler(MotionNotFoundError)
    async def not_found(request: Request, exc: MotionNotFoundError) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(exc)})

    @app.exception_handler(StoreConflictError)
    async def conflict(request: Request, exc: StoreConflictError) -> JSONResponse:
        return conflict_response(exc.name, str(exc), exc.current_sha256)

    @app.exception_handler(NameCollisionError)
    async def collision(request: Request, exc: NameCollisionError) -> JSONResponse:
        return JSONResponse(status_code=409, content={"detail": str(exc)})

    @app.exception_handler(IxiError)
    async def invalid(request: Request, exc: IxiError) -> JSONResponse:
        # Every engine and store error names the field, the value and the limit.
        return JSONResponse(status_code=422, content={"detail": _cut(str(exc))})


def conflict_response(name: str, message: str, current: str | None) -> JSONResponse:
    """409 with the version that won, so that the loser can reload it."""
    return JSONResponse(
        status_code=409, content={"detail": message, "name": name, "current_sha256": current}
    )


def validation_response(errors: Sequence[Any]) -> JSONResponse:
    """422: ``detail`` the first problem, ``errors`` up to `ERRORS_SHOWN` of them as
    ``{loc, msg, type}``, ``error_count`` how many there were."""
    shown = [_entry(error) for error in errors[:ERRORS_SHOWN]]
    detail = _sentence(shown[0]) if shown else "the request is not valid"
    if (more := len(errors) - 1) > 0:
        detail += f" (and {more} more problem{'s' if more > 1 else ''})"
    return JSONResponse(
        status_code=422,
        content={"detail": detail, "errors": shown, "error_count": len(errors)},
    )


def _entry(error: Any) -> dict[str, Any]:
    loc = [part if isinstance(part, int) else _cut(str(part), 64) for part in error.get("loc", ())]
    message = str(error.get("msg", "invalid"))
    if error.get("type") not in ("ixi_motion", "json_invalid", "missing") and "input" in error:
        message += f" (got {_shown(error['input'])})"
    return {"loc": loc, "msg": _cut(message), "type": str(error.get("type", ""))}


def _sentence(entry: dict[str, Any]) -> str:
    """``name: Input should be a valid string (got a number, NaN)``; a motion's own message
    already names its field."""
    loc = list(entry["loc"])
    source = loc.pop(0) if loc and loc[0] in _SOURCES else ""
    if entry["type"] == "ixi_motion" or not loc:
        return str(entry["msg"])
    where = "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in loc)
    where = where.removeprefix(".")
    if source and source != "body":
        where += f" ({source} parameter)"
    return f"{where}: {entry['msg']}"


def _shown(value: Any) -> str:
    """A refused input, bounded: numbers and short strings as JSON, anything else by its kind."""
    if isinstance(value, float) and value != value:
        return "NaN"
    if isinstance(value, float) and value in (float("inf"), float("-inf")):
        return "Infinity" if value > 0 else "-Infinity"
    if isinstance(value, bool | int | float) or value is None:
        return _cut(json.dumps(value), 40)
    if isinstance(value, str):
        return json.dumps(value) if len(value) <= 40 else f"a string of {len(value):,} characters"
    return json_type(value)


def _cut(text: str, limit: int = MESSAGE_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"
