"""`ixi-studio push` and `ixi-studio twin` as real processes: JSON, refusals, Ctrl-C.

The tests with a twin run on each firmware (`firmware_kind`: `twin --firmware python`, then
`--firmware c`), but for two that only repeat what the link tests check on the C core
(`PYTHON_ONLY`); those without a twin (refusals before any port is opened) run once.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from engine.motion import Motion
from studio.motion_file import save_motion
from studio.robot.recording import load_recording
from studio.robot.twin import FIRMWARE_KINDS
from tests.studio.patience import (
    HANG_S,
    PATIENT_LINK_TIMEOUT_S,
    PATIENT_WATCHDOG_MS,
    interruptible,
    nodding,
)
from tests.studio.robot.conftest import (
    EXE,
    TwinProcess,
    available_firmware,
    gentle,
    starvations,
)

PUSH_FIELDS = {
    "sent", "acked", "retransmits", "underruns", "crc_errors", "duration_s",
    "max_tracking_error_rad", "result",
}  # fmt: skip
"""The fields the issue promises for `push --json`."""
PATIENT = ("--link-timeout", f"{PATIENT_LINK_TIMEOUT_S:g}")
"""A loaded machine can starve the twin's process for more than the default 150 ms; these tests
are not about the link timeout (test_link_transports measures it)."""


def run(*args: str | Path, timeout_s: float = HANG_S) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(EXE), *map(str, args)], capture_output=True, text=True, timeout=timeout_s
    )


PYTHON_ONLY = pytest.mark.parametrize("firmware_kind", ["python"], indirect=True)
"""For a test that only repeats at the CLI what a link test covers for the C firmware: it runs on
the Python twin alone (the same one: the module's `twin` is not started twice)."""


@pytest.fixture(scope="module", params=FIRMWARE_KINDS)
def firmware_kind(request: pytest.FixtureRequest) -> str:
    """Each firmware in turn: "python", then "c" (tests/studio/robot/conftest.py's)."""
    return available_firmware(request.param)


@pytest.fixture(scope="module")
def twin(twin_factory: Callable[..., TwinProcess], firmware_kind: str) -> Iterator[TwinProcess]:
    # Not a watchdog test either: a `push` process starved past 100 ms must not make it hold.
    process = twin_factory("--tcp", "127.0.0.1:0", "--watchdog-ms", str(PATIENT_WATCHDOG_MS),
                           firmware=firmware_kind)  # fmt: skip
    yield process
    process.stop()


def test_push_json_reports_the_run_and_saves_the_recording_beside_the_motion(
    twin: TwinProcess, tmp_path: Path
) -> None:
    path = save_motion(gentle(), tmp_path / "gentle.json")
    since = time.monotonic()
    done = run("push", path, "--port", twin.url, "--json", *PATIENT)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert set(report) >= PUSH_FIELDS
    assert report["result"] == "completed"
    assert report["sent"] == report["acked"] == report["executed"] == 601
    assert 0 < report["max_tracking_error_rad"] < 0.02
    # Whether the robot's queue ran dry depends on how a loaded machine schedules `push`; what
    # it reports must be what the robot logged.
    log = twin.wait_log(lambda log: _executed(log, since) == 601)
    run_id = _run_id(log, since)
    assert run_id is not None and report["underruns"] == len(starvations(log, run_id))
    recording = load_recording(tmp_path / "recordings" / "gentle.json")
    assert report["recording"] == str(tmp_path / "recordings" / "gentle.json")
    assert recording.result == "completed" and len(recording.t_s) > 100
    assert recording.commanded_rad.shape == recording.measured_rad.shape == (len(recording.t_s), 6)
    assert np.abs(recording.tracking_error_rad).max() == pytest.approx(
        report["max_tracking_error_rad"], abs=0.01
    )


def test_push_refuses_an_unapproved_motion_in_one_line_with_exit_1(tmp_path: Path) -> None:
    far = Motion.create("too-far", [0, 1], [[0] * 6, [10, 0, 0, 0, 0, 0]], ["linear"] * 2)
    path = save_motion(far, tmp_path / "too-far.json")
    done = run("push", path, "--port", "socket://127.0.0.1:9")  # nothing is opened
    assert done.returncode == 1
    assert done.stderr == (
        "ixi-studio: refused: motion 'too-far' is not approved: t = 0.802 s: support tube 1 "
        "leaves its hole in the ring by 0.02 mm\n"
    )
    assert done.stdout == ""


@PYTHON_ONLY
def test_push_refuses_a_robot_with_another_profile(twin: TwinProcess, tmp_path: Path) -> None:
    """The C core's INFO with the profile's fingerprint: test_link_transports' handshake test."""
    profile = (Path(__file__).parents[3] / "engine" / "robots" / "ixi_play.toml").read_text()
    other = tmp_path / "other.toml"
    other.write_text(profile.replace("thickness_mm = 2.0", "thickness_mm = 2.1"))
    path = save_motion(gentle(), tmp_path / "gentle.json")
    done = run("--profile", other, "push", path, "--port", twin.url, "--json", *PATIENT)
    assert done.returncode == 1
    assert json.loads(done.stdout)["result"] == "refused"
    assert done.stderr.startswith(
        f"ixi-studio: refused: {twin.url}: the robot's profile fingerprint"
    )
    assert done.stderr.count("\n") == 1


def test_push_to_a_port_that_cannot_be_opened_exits_2(tmp_path: Path) -> None:
    path = save_motion(gentle(), tmp_path / "gentle.json")
    done = run("push", path, "--port", str(tmp_path / "no-such-tty"))
    assert done.returncode == 2
    assert done.stderr.startswith(f"ixi-studio: error: port '{tmp_path / 'no-such-tty'}' cannot")
    done = run("push", path, "--port", "loop://")
    assert done.returncode == 2
    assert done.stderr.endswith("ixi-studio: error: loop://: the port sends back what it is sent "
                                "(loop://?): no robot answers on it\n")  # fmt: skip


@PYTHON_ONLY
def test_ctrl_c_stops_the_robot_smoothly_and_exits_130(twin: TwinProcess, tmp_path: Path) -> None:
    """The C core's STOP while playing: test_link_transports' stop test."""
    # Long enough that it is still playing however late the interrupt lands.
    path = save_motion(nodding(name="long"), tmp_path / "long.json")
    since = time.monotonic()
    with interruptible():
        process = subprocess.Popen(
            [str(EXE), "push", str(path), "--port", twin.url, "--json", *PATIENT],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    # Interrupt once the robot runs the motion: the twin's log shows it executing this run's
    # setpoints.
    running = twin.wait_log(lambda log: _executed(log, since) >= 100 or process.poll() is not None)
    assert _executed(running, since) >= 100, f"the run never started: {process.poll()}"
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=HANG_S)
    assert process.returncode == 130, err
    report = json.loads(out)
    assert report["result"] == "stopped" and report["executed"] < report["setpoints"]
    assert "stopping (Ctrl-C again: e-stop)" in err

    def stopped(log: list[dict[str, Any]]) -> bool:
        return any(e.get("type") == "STOP" and e["monotonic_s"] > since for e in log)

    assert stopped(twin.wait_log(stopped)), "the robot never got a STOP"


def _run_id(log: list[dict[str, Any]], since: float) -> int | None:
    """The run that the last BEGIN after ``since`` (`time.monotonic`) began, if any."""
    begins = [
        e["run_id"]
        for e in log
        if e["event"] == "frame" and e.get("type") == "BEGIN" and e["monotonic_s"] > since
    ]
    return int(begins[-1]) if begins else None


def _executed(log: list[dict[str, Any]], since: float) -> int:
    """How many setpoints the twin executed of the run begun after ``since``."""
    run_id = _run_id(log, since)
    return sum(e["event"] == "tick" and e["run_id"] == run_id and "seq" in e for e in log)


def test_twin_needs_exactly_one_transport() -> None:
    done = run("twin")
    assert done.returncode == 2
    assert done.stderr == "ixi-studio: error: give exactly one of --tcp HOST:PORT and --pty\n"


@pytest.mark.parametrize("chosen", [(), ("--firmware", "c")], ids=["default", "--firmware c"])
def test_a_twin_whose_c_firmware_cannot_be_loaded_says_so_and_exits_2(
    tmp_path: Path, chosen: tuple[str, ...]
) -> None:
    missing = tmp_path / "libixi_firmware.so"
    done = subprocess.run(
        [str(EXE), "twin", "--tcp", "127.0.0.1:0", *chosen],  # the C core is the default
        capture_output=True, text=True, timeout=HANG_S,
        env={**os.environ, "IXI_FIRMWARE_LIB": str(missing)},
    )  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""  # no URL: nothing listens
    assert done.stderr == (
        f"ixi-studio: error: $IXI_FIRMWARE_LIB = {missing}: no such file: point it at a built "
        "library (`make -C firmware host` builds firmware/build/libixi_firmware.so), or unset it "
        "to have firmware/'s built on first use; or run the Python reference firmware instead: "
        "--firmware python\n"
    )
