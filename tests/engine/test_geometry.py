"""The reference profile: its arrays, the thesis facts it must show, loading and fingerprints."""

from __future__ import annotations

import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from engine import Geometry, GeometryError, inverse, jacobian


def _profile_text() -> str:
    return resources.files("engine.robots").joinpath("ixi_play.toml").read_text("utf-8")


def _profile() -> dict[str, Any]:
    return tomllib.loads(_profile_text())


def test_arrays_have_documented_shapes_and_units(geometry: Geometry) -> None:
    for name in ("wheel_centers", "wheel_axes", "crank_dirs", "crank_ups", "ring_joints"):
        assert getattr(geometry, name).shape == (6, 3), name
    assert geometry.link_lengths.shape == (6,)
    for name in ("wheel_axes", "crank_dirs", "crank_ups"):
        np.testing.assert_allclose(np.linalg.norm(getattr(geometry, name), axis=1), 1.0, atol=1e-15)
    # The crank turns in the wheel plane: c ⟂ u, both ⟂ the axis, and positive θ is right-handed.
    np.testing.assert_allclose(
        np.sum(geometry.crank_dirs * geometry.crank_ups, axis=1), 0, atol=1e-15
    )
    np.testing.assert_allclose(
        np.cross(geometry.crank_dirs, geometry.crank_ups), geometry.wheel_axes, atol=1e-15
    )


def test_arrays_are_read_only(geometry: Geometry) -> None:
    with pytest.raises(ValueError, match="read-only"):
        geometry.wheel_centers[0, 0] = 1.0


def test_wheel_radius_is_the_thesis_value(geometry: Geometry) -> None:
    # Thesis 2.3: circumference 20π = 62.83 mm.
    assert geometry.wheel_radius == 10.0
    assert 2 * math.pi * geometry.wheel_radius == pytest.approx(62.83, abs=0.005)


def test_two_wheels_on_each_horizontal_radial_axis(geometry: Geometry) -> None:
    for pair, azimuth_deg in enumerate((30.0, 150.0, 270.0)):
        radial = np.array(
            [math.cos(math.radians(azimuth_deg)), math.sin(math.radians(azimuth_deg)), 0.0]
        )
        for wheel in (2 * pair, 2 * pair + 1):
            centre = geometry.wheel_centers[wheel]
            # Horizontal axis through the z axis: the centre lies on the radial line, the
            # rotation axis is that line's direction.
            np.testing.assert_allclose(
                centre[0] * radial[1] - centre[1] * radial[0], 0.0, atol=1e-12
            )
            assert centre[:2] @ radial[:2] > 0
            np.testing.assert_allclose(np.abs(geometry.wheel_axes[wheel] @ radial), 1.0, atol=1e-15)
            assert geometry.wheel_axes[wheel][2] == 0.0
        assert geometry.wheel_centers[2 * pair, 2] == geometry.wheel_centers[2 * pair + 1, 2]
    # Wheels 4 and 5 sit on the −y axis (thesis 4.2).
    np.testing.assert_allclose(geometry.wheel_centers[4:, 0], 0.0, atol=1e-12)
    assert np.all(geometry.wheel_centers[4:, 1] < 0)


def test_cranks_are_horizontal_at_home(geometry: Geometry) -> None:
    np.testing.assert_allclose(geometry.crank_dirs[:, 2], 0.0, atol=1e-15)
    home = inverse(geometry, np.zeros((1, 6)))
    assert home.reachable.all()
    np.testing.assert_allclose(home.angles, 0.0, atol=1e-14)


def test_vertical_sensitivity_at_home_is_one_over_r(geometry: Geometry) -> None:
    # With the crank horizontal its end moves straight up: dθ/dz = 1/r for every wheel...
    J = jacobian(geometry, np.zeros((1, 6)))[0]
    np.testing.assert_allclose(J[:, 2], 1 / geometry.wheel_radius, rtol=1e-12)
    # ...so 3 mm up moves the wheels by 0.2–0.4 rad, as in the thesis's example (4.9).
    up = inverse(geometry, np.array([[0, 0, 3.0, 0, 0, 0]])).angles[0]
    assert np.all((up > 0.2) & (up < 0.4))


def test_rods_are_inclined_not_vertical(geometry: Geometry) -> None:
    rods = geometry.ring_joints - geometry.crank_points(np.zeros((1, 6)))[0]
    tilt_deg = np.degrees(np.arccos(rods[:, 2] / np.linalg.norm(rods, axis=1)))
    assert np.all((tilt_deg > 5) & (tilt_deg < 40))
    # Inclined rods constrain all six directions at home: the Jacobian is well conditioned.
    ring_radius_mm = np.linalg.norm(geometry.ring_joints[:, :2], axis=1).mean()
    J = jacobian(geometry, np.zeros((1, 6)))[0] * np.r_[1, 1, 1, 3 * [1 / ring_radius_mm]]
    assert np.linalg.cond(J) < 10


def test_platform_is_head_sized(geometry: Geometry) -> None:
    ring_radius_mm = np.linalg.norm(geometry.ring_joints[:, :2], axis=1)
    assert np.all((ring_radius_mm > 10) & (ring_radius_mm < 50))
    assert np.all(geometry.ring_joints[:, 2] == 0.0)


