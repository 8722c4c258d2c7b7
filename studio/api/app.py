"""The FastAPI application: routers, errors as HTTP statuses, the token, the body limit, static/."""

from __future__ import annotations

import contextlib
import hmac
import json
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable, MutableMapping
from pathlib import Path
from typing import Any, Protocol

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from engine.errors import IxiError
from studio.api import events, motions, system, workspace
from studio.api import robot as robot_routes
from studio.motion_file import MAX_FILE_BYTES
from studio.robot_control import RobotControl
from studio.service import Studio
from studio.store import MotionNotFoundError, StoreConflictError

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"
"""The landing page's folder: served at / (plain HTML, CSS and JavaScript, no build step)."""

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


class Part(Protocol):
    """Something the app opens when it starts and closes when it stops (the editor, the link)."""

    def start(self) -> None: ...

    def close(self) -> None: ...


def create_app(
    studio: Studio,
    robot: RobotControl | None = None,
    parts: Iterable[Part] = (),
    token: str | None = None,
    cors_origins: Iterable[str] = (),
    static_dir: Path | None = STATIC_DIR,
    editor_url: str | None = None,
) -> FastAPI:
    """The API over ``studio``, with the robot link ``robot`` (None: robot routes answer 503).

    ``parts`` (and ``robot``) are started in the app's lifespan and
    closed on shutdown, the robot first, so that it is stopped before anything else goes.
    With ``token`` every request must carry ``Authorization: Bearer TOKEN`` (or ``?token=``,
    for pages opened from a link); without it the service should bind only to loopback.
    """
    opened: list[Part] = [*parts, *([robot] if robot is not None else [])]

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        started: list[Part] = []
        try:
            for part in opened:
                part.start()
                started.append(part)
            yield
        finally:
            for part in reversed(started):  # the robot was started last: it stops first
                part.close()

    app = FastAPI(
        title="IXI Motion Studio",
        version="0.1.0",
        summary="Author, review and play motions for the IXI-Play robot.",
        lifespan=lifespan,
    )
    app.state.studio = studio
    app.state.robot = robot
    app.state.editor_url = editor_url
    for module in (system, motions, workspace, events, robot_routes):
        app.include_router(module.router)
    _add_error_handlers(app)
    origins = list(cors_origins)
    if origins:
        app.add_middleware(CORSMiddleware, allow_origins=origins, allow_methods=["*"],
                           allow_headers=["*"], expose_headers=["ETag"])  # fmt: skip
    app.add_middleware(BodyLimit, limit=MAX_FILE_BYTES)
    if token:
        app.add_middleware(BearerToken, token=token)
    if static_dir is not None and static_dir.is_dir():
        app.mount("/", StaticFiles(directory=static_dir, html=True), name="static")
    return app


def _add_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(MotionNotFoundError)
    async def not_found(request: Request, exc: MotionNotFoundError) -> JSONResponse:
        return JSONResponse(status_code=404, content={"detail": str(exc)})

    @app.exception_handler(StoreConflictError)
    async def conflict(request: Request, exc: StoreConflictError) -> JSONResponse:
        return motions.conflict_response(exc.name, str(exc), exc.current_sha256)

    @app.exception_handler(IxiError)
    async def invalid(request: Request, exc: IxiError) -> JSONResponse:
        # Every engine and store error names the field, the value and the limit.
        return JSONResponse(status_code=422, content={"detail": str(exc)})


class BodyLimit:
    """413 for a body over ``limit`` bytes, by its Content-Length or as it streams in."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.limit:
            await _reply(send, 413, self._message())
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise _TooLargeError
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLargeError:
            await _reply(send, 413, self._message())

    def _message(self) -> str:
        return f"the request body is larger than {self.limit:,} bytes (5 MB), the limit"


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
        header = dict(scope.get("headers", [])).get(b"authorization", b"")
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
            await _reply(send, 401, "missing or wrong token: send Authorization: Bearer TOKEN",
                         {b"www-authenticate": b"Bearer"})  # fmt: skip
            return
        await self.app(scope, receive, send)


async def _reply(
    send: Send, status: int, detail: str, headers: dict[bytes, bytes] | None = None
) -> None:
    body = json.dumps({"detail": detail}).encode()
    extra = list((headers or {}).items())
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()), *extra]})  # fmt: skip
    await send({"type": "http.response.body", "body": body})
