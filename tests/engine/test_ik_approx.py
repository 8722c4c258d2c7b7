"""The thesis's polynomial IK (eq. 4.6): both fits, the 4.4 validation, and the C export."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from engine import Geometry, KinematicsError, angles_for_joints, ik_approx, inverse
from engine.ik_export import c_header
from tests.poses import reachable_box_poses


@pytest.fixture(scope="module")
def fits(geometry: Geometry) -> dict[str, ik_approx.IKApprox]:
    return {m: ik_approx.fit(geometry, m) for m in ("two-stage", "direct")}


def _grid_exact(geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    grid = ik_approx.fit_grid()
    home = geometry.ring_points(np.zeros((1, 6)))[0]
    joints = home + grid[:, None, :]
    exact = angles_for_joints(geometry, joints)
    return joints, exact.angles, exact.reachable


def test_fit_grid_is_the_thesis_grid() -> None:
    grid = ik_approx.fit_grid()
    assert grid.shape == (15**3, 3)
    assert grid[:, 0].min() == -8 and grid[:, 0].max() == 8
    assert grid[:, 2].min() == -12 and grid[:, 2].max() == 12
    assert len(np.unique(grid[:, 2])) == 15


def test_the_model_is_equation_4_6(fits: dict[str, ik_approx.IKApprox]) -> None:
    # Evaluate (4.6) literally, term by term in the thesis's order, and compare.
    approx = fits["two-stage"]
    rng = np.random.default_rng(0)
    offsets = rng.uniform(-8, 8, (50, 6, 3))
    ours = approx.angles_from_joints(approx.joint_home + offsets)
    for wheel in range(6):
        p = np.r_[0.0, approx.coefficients[wheel]]  # p[1] .. p[30] as in the thesis
        x, y, z = offsets[:, wheel, 0], offsets[:, wheel, 1], offsets[:, wheel, 2]
        P00 = p[1] * z**4 + p[2] * z**3 + p[3] * z**2 + p[4] * z + p[5]
        P10 = p[6] * z**4 + p[7] * z**3 + p[8] * z**2 + p[9] * z + p[10]
        P01 = p[11] * z**4 + p[12] * z**3 + p[13] * z**2 + p[14] * z + p[15]
        P20 = p[16] * z**4 + p[17] * z**3 + p[18] * z**2 + p[19] * z + p[20]
        P11 = p[21] * z**4 + p[22] * z**3 + p[23] * z**2 + p[24] * z + p[25]
        P02 = p[26] * z**4 + p[27] * z**3 + p[28] * z**2 + p[29] * z + p[30]
        theta = P00 + P10 * x + P01 * y + P11 * x * y + P20 * x**2 + P02 * y**2
        np.testing.assert_allclose(ours[:, wheel], theta, rtol=1e-12, atol=1e-12)


def test_direct_fit_is_the_least_squares_optimum_on_its_poses(
    geometry: Geometry, fits: dict[str, ik_approx.IKApprox]
) -> None:
    # The direct fit minimises the squared angle error over the joints of its feasible poses:
    # no other coefficients, the two-stage fit's included, do better there.
    poses = ik_approx.validation_poses(
        geometry, ik_approx.DIRECT_FIT_POSES, ik_approx.DIRECT_FIT_SEED, "feasible"
    )
    joints = geometry.ring_points(poses)
    exact = angles_for_joints(geometry, joints)
    assert exact.reachable.all()
    sse = {
        m: ((a.angles_from_joints(joints) - exact.angles) ** 2).sum(axis=0) for m, a in fits.items()
    }
    assert np.all(sse["direct"] <= sse["two-stage"])
    nudged = fits["direct"].coefficients + np.random.default_rng(0).normal(0, 1e-9, (6, 30))
    moved = ik_approx.IKApprox(
        nudged,
        *[
            getattr(fits["direct"], f)
            for f in ("joint_home", "ring_joints", "method", "fingerprint")
        ],
    )
    assert np.all(
        ((moved.angles_from_joints(joints) - exact.angles) ** 2).sum(axis=0)
        >= sse["direct"] * (1 - 1e-12)
    )


def test_two_stage_fit_uses_the_thesis_grid(
    geometry: Geometry, fits: dict[str, ik_approx.IKApprox]
) -> None:
    # Its planes are the 15 z-levels of the grid: on the reachable grid points it follows the
    # exact IK closely near home, where θ is gentle.
    joints, exact, reachable = _grid_exact(geometry)
    near = np.all(np.abs(joints - joints[len(joints) // 2]) <= [1.2, 1.2, 1.8], axis=(1, 2))
    assert reachable[near].all()
    error = np.abs(fits["two-stage"].angles_from_joints(joints[near]) - exact[near])
    assert error.max() < 0.05


def test_both_fits_recover_a_polynomial_of_the_model_exactly() -> None:
    # Data that lies in the span of (4.6) is fitted exactly by both procedures.
    grid = ik_approx.fit_grid()
    x, y, z = grid.T
    truth = np.random.default_rng(2).normal(size=30) * 10.0 ** -np.tile(np.arange(4, -1, -1), 6)
    theta = ik_approx._features(x, y, z) @ truth
    np.testing.assert_allclose(
        ik_approx._fit_two_stage(x, y, z, theta, wheel=0), truth, rtol=1e-6, atol=1e-12
    )
    direct = np.linalg.lstsq(ik_approx._features(x, y, z), theta, rcond=None)[0]
    np.testing.assert_allclose(direct, truth, rtol=1e-6, atol=1e-12)


def test_poses_and_joints_agree(geometry: Geometry, fits: dict[str, ik_approx.IKApprox]) -> None:
    poses = reachable_box_poses(geometry, 100, seed=1)
    approx = fits["direct"]
    np.testing.assert_allclose(
        approx.angles(poses), approx.angles_from_joints(geometry.ring_points(poses)), atol=1e-13
    )
    assert approx.fingerprint == geometry.fingerprint()


def test_validation_follows_section_4_4(
    geometry: Geometry, fits: dict[str, ik_approx.IKApprox]
) -> None:
    poses = ik_approx.validation_poses(geometry, 300, seed=3)
    assert poses.shape == (300, 6)
    assert inverse(geometry, poses).reachable.all()
    assert np.all(np.abs(poses) <= [8, 8, 12, np.pi / 4, np.pi / 4, np.pi / 4])
    report = ik_approx.validate(geometry, fits["direct"], poses)
    evaluated = ~np.isnan(report.position_error_mm)
    assert evaluated.sum() + report.out_of_range + report.unconverged == 300

    # The exact IK's own angles would land exactly: validate it against itself as a control.
    class Exact:
        method = "exact"

        def angles(self, p: np.ndarray) -> np.ndarray:
            return inverse(geometry, p).angles

    control = ik_approx.validate(geometry, Exact(), poses)  # type: ignore[arg-type]
    assert control.out_of_range == 0
    assert np.nanmax(control.position_error_mm) < 1e-9
    assert np.nanmax(control.rotation_error_deg) < 1e-6
    p50_position, p50_rotation = report.percentile(50)
    assert 0 < p50_position < 5 and 0 < p50_rotation < 5


def test_unknown_method_is_refused(geometry: Geometry) -> None:
    with pytest.raises(
        KinematicsError, match="method must be 'two-stage' or 'direct', got 'magic'"
    ):
        ik_approx.fit(geometry, "magic")  # type: ignore[arg-type]


_C_MAIN = r"""
#include <stdio.h>
#include "ixi_ik.h"

