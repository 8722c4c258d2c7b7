"""`ixi-studio serve` as a user runs it: URLs printed, the twin connected, SIGTERM shuts down."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.studio import http
from tests.studio.api.conftest import LIBRARY, free_port
from tests.studio.patience import HANG_S

EXE = Path(sys.executable).parent / "ixi-studio"


def test_serve_starts_the_twin_and_stops_cleanly_on_sigterm(tmp_path: Path) -> None:
    library = tmp_path / "library"
    library.mkdir()
    shutil.copy(LIBRARY / "shake-no.json", library)
    port = free_port()
    server = subprocess.Popen(
        [str(EXE), "serve", "--no-editor", "--port", str(port), "--library", str(library),
         "--allow-host", "studio.lan"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + HANG_S
        while True:
            try:
                robot = http.get(f"{url}/api/robot").json()
                if robot["connected"]:
                    break
            except httpx.HTTPError:
                pass
            assert server.poll() is None and time.monotonic() < deadline, "serve did not start"
            time.sleep(0.2)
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
    finally:
        server.send_signal(signal.SIGTERM)
        out, err = server.communicate(timeout=HANG_S)
    # uvicorn shuts down gracefully, then re-raises the signal: the shell sees "terminated".
    assert server.returncode in (0, -signal.SIGTERM), err
    assert "Robot stopped, editor and link closed" in out
    assert f"landing page  http://127.0.0.1:{port}/" in out
    assert f"API docs      http://127.0.0.1:{port}/docs" in out


def test_binding_beyond_loopback_needs_a_token() -> None:
    done = subprocess.run([str(EXE), "serve", "--host", "0.0.0.0", "--no-editor"],
                          capture_output=True, text=True, timeout=HANG_S)  # fmt: skip
    assert done.returncode == 2
    assert "--host 0.0.0.0 exposes the studio beyond this machine: give --token" in done.stderr
