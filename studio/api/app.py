"""The FastAPI application: the routers, their guards and error answers, and static/."""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator, Iterable
from pathlib import Path
from typing import Any, Protocol

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel

from studio.api import curves_page, events, motions, pull_inside, sound, system, workspace
from studio.api import robot as robot_routes
from studio.api.errors import add_error_handlers
from studio.api.guards import BearerToken, BodyLimit, SiteGuard
from studio.motion_file import MotionModel
from studio.robot.control import RobotControl
from studio.service import Studio
from studio.sites import SitePolicy

COMPONENTS = "#/components/schemas/"
"""Where OpenAPI keeps the models that bodies name by ``$ref``."""
STATIC_DIR = Path(__file__).resolve().parents[2] / "static"
"""The landing page's folder: served at / (plain HTML, CSS and JavaScript, no build step)."""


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
    sites: SitePolicy | None = None,
) -> FastAPI:
    """The API over ``studio``, with the robot link ``robot`` (None: robot routes answer 503).

    ``parts`` (and ``robot``) are started in the app's lifespan and
    closed on shutdown, the robot first, so that it is stopped before anything else goes.
    With ``token`` every request must carry ``Authorization: Bearer TOKEN`` (or ``?token=``,
    for pages opened from a link); without it the service should bind only to loopback.
    ``sites`` says which Host names and page Origins are served (default: a studio on
    loopback, with ``cors_origins`` allowed); every other site gets 403 (`studio.sites`).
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
    routers = (system, motions, workspace, pull_inside, events, robot_routes, curves_page, sound)
    for module in routers:
        app.include_router(module.router)
    add_error_handlers(app)
    _document_bodies(app, MotionModel)
    origins = list(cors_origins)
    if origins:
        app.add_middleware(CORSMiddleware, allow_origins=origins, allow_methods=["*"],
                           allow_headers=["*"], expose_headers=["ETag"])  # fmt: skip
    # The last added runs first: a foreign site is refused before the token or the body.
    app.add_middleware(BodyLimit)
    if token:
        app.add_middleware(BearerToken, token=token)
    app.add_middleware(SiteGuard, sites=sites or SitePolicy.for_bind("127.0.0.1", origins=origins))
    if static_dir is not None and static_dir.is_dir():
        app.mount("/", StaticFiles(directory=static_dir, html=True), name="static")
    return app


def _document_bodies(app: FastAPI, *models: type[BaseModel]) -> None:
    """Put ``models`` into the OpenAPI components: routes that validate their bodies in a
    worker thread (a motion's save) declare them by reference, not as parameters."""
    default = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = default()
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            for model in models:
                found = model.model_json_schema(ref_template=f"{COMPONENTS}{{model}}")
                for name, definition in found.pop("$defs", {}).items():
                    components.setdefault(name, definition)
                components[model.__name__] = found
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
