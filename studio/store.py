"""The motion library on disk: a folder of motion files, saved atomically, with history.

Each motion lives in ``FOLDER/NAME.json``: read as ixi-motion/2 or /1 (migrated on read: the
same motion and hash), written as /2. A motion's soundtrack names a sound file beside it in the
folder (`MotionStore.sound_path`); the store keeps the reference, not the sound. A save writes a
temporary file, fsyncs and renames it over the old one (`studio.atomic`), after copying the old
version into ``FOLDER/.history/NAME/`` (the last `HISTORY_KEPT` are kept), so neither a crash nor
a kill during a save loses anything.
Saves of one motion are serialised, across threads by a lock and across processes by an
advisory lock file; a save or delete that names the version it started from (``base_sha256``,
the motion's `Motion.sha256`) fails with `StoreConflictError` when another save came first, so the
loser learns the current version instead of overwriting it. The locks are `LOCK_STRIPES`
stripes shared by hash of the lower-cased name, so that neither the lock files nor the locks in
memory grow with the names requests make up, and two names that differ only in case (one file
on macOS or Windows) always share one.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

from engine.errors import IxiError
from engine.motion import Motion, MotionError
from engine.motion_rules import check_name as check_motion_name
from studio.atomic import write_atomic
from studio.motion_file import MotionFileError, load_motion, motion_file_text

HISTORY_KEPT = 10
"""Previous versions kept per motion in ``.history/NAME/``."""
LOCK_STRIPES = 64
"""Lock files in ``.locks/`` (and locks in memory) that every name's saves share."""
EXISTING = "*"
"""A ``base_sha256`` that asks for any saved version (``If-Match: *``): the motion must exist."""
NAME_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
"""A motion's name is its file name: letters, digits, '-' and '_', nothing that could leave the
folder (no '/', '.', '..', or a drive)."""


class StoreError(IxiError):
    """A library operation was refused: a bad name, a missing motion."""


class MotionNotFoundError(StoreError):
    """No motion of that name in the library."""


class StoreConflictError(StoreError):
    """The motion changed since the version a save or delete started from."""

    def __init__(self, name: str, base_sha256: str, current_sha256: str | None) -> None:
        self.name, self.base_sha256, self.current_sha256 = name, base_sha256, current_sha256
        if not base_sha256:
            message = (
                f"motion {name!r} already exists (version {str(current_sha256)[:12]}…) and the "
                "request asked to create it: load it and apply the change to it"
            )
        elif current_sha256 is None and base_sha256 == EXISTING:
            message = f"motion {name!r} does not exist, and the request asked for a saved one"
        elif current_sha256 is None:
            message = (
                f"motion {name!r} does not exist, and the request named its version "
                f"{base_sha256[:12]}… (deleted since, or never saved)"
            )
        else:
            message = (
                f"motion {name!r} changed since version {base_sha256[:12]}…: it is now "
                f"{current_sha256[:12]}…; reload it and apply the change again"
            )
        super().__init__(message)


class NameCollisionError(StoreError):
    """A new motion's name differs only in case from a saved one's: one file on macOS and
    Windows, whose file systems ignore case."""


@dataclass(frozen=True)
class StoredMotion:
    """A motion as the library holds it."""

    motion: Motion
    sha256: str
    """`Motion.sha256` of the saved motion: what a review approves and a save's base names."""
    path: Path
    modified_s: float
    """The file's modification time, seconds since the epoch."""


def check_name(name: str) -> str:
    """``name`` if it is a valid motion name, else StoreError naming the rule: 1 to 64
    letters, digits, '-' or '_', and not a Windows device name (CON, NUL, COM1...)."""
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise StoreError(
            f"motion name {name!r} is not allowed: use 1 to 64 letters, digits, '-' or '_'"
        )
    try:
        check_motion_name(name)
    except MotionError as exc:
        raise StoreError(f"motion {exc}") from None
    return name


