"""The studio reviews on the connected robot's own calibration (`CalibrationChoice`)."""

from __future__ import annotations

from pathlib import Path

from engine.control import random_robot
from studio.motion_file import load_motion
from studio.robot.calibration_choice import CalibrationChoice
from studio.robot_file import Identity, RobotFile, calibration_path, save_robot_file
from studio.service import Studio

LIBRARY = Path(__file__).resolve().parents[3] / "trajectories"


def test_a_connected_robot_with_a_calibration_gets_its_own_previews(tmp_path: Path) -> None:
    studio = Studio(tmp_path / "library")
    folder = tmp_path / "calibrations"
    identity = Identity(firmware_id="ixi-0042", fingerprint=studio.fingerprint)
    robot = random_robot(3)
    save_robot_file(RobotFile.of(robot, identity=identity), calibration_path(folder, identity))
    choice = CalibrationChoice(studio, folder)
    motion = load_motion(LIBRARY / "nod-yes.json")
    nominal = studio.review(motion)

    choice.robot_connected("ixi-0042")
    assert studio.robot == robot
    assert choice.path == calibration_path(folder, identity)
    assert "ixi-0042's calibration" in (choice.words() or "")
    calibrated = studio.review(motion)
    assert calibrated.robot == robot.name and nominal.robot == "nominal"
    assert calibrated.wheel_error_max_rad != nominal.wheel_error_max_rad

    choice.robot_connected("ixi-0043")  # another robot: no calibration, nominal previews
    assert studio.robot is None and choice.path is None
    assert "identify" in (choice.words() or "")
    assert studio.review(motion) is nominal  # the cache keeps each model's review

    choice.robot_connected(None)
    assert choice.words() is None


def test_a_calibration_for_another_profile_is_not_used(tmp_path: Path) -> None:
    studio = Studio(tmp_path / "library")
    folder = tmp_path / "calibrations"
    other = Identity(firmware_id="ixi-0042", fingerprint="0" * 64)
    mine = Identity(firmware_id="ixi-0042", fingerprint=studio.fingerprint)
    file = RobotFile.of(random_robot(1), identity=other)
    save_robot_file(file, calibration_path(folder, mine))  # misfiled under this profile's name
    choice = CalibrationChoice(studio, folder)
    choice.robot_connected("ixi-0042")
    assert studio.robot is None and choice.path is None


def test_the_connected_robot_runs_its_calibrations_feedforwards_and_the_previews_too(
    tmp_path: Path,
) -> None:
    """The embedded twin (firmware id ixi-twin/1) has a calibration with its own feedforward
    on wheel 2: the service installs it on the robot, whose telemetry then says so, and the
    previews switch from the robot's nominal feedforward to it."""
    import dataclasses

    import numpy as np

    from engine.control import FeedforwardModel, nominal_robot, plant
    from studio.robot.control import TWIN, RobotControl
    from studio.robot.firmware import FirmwareConfig
    from studio.robot.twin import TwinConfig
    from tests.studio.patience import PATIENT_LINK_TIMEOUT_S, PATIENT_WATCHDOG_TICKS, until

    studio = Studio(tmp_path / "library")
    folder = tmp_path / "calibrations"
    inverse = plant("integrating", pole_scale=0.8).inverse
    own = FeedforwardModel(tuple(np.ravel(inverse.num)), tuple(np.ravel(inverse.den)))
    wheels = list(nominal_robot().wheels)
    wheels[2] = dataclasses.replace(wheels[2], pole_scale=0.8, feedforward=own)
    robot = dataclasses.replace(nominal_robot(), wheels=tuple(wheels), name="ixi-twin/1")
    identity = Identity(firmware_id="ixi-twin/1", fingerprint=studio.fingerprint)
    save_robot_file(RobotFile.of(robot, identity=identity), calibration_path(folder, identity))
    twin = TwinConfig(firmware=FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS))
    control = RobotControl(
        studio, TWIN, link_timeout_s=PATIENT_LINK_TIMEOUT_S, twin_config=twin,
        calibrations=folder,
    )  # fmt: skip
    control.start()
    try:
        until(lambda: "own feedforward on 1 of 6" in (control.summary()["calibration"] or ""))
        assert studio.robot is not None and studio.robot.wheels[2].feedforward == own
        until(lambda: (s := control.status().sample) is not None and s.own_feedforward[2])
        sample = control.status().sample
        assert sample is not None and not sample.own_feedforward[0]
    finally:
        control.close()
