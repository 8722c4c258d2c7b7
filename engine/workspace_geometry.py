"""The workspace kernel's view of a robot: each ring joint's frame, and the kernel's arrays of a
`Geometry`, built once per geometry object (`engine.workspace` and `engine.workspace_pull`)."""

from __future__ import annotations

import weakref

import numpy as np
import numpy.typing as npt

from engine import workspace_kernel
from engine.geometry import N_WHEELS, Geometry
from engine.workspace_specs import TRANSMISSION_LIMIT

FloatArray = npt.NDArray[np.float64]

KERNEL_GEOMETRIES: dict[int, tuple[weakref.ref[Geometry], workspace_kernel.KernelGeometry]] = {}


def kernel_geometry(geometry: Geometry) -> workspace_kernel.KernelGeometry:
    """The kernel's arrays of ``geometry``, built once per `Geometry` object: the editor checks
    a few hundred poses per drag event, and building them costs as much as checking those."""
    key = id(geometry)
    entry = KERNEL_GEOMETRIES.get(key)
    if entry is not None and entry[0]() is geometry:
        return entry[1]
    built = workspace_kernel.KernelGeometry.of(geometry, joint_frames(geometry), TRANSMISSION_LIMIT)
    KERNEL_GEOMETRIES[key] = (
        weakref.ref(geometry, lambda _: KERNEL_GEOMETRIES.pop(key, None)),
        built,
    )
    return built


def joint_frames(g: Geometry) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each ring joint's frame (W0, C, A), three (6, 3) unit-vector arrays in the ring frame.

    W0 is the rod's direction at home, from the ring joint down to the crank. A is the
    rotational joint's axis: horizontal and square to the plane in which the rod leans, so that
    the ring-angle α swings the rod in that plane; C = W0 × A completes the frame. The flexible
    hinge bends the rod out of that plane by the flex-angle β:
    w = cos β (cos α W0 + sin α C) + sin β A (thesis figure 5.4a).
    """
    w0 = g.crank_points(np.zeros((1, N_WHEELS)))[0] - g.ring_joints
    w0 /= np.linalg.norm(w0, axis=1, keepdims=True)
    axis = np.cross(np.array([0.0, 0.0, 1.0]), w0)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return w0, np.cross(w0, axis), axis
