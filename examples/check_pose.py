"""Check a pose against the robot's workspace, and say why it fails.

Shows `engine.check` (the six workspace tests on N poses: feasible or not, which tests fail,
the margin of each) and `engine.explain` (every part of the robot that is at fault at one
pose, in words). docs/workspace.md describes the tests.

Run it from the repository root::

    python examples/check_pose.py                      # 9 mm to the right: too far
    python examples/check_pose.py 0 0 0 0 0 20         # x y z mm, roll pitch yaw deg

The exit status is 0 where the pose is feasible, 1 where it is not.
"""

from __future__ import annotations

import argparse

import numpy as np

from engine import Geometry, check, explain


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("x_mm", type=float, nargs="?", default=9.0)
    parser.add_argument("y_mm", type=float, nargs="?", default=0.0)
    parser.add_argument("z_mm", type=float, nargs="?", default=0.0)
    parser.add_argument("roll_deg", type=float, nargs="?", default=0.0)
    parser.add_argument("pitch_deg", type=float, nargs="?", default=0.0)
    parser.add_argument("yaw_deg", type=float, nargs="?", default=0.0)
    args = parser.parse_args(argv)

    geometry = Geometry.default()
    rotation_rad = np.radians([args.roll_deg, args.pitch_deg, args.yaw_deg])
    pose = np.array([args.x_mm, args.y_mm, args.z_mm, *rotation_rad])

    result = check(geometry, pose.reshape(1, 6))  # check takes (N, 6): here N = 1
    margin_mm = float(result.margin[0])
    if result.feasible[0]:
        print(f"feasible: every test passes, {margin_mm:.3f} mm from the nearest limit")
        return 0
    names = ", ".join(test.name or "" for test in result.failed_tests(0))
    print(f"infeasible: fails {names}, {-margin_mm:.3f} mm past the nearest limit")
    for finding in explain(geometry, pose):
        print(f"  {finding.test.name}: {finding.text}")
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
