"""FEEDFORWARD over the link: `RobotLink.set_feedforward` and `install_calibration` against a
twin on a real TCP socket, each firmware, on a robot whose wheel 0 differs from the nominal.

The wheel tracks better on its own feedforward than on the nominal one (the twin's log of the
true angles); the telemetry's flags say which wheels run an installed one; the host refuses
what cannot go, the robot what it cannot run. A test waits on state, never on the clock.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from engine.control import FeedforwardModel, RobotModel, WheelModel, plant
from studio.robot.errors import RobotError
from studio.robot.feedforward import FeedforwardError
from studio.robot.firmware import FirmwareConfig
from studio.robot.firmware_config import with_robot
from studio.robot.link import RobotLink
from studio.robot.messages import SETPOINT_UNIT_RAD, ErrorCode
from studio.robot.twin import FirmwareKind, Twin, TwinConfig, read_log
from studio.store import MotionStore
from tests.studio.patience import PATIENT_WATCHDOG_TICKS, until

ROOT = Path(__file__).resolve().parents[3]
POLE_SCALE = 0.8
"""Wheel 0's drive resonance, relative to the nominal one's."""


def own_feedforward(name: str = "integrating", scale: float = POLE_SCALE) -> FeedforwardModel:
    """The wheel's exact feedforward: its plant's inverse, as a calibration would refit it."""
    inverse = plant(name, pole_scale=scale).inverse
    return FeedforwardModel(tuple(np.ravel(inverse.num)), tuple(np.ravel(inverse.den)))


ROBOT = RobotModel(tuple(WheelModel(pole_scale=POLE_SCALE if w == 0 else 1.0) for w in range(6)))
CALIBRATED = RobotModel(
    tuple(WheelModel(w.pole_scale, feedforward=own_feedforward() if i == 0 else None)
          for i, w in enumerate(ROBOT.wheels)))  # fmt: skip


@pytest.fixture
def twin(firmware_kind: FirmwareKind, tmp_path: Path) -> Iterator[Twin]:
    firmware = with_robot(FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS), ROBOT)
    config = TwinConfig(firmware=firmware, firmware_kind=firmware_kind, baud=0,
                        log_path=tmp_path / "twin.log")  # fmt: skip
    with Twin(config=config) as twin:
        twin.start_tcp()
        yield twin


def _url(twin: Twin) -> str:
    assert twin.url is not None
    return twin.url


def _flags(link: RobotLink) -> list[bool]:
    """The installed-feedforward flags of the next telemetry."""
    first = link.telemetry()
    assert first is not None
    until(lambda: (t := link.telemetry()) is not None and t.tick > first.tick)
    sample = link.telemetry()
    assert sample is not None
    return [bool(v) for v in sample.own_feedforward]


def _smoothed_error(entries: list[dict[str, object]], run_id: int, after: int) -> np.ndarray:
    """Wheel 0's true angle less its setpoint over the run (past the approach), averaged over
    50 ms: the tracking, not the loop's hunting within an encoder count."""
    ticks = [e for e in entries if e.get("event") == "tick" and e.get("run_id") == run_id
             and isinstance(e.get("seq"), int) and e["seq"] >= after]  # type: ignore[operator]  # fmt: skip
    angles = np.array([e["angles_rad"] for e in ticks])[1:, 0]
    setpoints = np.array([e["setpoint"] for e in ticks])[:-1, 0] * SETPOINT_UNIT_RAD
    return np.convolve(angles - setpoints, np.ones(25) / 25, mode="valid")


def test_the_wheel_tracks_better_on_its_own_feedforward(twin: Twin) -> None:
    motion = MotionStore(ROOT / "trajectories").get("shake-no").motion
    runs = []
    with RobotLink(_url(twin)) as link:
        assert _flags(link) == [False] * 6
        for robot in (ROBOT, CALIBRATED):
            link.install_calibration(robot)  # ROBOT has none of its own: nominal everywhere
            assert _flags(link) == [robot is CALIBRATED] + [False] * 5
            playback = link.play(motion)
            assert playback.wait(timeout_s=60).outcome.value == "completed"
            runs.append((playback._stream.run_id, playback._stream.plan.approach_setpoints))
    twin.stop()
    entries = read_log(twin.config.log_path)  # type: ignore[arg-type]
    nominal, own = (_smoothed_error(entries, *run) for run in runs)
    rms = [float(np.sqrt(np.mean(e**2))) for e in (nominal, own)]
    peak = [float(np.abs(e).max()) for e in (nominal, own)]
    assert rms[1] < 0.9 * rms[0] and peak[1] < 0.9 * peak[0], (rms, peak)


def test_what_cannot_go_and_what_the_robot_refuses(twin: Twin) -> None:
    with RobotLink(_url(twin)) as link:
        with pytest.raises(FeedforwardError, match="third order"):
            link.set_feedforward(1, FeedforwardModel((1.0, 2.0), (1.0, 3.0)))
        with pytest.raises(FeedforwardError, match="wheel = 6"):
            link.set_feedforward(6, own_feedforward())
        with pytest.raises(FeedforwardError, match=r"fixed-point|mantissas"):
            link.set_feedforward(1, own_feedforward(scale=0.6))
        identified = own_feedforward("identified")
        with pytest.raises(FeedforwardError, match="zero at s = 0"):
            link.set_feedforward(1, identified, "integrating")
        # Not checked on the host without the plant: the robot's loop refuses it.
        with pytest.raises(FeedforwardError, match="PARAMETER") as refused:
            link.set_feedforward(1, identified)
        assert refused.value.code == ErrorCode.PARAMETER
        assert _flags(link) == [False] * 6
        motion = MotionStore(ROOT / "trajectories").get("nod-yes").motion
        playback = link.play(motion)
        with pytest.raises(RobotError, match=r"playing|busy"):
            link.set_feedforward(0, own_feedforward())
        link.stop()
        playback.wait(timeout_s=60)
        until(lambda: (t := link.telemetry()) is not None and t.state.name == "IDLE")
        link.set_feedforward(0, own_feedforward())
        assert _flags(link) == [True] + [False] * 5
