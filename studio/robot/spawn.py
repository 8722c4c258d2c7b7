"""Starting the robot's process: spawned without the parent's main module, deaf to Ctrl-C.

Spawn's child imports the parent's ``__main__`` (the ``ixi-studio`` script: FastAPI, uvicorn,
click; or pytest) unless its spec is named ``__main__``, which spawn skips; the child's target
lives in `studio.robot.process`, so it needs nothing from there, and starts lighter. It starts
with SIGINT ignored, so that a Ctrl-C while it imports cannot kill it before the parent has
stopped the robot through it.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from importlib.machinery import ModuleSpec
from multiprocessing.process import BaseProcess

_SPAWN_LOCK = threading.Lock()


def start_quietly(process: BaseProcess) -> None:
    """``process.start()`` without the parent's ``__main__`` and with SIGINT ignored."""
    with _light_main(), _sigint_ignored():
        process.start()


@contextlib.contextmanager
def _light_main() -> Iterator[None]:
    """Spawn without importing this process's main module in the child (see the module)."""
    main = sys.modules["__main__"]
    missing = object()
    saved = main.__dict__.get("__spec__", missing)
    with _SPAWN_LOCK:
        main.__spec__ = ModuleSpec("__main__", None)
        try:
            yield
        finally:
            if saved is missing:
                del main.__spec__
            else:
                main.__spec__ = saved


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Start the child with SIGINT ignored (a disposition exec keeps), so that a Ctrl-C while it
    imports cannot kill it before it ignores SIGINT itself. Only the main thread may set
    handlers: elsewhere (a request's thread, a test's server thread) this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