def test_reach_at_zero_rotation_covers_8_mm_in_x_and_y(geometry: Geometry) -> None:
    # The support tubes (workspace issue) stop the ring 8 mm from home in any horizontal
    # direction; the mechanism reaches the whole ±8 mm square at z = 0 and that disc for
    # |z| ≤ 6 mm, so that the supports, not the mechanism, bound the workspace there.
    xy = np.linspace(-8, 8, 33)
    X, Y = np.meshgrid(xy, xy)
    square = np.zeros((X.size, 6))
    square[:, 0], square[:, 1] = X.ravel(), Y.ravel()
    assert inverse(geometry, square).reachable.all()
    disc = square[np.hypot(square[:, 0], square[:, 1]) <= 8.0]
    for z_mm in np.linspace(-6, 6, 13):
        disc[:, 2] = z_mm
        assert inverse(geometry, disc).reachable.all(), z_mm


def test_reach_in_z_is_what_a_10_mm_crank_allows(geometry: Geometry) -> None:
    z = np.linspace(-12, 12, 2401)
    poses = np.zeros((z.size, 6))
    poses[:, 2] = z
    reach = z[inverse(geometry, poses).reachable.all(axis=1)]
    low, high = reach.min(), reach.max()
    # Contiguous, 20 mm long (the crank's end rises and falls 10 mm), and about home.
    assert reach.size == round((high - low) / 0.01) + 1
    assert high - low == pytest.approx(20.0, abs=0.05)
    assert -9.6 < low < -9.2 and 10.4 < high < 10.8


def test_the_profile_documents_every_value() -> None:
    # Every assignment in the TOML is preceded by a comment naming a thesis fact or a design choice.
    lines = _profile_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(r"^[a-z_]+\s*=", line) and not line.startswith(("format", "name")):
            block: list[str] = []
            j = i - 1
            while j >= 0 and lines[j].startswith("#"):
                block.insert(0, lines[j])
                j -= 1
            text = " ".join(block)
            assert re.search(r"Thesis fact \(\d\.\d\)|Design choice|Convention", text), line


def test_from_toml_reads_the_same_robot(tmp_path: Path, geometry: Geometry) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(_profile_text(), encoding="utf-8")
    again = Geometry.from_toml(path)
    assert again.fingerprint() == geometry.fingerprint()
    np.testing.assert_array_equal(again.ring_joints, geometry.ring_joints)


def test_fingerprint_is_stable_and_sensitive(geometry: Geometry) -> None:
    assert re.fullmatch(r"[0-9a-f]{64}", geometry.fingerprint())
    assert Geometry.default().fingerprint() == geometry.fingerprint()
    data = _profile()
    data["rods"]["radial_lean_mm"] += 0.001
    assert Geometry.from_dict(data).fingerprint() != geometry.fingerprint()
    renamed = _profile()
    renamed["name"] = "my-robot"
    assert Geometry.from_dict(renamed).fingerprint() == geometry.fingerprint()


def test_crank_and_ring_points(geometry: Geometry) -> None:
    angles = np.array([[0.0, 0.5, -0.5, np.pi / 2, -np.pi / 2, 0.1]])
    P = geometry.crank_points(angles)
    assert P.shape == (1, 6, 3)
    np.testing.assert_allclose(
        np.linalg.norm(P[0] - geometry.wheel_centers, axis=1), 10.0, rtol=1e-15
    )
    np.testing.assert_allclose(P[0, 3], geometry.wheel_centers[3] + 10.0 * geometry.crank_ups[3])
    T = geometry.ring_points(np.array([[1.0, 2.0, 3.0, 0, 0, np.pi / 2]]))
    expected = geometry.ring_joints[:, [1, 0, 2]] * np.array([-1, 1, 1]) + [1.0, 2.0, 3.0]
    np.testing.assert_allclose(T[0], expected, atol=1e-12)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["wheels"].pop("radius_mm"),
            "wheels.radius_mm is missing from the robot profile",
        ),
        (
            lambda d: d["wheels"].__setitem__("radius_mm", -1.0),
            "wheels.radius_mm = -1.0 must be > 0",
        ),
        (
            lambda d: d["wheels"].__setitem__("radius_mm", "10"),
            "wheels.radius_mm = '10' must be a finite number",
        ),
        (
            lambda d: d["wheels"].__setitem__("centre_radii_mm", [12.0]),
            "wheels.centre_radii_mm = [12.0] must be a list of 2 numbers",
        ),
        (
            lambda d: d["wheels"].__setitem__("centre_radii_mm", [0.0, 17.0]),
            "wheels.centre_radii_mm[0] = 0.0 must be > 0 mm",
        ),
        (
            lambda d: d["wheels"].__setitem__("even_crank", "left"),
            "wheels.even_crank = 'left' must be one of clockwise, counter-clockwise",
        ),
        (
            lambda d: d["limits"].__setitem__("wheel_angle_deg", [90.0, -90.0]),
            "limits.wheel_angle_deg = [90.0, -90.0] must be increasing within [-180, 180]",
        ),
        (
            lambda d: d.__setitem__("format", "ixi-robot/9"),
            "format must be 'ixi-robot/1', got 'ixi-robot/9'",
        ),
    ],
)
def test_bad_profiles_name_the_field(edit: Any, message: str) -> None:
    data = _profile()
    edit(data)
    with pytest.raises(GeometryError) as info:
        Geometry.from_dict(data)
    assert str(info.value) == message


def test_bad_toml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("[wheels\nradius_mm = 1", encoding="utf-8")
    with pytest.raises(GeometryError, match=r"broken\.toml: not valid TOML"):
        Geometry.from_toml(path)
