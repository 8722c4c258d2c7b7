"""One motion being edited: its versions, undo history, derived data and autosave, shared by
every browser tab that shows it.

The session is the single source of truth: tabs call its edit methods and render the
`Snapshot`s it publishes, so two tabs on one motion always agree. One worker thread per session
does the slow work in order: it applies the latest gizmo pose (coalescing a drag's stream of
updates into one computation at a time), reviews every version it shows (a drag's previews
too: the whole review, not a cheaper part of it) and saves.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from engine.errors import IxiError
from engine.motion import Motion
from studio.editor import derived, edits
from studio.editor.derived import Derived
from studio.editor.history import History
from studio.service import Change, Studio
from studio.store import MotionNotFoundError, StoreConflictError

FloatArray = npt.NDArray[np.float64]
log = logging.getLogger(__name__)

SAVE_DELAY_S = 0.5
"""Autosave waits this long after the last edit, so that typing a number saves once. A drag's
release, an undo and a redo are whole gestures: they save at once, so that the curves page and
every other follower of the library sees them without the wait."""


@dataclass(frozen=True)
class Snapshot:
    """What every tab on a motion renders: one consistent state of the session."""

    name: str
    motion: Motion
    """The version shown: the committed one, or the drag preview while a keyframe is dragged."""
    version: int
    """Increases with every new motion (edit, undo, redo, drag update, library change)."""
    committed: int
    """The version of the last committed motion (the one undo steps back from)."""
    derived: Derived | None
    """The review of `motion` or, while it is being computed, of an earlier version; None
    until the first one is done."""
    dragging: frozenset[int]
    """Ids of the tabs dragging a keyframe now."""
    saved_sha256: str | None
    """The library's version this session last saved or loaded; None if it is not there."""
    save_error: str
    """Why the last save failed, or ""."""
    undo_label: str | None
    redo_label: str | None
    note: str
    """The last thing that happened that people should know, e.g. a change from the API."""

    @property
    def saved(self) -> bool:
        """The library holds exactly the motion shown."""
        return self.saved_sha256 is not None and self.saved_sha256 == self.motion.sha256()

    @property
    def review_current(self) -> bool:
        """The derived data are the review of the motion shown."""
        d = self.derived
        return d is not None and d.version == self.version


@dataclass
class _Drag:
    tab: int
    keyframe: int
    pose: FloatArray
    received_s: float
    end: bool = False


@dataclass
class _Work:
    """What the worker has to do, all coalesced: only the latest of each kind matters."""

    drag: _Drag | None = None
    review: bool = False
    save_at_s: float | None = None
    changes: list[Change] = field(default_factory=list)


