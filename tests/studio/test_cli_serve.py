"""`ixi-studio serve` as a user runs it: URLs printed, the twin connected, SIGTERM shuts down."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.studio.api.conftest import LIBRARY, free_port

EXE = Path(sys.executable).parent / "ixi-studio"


def test_serve_starts_the_twin_and_stops_cleanly_on_sigterm(tmp_path: Path) -> None:
    library = tmp_path / "library"
    library.mkdir()
    shutil.copy(LIBRARY / "shake-no.json", library)
    port = free_port()
    server = subprocess.Popen(
        [str(EXE), "serve", "--no-editor", "--port", str(port), "--library", str(library)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                robot = httpx.get(f"{url}/api/robot", timeout=2).json()
                if robot["connected"]:
                    break
            except httpx.HTTPError:
                pass
            assert server.poll() is None and time.monotonic() < deadline, "serve did not start"
            time.sleep(0.2)
        sha = httpx.get(f"{url}/api/motions/shake-no").headers["etag"].strip('"')
        played = httpx.post(f"{url}/api/robot/play", json={"name": "shake-no", "sha256": sha})
        assert played.status_code == 200, played.text
        assert "text/html" in httpx.get(f"{url}/").headers["content-type"]
    finally:
        server.send_signal(signal.SIGTERM)
        out, err = server.communicate(timeout=20)
    # uvicorn shuts down gracefully, then re-raises the signal: the shell sees "terminated".
    assert server.returncode in (0, -signal.SIGTERM), err
    assert "Robot stopped, editor and link closed" in out
    assert f"landing page  http://127.0.0.1:{port}/" in out
    assert f"API docs      http://127.0.0.1:{port}/docs" in out


def test_binding_beyond_loopback_needs_a_token() -> None:
    done = subprocess.run([str(EXE), "serve", "--host", "0.0.0.0", "--no-editor"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert done.returncode == 2
    assert "--host 0.0.0.0 exposes the studio beyond this machine: give --token" in done.stderr
