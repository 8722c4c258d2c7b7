"""Where the C firmware's host library is; its build from firmware/ when missing or stale."""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import subprocess
import threading
from pathlib import Path

from studio.robot.cfirmware.binding import CFirmwareError, Library

ROOT = Path(__file__).resolve().parents[3]
FIRMWARE = ROOT / "firmware"
"""The firmware's sources (a clone of the repository; an installed wheel has none)."""
LIBRARY_NAME = "libixi_firmware.so"
DEFAULT_PATH = FIRMWARE / "build" / LIBRARY_NAME
"""Where `make -C firmware host` puts the library, and where it is built on first use."""
ENVIRONMENT = "IXI_FIRMWARE_LIB"
"""A library to load instead (used as it is: never built nor checked for staleness)."""
MAKEFILE_VARIABLES = ("CORE_SOURCES", "HOST_SOURCES", "STRICT", "HOST_FLAGS")
"""What firmware/Makefile's host target compiles, one line each (as tests/firmware reads them)."""

_loaded: dict[Path, Library] = {}
_loading = threading.Lock()


def library_path() -> Path:
    """`$IXI_FIRMWARE_LIB`, else firmware/build/libixi_firmware.so, built first if missing or
    older than a source, header or the Makefile."""
    given = os.environ.get(ENVIRONMENT)
    if given:
        path = Path(given)
        if not path.is_file():
            raise CFirmwareError(
                f"${ENVIRONMENT} = {given}: no such file: point it at a built library "
                f"(`make -C firmware host` builds firmware/build/{LIBRARY_NAME}), or unset it "
                "to have firmware/'s built on first use"
            )
        return path
    if not _current(DEFAULT_PATH):
        build(DEFAULT_PATH)
    return DEFAULT_PATH


def load_library() -> Library:
    """The library of `library_path`, loaded once per process."""
    with _loading:
        path = library_path()
        if path not in _loaded:
            _loaded[path] = Library(path)
        return _loaded[path]


def makefile_variable(name: str) -> list[str]:
    """The words of `NAME := ...` in firmware/Makefile."""
    makefile = FIRMWARE / "Makefile"
    if not makefile.is_file():
        raise CFirmwareError(
            f"{makefile}: not found, so the C firmware cannot be built (an installed package "
            f"has no firmware sources): build it in a clone and set ${ENVIRONMENT}"
        )
    match = re.search(rf"^{name} :?= (.*)$", makefile.read_text(encoding="utf-8"), re.MULTILINE)
    if match is None:
        raise CFirmwareError(f"{makefile} defines no {name} on one line")
    return match.group(1).split()


def _inputs() -> list[Path]:
    """Every file the host library is built from: the sources, the headers, the Makefile."""
    sources = makefile_variable("CORE_SOURCES") + makefile_variable("HOST_SOURCES")
    headers = sorted((FIRMWARE / "core").glob("*.h")) + sorted((FIRMWARE / "host").glob("*.h"))
    return [FIRMWARE / s for s in sources] + headers + [FIRMWARE / "Makefile"]


def _current(path: Path) -> bool:
    if not path.is_file():
        return False
    built = path.stat().st_mtime
    return all(p.stat().st_mtime <= built for p in _inputs() if p.exists())


def build(path: Path = DEFAULT_PATH) -> Path:
    """Compile the core and the host ABI into `path` with the Makefile's host flags.

    Processes that start at once (a test module's twins) build once: a lock file beside the
    library serialises them, and the library appears by an atomic rename, never half written."""
    compiler = shutil.which("gcc")
    if compiler is None:
        raise CFirmwareError(
            f"gcc is not installed, so the C firmware ({path}) cannot be built: install gcc "
            f"(apt-get install gcc), run `make -C firmware host`, or set ${ENVIRONMENT}"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f".{path.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if _current(path):  # another process built it meanwhile
            return path
        flags = [word for name in MAKEFILE_VARIABLES[2:] for word in makefile_variable(name)]
        sources = [str(FIRMWARE / s) for name in MAKEFILE_VARIABLES[:2]
                   for s in makefile_variable(name)]  # fmt: skip
        partial = path.with_name(f".{path.name}.{os.getpid()}")
        command = [compiler, *flags, "-o", str(partial), *sources, "-lm"]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            partial.unlink(missing_ok=True)
            raise CFirmwareError(f"building the C firmware failed: {' '.join(command)}\n"
                                 f"{done.stderr.strip()}")  # fmt: skip
        partial.replace(path)
    return path
