"""The studio's shared state: the library, the reviews, the workspace table, change events.

One `Studio` lives in the `ixi-studio serve` process; the REST API, the editor and the robot
link all go through it, so that an edit made in one place is what every other place sees.
Thread-safe: request handlers, viser callbacks and the link's thread call it concurrently.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from engine.control import DEFAULT_PLANT, RobotModel
from engine.geometry import Geometry
from engine.motion import Motion
from engine.retime import Retime, retime
from engine.review import Review, review
from engine.workspace_table import THESIS_GRID, WorkspaceTable
from studio import row_pool, workspace_cache
from studio.json_text import JsonTextError, parse_json
from studio.listeners import Listeners
from studio.motion_file import MotionFileError, parse_motion
from studio.store import MotionStore, StoreConflictError, StoredMotion, StoreError, check_name

REVIEWS_KEPT = 128
"""Reviews cached in memory, by (motion hash, profile fingerprint, plant, time stamping)."""
NAME_VARIANTS = 1000
"""A new motion whose name is taken gets the first free one of ``NAME-2`` … ``NAME-999``."""

TableState = Literal["absent", "building", "ready", "failed"]


@dataclass(frozen=True)
class Change:
    """A motion was saved or deleted: what listeners (editor tabs, the landing page) hear."""

    name: str
    sha256: str | None
    """The new version's hash; None when the motion was deleted."""
    origin: str = ""
    """Who made the change (an editor session id, "api"), so a tab can skip its own echo."""


@dataclass
class _Table:
    state: TableState = "absent"
    table: WorkspaceTable | None = None
    error: str = ""
    progress: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)


