"""How long the studio's tests wait, and the long motion that no check can outrun.

A test waits on state, never on the clock: a deadline only bounds a hang, so it is long
(`HANG_S`), and a test that is not about a link timeout or the robot's watchdog gets patient
ones, so that a loaded machine (a browser rendering in software on the other core, another
test run beside this one) that starves a process for a moment does not fail it. The tests of
the timeouts themselves keep the real ones.
"""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Callable, Iterator

import numpy as np

from engine.motion import Interpolation, Motion
from studio.robot.control import TWIN, RobotControl
from studio.robot.firmware import FirmwareConfig
from studio.robot.protocol import CONTROL_RATE_HZ
from studio.robot.twin import TwinConfig
from studio.service import Studio

HANG_S = 120.0
"""The longest a test waits for a state before it calls it a hang."""
PATIENT_LINK_TIMEOUT_S = 10.0
"""The host's link timeout in tests that are not about a lost link (the real one: 150 ms).
With both cores of a two-core machine busy, processes here have been starved for 3 s."""
PATIENT_WATCHDOG_MS = 5000
"""The twin's watchdog in tests that are not about the watchdog (the robot's: 100 ms)."""
PATIENT_WATCHDOG_TICKS = PATIENT_WATCHDOG_MS * CONTROL_RATE_HZ // 1000

NOD_OUT = np.array([0.5, 0.0, 1.0, 0.08, 0.0, 0.05])
"""The far pose of a gentle nod (mm, rad): approved with no warning at 1.2 s a nod."""
PATIENT_TWIN = TwinConfig(firmware=FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS))
"""The embedded twin of the tests that are not about its watchdog: a process starved past
100 ms by a loaded machine would otherwise make it stop and hold mid-motion."""


def patient_robot(studio: Studio, url: str = TWIN) -> RobotControl:
    """The service's robot on ``url`` for a test about neither the link timeout nor the
    watchdog: both patient, so that a loaded machine does not fail it."""
    return RobotControl(
        studio, url, link_timeout_s=PATIENT_LINK_TIMEOUT_S, twin_config=PATIENT_TWIN
    )


def nodding(nods: int = 20, period_s: float = 1.5, name: str = "nodding") -> Motion:
    """Gentle nods out and back, minimum-jerk, ``nods × period_s`` long (30 s by default).

    For the tests that stop, e-stop or watch a motion while it plays: it is still playing when
    a starved test gets round to its check, and it moves all the time, as a short one does."""
    times = np.arange(2 * nods + 1, dtype=np.float64) * (period_s / 2)
    poses = np.zeros((len(times), 6))
    poses[1::2] = NOD_OUT
    return Motion(name, times, poses, (Interpolation.MINIMUM_JERK,) * len(times))


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Processes started inside take SIGINT (Ctrl-C) as a terminal's foreground job does.

    A test run started where SIGINT is ignored (a background job of a script, ``nohup``)
    hands that on to every process it starts, and Python then never raises KeyboardInterrupt:
    a Ctrl-C test would see its command finish untouched. A handled signal is reset to its
    default at exec, so the children start with the default while this handles it."""
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def until(condition: Callable[[], bool], timeout_s: float = HANG_S) -> None:
    """Wait for ``condition`` on the process's own state, polling it: no event need come.
    ``timeout_s`` only bounds a hang."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "the state did not change before the hang bound"
        time.sleep(0.02)
