"""The robot over HTTP: its state, ports, connect, play, stop, e-stop, and live telemetry."""

from __future__ import annotations

import asyncio
import functools
import itertools
import json
import logging
from collections.abc import AsyncIterator, Callable
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Query, Request
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, Field
from starlette.types import Receive, Scope, Send

from studio.api.deps import MaybeRobotDep, RobotDep, get_robot, linked
from studio.api.json_route import JSONRoute
from studio.api.robot_models import Port, RobotSummary
from studio.robot.control import RobotControl
from studio.robot.errors import (
    HandshakeError,
    LinkLostError,
    NoRobotError,
    PortError,
    RefusedError,
    RobotError,
)
from studio.store import NAME_RE

router = APIRouter(prefix="/api/robot", tags=["robot"], route_class=JSONRoute)
_log = logging.getLogger(__name__)

MAX_TELEMETRY_STREAMS = 128
"""Telemetry streams open at once; one more is answered 503."""
MAX_TELEMETRY_HZ = 100.0
"""The robot sends telemetry at 100 Hz: a faster stream would repeat itself."""


class ConnectRequest(BaseModel):
    url: str = Field(
        min_length=1,
        max_length=512,
        description="'twin' (a simulated robot), a device path, or socket://host:port.",
    )


class PlayRequest(BaseModel):
    name: str = Field(pattern=NAME_RE.pattern, description="The library motion to play.")
    sha256: str = Field(
        pattern=r"^[0-9a-f]{64}$",
        description="The version reviewed and approved: play refuses any other.",
    )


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
    if isinstance(exc, PortError):
        return HTTPException(422, str(exc))
    return HTTPException(409, str(exc))


@router.get("")
def robot_state(robot: RobotDep) -> RobotSummary:
    """Connection, state, the run in progress and the latest telemetry."""
    return RobotSummary.model_validate(robot.summary())


@router.get("/ports", dependencies=[Depends(get_robot)])  # 503 without a link, like the rest
def ports() -> list[Port]:
    """The serial ports this machine lists."""
    return [Port.model_validate(port) for port in RobotControl.ports()]


@router.post("/connect", responses={409: {}, 422: {}, 504: {"description": "No answer."}})
def connect(body: ConnectRequest, robot: MaybeRobotDep) -> RobotSummary:
    try:
        return RobotSummary.model_validate(linked(robot).connect(body.url))
    except RobotError as exc:
        raise _http(exc) from None


@router.post("/disconnect")
def disconnect(robot: RobotDep) -> RobotSummary:
    robot.disconnect()
    return RobotSummary.model_validate(robot.summary())


@router.post("/play", responses={404: {}, 409: {"description": "Not approved, changed, busy."}})
def play(body: PlayRequest, robot: MaybeRobotDep) -> RobotSummary:
    """Play a library motion: only the approved version named by its hash."""
    try:
        return RobotSummary.model_validate(linked(robot).play(body.name, body.sha256))
    except RobotError as exc:
        raise _http(exc) from None


@router.post("/stop", responses={409: {"description": "No robot connected."}})
def stop(robot: RobotDep) -> RobotSummary:
    """Stop smoothly: the robot is at rest within 200 ms."""
    return _then_summary(robot, robot.stop)


@router.post("/estop", responses={409: {"description": "No robot connected."}})
def estop(robot: RobotDep) -> RobotSummary:
    """E-stop: the robot holds where it is, now."""
    return _then_summary(robot, robot.estop)


def _then_summary(robot: RobotControl, command: Callable[[], None]) -> RobotSummary:
    """Run a robot command, then answer the robot's summary; a refusal as its status."""
    try:
        command()
    except RobotError as exc:
        raise _http(exc) from None
    return RobotSummary.model_validate(robot.summary())