class Studio:
    """The library in ``library``, reviewed against ``geometry`` with the ``plant`` model, the
    loops fed back the count, or the time-stamped estimate where ``timestamping`` (the default
    of every review; one call may ask for the other)."""

    def __init__(
        self,
        library: Path,
        geometry: Geometry | None = None,
        plant: str = DEFAULT_PLANT,
        timestamping: bool = False,
    ) -> None:
        self.store = MotionStore(library)
        self.geometry = geometry or Geometry.default()
        self.plant = plant
        self.timestamping = timestamping
        self.fingerprint = self.geometry.fingerprint()
        """The profile's fingerprint, computed once: it keys every cached review."""
        self.robot: RobotModel | None = None
        """The calibrated robot whose wheels the reviews run on (`use_robot`); None: nominal."""
        self._reviews: OrderedDict[tuple[str, str, str, bool], tuple[Review, float]] = OrderedDict()
        self._reviews_lock = threading.Lock()
        self._listeners: Listeners[Change] = Listeners()
        self._model_listeners: Listeners[str] = Listeners()
        self._table = _Table()

    # --- motions ---------------------------------------------------------------------------

    def save(
        self, name: str, motion: Motion, base_sha256: str | None = None, origin: str = ""
    ) -> StoredMotion:
        saved = self.store.put(name, motion, base_sha256=base_sha256)
        self._notify(Change(name, saved.sha256, origin))
        return saved

    def delete(self, name: str, base_sha256: str | None = None, origin: str = "") -> None:
        self.store.delete(name, base_sha256=base_sha256)
        self._notify(Change(name, None, origin))

    def create(self, name: str, motion: Motion, origin: str = "") -> StoredMotion:
        """``motion`` as a new library motion named ``name``, or the first free variant of it
        (`free_name`) when ``name`` is taken; its stored name is the one it got."""
        base = check_name(name)
        while True:
            name = self.free_name(base)
            try:
                return self.save(name, motion, base_sha256="", origin=origin)
            except StoreConflictError:
                # Another writer took the name between the look and the save: look again,
                # unless no variant is left (the last one is what `free_name` falls back to).
                if name == self.free_name(base):
                    raise

    def save_as(self, name: str, motion: Motion, origin: str = "") -> StoredMotion:
        """``motion`` as a new library motion named exactly ``name``; a name that exists is
        refused (`StoreError`), and the motion there is left as it was."""
        check_name(name)
        if name in self.store.names():
            raise StoreError(f"a motion named {name!r} exists already: choose another name")
        return self.save(name, motion, base_sha256="", origin=origin)

    def import_file(self, filename: str, data: bytes, origin: str = "") -> StoredMotion:
        """The ``ixi-motion/1`` file ``data`` (uploaded as ``filename``) as a new library
        motion under its own name, or a free variant of it (`create`)."""
        try:
            motion = parse_motion(parse_json(data))
        except JsonTextError as exc:
            raise MotionFileError(f"{filename}: not a JSON motion file: {exc}") from None
        return self.create(motion.name, motion, origin=origin)

    def free_name(self, name: str) -> str:
        """``name`` if the library has no motion of that name, else the first of ``name-2``,
        ``name-3``, … that it has not (the last variant if every one is taken: its save is
        then refused as a conflict)."""
        names = set(self.store.names())
        candidate = name
        for i in range(2, NAME_VARIANTS):
            if candidate not in names:
                break
            candidate = f"{name}-{i}"
        return candidate

    def subscribe(self, listener: Callable[[Change], None]) -> Callable[[], None]:
        """Call ``listener`` after every save and delete (from the saving thread); returns the
        function that unsubscribes it."""
        return self._listeners.subscribe(listener)

    def _notify(self, change: Change) -> None:
        self._listeners.emit(change)

    # --- reviews ---------------------------------------------------------------------------

    def use_robot(self, robot: RobotModel | None) -> None:
        """Review on ``robot``'s own wheels from now on (a connected robot's calibration), or on
        the nominal plant (None). Reviews already made stay cached under their own model;
        `subscribe_model`'s listeners hear of a change, to review what they show again."""
        if robot == self.robot:
            return
        self.robot = robot
        self._model_listeners.emit(self.model)

    def subscribe_model(self, listener: Callable[[str], None]) -> Callable[[], None]:
        """Call ``listener(model)`` when the reviews' model changes (`use_robot`), from the
        changing thread; returns the function that unsubscribes it."""
        return self._model_listeners.subscribe(listener)

    @property
    def model(self) -> str:
        """Which model the reviews run on: the plant, or the calibrated robot's name."""
        return self._model_of(self.robot)

    def _model_of(self, robot: RobotModel | None) -> str:
        return self.plant if robot is None else f"{robot.plant}:{robot.name}"

    def review(self, motion: Motion, timestamping: bool | None = None, keep: bool = True) -> Review:
        """The review of ``motion``, from the cache when this exact motion was reviewed with
        the same feedback (``timestamping``; None: the studio's default). ``keep``: cache the
        result; False for a drag's previews, a new motion twenty times a second that nobody
        asks for again (each review holds several MB)."""
        stamped = self._stamped(timestamping)
        robot = self.robot  # read once: a robot may connect meanwhile
        key = (motion.sha256(), self.fingerprint, self._model_of(robot), stamped)
        with self._reviews_lock:
            cached = self._reviews.get(key)
            if cached is not None:
                self._reviews.move_to_end(key)
                return cached[0]
        result = review(
            motion,
            self.geometry,
            plant=self.plant,
            timestamping=stamped,
            parts=row_pool.parts(),
            robot=robot,
        )
        if not keep:
            return result
        with self._reviews_lock:
            self._reviews[key] = (result, time.time())
            while len(self._reviews) > REVIEWS_KEPT:
                self._reviews.popitem(last=False)
        return result

    def cached_review(self, motion_sha256: str, timestamping: bool | None = None) -> Review | None:
        """The review of the motion with this hash, if one was made; never computes."""
        found = self._cached(motion_sha256, timestamping)
        return None if found is None else found[0]

    def reviewed_at(self, motion_sha256: str, timestamping: bool | None = None) -> float | None:
        """When the motion with this hash was reviewed (seconds since the epoch), or None."""
        found = self._cached(motion_sha256, timestamping)
        return None if found is None else found[1]

    def _stamped(self, timestamping: bool | None) -> bool:
        return self.timestamping if timestamping is None else bool(timestamping)

    def _cached(self, motion_sha256: str, timestamping: bool | None) -> tuple[Review, float] | None:
        key = (motion_sha256, self.fingerprint, self.model, self._stamped(timestamping))
        with self._reviews_lock:
            return self._reviews.get(key)

    def retime(self, motion: Motion, timestamping: bool | None = None) -> Retime:
        """The retime of ``motion`` under the same model as `review`."""
        stamped = self._stamped(timestamping)
        first = self.review(motion, timestamping=stamped)
        return retime(
            motion, first, self.geometry, plant=self.plant, timestamping=stamped, robot=self.robot
        )

    # --- the workspace table ---------------------------------------------------------------

    def table_state(self) -> tuple[TableState, float, str]:
        """The table's state, its build progress in [0, 1] and the last error."""
        t = self._table
        return t.state, t.progress, t.error

    def table(self) -> WorkspaceTable | None:
        """The thesis-grid table if it is ready; else None (see `ensure_table`)."""
        return self._table.table

    def ensure_table(self, build: bool = True) -> None:
        """Load the table from the user cache, or (``build``) build it in a background thread:
        ~10 s on two cores the first time for a profile, instant after that."""
        t = self._table
        with t.lock:
            if t.state in ("building", "ready"):
                return
            cached = workspace_cache.load(self.geometry, THESIS_GRID)
            if cached is not None:
                t.table, t.state, t.progress = cached, "ready", 1.0
                return
            if not build:
                return
            t.state, t.progress, t.error = "building", 0.0, ""
        threading.Thread(target=self._build_table, name="workspace-build", daemon=True).start()

    def _build_table(self) -> None:
        t = self._table

        def progress(done: int, total: int) -> None:
            t.progress = done / total

        try:
            with workspace_cache.default_executor() as pool:
                table, _ = workspace_cache.load_or_build(
                    self.geometry, THESIS_GRID, executor=pool, progress=progress
                )
        except Exception as exc:  # a failed build must not take the service down
            t.state, t.error = "failed", f"{type(exc).__name__}: {exc}"
            return
        t.table, t.state, t.progress = table, "ready", 1.0