class Session:
    """Edits of the library motion ``name``; `close` saves what is unsaved and stops."""

    def __init__(self, studio: Studio, name: str, origin: str) -> None:
        stored = studio.store.get(name)
        self.studio, self.name, self.origin = studio, name, origin
        self._lock = threading.Condition()
        self._history = History(stored.motion, "open")
        self._version = 0
        self._committed = 0
        self._preview: Motion | None = None
        self._derived: Derived | None = None
        self._dragging: dict[int, int] = {}
        self._saved_sha256: str | None = stored.sha256
        self._save_error = ""
        self._note = ""
        self._work = _Work(review=True)
        self._listeners: list[Callable[[Snapshot], None]] = []
        self._closed = False
        self._timestamping = studio.timestamping
        self._worker = threading.Thread(target=self._run, name=f"editor-{name}", daemon=True)
        self._worker.start()
        self._unsubscribe_model = studio.subscribe_model(lambda _model: self.model_changed())

    # --- what tabs call ------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        with self._lock:
            return self._snapshot()

    def attach(self, listener: Callable[[Snapshot], None]) -> Callable[[], None]:
        """Publish every new snapshot to ``listener`` (from the worker thread); returns the
        function that detaches it."""
        with self._lock:
            self._listeners.append(listener)

        def detach() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return detach

    def apply(self, edit: Callable[[Motion], Motion], label: str) -> Motion:
        """Commit ``edit`` of the current motion as one undo step; returns the new motion.
        Raises what the edit raises (`EditError`, `MotionError`), leaving everything as it was."""
        with self._lock:
            motion = edit(self._history.current)
            if motion.sha256() != self._history.current.sha256():
                self._history.push(motion, label)
                self._changed()
            return motion

    def undo(self) -> bool:
        with self._lock:
            if not self._history.can_undo:
                return False
            self._history.undo()
            self._changed(save_delay_s=0.0)
            return True

    def redo(self) -> bool:
        with self._lock:
            if not self._history.can_redo:
                return False
            self._history.redo()
            self._changed(save_delay_s=0.0)
            return True

    def drag(self, tab: int, phase: str, keyframe: int, pose: FloatArray) -> None:
        """A gizmo event of ``tab`` for ``keyframe``: "start", "update" or "end". Cheap: it
        stores the latest pose for the worker and returns (safe on viser's event loop)."""
        with self._lock:
            now = time.perf_counter()
            if phase == "start":
                self._dragging[tab] = keyframe
            elif tab not in self._dragging:
                # An update after the end (out of order), or for a drag that never started.
                return
            end = phase == "end"
            if end:
                del self._dragging[tab]
            self._work.drag = _Drag(tab, keyframe, np.array(pose, dtype=np.float64), now, end)
            self._lock.notify_all()

    @property
    def timestamping(self) -> bool:
        """Whether the preview's loops feed back the chapter-8 time-stamped estimate (the
        robot's firmware option) instead of the raw count: one choice for every tab."""
        return self._timestamping

    def set_timestamping(self, on: bool) -> None:
        """Review again with the other feedback; the motion itself does not change."""
        with self._lock:
            if self._timestamping == on:
                return
            self._timestamping = on
            self._work.review = True
            self._lock.notify_all()

    def model_changed(self) -> None:
        """The studio's reviews run on another model now (a robot's calibration): review the
        motion again; the motion itself does not change."""
        with self._lock:
            self._work.review = True
            self._lock.notify_all()

    def library_changed(self, change: Change) -> None:
        """A save or delete of this motion from elsewhere (the API, another session)."""
        if change.origin == self.origin:
            return
        with self._lock:
            self._work.changes.append(change)
            self._lock.notify_all()

    def close(self, timeout_s: float = 5.0) -> None:
        """Save what is unsaved, then stop the worker."""
        self._unsubscribe_model()
        with self._lock:
            self._closed = True
            self._lock.notify_all()
        self._worker.join(timeout_s)

    # --- the worker ----------------------------------------------------------------------

    def _changed(self, note: str = "", save_delay_s: float = SAVE_DELAY_S) -> None:
        """A new committed motion (lock held): derive it, save it soon, tell the tabs."""
        self._version += 1
        self._committed = self._version
        self._preview = None
        self._note = note
        self._work.review = True
        self._work.save_at_s = time.monotonic() + save_delay_s
        self._lock.notify_all()

    def _snapshot(self) -> Snapshot:
        motion = self._preview if self._preview is not None else self._history.current
        return Snapshot(
            name=self.name,
            motion=motion,
            version=self._version,
            committed=self._committed,
            derived=self._derived,
            dragging=frozenset(self._dragging),
            saved_sha256=self._saved_sha256,
            save_error=self._save_error,
            undo_label=self._history.undo_label,
            redo_label=self._history.redo_label,
            note=self._note,
        )

    def _publish(self) -> None:
        with self._lock:
            snapshot, listeners = self._snapshot(), list(self._listeners)
        for listener in listeners:
            try:
                listener(snapshot)
            except Exception:  # one broken tab must not stop the others or the worker
                log.exception("an editor tab failed to render %s", self.name)

    def _run(self) -> None:
        self._publish()
        while True:
            with self._lock:
                while not self._ready():
                    self._lock.wait(self._wait_s())
                if self._closed and self._idle():
                    break
                work = self._take()
            try:
                work()
            except Exception:  # keep the session alive; the tabs see the last good state
                log.exception("editor session %s failed", self.name)
            self._publish()
        self._save()

    def _idle(self) -> bool:
        w = self._work
        return w.drag is None and not w.changes

    def _ready(self) -> bool:
        w = self._work
        due = w.save_at_s is not None and time.monotonic() >= w.save_at_s and not self._dragging
        return self._closed or bool(w.drag or w.changes or w.review or due)

    def _wait_s(self) -> float | None:
        """Until the save is due; while a drag lasts, until the next gizmo event wakes us."""
        at = self._work.save_at_s
        if at is None or self._dragging:
            return None
        return max(0.0, at - time.monotonic()) + 1e-3

    def _take(self) -> Callable[[], None]:
        """The next job (lock held), most urgent first: a drag, a library change, the review,
        a save."""
        w = self._work
        if w.drag is not None:
            drag, w.drag = w.drag, None
            return lambda: self._apply_drag(drag)
        if w.changes:
            change = w.changes.pop(0)
            return lambda: self._load(change)
        version, motion = self._version, self._snapshot().motion
        if w.review:
            w.review = False
            return lambda: self._derive(version, motion, time.perf_counter())
        w.save_at_s = None
        return self._save

    def _apply_drag(self, drag: _Drag) -> None:
        with self._lock:
            base = self._history.current
            if drag.keyframe >= len(base.times_s):
                return  # another tab deleted it meanwhile
            try:
                motion = edits.set_pose(base, drag.keyframe, drag.pose)
            except IxiError:
                return
            if drag.end:
                if motion.sha256() != base.sha256():
                    self._history.push(motion, f"move keyframe {drag.keyframe}")
                self._changed(save_delay_s=0.0)
                self._work.review = False  # reviewed right below, with the drag's timestamp
                version = self._version
            else:
                self._version += 1
                self._preview, version = motion, self._version
        self._derive(version, motion, drag.received_s, keep=drag.end)

    def _derive(self, version: int, motion: Motion, received_s: float, keep: bool = True) -> None:
        """Review ``motion`` (``keep``: in the studio's cache; not a drag's previews)."""
        review = self.studio.review(motion, timestamping=self.timestamping, keep=keep)
        with self._lock:
            # A later version's review may have landed first (an undo during a review).
            if self._derived is None or self._derived.version <= version:
                self._derived = derived.full(motion, version, review, received_s, not keep)

    def _save(self) -> None:
        with self._lock:
            motion = self._history.current
            base = self._saved_sha256
            if base == motion.sha256():
                return
        try:
            stored = self.studio.save(self.name, motion, base_sha256=base or "", origin=self.origin)
        except StoreConflictError as exc:
            with self._lock:
                self._save_error = str(exc)
                self._work.changes.append(Change(self.name, exc.current_sha256, "another writer"))
            return
        except IxiError as exc:
            with self._lock:
                self._save_error = str(exc)
            return
        except OSError as exc:
            with self._lock:
                self._save_error = f"cannot save {self.name}: {exc}"
            return
        with self._lock:
            self._saved_sha256, self._save_error = stored.sha256, ""

    def _load(self, change: Change) -> None:
        """Take the library's version after a change from elsewhere: it becomes one more undo
        step, so a local edit it replaced is one undo away."""
        try:
            stored = self.studio.store.get(self.name)
        except MotionNotFoundError:
            with self._lock:
                self._saved_sha256 = None
                self._note = (
                    f"{self.name} was deleted from the library ({change.origin or 'elsewhere'}); "
                    "the next edit saves it again"
                )
            return
        with self._lock:
            self._save_error = ""
            self._saved_sha256 = stored.sha256
            if stored.sha256 == self._history.current.sha256():
                return
            self._history.push(
                stored.motion, f"library version from {change.origin or 'elsewhere'}"
            )
            self._changed(
                f"{self.name} changed in the library ({change.origin or 'elsewhere'}): showing "
                "that version; undo brings back the one before"
            )
            self._work.save_at_s = None  # it is the library's version already
