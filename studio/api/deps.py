"""What the routers share: the app's Studio and robot, as dependencies of their routes."""

from __future__ import annotations

from typing import Annotated, cast

from fastapi import Depends, HTTPException, Request

from studio.robot.control import RobotControl
from studio.service import Studio


# Async, though they await nothing: FastAPI runs a sync dependency in its threadpool, and these
# only read app.state.
async def get_studio(request: Request) -> Studio:
    return cast(Studio, request.app.state.studio)


async def get_robot(request: Request) -> RobotControl:
    """The app's robot link, or 503 when the studio runs without one."""
    return linked(await get_robot_or_none(request))


async def get_robot_or_none(request: Request) -> RobotControl | None:
    """The app's robot link or None, for a route whose body and query must be checked first:
    FastAPI runs dependencies before it validates them, so `get_robot`'s 503 would hide a 422."""
    return cast("RobotControl | None", request.app.state.robot)


def linked(robot: RobotControl | None) -> RobotControl:
    """``robot``, or 503 when the studio runs without one."""
    if robot is None:
        raise HTTPException(503, "no robot link: start the studio with --robot twin or a URL")
    return robot


StudioDep = Annotated[Studio, Depends(get_studio)]
RobotDep = Annotated[RobotControl, Depends(get_robot)]
MaybeRobotDep = Annotated[RobotControl | None, Depends(get_robot_or_none)]
