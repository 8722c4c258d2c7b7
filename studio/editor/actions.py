"""What a person's inputs in a tab do: edits of the motion through its session, undo and redo,
"Make feasible", the library's files, and the robot's buttons.

Every action runs on the tab's inbox thread, in the order the inputs were made. An edit the
motion cannot take is refused with a notification that says why, and changes nothing. Actions
never reach into the tab: what they need of it (the selected keyframe, the playhead) comes as
arguments, and what the tab should show next (a keyframe to select, another motion's session)
is their return value.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import viser

from engine.errors import IxiError
from engine.motion import Motion
from studio.editor import edits
from studio.editor.context import EditorContext
from studio.editor.derived import Derived, classes_of_review
from studio.editor.handles import Inbox
from studio.editor.pull import confirm_pull, describe, plan_pull
from studio.editor.review_panel import confirm_retime
from studio.editor.robot_panel import RobotBackend
from studio.editor.session import Session, Snapshot
from studio.motion_file import motion_file_text
from studio.store import StoreError, check_name

KeyframeEdit = Callable[[Motion, int], Motion]


class Actions:
    """The actions of one tab on ``session``, the motion it shows (the tab sets `session`
    again when it opens another). ``client`` and ``inbox`` are the tab's browser and thread:
    notifications, downloads and the retime dialog go there."""

    def __init__(
        self, context: EditorContext, session: Session, client: viser.ClientHandle, inbox: Inbox
    ) -> None:
        self.context, self.session, self.client, self.inbox = context, session, client, inbox

    def notify_error(self, exc: Exception) -> None:
        self.client.add_notification("Not possible", str(exc), color="red", auto_close_seconds=10.0)

    # --- edits ---------------------------------------------------------------------------

    def apply(self, edit: Callable[[Motion], Motion], label: str) -> Motion | None:
        """``edit`` committed through the session, or None (and a notification) if refused."""
        try:
            return self.session.apply(edit, label)
        except IxiError as exc:
            self.notify_error(exc)
            return None

    def keyframe(self, k: int | None, edit: KeyframeEdit, label: str) -> bool:
        """``edit`` of keyframe ``k`` (the selected one); False if it was refused or none is
        selected: the keyframe's fields should then show the motion's values again."""
        if k is None:
            return False
        return self.apply(lambda m: edit(m, k), f"{label} of keyframe {k}") is not None

    def set_component(self, k: int | None, j: int, value: float) -> bool:
        return self.keyframe(k, lambda m, k: edits.set_component(m, k, j, value), "set pose")

    def set_time(self, k: int | None, t_s: float) -> bool:
        return self.keyframe(k, lambda m, k: edits.set_time(m, k, t_s), "move in time")

    def set_interpolation(self, k: int | None, kind: str) -> bool:
        return self.keyframe(k, lambda m, k: edits.set_interpolation(m, k, kind), "interpolate")

    def mirror_keyframe(self, k: int | None) -> bool:
        return self.keyframe(k, edits.mirror, "mirror")

    def mirror_motion(self) -> None:
        self.apply(edits.mirror, "mirror the motion")

    def _insert(self, edit: Callable[[Motion], tuple[Motion, int]], label: str) -> int | None:
        """An edit that makes a keyframe: its index, for the tab to select; None if refused."""
        made: list[int] = []

        def run(motion: Motion) -> Motion:
            result, index = edit(motion)
            made.append(index)
            return result

        return made[0] if self.apply(run, label) is not None and made else None

    def add_keyframe(self, t_s: float) -> int | None:
        """A keyframe at the playhead ``t_s``; its index, or None if refused."""
        return self._insert(lambda m: edits.add_at(m, t_s), f"add keyframe at {t_s:.2f} s")

    def duplicate_keyframe(self, k: int | None) -> int | None:
        """A copy of keyframe ``k``; its index, or None."""
        if k is None:
            return None
        return self._insert(lambda m: edits.duplicate(m, k), f"duplicate keyframe {k}")

    def delete_keyframe(self, k: int | None) -> int | None:
        """Keyframe ``k`` deleted; the one to select instead, or None if nothing changed."""
        if k is None or not self.apply(lambda m: edits.delete(m, k), f"delete keyframe {k}"):
            return None
        return max(0, k - 1)

    def undo(self) -> None:
        self.session.undo()

    def redo(self) -> None:
        self.session.redo()

    def make_feasible(self, preview: Callable[[Derived | None], None]) -> None:
        """The retime of the reviewed motion in a dialog with its before and after. Where it is
        better (`engine.retime.is_better`) it is handed to ``preview`` to show beside the
        current review until the person accepts it (one undo step) or cancels
        (``preview(None)``); where it is not, the dialog says why and offers no Accept."""
        session = self.session
        snapshot = session.snapshot()
        d = snapshot.derived
        if not snapshot.review_current or d is None:
            return
        before, base = d.review, snapshot.motion
        try:
            after = self.context.studio.retime(base, timestamping=session.timestamping)
        except IxiError as exc:
            self.notify_error(exc)
            return
        if not after.better:
            confirm_retime(self.client.gui, self.inbox, before, after, None, lambda: None)
            return
        r = after.review
        classes = classes_of_review(r)
        shown = Derived(-1, after.motion, r.t_s, r.poses, classes, r, time.perf_counter())

        def accept() -> None:
            def retimed(motion: Motion) -> Motion:
                if motion.sha256() != base.sha256():
                    raise edits.EditError("the motion changed meanwhile: make feasible again")
                return after.motion

            self.apply(retimed, "make feasible (retime)")

        preview(shown)
        confirm_retime(self.client.gui, self.inbox, before, after, accept, lambda: preview(None))

    def pull_inside(self, k: int | None, preview: Callable[[Derived | None], None]) -> None:
        """Keyframe ``k`` (None: every keyframe too close to the workspace's edge) pulled to the
        nearest pose that keeps the library's margin (`studio.editor.pull`), its review handed
        to ``preview`` beside a dialog that says how far each moves: Apply is one undo step."""
        session = self.session
        base = session.snapshot().motion
        try:
            plan = plan_pull(self.context.studio.geometry, base, k)
            text = describe(plan, base)
            if not plan.moved_any:
                confirm_pull(self.client.gui, self.inbox, text, None, lambda: None)
                return
            r = self.context.studio.review(plan.motion, timestamping=session.timestamping)
        except IxiError as exc:
            self.notify_error(exc)
            return
        classes = classes_of_review(r)
        shown = Derived(-1, plan.motion, r.t_s, r.poses, classes, r, time.perf_counter())

        def apply() -> None:
            def pulled(motion: Motion) -> Motion:
                if motion.sha256() != base.sha256():
                    raise edits.EditError("the motion changed meanwhile: pull inside again")
                return plan.motion

            self.apply(pulled, "pull inside")

        preview(shown)
        confirm_pull(self.client.gui, self.inbox, text, apply, lambda: preview(None))

    # --- the library ---------------------------------------------------------------------

    def open(self, name: str) -> Session | None:
        """The session of library motion ``name`` for the tab to show; None if it is the one
        shown already or cannot be opened (a notification says why)."""
        if name == self.session.name:
            return None
        return self._opened(lambda: name)

    def new(self, name: str) -> Session | None:
        """A new motion (two keyframes at home) named ``name`` or a free variant, opened."""

        def create() -> str:
            if not name:
                raise StoreError("give the new motion a name first (letters, digits, - and _)")
            blank = edits.blank(check_name(name))
            return self.context.studio.create(name, blank, self.context.origin).motion.name

        return self._opened(create)

    def save_as(self, name: str) -> Session | None:
        """The motion shown saved under the new ``name`` and opened; a taken name is refused."""

        def save() -> str:
            if not name:
                raise StoreError("type the new name first (letters, digits, - and _)")
            motion = self.session.snapshot().motion
            return self.context.studio.save_as(name, motion, self.context.origin).motion.name

        return self._opened(save)

    def import_file(self, filename: str, data: bytes) -> Session | None:
        """An uploaded ``ixi-motion/1`` file as a new library motion, opened."""
        studio, origin = self.context.studio, self.context.origin
        return self._opened(lambda: studio.import_file(filename, data, origin).motion.name)

    def _opened(self, name: Callable[[], str]) -> Session | None:
        """The session of the motion ``name()`` leaves in the library, or None (notified)."""
        try:
            return self.context.open_session(name())
        except IxiError as exc:
            self.notify_error(exc)
            return None

    def export(self) -> None:
        motion = self.session.snapshot().motion
        # Saved at once: without it viser shows a notification whose link must be clicked.
        self.client.send_file_download(
            f"{motion.name}.json", motion_file_text(motion).encode("utf-8"), save_immediately=True
        )

    # --- the robot -----------------------------------------------------------------------

    def _robot(self, call: Callable[[RobotBackend], None]) -> None:
        """``call`` the link; its failures (its own exception types) are shown."""
        robot = self.context.robot
        if robot is None:
            return
        try:
            call(robot)
        except Exception as exc:  # the link's errors are its own types: show them all
            self.notify_error(exc)

    def connect(self, port: str) -> None:
        self._robot(lambda robot: robot.connect(port))

    def disconnect(self) -> None:
        self._robot(lambda robot: robot.disconnect())

    def stop(self) -> None:
        self._robot(lambda robot: robot.stop())

    def estop(self) -> None:
        self._robot(lambda robot: robot.estop())

    def play_on_robot(self, blocker: Callable[[Snapshot], str | None]) -> None:
        """Play the motion as the library holds it, unless ``blocker`` says why not (shown)."""
        snapshot = self.session.snapshot()
        why = blocker(snapshot)
        if why is not None:
            self.client.add_notification("Cannot play", why, auto_close_seconds=6.0)
            return
        sha256 = snapshot.motion.sha256()
        self._robot(lambda robot: robot.play(snapshot.name, sha256))
