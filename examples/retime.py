"""Retime a motion that asks too much of the motors, and show what changed.

Shows `engine.retime`: it stretches, round by round, the segments whose review warns
(a saturated wheel, a noisy one, too fast, tracking worse than the thresholds) and keeps the
rest of the timing. docs/review.md, "The retime".

Run it from the repository root::

    python examples/retime.py
"""

from __future__ import annotations

import argparse

import numpy as np

from engine import Motion, retime, review


def quick_nod() -> Motion:
    """A nod out and back in half a second: approved, but the wheels cannot keep up."""
    roll_rad = np.radians(12.0)
    poses = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 1.0, roll_rad, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]
    return Motion.create("quick-nod", [0.0, 0.25, 0.5], poses, ["minimum-jerk"] * 3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)

    motion = quick_nod()
    before = review(motion)
    print(f"{motion.name}: {motion.duration_s:.3f} s, {len(before.warnings)} warnings")
    for warning in before.warnings:
        print(f"  {warning}")

    result = retime(motion, before)  # reuses the review it is given
    after = result.review
    print(
        f"retimed in {result.rounds} rounds: {result.motion.duration_s:.3f} s "
        f"(+{result.added_s:.3f} s), {len(after.warnings)} warnings"
    )
    for index, factor in enumerate(result.factors):
        start_s, end_s = result.motion.times_s[index : index + 2]
        print(f"  segment {index}: x{factor:.2f} longer, now {start_s:.3f} to {end_s:.3f} s")
    print(
        f"position error p95: {before.position_error_p95_mm:.2f} mm -> "
        f"{after.position_error_p95_mm:.2f} mm"
    )
    print(f"cleared: {result.cleared}")
    return 0 if result.cleared else 1


if __name__ == "__main__":
    raise SystemExit(main())