class MotionStore:
    """The library folder. Safe to share between threads and processes."""

    def __init__(self, folder: Path, history_kept: int = HISTORY_KEPT) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.history_kept = history_kept
        self._locks = [threading.Lock() for _ in range(LOCK_STRIPES)]
        self._parsed: dict[str, tuple[tuple[int, int, int], StoredMotion]] = {}
        self._parsed_lock = threading.Lock()

    def path(self, name: str) -> Path:
        return self.folder / f"{check_name(name)}.json"

    def sound_path(self, name: str) -> Path | None:
        """Where the saved motion ``name``'s soundtrack file is (or would be): beside it in the
        library; None when it has no soundtrack. Its file name is validated (no path, a sound
        extension), so the path cannot leave the folder. Whether the file exists is not
        checked: a sound may be copied in after the motion that names it."""
        soundtrack = self.get(name).motion.soundtrack
        return None if soundtrack is None else self.folder / soundtrack.file

    def names(self) -> list[str]:
        """The motions' names, sorted; files whose names are not motion names are ignored."""
        return sorted(p.stem for p in self.folder.glob("*.json") if NAME_RE.match(p.stem))

    def get(self, name: str) -> StoredMotion:
        path = self.path(name)
        try:
            status = path.stat()
        except FileNotFoundError:
            with self._parsed_lock:
                self._parsed.pop(name, None)
            raise MotionNotFoundError(f"no motion named {name!r} in {self.folder}") from None
        # A file is parsed once per version: a save renames a new inode into place, so the
        # (inode, size, mtime) key changes with every save, by this process or another.
        key = (status.st_ino, status.st_size, status.st_mtime_ns)
        with self._parsed_lock:
            cached = self._parsed.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        motion = load_motion(path)
        stored = StoredMotion(motion, motion.sha256(), path, status.st_mtime)
        with self._parsed_lock:
            self._parsed[name] = (key, stored)
        return stored

    def current_sha256(self, name: str) -> str | None:
        """The saved version's hash, or None when there is no such motion."""
        try:
            return self.get(name).sha256
        except MotionNotFoundError:
            return None

    def put(self, name: str, motion: Motion, base_sha256: str | None = None) -> StoredMotion:
        """Save ``motion`` as ``name`` (its own name is set to ``name``). With ``base_sha256``
        the save happens only if the saved version is still that one (a new motion: pass
        ``base_sha256=""`` to insist it does not exist yet, `EXISTING` that it does). A new
        name that differs only in case from a saved one raises `NameCollisionError`."""
        path = self.path(name)
        if motion.name != name:
            motion = replace(motion, name=name)
        text = motion_file_text(motion).encode("utf-8")
        with self._locked(name):
            current = self.current_sha256(name)
            if base_sha256 is not None and not _matches(base_sha256, current):
                raise StoreConflictError(name, base_sha256, current)
            if current is None:
                self._check_case(name)
            else:
                self._keep(name, path)
            try:
                write_atomic(path, text)
            except OSError as exc:
                raise MotionFileError(f"{path}: cannot write the motion: {exc}") from exc
            return StoredMotion(motion, motion.sha256(), path, path.stat().st_mtime)

    def delete(self, name: str, base_sha256: str | None = None) -> None:
        """Remove ``name`` (its last version stays in the history)."""
        path = self.path(name)
        if not path.exists():  # most refused deletes never take a lock
            raise MotionNotFoundError(f"no motion named {name!r} in {self.folder}")
        with self._locked(name):
            current = self.current_sha256(name)
            if current is None:
                raise MotionNotFoundError(f"no motion named {name!r} in {self.folder}")
            if base_sha256 is not None and not _matches(base_sha256, current):
                raise StoreConflictError(name, base_sha256, current)
            self._keep(name, path)
            path.unlink()

    def history(self, name: str) -> list[Path]:
        """Earlier versions of ``name``, oldest first."""
        folder = self.folder / ".history" / check_name(name)
        return sorted(folder.glob("*.json")) if folder.is_dir() else []

    def _keep(self, name: str, path: Path) -> None:
        """Copy the saved version into the history, then trim it to `history_kept`."""
        folder = self.folder / ".history" / name
        folder.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + f"{time.time_ns() % 10**9:09d}"
        write_atomic(folder / f"{stamp}.json", path.read_bytes())
        for old in self.history(name)[: -self.history_kept]:
            old.unlink(missing_ok=True)

    def _check_case(self, name: str) -> None:
        """Refuse a new ``name`` that another saved motion's differs from only in case."""
        folded = name.lower()
        for other in self.names():
            if other.lower() == folded and other != name:
                raise NameCollisionError(
                    f"motion name {name!r} differs only in case from the saved {other!r}: "
                    "on macOS and Windows they would be one file; choose another name, or "
                    f"save over {other!r}"
                )

    @contextlib.contextmanager
    def _locked(self, name: str) -> Iterator[None]:
        """One writer of ``name`` at a time: the stripe's lock in this process, and an advisory
        lock on ``.locks/STRIPE`` for other processes."""
        stripe = zlib.crc32(name.lower().encode()) % LOCK_STRIPES
        locks = self.folder / ".locks"
        locks.mkdir(exist_ok=True)
        with self._locks[stripe]:
            fd = os.open(locks / f"{stripe:02d}", os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                yield
            finally:
                os.close(fd)  # closing releases the flock


def _matches(base_sha256: str, current: str | None) -> bool:
    """Whether the saved version ``current`` is the one a request started from."""
    if base_sha256 == EXISTING:
        return current is not None
    return (base_sha256 or None) == current
