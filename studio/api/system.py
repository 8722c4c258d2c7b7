"""Health and info: is the service up, which versions, which robot profile, the table's state."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any

import numpy as np
from fastapi import APIRouter, Request

from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute

router = APIRouter(prefix="/api", tags=["system"], route_class=JSONRoute)


@router.get("/health")
def health() -> dict[str, str]:
    """Liveness: 200 while the process serves."""
    return {"status": "ok"}


@router.get("/info")
def info(studio: StudioDep, request: Request) -> dict[str, Any]:
    """Versions, the robot profile, the library and the workspace table's state."""
    state, progress, error = studio.table_state()
    robot = request.app.state.robot
    return {
        "versions": {
            "ixi_studio": metadata.version("ixi-studio"),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "fastapi": metadata.version("fastapi"),
        },
        "profile": {"name": studio.geometry.name, "fingerprint": studio.fingerprint},
        "plant": studio.plant,
        "library": {"folder": str(studio.store.folder), "motions": len(studio.store.names())},
        "workspace_table": {"state": state, "progress": progress, "error": error or None},
        "robot": None if robot is None else robot.summary(),
        "editor_url": request.app.state.editor_url,
    }
