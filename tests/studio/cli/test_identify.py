"""`ixi-studio identify` against a perturbed twin (`twin --robot-seed N`), as real processes.

The experiments here are short (two Welch averages: 3 s a wheel) so that the suite stays
quick; tests/engine/test_identification*.py holds the estimators to their accuracy on full
experiments. What this shows is the chain: the twin's robot, the experiment over the link,
the fit, the calibration file keyed by the robot's identity, and `review --calibration`.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from engine.control import nominal_robot, random_robot
from studio.robot_file import load_robot_file
from tests.studio.patience import HANG_S, PATIENT_LINK_TIMEOUT_S, PATIENT_WATCHDOG_MS
from tests.studio.robot.conftest import EXE, TwinProcess

SEED = 5
WHEELS = (1, 4)
LIBRARY = Path(__file__).resolve().parents[3] / "trajectories"


def run(*args: str | Path, timeout_s: float = HANG_S) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(EXE), *map(str, args)], capture_output=True, text=True, timeout=timeout_s
    )


def test_identify_measures_the_twins_robot_and_writes_its_calibration(tmp_path: Path) -> None:
    twin = TwinProcess(
        tmp_path,
        "--tcp",
        "127.0.0.1:0",
        "--robot-seed",
        str(SEED),
        "--watchdog-ms",
        str(PATIENT_WATCHDOG_MS),
        firmware="c",
    )
    try:
        out = tmp_path / "calibration.toml"
        done = run(
            "identify", "--port", twin.url, "--wheels", ",".join(map(str, WHEELS)),
            "--averages", "2", "--out", out, "--json",
            "--link-timeout", f"{PATIENT_LINK_TIMEOUT_S:g}",
        )  # fmt: skip
    finally:
        twin.stop()
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["robot"] == f"ixi-twin-s{SEED}"
    assert report["calibration"] == str(out)
    assert [w["wheel"] for w in report["wheels"]] == list(WHEELS)
    assert report["feedforward"][0].startswith("the robot runs its own feedforward on")
    truth = random_robot(SEED)
    calibration = load_robot_file(out)
    assert calibration.identity is not None
    assert calibration.identity.firmware_id == f"ixi-twin-s{SEED}"
    robot = calibration.robot()
    for wheel in WHEELS:
        fitted, true = robot.wheels[wheel], truth.wheels[wheel]
        assert abs(fitted.gain / true.gain - 1) < 0.10
        assert abs(fitted.pole_scale / true.pole_scale - 1) < 0.10
        assert abs(fitted.dead_band_pct - true.dead_band_pct) < 1.625
        assert fitted.feedforward is not None
        figures = calibration.wheel[wheel].fit
        assert figures is not None
        margin = figures["phase_margin_deg"]
        assert isinstance(margin, float) and margin > 0
    # The wheels not identified keep the nominal model.
    assert robot.wheels[0] == nominal_robot().wheels[0]
    # The calibration is a review's model: the robot's own wheels, by its name.
    reviewed = run("review", LIBRARY / "nod-yes.json", "--json", "--calibration", out)
    assert reviewed.returncode == 0, reviewed.stderr
    assert json.loads(reviewed.stdout)[0]["robot"] == f"ixi-twin-s{SEED}"


def test_identify_refuses_bad_wheels_before_opening_anything() -> None:
    done = run("identify", "--port", "socket://127.0.0.1:9", "--wheels", "0,7")
    assert done.returncode == 2
    assert "--wheels '0,7'" in done.stderr
