"""What the routers share: the app's Studio and robot, taken from the request."""

from __future__ import annotations

from typing import Any, cast

from fastapi import HTTPException, Request

from studio.service import Studio


def studio_of(request: Request) -> Studio:
    return cast(Studio, request.app.state.studio)


def robot_of(request: Request) -> Any:
    """The app's robot link, or 503 when the studio runs without one."""
    robot = request.app.state.robot
    if robot is None:
        raise HTTPException(503, "no robot link: start the studio with --robot twin or a URL")
    return robot
