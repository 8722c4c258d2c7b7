"""Write a motion in Python, review it, and plot the review.

Shows `engine.Motion.create` (keyframe times in s, poses as rows [x, y, z mm, roll, pitch,
yaw rad] and one interpolation per keyframe), `engine.review` (every 500 Hz sample checked
against the workspace, the six wheel loops simulated) and `studio.review_plots.plot_review`
(wheel angles, duty, tracking error and feasibility over time, as a PNG).

Run it from the repository root::

    python examples/write_and_review.py            # the PNG goes to a temporary folder
    python examples/write_and_review.py plots/     # ... or to plots/nod-and-turn.png
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from engine import Motion, review
from studio.review_plots import plot_review  # draws with matplotlib's Agg backend: files only


def nod_and_turn() -> Motion:
    """A nod up, a turn to the left and back home, 3 s, rest to rest."""
    roll_rad, yaw_rad = np.radians(10.0), np.radians(15.0)
    times_s = [0.0, 1.0, 2.0, 3.0]
    poses = [  # x, y, z mm, roll, pitch, yaw rad
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 1.0, roll_rad, 0.0, 0.0],
        [0.0, 0.0, 0.5, 0.0, 0.0, yaw_rad],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]
    interpolations = ["minimum-jerk", "minimum-jerk", "minimum-jerk", "hold"]
    return Motion.create(
        "nod-and-turn",
        times_s,
        poses,
        interpolations,
        description="A nod up, a turn to the left, home.",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plot_dir", type=Path, nargs="?", help="folder for the PNG")
    args = parser.parse_args(argv)

    motion = nod_and_turn()
    result = review(motion)  # against the reference robot, Geometry.default()
    verdict = "approved" if result.approved else f"not approved: {result.reason}"
    print(f"{motion.name}: {verdict}")
    print(f"  {result.samples} samples over {result.duration_s:.2f} s")
    print(
        f"  position error p95 {result.position_error_p95_mm:.3f} mm, "
        f"rotation error p95 {result.rotation_error_p95_deg:.3f} deg"
    )
    print(
        f"  peak wheel speed {result.peak_wheel_speed_rad_s:.2f} rad/s, "
        f"worst saturation {100 * result.saturation_fraction.max():.1f} % of the samples"
    )
    print(f"  warnings: {len(result.warnings)}")
    for warning in result.warnings:
        print(f"    {warning}")

    folder = args.plot_dir or Path(tempfile.mkdtemp(prefix="ixi-review-"))
    png = plot_review(result, folder)  # writes folder/NAME.png
    print(f"plot: {png}")
    return 0 if result.approved else 1


if __name__ == "__main__":
    raise SystemExit(main())
