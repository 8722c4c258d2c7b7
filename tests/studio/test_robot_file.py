"""Robot files and calibrations (`studio.robot_file`) and `review --calibration`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from engine.control import FeedforwardModel, RobotModel, WheelModel, plant, random_robot
from studio.cli import cli
from studio.robot_file import (
    Identity,
    RobotFile,
    RobotFileError,
    calibration_path,
    find_calibration,
    load_robot_file,
    save_robot_file,
)

LIBRARY = Path(__file__).resolve().parents[2] / "trajectories"
FINGERPRINT = "ab" * 32


def _calibrated() -> RobotModel:
    inverse = plant("integrating", pole_scale=0.8).inverse
    own = FeedforwardModel(tuple(np.ravel(inverse.num)), tuple(np.ravel(inverse.den)))
    wheels = random_robot(5).wheels
    return RobotModel(
        (WheelModel(wheels[0].gain, 0.8, wheels[0].dead_band_pct, own), *wheels[1:]),
        name="ixi-0042",
    )


def test_a_calibration_round_trips_through_toml(tmp_path: Path) -> None:
    robot = _calibrated()
    identity = Identity(firmware_id="ixi-0042", fingerprint=FINGERPRINT)
    fits: list[dict[str, float | str | list[float]] | None] = [
        {"trusted_to_hz": 42.5, "note": "ok"}
    ]
    fits += [None] * 5
    written = RobotFile.of(robot, identity=identity, date="2026-12-17T12:00:00Z", fits=fits)
    path = save_robot_file(written, calibration_path(tmp_path, identity))
    again = load_robot_file(path)
    assert again == written
    assert again.robot() == robot
    assert find_calibration(tmp_path, identity) == written
    other = Identity(firmware_id="ixi-0043", fingerprint=FINGERPRINT)
    assert find_calibration(tmp_path, other) is None


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ('format = "ixi-robot/1"\nname = "x"\nwheel = []\n', "wheel"),
        ('format = "ixi-robot/2"\nname = "x"\n', "format"),
        ("name = ", "TOML"),
    ],
)
def test_a_bad_robot_file_names_what_is_wrong(tmp_path: Path, text: str, named: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError, match=named):
        load_robot_file(path)


def test_a_bad_wheel_value_names_the_wheel_and_the_field(tmp_path: Path) -> None:
    good = RobotFile.of(random_robot(1))
    path = save_robot_file(good, tmp_path / "robot.toml")
    path.write_text(path.read_text().replace("gain = ", "gain = -", 1))
    with pytest.raises(RobotFileError, match=r"wheel\.0\.gain"):
        load_robot_file(path)


def test_review_with_a_calibration_runs_that_robots_wheels(tmp_path: Path) -> None:
    slow = RobotModel(tuple(WheelModel(gain=0.6, pole_scale=0.7) for _ in range(6)), name="slow")
    path = save_robot_file(RobotFile.of(slow), tmp_path / "slow.toml")
    motion = str(LIBRARY / "nod-yes.json")
    runner = CliRunner()
    nominal = runner.invoke(cli, ["review", motion, "--json"])
    calibrated = runner.invoke(cli, ["review", motion, "--json", "--calibration", str(path)])
    assert nominal.exit_code == calibrated.exit_code == 0, calibrated.output
    before, after = json.loads(nominal.stdout)[0], json.loads(calibrated.stdout)[0]
    assert (before["robot"], after["robot"]) == ("nominal", "slow")
    assert after["wheel_err_max_rad"] > before["wheel_err_max_rad"] > 0
    assert after["pos_err_p95_mm"] > before["pos_err_p95_mm"]
