"""`ixi-studio serve` as a user runs it: URLs printed, the twin connected, SIGTERM shuts down.

Its embedded twin runs the C firmware core unless told `--firmware python`; where that core
cannot be built or loaded, a bare `serve` runs the Python reference and says so loudly, and an
explicit `--firmware c` is an error (tests/studio/test_wiring.py has the wiring beneath).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.studio import http
from tests.studio.api.conftest import LIBRARY
from tests.studio.patience import HANG_S
from tests.studio.robot.conftest import available_firmware
from tests.support.cli import run_cli
from tests.support.servers import free_port

EXE = Path(sys.executable).parent / "ixi-studio"


class Serving:
    """A `serve` process once its robot is connected: its base URL, later its output."""

    def __init__(self, process: subprocess.Popen[str], url: str) -> None:
        self.process, self.url = process, url
        self.out = self.err = ""

    def robot(self) -> dict[str, Any]:
        answer: dict[str, Any] = http.get(f"{self.url}/api/robot").json()
        return answer


@contextlib.contextmanager
def serving(tmp_path: Path, *args: str, env: dict[str, str] | None = None) -> Iterator[Serving]:
    """``ixi-studio serve --no-editor ARGS`` on a free port over a one-motion library, until its
    robot is connected; SIGTERM afterwards, and its exit status checked."""
    library = tmp_path / "library"
    library.mkdir()
    shutil.copy(LIBRARY / "shake-no.json", library)
    port = free_port()
    process = subprocess.Popen(
        [str(EXE), "serve", "--no-editor", "--port", str(port), "--library", str(library), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, **(env or {})},
    )  # fmt: skip
    served = Serving(process, f"http://127.0.0.1:{port}")
    try:
        deadline = time.monotonic() + HANG_S
        while True:
            try:
                if served.robot()["connected"]:
                    break
            except httpx.HTTPError:
                pass
            assert process.poll() is None and time.monotonic() < deadline, "serve did not start"
            time.sleep(0.2)
        yield served
    finally:
        process.send_signal(signal.SIGTERM)
        served.out, served.err = process.communicate(timeout=HANG_S)
    # uvicorn shuts down gracefully, then re-raises the signal: the shell sees "terminated".
    assert process.returncode in (0, -signal.SIGTERM), served.err
    assert "Robot stopped, editor and link closed" in served.out


def test_serve_starts_the_twin_on_the_c_core_and_stops_cleanly_on_sigterm(
    tmp_path: Path,
) -> None:
    available_firmware("c")  # built here once, not by the serve's robot process
    with serving(tmp_path, "--allow-host", "studio.lan") as served:
        url = served.url
        assert served.robot()["twin_firmware"] == "c" and served.robot()["warning"] is None
        sha = http.get(f"{url}/api/motions/shake-no").headers["etag"].strip('"')
        for _ in range(3):
            played = http.post(f"{url}/api/robot/play", json={"name": "shake-no", "sha256": sha})
            if played.status_code == 200:
                break
            # `serve` keeps the link's real 150 ms timeout (it has no option for a patient one):
            # a process that a loaded machine starves past it loses the link, rightly. Then
            # connect again, as a user would from the landing page, and play again.
            error = http.get(f"{url}/api/robot").json()["error"] or ""
            assert "the link is lost" in error or "no recent telemetry" in played.text, played.text
            http.post(f"{url}/api/robot/connect", json={"url": "twin"})
        assert played.status_code == 200, played.text
        assert "text/html" in http.get(f"{url}/").headers["content-type"]
        assert http.get(f"{url}/api/health", headers={"host": "studio.lan"}).status_code == 200
        assert http.get(f"{url}/api/health", headers={"host": "evil.lan"}).status_code == 403
        foreign = http.post(f"{url}/api/robot/estop", headers={"origin": "http://evil.lan"})
        assert foreign.status_code == 403
    assert "robot twin (the C firmware core)" in served.out
    assert f"landing page  {url}/" in served.out
    assert f"API docs      {url}/docs" in served.out
    assert "WARNING" not in served.err


@pytest.mark.parametrize("chosen", [False, True], ids=["default", "--firmware python"])
def test_without_the_c_core_the_twin_runs_the_reference_warning_only_when_not_chosen(
    tmp_path: Path, chosen: bool
) -> None:
    missing = tmp_path / "libixi_firmware.so"
    args = ("--firmware", "python") if chosen else ()
    with serving(tmp_path, *args, env={"IXI_FIRMWARE_LIB": str(missing)}) as served:
        robot = served.robot()
    assert robot["twin_firmware"] == "python", robot
    assert "robot twin (the Python reference firmware)" in served.out
    if chosen:
        assert robot["warning"] is None and "WARNING" not in served.err
        return
    reason = f"$IXI_FIRMWARE_LIB = {missing}: no such file: point it at a built library"
    warning = f"the embedded twin runs the Python reference firmware, not the C core: {reason}"
    assert robot["warning"].startswith(warning), robot
    assert f"WARNING: {warning}" in served.err
    assert "(--firmware python runs the reference without this warning)" in served.err


def test_an_explicit_c_core_that_cannot_run_is_an_error_that_says_what_to_do(
    tmp_path: Path,
) -> None:
    missing = tmp_path / "libixi_firmware.so"
    done = run_cli("serve", "--no-editor", "--firmware", "c", "--library", tmp_path,
                   env={"IXI_FIRMWARE_LIB": str(missing)})  # fmt: skip
    assert done.returncode == 2 and done.stdout == ""  # nothing served
    assert done.stderr.startswith(
        f"ixi-studio: error: --firmware c: $IXI_FIRMWARE_LIB = {missing}: no such file: "
    ), done.stderr
    assert "`make -C firmware host`" in done.stderr
    assert done.stderr.endswith(
        "; or run the Python reference firmware instead: --firmware python\n"
    )


def test_binding_beyond_loopback_needs_a_token() -> None:
    done = subprocess.run([str(EXE), "serve", "--host", "0.0.0.0", "--no-editor"],
                          capture_output=True, text=True, timeout=HANG_S)  # fmt: skip
    assert done.returncode == 2
    assert "--host 0.0.0.0 exposes the studio beyond this machine: give --token" in done.stderr
