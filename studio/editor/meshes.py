"""Triangle meshes of the robot's parts from the profile's numbers: vertices mm, faces."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import Delaunay

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.uint32]


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in its own frame."""

    vertices: FloatArray
    """(V, 3) mm."""
    faces: IntArray
    """(F, 3) vertex indices, counter-clockwise seen from outside."""


def _mesh(vertices: object, faces: object) -> Mesh:
    return Mesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.uint32))


def sphere(radius: float, rings: int = 8, sectors: int = 12) -> Mesh:
    """A UV sphere about the origin: few triangles, since dozens are drawn at once."""
    vertices = [[0.0, 0.0, radius]]
    for i in range(1, rings):
        polar = math.pi * i / rings
        for j in range(sectors):
            azimuth = 2 * math.pi * j / sectors
            vertices.append(
                [
                    radius * math.sin(polar) * math.cos(azimuth),
                    radius * math.sin(polar) * math.sin(azimuth),
                    radius * math.cos(polar),
                ]
            )
    vertices.append([0.0, 0.0, -radius])
    bottom = len(vertices) - 1
    faces = []
    for j in range(sectors):
        faces.append([0, 1 + j, 1 + (j + 1) % sectors])
    for i in range(rings - 2):
        for j in range(sectors):
            a, b = 1 + i * sectors + j, 1 + i * sectors + (j + 1) % sectors
            c, d = a + sectors, b + sectors
            faces += [[a, c, d], [a, d, b]]
    last = 1 + (rings - 2) * sectors
    for j in range(sectors):
        faces.append([bottom, last + (j + 1) % sectors, last + j])
    return _mesh(vertices, faces)


def _prism(outline: FloatArray, z0: float, z1: float, cap: bool = True) -> Mesh:
    """A closed outline (P, 2), counter-clockwise, extruded from z0 to z1, with caps fanned
    from its centroid (so the outline must be star-shaped about it)."""
    p = len(outline)
    bottom = np.column_stack([outline, np.full(p, z0)])
    top = np.column_stack([outline, np.full(p, z1)])
    vertices = [*bottom, *top]
    faces = []
    for i in range(p):
        j = (i + 1) % p
        faces += [[i, j, p + j], [i, p + j, p + i]]
    if cap:
        centre = outline.mean(axis=0)
        vertices += [[*centre, z0], [*centre, z1]]
        cb, ct = 2 * p, 2 * p + 1
        for i in range(p):
            j = (i + 1) % p
            faces += [[cb, j, i], [ct, p + i, p + j]]
    return _mesh(vertices, faces)


def cylinder(radius: float, length: float, sectors: int = 12) -> Mesh:
    """A cylinder along +z from 0 to ``length``: scaled in z, it joins two points."""
    angles = np.linspace(0.0, 2 * math.pi, sectors, endpoint=False)
    outline = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return _prism(outline, 0.0, length)


def half_wheel(radius: float, thickness: float, sectors: int = 16) -> Mesh:
    """A half-disc in its local x-y plane, centred on the z axis, spanning ±90° about +x (the
    crank's direction), ``thickness`` along z: the half-wheel that the piezo motor turns."""
    angles = np.linspace(-math.pi / 2, math.pi / 2, sectors + 1)
    outline = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    # The fan cap needs a point inside the half-disc, not its chord's midpoint on the edge.
    outline = np.vstack([outline, [[0.0, 0.0]]])
    mesh = _prism(outline, -thickness / 2, thickness / 2, cap=False)
    p = len(outline)
    hub_bottom, hub_top = p - 1, 2 * p - 1
    faces = [list(f) for f in mesh.faces]
    for i in range(p - 2):
        faces += [[hub_bottom, i + 1, i], [hub_top, p + i, p + i + 1]]
    return _mesh(mesh.vertices, faces)


def plate_with_holes(
    radius: float,
    thickness: float,
    hole_centres: FloatArray,
    hole_radius: float,
    segments: int = 48,
) -> Mesh:
    """The ring: a disc of ``radius`` and ``thickness`` (about z = 0) with round holes at
    ``hole_centres`` (H, 2), triangulated by Delaunay over its boundary and inner points."""
    angles = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    unit = np.column_stack([np.cos(angles), np.sin(angles)])
    outer = radius * unit
    holes = [c + hole_radius * unit for c in np.asarray(hole_centres, dtype=np.float64)]
    # Inner points keep the triangles small enough that none spans a hole's edge.
    step = radius / 8
    grid = np.mgrid[-radius:radius:step, -radius:radius:step].reshape(2, -1).T
    keep = np.linalg.norm(grid, axis=1) < radius - step / 2
    for c in hole_centres:
        keep &= np.linalg.norm(grid - c, axis=1) > hole_radius + step / 2
    points = np.vstack([outer, *holes, grid[keep]])
    triangles = Delaunay(points).simplices
    centroids = points[triangles].mean(axis=1)
    inside = np.linalg.norm(centroids, axis=1) < radius
    for c in hole_centres:
        inside &= np.linalg.norm(centroids - c, axis=1) > hole_radius
    triangles = triangles[inside]
    # Orient every triangle counter-clockwise seen from above.
    a, b, c2 = (points[triangles[:, i]] for i in range(3))
    cross = (b - a)[:, 0] * (c2 - a)[:, 1] - (b - a)[:, 1] * (c2 - a)[:, 0]
    triangles[cross < 0] = triangles[cross < 0][:, ::-1]
    n = len(points)
    h = thickness / 2
    vertices = np.vstack(
        [np.column_stack([points, np.full(n, h)]), np.column_stack([points, np.full(n, -h)])]
    )
    faces = [triangles, triangles[:, ::-1] + n]
    # Side walls along the outer edge (facing out) and each hole's edge (facing in).
    for start, outward in [(0, True)] + [(segments * (i + 1), False) for i in range(len(holes))]:
        i = np.arange(segments) + start
        j = (np.arange(segments) + 1) % segments + start
        quad = np.column_stack([i, j, j + n]), np.column_stack([i, j + n, i + n])
        walls = np.vstack(quad)
        faces.append(walls[:, ::-1] if outward else walls)
    return _mesh(vertices, np.vstack(faces))


def dome(radius: float, height: float, rings: int = 8, sectors: int = 24) -> Mesh:
    """An open half-ellipsoid over the z = 0 plane: the head's shell, seen through."""
    vertices, faces = [[0.0, 0.0, height]], []
    for i in range(1, rings + 1):
        polar = 0.5 * math.pi * i / rings
        for j in range(sectors):
            azimuth = 2 * math.pi * j / sectors
            vertices.append(
                [
                    radius * math.sin(polar) * math.cos(azimuth),
                    radius * math.sin(polar) * math.sin(azimuth),
                    height * math.cos(polar),
                ]
            )
    for j in range(sectors):
        faces.append([0, 1 + j, 1 + (j + 1) % sectors])
    for i in range(rings - 1):
        for j in range(sectors):
            a, b = 1 + i * sectors + j, 1 + i * sectors + (j + 1) % sectors
            faces += [[a, a + sectors, b + sectors], [a, b + sectors, b]]
    return _mesh(vertices, faces)
