"""The robot profile: IXI-Play's geometry as named numpy arrays in the base frame."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from engine.errors import GeometryError
from engine.profile import Profile
from engine.rotations import place
from engine.supports import Supports

FloatArray = npt.NDArray[np.float64]

PROFILE_FORMAT = "ixi-robot/1"
N_WHEELS = 6


def _frozen(values: Any, shape: tuple[int, ...]) -> FloatArray:
    array = np.array(values, dtype=np.float64)
    assert array.shape == shape, f"expected shape {shape}, got {array.shape}"
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Geometry:
    """IXI-Play's kinematic geometry. Lengths in mm, angles in rad, base frame of DESIGN.md.

    Wheel i's crank point is P_i(θ) = wheel_centers[i] + r (cos θ · crank_dirs[i] +
    sin θ · crank_ups[i]); its rod (length link_lengths[i]) ends at ring_joints[i], fixed in the
    ring frame. Arrays are read-only; build one with `Geometry.default()` or `from_toml`.
    """

    name: str
    """Profile name, e.g. "ixi-play-reference"."""
    wheel_radius: float
    """Crank radius r in mm (the half-wheel's radius)."""
    wheel_centers: FloatArray
    """(6, 3) wheel centres B_i in the base frame, mm."""
    wheel_axes: FloatArray
    """(6, 3) unit rotation axes: positive θ turns the crank about it right-handedly."""
    crank_dirs: FloatArray
    """(6, 3) unit direction from B_i to the crank point at θ = 0 (horizontal)."""
    crank_ups: FloatArray
    """(6, 3) unit vector in the wheel plane, ⟂ crank_dirs: where the crank points at θ = π/2."""
    ring_joints: FloatArray
    """(6, 3) rod joints T_i on the ring, in the ring frame (origin at the ring's centre), mm."""
    link_lengths: FloatArray
    """(6,) rod lengths L_i, mm: |T_i − P_i(θ_i)| = L_i for every reachable pose."""
    wheel_limits: tuple[float, float]
    """Feasible wheel angle range (low, high), rad (thesis 5.1: [−π/2, π/2])."""
    supports: Supports
    """The end stops, tubes and coverings that bound the workspace, and the rod joints' limits."""

    @classmethod
    def default(cls) -> Geometry:
        """The reference IXI-Play profile shipped in `engine/robots/ixi_play.toml`."""
        text = resources.files("engine.robots").joinpath("ixi_play.toml").read_text("utf-8")
        return cls.from_dict(tomllib.loads(text))

    @classmethod
    def from_toml(cls, path: str | Path) -> Geometry:
        """Load a robot profile from a TOML file (format ``ixi-robot/1``)."""
        try:
            data = tomllib.loads(Path(path).read_text("utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise GeometryError(f"{path}: not valid TOML: {exc}") from exc
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Geometry:
        """Build the geometry from a parsed profile (the TOML's tables as nested dicts)."""
        profile = Profile(data)
        if (fmt := data.get("format")) != PROFILE_FORMAT:
            raise GeometryError(f"format must be {PROFILE_FORMAT!r}, got {fmt!r}")
        r = profile.positive("wheels.radius_mm")
        azimuths = profile.floats("wheels.axis_azimuths_deg", 3)
        height = profile.number("wheels.axis_height_mm")
        radii = profile.floats("wheels.centre_radii_mm", 2)
        for j, radius in enumerate(radii):
            if radius <= 0:
                raise GeometryError(f"wheels.centre_radii_mm[{j}] = {radius} must be > 0 mm")
        lean = profile.number("rods.radial_lean_mm")
        offset = profile.number("rods.tangential_offset_mm")
        joint_z = profile.number("rods.joint_height_mm")
        even_crank = profile.choice("wheels.even_crank", ("clockwise", "counter-clockwise"))
        wheel_limits = profile.range_deg("limits.wheel_angle_deg")

        centers, axes, dirs, ups, joints = [], [], [], [], []
        up = np.array([0.0, 0.0, 1.0])
        for azimuth_deg in azimuths:
            phi = math.radians(azimuth_deg)
            radial = np.array([math.cos(phi), math.sin(phi), 0.0])
            tangent = np.cross(up, radial)
            # tangent = ẑ × radial points counter-clockwise seen from above.
            even_side = -1.0 if even_crank == "clockwise" else 1.0
            for side, radius in zip((even_side, -even_side), radii, strict=True):
                crank = side * tangent
                centers.append(radius * radial + height * up)
                dirs.append(crank)
                ups.append(up)
                axes.append(np.cross(crank, up))
                # The ring joint, with the ring at home (ring frame = base frame there).
                joints.append((radius + lean) * radial + offset * crank + joint_z * up)
        centers_a, dirs_a, joints_a = np.array(centers), np.array(dirs), np.array(joints)
        # Home is where every crank is horizontal (θ = 0): that fixes the rod lengths.
        lengths = np.linalg.norm(joints_a - (centers_a + r * dirs_a), axis=1)
        return cls(
            name=str(data.get("name", "unnamed")),
            wheel_radius=r,
            wheel_centers=_frozen(centers_a, (N_WHEELS, 3)),
            wheel_axes=_frozen(axes, (N_WHEELS, 3)),
            crank_dirs=_frozen(dirs_a, (N_WHEELS, 3)),
            crank_ups=_frozen(ups, (N_WHEELS, 3)),
            ring_joints=_frozen(joints_a, (N_WHEELS, 3)),
            link_lengths=_frozen(lengths, (N_WHEELS,)),
            wheel_limits=wheel_limits,
            supports=Supports.from_profile(profile),
        )

    def crank_points(self, angles: FloatArray) -> FloatArray:
        """Crank points P_i(θ_i) (N, 6, 3) in the base frame for wheel angles (N, 6) in rad."""
        angles = np.asarray(angles, dtype=np.float64)
        assert angles.ndim == 2 and angles.shape[1] == N_WHEELS, angles.shape
        cos, sin = np.cos(angles)[..., None], np.sin(angles)[..., None]
        return self.wheel_centers + self.wheel_radius * (
            cos * self.crank_dirs + sin * self.crank_ups
        )

    def ring_points(self, poses: FloatArray) -> FloatArray:
        """Ring joints T_i (N, 6, 3) in the base frame for poses (N, 6) [x, y, z mm, rpy rad]."""
        poses = np.asarray(poses, dtype=np.float64)
        assert poses.ndim == 2 and poses.shape[1] == 6, poses.shape
        return place(self.ring_joints, poses)

    def fingerprint(self) -> str:
        """A stable SHA-256 (hex) of every number that defines the robot: keys caches and approvals.

        Floats are rounded to 1e-9 so that a profile re-read from its TOML hashes the same.
        """
        canon = _canonical(self)
        blob = json.dumps(canon, sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()


def _canonical(value: Any) -> Any:
    """Every number of a (nested) dataclass as rounded lists, by field name; names are skipped."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: _canonical(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name != "name"
        }
    # + 0.0 turns -0.0 into 0.0, which json would otherwise print differently.
    return (np.round(np.asarray(value, dtype=np.float64), 9) + 0.0).tolist()
