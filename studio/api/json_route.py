"""Routes whose JSON bodies go through the studio's one reader, and only as application/json.

FastAPI reads bodies with Python's `json`, which lets a repeated key win silently; every
router of the API uses `JSONRoute` instead, so that a body is read exactly as a motion file
is (`studio.json_text`). A route that takes a body refuses any other content type with 415:
besides saying what is wrong (a ``text/plain`` body is not "a list"), it keeps a page on
another site from sending one without a CORS preflight. Bodies larger than `OFF_LOOP_BYTES`
are parsed in a worker thread, so a 5 MB body does not hold up the other requests.
"""

from __future__ import annotations

import email.message
from collections.abc import Callable, Coroutine
from typing import Any

from fastapi import HTTPException, Request, Response
from fastapi.routing import APIRoute
from starlette.concurrency import run_in_threadpool

from studio.json_text import JsonTextError, parse_json

OFF_LOOP_BYTES = 64 * 1024
"""Bodies above this size are parsed off the event loop (about a millisecond's parsing)."""


def is_json_type(content_type: str | None) -> bool:
    """Whether a Content-Type header is JSON's: ``application/json`` or ``application/*+json``,
    with any parameters (``; charset=utf-8``)."""
    if not content_type:
        return False
    message = email.message.Message()
    message["content-type"] = content_type
    subtype = message.get_content_subtype()
    return message.get_content_maintype() == "application" and (
        subtype == "json" or subtype.endswith("+json")
    )


def require_json_type(request: Request) -> None:
    """415 unless the request's body, if it has one, is declared JSON."""
    content_type = request.headers.get("content-type")
    if is_json_type(content_type):
        return
    has_body = request.headers.get("content-length", "0") != "0" or (
        "transfer-encoding" in request.headers
    )
    if not has_body and content_type is None:
        return  # no body at all: the route's own validation says what is missing
    got = f"Content-Type {content_type!r}" if content_type else "no Content-Type"
    raise HTTPException(415, f"send the body as JSON with Content-Type: application/json ({got})")


async def read_json(request: Request) -> Any:
    """The request's body read by `parse_json`; 422 naming the problem when it is not JSON."""
    body = await request.body()
    try:
        if len(body) > OFF_LOOP_BYTES:
            return await run_in_threadpool(parse_json, body)
        return parse_json(body)
    except JsonTextError as exc:
        raise HTTPException(422, f"the body cannot be read: {exc}") from None


class JSONRequest(Request):
    """A request whose `json` is `read_json`'s."""

    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            self._json = await read_json(self)
        return self._json


class JSONRoute(APIRoute):
    """An API route with the studio's JSON rules (see the module's docstring)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()
        takes_body = self.body_field is not None or "requestBody" in (self.openapi_extra or {})

        async def route(request: Request) -> Response:
            if takes_body:
                require_json_type(request)
            return await handler(JSONRequest(request.scope, request.receive))

        return route
