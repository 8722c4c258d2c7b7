"""IXI Motion Studio's engine: pure computation on numpy arrays, no IO."""

from engine.errors import GeometryError, IxiError, KinematicsError
from engine.geometry import Geometry
from engine.kinematics import FKResult, IKResult, angles_for_joints, forward, inverse, jacobian

__all__ = [
    "FKResult",
    "Geometry",
    "GeometryError",
    "IKResult",
    "IxiError",
    "KinematicsError",
    "angles_for_joints",
    "forward",
    "inverse",
    "jacobian",
]
