"""The robot over HTTP: its state, ports, connect, play, stop, e-stop, and live telemetry."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, Field

from studio.api.deps import robot_of
from studio.robot.errors import (
    HandshakeError,
    LinkLostError,
    NoRobotError,
    RefusedError,
    RobotError,
)
from studio.robot_control import RobotControl
from studio.store import NAME_RE

router = APIRouter(prefix="/api/robot", tags=["robot"])


class ConnectRequest(BaseModel):
    url: str = Field(
        min_length=1,
        max_length=512,
        description="'twin' (a twin in this process), a device path, or socket://host:port.",
    )


class PlayRequest(BaseModel):
    name: str = Field(pattern=NAME_RE.pattern, description="The library motion to play.")
    sha256: str = Field(
        pattern=r"^[0-9a-f]{64}$",
        description="The version reviewed and approved: play refuses any other.",
    )


def _robot(request: Request) -> RobotControl:
    robot: RobotControl = robot_of(request)
    return robot


def _http(exc: RobotError) -> HTTPException:
    """The status of a robot error. A port that cannot be opened is the request's fault (422);
    a robot with another profile or protocol, a refused motion, a robot busy or not
    connected conflict with the state of things (409); a robot that does not answer, or a
    link lost, is the service's trouble (504, 503)."""
    if isinstance(exc, NoRobotError):
        return HTTPException(504, str(exc))
    if isinstance(exc, LinkLostError):
        return HTTPException(503, str(exc))
    if isinstance(exc, RefusedError | HandshakeError):
        return HTTPException(409, str(exc))
    if "cannot be opened" in str(exc):
        return HTTPException(422, str(exc))
    return HTTPException(409, str(exc))


@router.get("")
def robot_state(request: Request) -> dict[str, Any]:
    """Connection, state, the run in progress and the latest telemetry."""
    return _robot(request).summary()


@router.get("/ports")
def ports(request: Request) -> list[dict[str, str]]:
    """The serial ports this machine lists."""
    _robot(request)
    return RobotControl.ports()


@router.post("/connect", responses={409: {}, 422: {}, 504: {"description": "No answer."}})
def connect(body: ConnectRequest, request: Request) -> dict[str, Any]:
    try:
        return _robot(request).connect(body.url)
    except RobotError as exc:
        raise _http(exc) from None


@router.post("/disconnect")
def disconnect(request: Request) -> dict[str, Any]:
    robot = _robot(request)
    robot.disconnect()
    return robot.summary()


@router.post("/play", responses={404: {}, 409: {"description": "Not approved, changed, busy."}})
def play(body: PlayRequest, request: Request) -> dict[str, Any]:
    """Play a library motion: only the approved version named by its hash."""
    try:
        return _robot(request).play(body.name, body.sha256)
    except RobotError as exc:
        raise _http(exc) from None


@router.post("/stop", responses={409: {"description": "No robot connected."}})
def stop(request: Request) -> dict[str, Any]:
    """Stop smoothly: the robot is at rest within 200 ms."""
    robot = _robot(request)
    try:
        robot.stop()
    except RobotError as exc:
        raise _http(exc) from None
    return robot.summary()


@router.post("/estop", responses={409: {"description": "No robot connected."}})
def estop(request: Request) -> dict[str, Any]:
    """E-stop: the robot holds where it is, now."""
    robot = _robot(request)
    try:
        robot.estop()
    except RobotError as exc:
        raise _http(exc) from None
    return robot.summary()


@router.get("/telemetry", response_class=StreamingResponse)
async def telemetry(
    request: Request,
    rate_hz: Annotated[float, Query(gt=0, le=100, description="Events per second.")] = 50.0,
) -> StreamingResponse:
    """Server-Sent Events, ``event: robot``, the robot's summary (state, run, measured wheel
    angles, duty, saturation) at ``rate_hz``."""
    robot = _robot(request)
    period = 1.0 / rate_hz

    async def stream() -> AsyncIterator[bytes]:
        yield b": connected\n\n"
        while not await request.is_disconnected():
            data = json.dumps(robot.summary())
            yield f"event: robot\ndata: {data}\n\n".encode()
            await asyncio.sleep(period)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-store"})  # fmt: skip
