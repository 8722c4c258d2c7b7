"""Inverse kinematics of one pose, and forward kinematics back to it.

Shows `engine.inverse` (pose → the six wheel angles) and `engine.forward` (wheel angles →
pose), and how far the round trip lands from where it started.

Run it from the repository root::

    python examples/ik_fk.py
    python examples/ik_fk.py 1.0 -2.0 3.0 5 -5 10   # x y z mm, roll pitch yaw deg
"""

from __future__ import annotations

import argparse

import numpy as np

from engine import Geometry, forward, inverse


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("x_mm", type=float, nargs="?", default=3.0)
    parser.add_argument("y_mm", type=float, nargs="?", default=3.0)
    parser.add_argument("z_mm", type=float, nargs="?", default=3.0)
    parser.add_argument("roll_deg", type=float, nargs="?", default=5.0)
    parser.add_argument("pitch_deg", type=float, nargs="?", default=5.0)
    parser.add_argument("yaw_deg", type=float, nargs="?", default=5.0)
    args = parser.parse_args(argv)

    geometry = Geometry.default()  # the reference robot, engine/robots/ixi_play.toml
    # Poses are rows [x, y, z mm, roll, pitch, yaw rad]; every function takes N of them.
    rotation_rad = np.radians([args.roll_deg, args.pitch_deg, args.yaw_deg])
    pose = np.array([[args.x_mm, args.y_mm, args.z_mm, *rotation_rad]])

    ik = inverse(geometry, pose)
    if not ik.reachable.all():
        print("unreachable: no wheel angles for this pose (see examples/check_pose.py)")
        return 1
    wheel_angles_rad = ik.angles[0]
    print("wheel angles (deg):", " ".join(f"{a:8.3f}" for a in np.degrees(wheel_angles_rad)))

    fk = forward(geometry, ik.angles)
    back = fk.poses[0]
    position_error_mm = float(np.linalg.norm(back[:3] - pose[0, :3]))
    rotation_error_rad = float(np.abs(back[3:] - pose[0, 3:]).max())
    print(f"forward kinematics converged: {bool(fk.converged[0])} ({fk.iterations} Newton steps)")
    print(f"round-trip position error: {position_error_mm:.3e} mm")
    print(f"round-trip rotation error: {rotation_error_rad:.3e} rad")
    return 0 if fk.converged[0] else 1


if __name__ == "__main__":
    raise SystemExit(main())
