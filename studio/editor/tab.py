"""One browser tab: its scene and panels, its playhead and selection, wired to a motion session.

A tab owns only what is its own (where its playhead is, which keyframe it has selected, what it
shows); the motion and everything derived from it belong to the `Session`, whose snapshots the
tab renders. Handle assignments happen inside ``client.atomic()`` so that the browser applies
each update in one frame. A person's inputs arrive through the tab's `Inbox`, in order, on the
tab's own thread; the session's snapshots arrive on the session's worker thread, and animation
frames on the editor's animator: one lock keeps them from interleaving.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import numpy.typing as npt
import viser

from engine.motion import Motion
from studio.editor.actions import Actions
from studio.editor.context import EditorContext
from studio.editor.derived import Derived
from studio.editor.ghost import Ghost
from studio.editor.gizmo import GIZMO_SCALE_MM as GIZMO_SCALE_MM  # the tests grab it by this
from studio.editor.gizmo import add_gizmo, dragged_pose, show_gizmo
from studio.editor.handles import Inbox
from studio.editor.path import PathView
from studio.editor.robot_panel import RobotEvent
from studio.editor.robot_scene import RobotScene, Style, solve
from studio.editor.session import Session, Snapshot
from studio.editor.shortcuts import add_shortcuts
from studio.editor.sound_wiring import SoundWiring
from studio.editor.tab_panels import build_panels
from studio.editor.timeline import advance

FloatArray = npt.NDArray[np.float64]

PLOT_PERIOD_S = 0.25
"""The charts' playhead moves at most this often: each move resends the charts' data (about
100 kB), and a line that jumps four times a second reads as moving."""


class Tab:
    """The editor as one browser tab shows it; ``context`` is the editor that hosts it."""

    def __init__(
        self, context: EditorContext, client: viser.ClientHandle, session: Session
    ) -> None:
        self.context, self.client, self.id = context, client, client.client_id
        self.studio, self.geometry = context.studio, context.studio.geometry
        self._lock = threading.RLock()
        self.inbox = Inbox(f"editor-tab-{self.id}")
        self.actions = Actions(context, session, client, self.inbox)
        self.playhead_s = 0.0
        self.playing = False
        self.loop = False
        self.selected: int | None = 0
        self._drag_keyframe: int | None = None
        self._last_tick_s = time.monotonic()
        self._snapshot: Snapshot | None = None
        self._drawn: dict[str, object] = {}
        self._pose_dirty = True
        self._plots_at_s = 0.0
        self._plots_t: float | None = None
        self._retime_preview: Derived | None = None
        self._library_dirty = False
        self._closed = False
        self.sound = SoundWiring(
            None, self.studio, self.actions, self.inbox, lambda: self.session.name,
            self._rendering, context.api_url,
        )  # fmt: skip
        with client.atomic():
            self._build_scene()
            p = build_panels(self)
        self.sound.panel = p.sound
        self.header, self.timeline, self.keyframes = p.header, p.timeline, p.keyframes
        self.workspace, self.magnified, self.review, self.plots = (
            p.workspace,
            p.magnified,
            p.review,
            p.plots,
        )
        self.library, self.robot_panel = p.library, p.robot_panel
        self.shortcuts = add_shortcuts(client.gui, self)
        self._detach = session.attach(self.render)
        self.render(session.snapshot())

    @property
    def session(self) -> Session:
        """The session of the motion this tab shows: its actions' (`show_session` changes it)."""
        return self.actions.session

    # --- building ------------------------------------------------------------------------

    def _build_scene(self) -> None:
        scene, g = self.client.scene, self.geometry
        self.robot = RobotScene(scene, g, Style("/robot", labels=True))
        self.ghost = Ghost(scene, g)
        self.path = PathView(scene, lambda k: self.inbox.post(lambda: self.pick(k)))
        self.gizmo = add_gizmo(scene)
        self.gizmo.on_update(self._on_gizmo)

    # --- rendering -----------------------------------------------------------------------

    @contextmanager
    def _rendering(self) -> Iterator[None]:
        with self._lock, self.client.atomic():
            yield

    def render(self, snapshot: Snapshot) -> None:
        """Show ``snapshot``: only what changed since the last one is assigned."""
        recorded: Derived | None = None
        with self._rendering():
            if self._closed or not self.context.connected(self.id):
                return
            self._snapshot = snapshot
            motion = snapshot.motion
            if motion is not self._drawn.get("motion"):
                self._show_motion(motion, snapshot)
            d = self._retime_preview or snapshot.derived
            if d is not None and d is not self._drawn.get("derived"):
                self.path.show_path(d.poses, d.classes)
                self.magnified.show_path(d.poses, d.classes)
                self._drawn["derived"] = recorded = d
                self._pose_dirty = True  # the ghost follows the review
                if d.review is not self._drawn.get("review"):
                    self.plots.show_review(d.review)
                    self._drawn["review"] = d.review
            current = snapshot.review_current or self._retime_preview is not None
            self.review.show(d.review if d is not None else None, current)
            self.header.show(snapshot, self.context.api_url)
            self.robot_panel.dirty = True
            self._show_pose()
            if snapshot.note and snapshot.note != self._drawn.get("note"):
                self.client.add_notification("Library", snapshot.note, auto_close_seconds=8.0)
            self._drawn["note"] = snapshot.note
        if recorded is not None:
            self.context.record_latency(time.perf_counter() - recorded.received_s, recorded)

    def _show_motion(self, motion: Motion, snapshot: Snapshot) -> None:
        count = len(motion.times_s)
        if self.selected is not None and self.selected >= count:
            self.selected = count - 1
        self._drawn["motion"] = motion
        self.path.show_keyframes(motion.poses[:, :3], self.selected)
        self.magnified.show_keyframes(motion.poses, self.selected)
        self.keyframes.show(motion, self.selected)
        self.sound.motion_shown(motion)
        self.timeline.show_motion(motion.duration_s, motion.times_s, motion.loop)
        if motion.loop:
            self.loop = True
        self.playhead_s = min(self.playhead_s, motion.duration_s)
        if self._drawn.get("library") != snapshot.name:
            # Not on every motion: listing the library reads its folder, and a drag makes a
            # new motion 20 times a second. `library_changed` lists it again.
            self.library.show(self.studio.store.names(), snapshot.name)
            self._drawn["library"] = snapshot.name
        if self._drag_keyframe is None:
            # While this tab drags, the browser moves the gizmo itself: setting it from here
            # would fight the pointer.
            show_gizmo(self.gizmo, motion, self.selected)
        self._pose_dirty = True

    def _show_pose(self) -> None:
        """The robot at the playhead, the ghost, the workspace clouds and the timeline."""
        snapshot = self._snapshot
        if snapshot is None or not self._pose_dirty:
            return
        self._pose_dirty = False
        motion = snapshot.motion
        t = min(max(self.playhead_s, 0.0), motion.duration_s)
        pose = motion.at_time(t)[0]
        self.robot.show(solve(self.geometry, pose))
        self.magnified.show_pose(pose)
        self.ghost.show(snapshot, t, bool(self.workspace.show_ghost.value))
        self.workspace.show_studio(self.studio, pose)
        self.timeline.show_time(t, self.playing)

    def tick(self, now_s: float) -> None:
        """One animation frame (from the editor's animator thread)."""
        with self._rendering():
            if self._closed or not self.context.connected(self.id):
                return
            if self._library_dirty:
                self._library_dirty = False
                self.library.show(self.studio.store.names(), self.session.name)
            if self.playing and self._snapshot is not None:
                motion, dt_s = self._snapshot.motion, now_s - self._last_tick_s
                end_s, loop = motion.duration_s, self.loop or motion.loop
                self.playhead_s, self.playing = advance(self.playhead_s, dt_s, end_s, loop)
                self._pose_dirty = True
            self._last_tick_s = now_s
            if self.workspace.wanted and self.studio.table() is None:
                self._pose_dirty = True  # show the build's progress
            self._show_pose()
            if self._plots_t != self.playhead_s and now_s - self._plots_at_s >= PLOT_PERIOD_S:
                self.plots.show_playhead(self.playhead_s)
                self._plots_t, self._plots_at_s = self.playhead_s, now_s
            sample = self.robot_panel.take_telemetry()
            if sample is not None and sample.motion == self.session.name:
                self.plots.show_measured(sample.t_s, sample.angles_rad)
                # The editor's robot follows the robot's play: the commanded pose beside the
                # measured one, at the time the robot has reached.
                self.playhead_s, self.playing, self._pose_dirty = sample.t_s, False, True
            self.robot_panel.poll(now_s)
            if self.robot_panel.dirty and self._snapshot is not None:
                blocker = self.robot_panel.blocker_of(self._snapshot)
                self.robot_panel.show(self.context.robot_ports(), blocker)

    # --- the playhead and the selection --------------------------------------------------

    def seek(self, t_s: float) -> None:
        with self._lock:
            self.playhead_s = t_s
            self._pose_dirty = True

    def toggle_play(self) -> None:
        with self._rendering():
            if self._snapshot is None:
                return
            if not self.playing and self.playhead_s >= self._snapshot.motion.duration_s - 1e-3:
                self.playhead_s = 0.0
            self.playing = not self.playing
            self._last_tick_s = time.monotonic()
            self._pose_dirty = True
            self._show_pose()

    def set_loop(self, loop: bool) -> None:
        self.loop = loop

    def pick(self, k: int) -> None:
        """Select keyframe k (a click on its marker or the list) and put the playhead on it."""
        with self._rendering():
            snapshot = self._snapshot
            if snapshot is None or not 0 <= k < len(snapshot.motion.times_s):
                return
            self.selected, self.playing = k, False
            self.playhead_s = float(snapshot.motion.times_s[k])
            self.path.show_keyframes(snapshot.motion.poses[:, :3], k)
            self.magnified.show_keyframes(snapshot.motion.poses, k)
            self.keyframes.show(snapshot.motion, k)
            show_gizmo(self.gizmo, snapshot.motion, k)
            self._pose_dirty = True
            self._show_pose()

    # --- editing -------------------------------------------------------------------------

    async def _on_gizmo(self, event: viser.TransformControlsEvent) -> None:
        """On viser's event loop, so in order: hand the pose over and return at once."""
        target = event.target
        self.drag(event.phase, np.asarray(target.position), np.asarray(target.wxyz))

    def drag(self, phase: str, position_mm: FloatArray, wxyz: FloatArray | None) -> None:
        """A gizmo event: "start", "update" or "end" at ``position_mm`` (3,) and ``wxyz`` (4,)
        (None: the keyframe keeps its orientation, as the magnified path's gizmo moves it).
        Takes no lock (it runs on the event loop): the session coalesces the poses."""
        snapshot = self._snapshot
        if phase == "start":
            self._drag_keyframe = self.selected
        k = self._drag_keyframe
        if k is None or snapshot is None or k >= len(snapshot.motion.times_s):
            return
        if phase == "end":
            self._drag_keyframe = None
        rpy = snapshot.motion.poses[k, 3:]
        if wxyz is None:
            pose = np.concatenate([np.asarray(position_mm, dtype=np.float64), rpy])
        else:
            pose = dragged_pose(position_mm, wxyz, rpy)
        self.session.drag(self.id, phase, k, pose)

    def edited(self, applied: bool) -> None:
        """After a person's edit of the selected keyframe: its fields show the motion's values
        (what was typed, or what the motion kept if it was refused), pushed to the page."""
        del applied  # either way: the page may show a value the motion does not hold
        self.show_keyframe_fields()

    def undo(self) -> None:
        self.step(self.actions.undo)

    def redo(self) -> None:
        self.step(self.actions.redo)

    def delete_selected(self) -> None:
        self.select_after_edit(self.actions.delete_keyframe(self.selected))

    def pick_next(self, step: int) -> None:
        """Select the keyframe ``step`` away from the selected one (the first if none is)."""
        snapshot, k = self._snapshot, self.selected
        if snapshot is not None:
            last = len(snapshot.motion.times_s) - 1
            self.pick(0 if k is None else min(max(k + step, 0), last))

    def step(self, step: Callable[[], None]) -> None:
        """Undo or redo: the motion it brings back is drawn in full."""
        self.redraw_motion()
        step()

    def select_after_edit(self, k: int | None) -> None:
        """Select ``k`` (None: leave the selection) in the motion the edit made; the session's
        snapshot follows."""
        if k is None:
            return
        with self._lock:
            self.selected = k
            self._drawn.pop("motion", None)

    def redraw_motion(self, derived: bool = False) -> None:
        """Draw the next snapshot's motion in full, as after an undo; ``derived``: its path
        too, now (a view's control changed)."""
        with self._lock:
            self._drawn.pop("motion", None)
            if derived:
                self._drawn.pop("derived", None)
        if derived:
            self.render(self.session.snapshot())

    def show_keyframe_fields(self) -> None:
        """The selected keyframe's fields again, as the session's motion has them now."""
        with self._rendering():
            self.keyframes.show(self.session.snapshot().motion, self.selected, push=True)

    def show_retime(self, preview: Derived | None) -> None:
        """Show a retime's review in place of the current one (None: back to the current)."""
        with self._lock:
            self._retime_preview = preview
            self._drawn.pop("derived", None)
            self._drawn.pop("review", None)
        self.render(self.session.snapshot())

    # --- library -------------------------------------------------------------------------

    def show_session(self, session: Session | None) -> None:
        """Show another session's motion (opened, created, saved as or imported); None or the
        session shown already: nothing changes."""
        if session is None or session is self.session:
            return
        with self._lock:
            self.actions.session = session
            self._detach()
            self.selected, self.playhead_s, self.playing = 0, 0.0, False
            self._drawn.clear()
            self._detach = session.attach(self.render)
        self.render(session.snapshot())

    def library_changed(self) -> None:
        """A motion was saved or deleted somewhere: the next frame lists the library again."""
        self._library_dirty = True

    def close(self) -> None:
        """The browser went away: stop listening to the session and stop the inbox."""
        with self._lock:
            self._closed = True
            self._detach()
            self.playing = False
        self.inbox.close()

    # --- the robot -----------------------------------------------------------------------

    def on_robot(self, event: RobotEvent) -> None:
        """A link event (from the link's thread): kept for the next frame to draw."""
        with self._lock:
            if self.robot_panel.on_event(event):
                self.plots.clear_measured()

    def mark_pose(self) -> None:
        with self._lock:
            self._pose_dirty = True
