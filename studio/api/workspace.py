"""The workspace table over HTTP: its summary and the slices of the thesis's figure 5.5."""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request

from engine.workspace_table import THESIS_GRID, WorkspaceTable
from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute
from studio.service import Studio
from studio.workspace_report import report

router = APIRouter(prefix="/api/workspace", tags=["workspace"], route_class=JSONRoute)

_ROT_LIMIT_DEG = math.degrees(THESIS_GRID.highs[3])
_POS_LIMITS_MM = THESIS_GRID.highs[:3]


def _table(studio: Studio) -> WorkspaceTable:
    """The thesis-grid table, or 503 (with the build under way) while it is not ready."""
    studio.ensure_table()
    table = studio.table()
    if table is None:
        state, progress, error = studio.table_state()
        why = f": {error}" if error else ""
        raise HTTPException(
            503,
            f"the workspace table is {state} ({100 * progress:.0f} %){why}; try again shortly",
            headers={"Retry-After": "5"},
        )
    return table


@router.get("")
def summary(studio: StudioDep, request: Request) -> dict[str, Any]:
    """The workspace report: feasible count and share, counts per test, travel, rotations."""
    table = _table(studio)
    cached = getattr(request.app.state, "workspace_report", None)
    if cached is None:
        cached = report(studio.geometry, table).to_json()
        request.app.state.workspace_report = cached
    return dict(cached)


Degrees = Annotated[float, Query(ge=-_ROT_LIMIT_DEG, le=_ROT_LIMIT_DEG)]


@router.get("/positions")
def positions(studio: StudioDep, roll: Degrees = 0.0, pitch: Degrees = 0.0,
              yaw: Degrees = 0.0) -> dict[str, Any]:  # fmt: skip
    """Reachable ring-centre positions (mm) at the grid orientation nearest roll, pitch, yaw
    (degrees): figure 5.5a."""
    table = _table(studio)
    rpy = np.radians([roll, pitch, yaw])
    points = table.slice_positions(rpy)
    return {"rotation_deg": [roll, pitch, yaw], "count": int(points.shape[0]),
            "positions_mm": points.round(6).tolist()}  # fmt: skip


@router.get("/rotations")
def rotations(
    studio: StudioDep,
    x: Annotated[float, Query(ge=-_POS_LIMITS_MM[0], le=_POS_LIMITS_MM[0])] = 0.0,
    y: Annotated[float, Query(ge=-_POS_LIMITS_MM[1], le=_POS_LIMITS_MM[1])] = 0.0,
    z: Annotated[float, Query(ge=-_POS_LIMITS_MM[2], le=_POS_LIMITS_MM[2])] = 0.0,
) -> dict[str, Any]:
    """Feasible orientations (roll, pitch, yaw in degrees, and the ring's normal) at the grid
    position nearest x, y, z (mm): figure 5.5b."""
    table = _table(studio)
    found = table.slice_rotations(np.array([x, y, z]))
    return {"position_mm": [x, y, z], "count": int(found.rpy.shape[0]),
            "rotations_deg": np.degrees(found.rpy).round(6).tolist(),
            "normals": found.normals.round(6).tolist()}  # fmt: skip