int main(void)
{
    double p[6], a[6];
    while (scanf("%lf %lf %lf %lf %lf %lf", p, p + 1, p + 2, p + 3, p + 4, p + 5) == 6) {
        ixi_ik_approx(p, a);
        printf("%.17g %.17g %.17g %.17g %.17g %.17g\n", a[0], a[1], a[2], a[3], a[4], a[5]);
    }
    return 0;
}
"""


def test_c_header_compiles_and_agrees_with_python(
    tmp_path: Path, geometry: Geometry, fits: dict[str, ik_approx.IKApprox]
) -> None:
    approx = fits["two-stage"]
    (tmp_path / "ixi_ik.h").write_text(c_header(approx), encoding="utf-8")
    (tmp_path / "main.c").write_text(_C_MAIN, encoding="utf-8")
    # The machine's C compiler is part of the test: the firmware header must build (-Werror).
    exe = tmp_path / "ik"
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-o",
            str(exe),
            str(tmp_path / "main.c"),
            "-lm",
        ],
        check=True,
    )
    poses = reachable_box_poses(geometry, 1000, seed=9)
    stdin = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in poses)
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout
    c_angles = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
    assert c_angles.shape == (1000, 6)
    np.testing.assert_allclose(c_angles, approx.angles(poses), atol=1e-6, rtol=0)
    assert np.abs(c_angles - approx.angles(poses)).max() < 1e-12  # in fact bit-close
