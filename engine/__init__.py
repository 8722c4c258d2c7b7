"""IXI Motion Studio's engine: pure computation on numpy arrays, no IO."""

from engine.errors import GeometryError, IxiError, KinematicsError
from engine.geometry import Geometry
from engine.kinematics import FKResult, IKResult, angles_for_joints, forward, inverse, jacobian
from engine.workspace import Check, Test, check
from engine.workspace_table import FINE_GRID, THESIS_GRID, Grid, WorkspaceError, WorkspaceTable

__all__ = [
    "FINE_GRID",
    "THESIS_GRID",
    "Check",
    "FKResult",
    "Geometry",
    "GeometryError",
    "Grid",
    "IKResult",
    "IxiError",
    "KinematicsError",
    "Test",
    "WorkspaceError",
    "WorkspaceTable",
    "angles_for_joints",
    "check",
    "forward",
    "inverse",
    "jacobian",
]
