"""Real servers for tests and benchmarks: a free loopback port, an ASGI app under uvicorn."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any, Literal

import uvicorn

STARTUP_S = 120.0
"""How long uvicorn may take to start or stop: a hang, not a slow machine (the tests' HANG_S)."""


def free_port() -> int:
    """A loopback port nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@contextlib.contextmanager
def serve(
    app: Any, lifespan: Literal["auto", "on", "off"] = "on", timeout_s: float = STARTUP_S
) -> Iterator[str]:
    """Run the ASGI ``app`` under uvicorn in a thread on a free port; yields its base URL and
    stops it (within ``timeout_s``) on the way out."""
    port = free_port()
    config = uvicorn.Config(
        app, host="127.0.0.1", port=port, log_level="warning", lifespan=lifespan
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    # A poll on uvicorn's own state (`started`); the deadline only bounds a hang.
    deadline = time.monotonic() + timeout_s
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout_s)
