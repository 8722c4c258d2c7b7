"""Play an approved motion on the robot's digital twin, in this process.

Shows `studio.robot.twin.Twin` (the simulated controller, listening on a free TCP port of
127.0.0.1), `studio.robot.link.RobotLink` (the studio's end of the link: handshake, streaming,
telemetry) and the run it plays: `RobotLink.play` returns a `Playback` at once, and
`Playback.wait` blocks until the robot reports the run's end. docs/protocol.md, "The twin".

Run it from the repository root::

    python examples/push_to_twin.py
    python examples/push_to_twin.py --link-timeout-s 10 --watchdog-ms 5000   # a busy machine
"""

from __future__ import annotations

import argparse

import numpy as np

from engine import Motion, review
from studio.robot.firmware import FirmwareConfig
from studio.robot.link import LINK_TIMEOUT_S, RobotLink
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.twin import Twin, TwinConfig

ROBOT_WATCHDOG_MS = 100
"""The real robot stops by itself after this long without a valid frame from the host."""


def gentle_nod() -> Motion:
    """A small nod out and back in 1.2 s: approved, no warning."""
    far = [0.5, 0.0, 1.0, np.radians(4.6), 0.0, np.radians(2.9)]  # x, y, z mm, roll, pitch, yaw rad
    home = [0.0] * 6
    return Motion.create("gentle-nod", [0.0, 0.6, 1.2], [home, far, home], ["minimum-jerk"] * 3)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--link-timeout-s",
        type=float,
        default=LINK_TIMEOUT_S,
        help="no frame from the twin for this long and the link is lost",
    )
    parser.add_argument(
        "--watchdog-ms",
        type=int,
        default=ROBOT_WATCHDOG_MS,
        help="no frame from the host for this long and the twin stops",
    )
    args = parser.parse_args(argv)

    motion = gentle_nod()
    motion_review = review(motion)  # the link plays only what a review approved
    print(f"{motion.name}: {'approved' if motion_review.approved else motion_review.reason}")

    watchdog_ticks = args.watchdog_ms * CONTROL_RATE_HZ // 1000
    config = TwinConfig(firmware=FirmwareConfig(watchdog_ticks=watchdog_ticks))
    with Twin(config=config) as twin:
        url = twin.start_tcp("127.0.0.1", 0)  # port 0: any free port
        print(f"twin listening on {url}")
        with RobotLink(url, link_timeout_s=args.link_timeout_s) as link:  # connects
            print(f"connected to {link.firmware_id}")
            playback = link.play(motion, motion_review)  # the approach first, then the motion
            result = playback.wait()  # until the robot says the run has ended
        print(f"outcome: {result.outcome}")
        status = result.status
        print(
            f"  {status.executed} of {status.total} setpoints executed "
            f"({status.approach_setpoints} of them the approach), "
            f"{status.retransmits} retransmits, {status.underruns} underruns"
        )
        print(
            f"  max tracking error {result.max_tracking_error_rad * 1000:.2f} mrad, "
            f"{result.duration_s:.2f} s"
        )
        if status.error:
            print(f"  error: {status.error}")
    return 0 if result.outcome == "completed" else 1


if __name__ == "__main__":
    raise SystemExit(main())
