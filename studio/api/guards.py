"""The API's ASGI guards: foreign sites, the token, body sizes; each refuses before any route runs.

They are plain ASGI middleware, not FastAPI dependencies, so that they also hold for the
static files, the OpenAPI page and the websocket scope, and so that a refused request costs
no body parsing at all.
"""

from __future__ import annotations

import hmac
import json
import re
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from studio.motion_file import MAX_FILE_BYTES
from studio.sites import SitePolicy
from studio.soundtrack import MAX_SOUND_BYTES

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

SMALL_BODY_BYTES = 64 * 1024
"""The largest body of every route but a motion's save (64 KiB): their bodies are a name and
a hash, or a URL."""
_MOTION_SAVE = re.compile(r"^/api/motions/[^/]+$")
_SOUND_UPLOAD = re.compile(r"^/api/motions/[^/]+/soundtrack$")


def body_limit(method: str, path: str) -> int:
    """The largest body a request may carry, bytes: a motion file's 5 MB for a motion's save, a
    sound file's `MAX_SOUND_BYTES` for a soundtrack's upload, `SMALL_BODY_BYTES` for everything
    else."""
    if method == "PUT" and _MOTION_SAVE.match(path):
        return MAX_FILE_BYTES
    if method == "POST" and _SOUND_UPLOAD.match(path):
        return MAX_SOUND_BYTES
    return SMALL_BODY_BYTES


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", []):
        if key == name:
            return bytes(value).decode("latin-1")
    return None


class SiteGuard:
    """403 for a request from another site: a foreign Host or Origin (see `studio.sites`)."""

    def __init__(self, app: ASGIApp, sites: SitePolicy) -> None:
        self.app, self.sites = app, sites

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        why = self.sites.refusal(
            _header(scope, b"host"),
            _header(scope, b"origin"),
            _header(scope, b"sec-fetch-site"),
            _header(scope, b"sec-fetch-mode"),
            _header(scope, b"sec-fetch-dest"),
            str(scope.get("path", "")),
        )
        if why is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": why[:120]})
        else:
            await reply(send, 403, why)


class BodyLimit:
    """413 for a body over `body_limit`, by its Content-Length or as it streams in."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = body_limit(scope.get("method", ""), scope.get("path", ""))
        length = _header(scope, b"content-length")
        if length is not None and length.isdigit() and int(length) > limit:
            await reply(send, 413, _too_large(limit))
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise _TooLargeError
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLargeError:
            await reply(send, 413, _too_large(limit))


def _too_large(limit: int) -> str:
    what = {MAX_FILE_BYTES: "a motion file's 5 MB", MAX_SOUND_BYTES: "a sound file's 128 MiB"}.get(
        limit, "this route's limit"
    )
    return f"the request body is larger than {limit:,} bytes, {what}"


class _TooLargeError(Exception):
    pass


class BearerToken:
    """401 unless the request carries the token: ``Authorization: Bearer TOKEN`` or ``?token=``."""

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app, self.token = app, token.encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        header = (_header(scope, b"authorization") or "").encode("latin-1")
        given = header[7:] if header[:7].lower() == b"bearer " else b""
        if not given:
            for pair in scope.get("query_string", b"").split(b"&"):
                key, _, value = pair.partition(b"=")
                if key == b"token":
                    given = value
        if not hmac.compare_digest(given, self.token):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            await reply(send, 401, "missing or wrong token: send Authorization: Bearer TOKEN",
                        {b"www-authenticate": b"Bearer"})  # fmt: skip
            return
        await self.app(scope, receive, send)


async def reply(
    send: Send, status: int, detail: str, headers: dict[bytes, bytes] | None = None
) -> None:
    """Answer with ``{"detail": detail}`` and close the exchange."""
    body = json.dumps({"detail": detail}).encode()
    extra = list((headers or {}).items())
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()), *extra]})  # fmt: skip
    await send({"type": "http.response.body", "body": body})