@router.get(
    "/telemetry",
    response_class=StreamingResponse,
    responses={503: {"description": f"{MAX_TELEMETRY_STREAMS} streams are open already."}},
)
async def telemetry(
    request: Request,
    robot: MaybeRobotDep,
    rate_hz: Annotated[float, Query(gt=0, le=100, description="Events per second.")] = 50.0,
) -> StreamingResponse:
    """Server-Sent Events, ``event: robot``, the robot's summary (state, run, measured wheel
    angles, duty, saturation) at ``rate_hz`` at most: a client too slow for it gets the latest
    summary each time, not a backlog."""
    broadcaster = _broadcaster(request, linked(robot))
    key = broadcaster.join(rate_hz)
    if key is None:
        raise HTTPException(
            503,
            f"too many telemetry streams: {MAX_TELEMETRY_STREAMS} are open, the most this "
            "studio serves; close one, or poll GET /api/robot",
        )
    return _Stream(broadcaster.frames(1.0 / rate_hz), functools.partial(broadcaster.leave, key))


def _broadcaster(request: Request, robot: RobotControl) -> TelemetryBroadcaster:
    """The app's broadcaster, made on first use (on the event loop, whose tasks it runs)."""
    state = request.app.state
    broadcaster: TelemetryBroadcaster | None = getattr(state, "robot_telemetry", None)
    if broadcaster is None:
        broadcaster = state.robot_telemetry = TelemetryBroadcaster(robot)
    return broadcaster


class TelemetryBroadcaster:
    """The robot's summary, formatted once a tick for every telemetry stream of an app.

    One task ticks at the highest rate a stream asked for (100 Hz at most: the link's telemetry
    rate) while any stream is open; each stream takes the latest frame when its own period
    comes round, so a hundred streams cost one ``json.dumps(summary())`` a tick.
    """

    def __init__(self, robot: RobotControl) -> None:
        self.robot = robot
        self.frame = b""
        self.serial = 0
        """Counts the frames made: a stream sends a frame once."""
        self._rates: dict[int, float] = {}
        self._keys = itertools.count()
        self._tick = asyncio.Event()
        self._task: asyncio.Task[None] | None = None

    @property
    def streams(self) -> int:
        return len(self._rates)

    def join(self, rate_hz: float) -> int | None:
        """A new stream at ``rate_hz``: its key, or None when `MAX_TELEMETRY_STREAMS` are open."""
        if len(self._rates) >= MAX_TELEMETRY_STREAMS:
            return None
        key = next(self._keys)
        self._rates[key] = min(rate_hz, MAX_TELEMETRY_HZ)
        if self._task is None or self._task.done():
            self._publish()  # the first stream's first frame is there at once
            self._task = asyncio.get_running_loop().create_task(self._run())
        return key

    def leave(self, key: int) -> None:
        """The stream ``key`` ended; with the last one the ticking stops (at its next tick)."""
        self._rates.pop(key, None)

    async def frames(self, period_s: float) -> AsyncIterator[bytes]:
        """A stream's body: the comment that opens it, then the latest frame at most once per
        ``period_s``, each frame once."""
        yield b": connected\n\n"
        loop = asyncio.get_running_loop()
        due = loop.time()
        sent = 0
        while True:
            while self.serial <= sent:
                await self._tick.wait()
            sent = self.serial
            yield self.frame
            # The k-th frame no earlier than k periods after the first; one late by more than a
            # period restarts the schedule instead of catching up in a burst.
            due += period_s
            now = loop.time()
            if now - due > period_s:
                due = now
            await asyncio.sleep(max(0.0, due - now))

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        due = loop.time()
        while self._rates:
            due += 1.0 / max(self._rates.values())
            now = loop.time()
            if now > due:
                due = now
            await asyncio.sleep(due - now)
            if self._rates:
                try:
                    self._publish()
                except Exception:  # a stream waits for the next tick: the ticking must go on
                    _log.exception("the robot's summary failed")

    def _publish(self) -> None:
        # summary() formats the robot process's cached snapshot: no IO, no lock held long.
        data = json.dumps(self.robot.summary())
        self.frame = f"event: robot\ndata: {data}\n\n".encode()
        self.serial += 1
        tick, self._tick = self._tick, asyncio.Event()
        tick.set()


class _Stream(StreamingResponse):
    """An event stream that gives its broadcaster slot back however it ends (the client gone,
    the server shutting down), even if its body never started."""

    def __init__(self, content: AsyncIterator[bytes], release: Callable[[], None]) -> None:
        super().__init__(
            content, media_type="text/event-stream", headers={"Cache-Control": "no-store"}
        )
        self._release = release

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            self._release()
