"""The support structure of thesis 2.2 and the rod joints' limits, from the robot profile."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.errors import GeometryError
from engine.profile import Profile

FloatArray = npt.NDArray[np.float64]
N_TUBES = 3


def _frozen(values: object) -> FloatArray:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Supports:
    """End stops, tubes and axis coverings (thesis 2.2, 5.1). mm and rad; frames as named.

    The ring is a plate of `ring_thickness` with three round holes; a vertical support tube
    passes through each. The holes' top and bottom edges are the parts of the ring that meet
    the supports first (thesis 5.1): the bottom edges come down onto the bottom support's flat
    top face, the top edges rise against the top stop's flat underside, and the tubes keep the
    edges from sliding or turning too far sideways.
    """

    ring_thickness: float
    """Thickness of the ring plate, mm: the hole edges lie at ±thickness/2 from its mid-plane."""
    hole_centers: FloatArray
    """(3, 3) centres of the three holes in the ring frame (in the mid-plane), mm."""
    hole_radius: float
    """Radius of each hole, mm."""
    tube_centers: FloatArray
    """(3, 2) x, y of the three vertical support tubes' axes in the base frame, mm."""
    tube_radius: float
    """Outer radius of each support tube, mm."""
    bottom_z: float
    """Height of the bottom support's top face in the base frame, mm."""
    top_z: float
    """Height of the top stop's underside in the base frame, mm."""
    covering_segments: FloatArray
    """(3, 2, 3) ends of the plastic covering on each wheel axis (pair k covers wheels 2k and
    2k + 1), base frame, mm: a cylinder of `covering_radius` around that segment."""
    covering_radius: float
    """Radius of the axis coverings, mm."""
    rod_radius: float
    """Radius of the rods, mm."""
    flex_limits: tuple[float, float]
    """Range of the flex-angle of each rod at the ring (thesis 5.1: [−π/4, π/4]), rad."""
    ring_angle_limits: tuple[float, float]
    """Range of the ring-angle of each rod at the ring (thesis 5.1: [−π/2, π/2]), rad."""

    @classmethod
    def from_profile(cls, profile: Profile) -> Supports:
        """Read the [ring], [supports] and [limits] tables of a robot profile."""
        thickness = profile.positive("ring.thickness_mm")
        azimuths = profile.floats("ring.hole_azimuths_deg", N_TUBES)
        hole_at = profile.positive("ring.hole_centre_radius_mm")
        hole_radius = profile.positive("ring.hole_radius_mm")
        tube_radius = profile.positive("supports.tube_radius_mm")
        if tube_radius >= hole_radius:
            raise GeometryError(
                f"supports.tube_radius_mm = {tube_radius} must be < ring.hole_radius_mm = "
                f"{hole_radius}"
            )
        bottom = profile.number("supports.bottom_face_z_mm")
        top = profile.number("supports.top_stop_z_mm")
        if not bottom + thickness / 2 < 0.0 < top - thickness / 2:
            raise GeometryError(
                f"supports.bottom_face_z_mm = {bottom} and supports.top_stop_z_mm = {top} must "
                f"leave room for the ring at home (its hole edges at ±{thickness / 2} mm)"
            )
        covering_radius = profile.positive("supports.covering_radius_mm")
        span = profile.floats("supports.covering_span_mm", 2)
        if not 0.0 <= span[0] < span[1]:
            raise GeometryError(
                f"supports.covering_span_mm = {span} must be increasing distances from the z axis"
            )
        axis_height = profile.number("wheels.axis_height_mm")
        axis_azimuths = profile.floats("wheels.axis_azimuths_deg", 3)
        centers, tubes, coverings = [], [], []
        for azimuth_deg in azimuths:
            phi = math.radians(azimuth_deg)
            radial = np.array([math.cos(phi), math.sin(phi), 0.0])
            centers.append(hole_at * radial)
            tubes.append(hole_at * radial[:2])  # concentric with its hole at home
        for azimuth_deg in axis_azimuths:
            phi = math.radians(azimuth_deg)
            radial = np.array([math.cos(phi), math.sin(phi), 0.0])
            base = np.array([0.0, 0.0, axis_height])
            coverings.append([base + span[0] * radial, base + span[1] * radial])
        return cls(
            ring_thickness=thickness,
            hole_centers=_frozen(centers),
            hole_radius=hole_radius,
            tube_centers=_frozen(tubes),
            tube_radius=tube_radius,
            bottom_z=bottom,
            top_z=top,
            covering_segments=_frozen(coverings),
            covering_radius=covering_radius,
            rod_radius=profile.positive("supports.rod_radius_mm"),
            flex_limits=profile.range_deg("limits.flex_angle_deg", -90.0, 90.0),
            ring_angle_limits=profile.range_deg("limits.ring_angle_deg", -180.0, 180.0),
        )
