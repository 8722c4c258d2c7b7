"""The session: one motion's versions, undo, drag coalescing, autosave and library changes."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from engine.motion import Motion
from studio.editor import edits
from studio.editor.session import Session, Snapshot
from studio.service import Change, Studio
from tests.studio.patience import HANG_S


class Seen:
    """The snapshots a session publishes, and a way to wait for one."""

    def __init__(self, session: Session) -> None:
        self.snapshots: list[Snapshot] = []
        self._cond = threading.Condition()
        session.attach(self._add)

    def _add(self, snapshot: Snapshot) -> None:
        with self._cond:
            self.snapshots.append(snapshot)
            self._cond.notify_all()

    def wait(self, predicate: Callable[[Snapshot], bool], timeout_s: float = HANG_S) -> Snapshot:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not (self.snapshots and predicate(self.snapshots[-1])):
                left = deadline - time.monotonic()
                assert left > 0, "the session did not get there"
                self._cond.wait(left)
            return self.snapshots[-1]


@pytest.fixture
def session(studio: Studio) -> Iterator[Session]:
    s = Session(studio, "nod-yes", "editor-test:nod-yes")
    yield s
    s.close()


def _raised(motion: Motion, k: int, dz: float) -> Motion:
    pose = motion.poses[k].copy()
    pose[2] += dz
    return edits.set_pose(motion, k, pose)


def test_edits_undo_and_redo_reach_every_listener(session: Session) -> None:
    seen = Seen(session)
    first = seen.wait(lambda s: s.review_current).motion
    edited = session.apply(lambda m: _raised(m, 1, 1.0), "raise keyframe 1")
    after = seen.wait(lambda s: s.motion.sha256() == edited.sha256() and s.review_current)
    assert after.undo_label == "raise keyframe 1" and after.derived is not None
    assert session.undo()
    assert seen.wait(lambda s: s.motion.sha256() == first.sha256()).redo_label == "raise keyframe 1"
    assert session.redo()
    seen.wait(lambda s: s.motion.sha256() == edited.sha256())
    assert not session.redo()


def test_a_refused_edit_changes_nothing(session: Session) -> None:
    before = session.snapshot()
    with pytest.raises(edits.EditError):
        session.apply(lambda m: edits.set_time(m, 0, 1.0), "move the start")
    assert session.snapshot().version == before.version


def test_a_drag_is_coalesced_and_commits_once_with_its_last_pose(session: Session) -> None:
    seen = Seen(session)
    start = seen.wait(lambda s: s.review_current)
    pose = start.motion.poses[1].copy()
    up = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    session.drag(7, "start", 1, pose)
    for dz in np.linspace(0.0, 15.0, 200):
        session.drag(7, "update", 1, pose + dz * up)
    red = seen.wait(lambda s: s.derived is not None and bool((s.derived.classes == 2).any()))
    assert red.dragging == frozenset({7})
    # The preview is reviewed in full: the tabs' ghost, charts and warnings follow the drag.
    assert red.derived is not None and red.derived.preview
    assert not red.derived.review.approved and red.derived.review.worst_reason
    # 200 updates in a few ms: the worker computes the latest, not each one.
    previews = {s.version for s in seen.snapshots if s.dragging}
    assert len(previews) < 100
    session.drag(7, "end", 1, pose + 15.0 * up)
    done = seen.wait(lambda s: not s.dragging and s.review_current)
    assert done.motion.poses[1, 2] == pytest.approx(pose[2] + 15.0)
    assert done.derived is not None and done.derived.review is not None
    assert not done.derived.review.approved
    assert done.undo_label == "move keyframe 1"
    session.undo()
    back = seen.wait(lambda s: s.motion.sha256() == start.motion.sha256() and s.review_current)
    assert back.derived is not None and not (back.derived.classes == 2).any()


def test_an_update_after_the_end_is_ignored(session: Session) -> None:
    pose = session.snapshot().motion.poses[1].copy()
    session.drag(3, "update", 1, pose + 5.0)
    assert session.snapshot().dragging == frozenset()


def test_edits_are_saved_to_the_library_with_the_sessions_origin(studio: Studio) -> None:
    heard: list[Change] = []
    studio.subscribe(heard.append)
    session = Session(studio, "nod-yes", "editor-test:nod-yes")
    seen = Seen(session)
    edited = session.apply(lambda m: _raised(m, 2, 0.5), "raise keyframe 2")
    saved = seen.wait(lambda s: s.saved and s.motion.sha256() == edited.sha256())
    assert studio.store.get("nod-yes").sha256 == saved.motion.sha256()
    assert heard[-1].origin == "editor-test:nod-yes"
    session.close()


def test_closing_saves_what_is_unsaved(studio: Studio) -> None:
    session = Session(studio, "nod-yes", "editor-test:nod-yes")
    edited = session.apply(lambda m: _raised(m, 2, 0.25), "raise keyframe 2")
    session.close()
    assert studio.store.get("nod-yes").sha256 == edited.sha256()


def test_a_change_from_the_api_becomes_an_undo_step(studio: Studio, session: Session) -> None:
    studio.subscribe(session.library_changed)  # as the editor wires it
    seen = Seen(session)
    ours = seen.wait(lambda s: s.review_current).motion
    theirs = _raised(ours, 1, 2.0)
    studio.save("nod-yes", theirs, origin="api")
    shown = seen.wait(lambda s: s.motion.sha256() == theirs.sha256())
    assert "changed in the library (api)" in shown.note and shown.saved
    session.undo()
    seen.wait(lambda s: s.motion.sha256() == ours.sha256())
    studio.delete("nod-yes", origin="api")
    gone = seen.wait(lambda s: s.saved_sha256 is None)
    assert "deleted from the library" in gone.note


def test_a_save_that_lost_the_race_shows_the_winner(studio: Studio, session: Session) -> None:
    seen = Seen(session)
    ours = seen.wait(lambda s: s.review_current).motion
    # A writer that does not go through the studio: no change event warns the session.
    studio.store.put("nod-yes", _raised(ours, 3, 1.0))
    mine = session.apply(lambda m: _raised(m, 1, 0.5), "raise keyframe 1")
    shown = seen.wait(lambda s: s.note.startswith("nod-yes changed in the library"))
    assert shown.motion.sha256() == studio.store.get("nod-yes").sha256
    session.undo()
    seen.wait(lambda s: s.motion.sha256() == mine.sha256())


def test_a_release_and_an_undo_save_at_once_while_typing_waits(
    session: Session, studio: Studio, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Typing waits SAVE_DELAY_S (an hour here: it never comes within the test); a drag's
    # release and an undo are whole gestures, which the curves page must see without a wait.
    monkeypatch.setattr("studio.editor.session.SAVE_DELAY_S", 3600.0)
    seen = Seen(session)
    start = seen.wait(lambda s: s.review_current)
    typed = session.apply(lambda m: _raised(m, 1, 0.5), "raise keyframe 1")
    pose = typed.poses[2].copy()
    session.drag(7, "start", 2, pose)
    pose[2] += 1.0
    session.drag(7, "end", 2, pose)
    released = seen.wait(lambda s: s.saved and s.motion.poses[2, 2] == pytest.approx(pose[2]))
    assert studio.store.get("nod-yes").sha256 == released.motion.sha256()
    session.apply(lambda m: _raised(m, 1, 0.5), "raise keyframe 1 again")
    assert not session.snapshot().saved  # typed: waits
    assert session.undo()
    undone = seen.wait(lambda s: s.saved and s.motion.sha256() == released.motion.sha256())
    assert studio.store.get("nod-yes").sha256 == undone.motion.sha256() != start.motion.sha256()


def test_a_new_robot_model_reviews_the_open_motion_again(studio: Studio) -> None:
    """A robot with a calibration connects (`Studio.use_robot`): the motion the editor shows
    is reviewed again on that robot's wheels, without an edit; and back when it leaves."""
    from engine.control import random_robot

    session = Session(studio, "nod-yes", "editor-test:nod-yes")
    try:
        seen = Seen(session)
        seen.wait(lambda s: s.review_current and s.derived is not None)
        robot = random_robot(2)
        studio.use_robot(robot)
        calibrated = seen.wait(
            lambda s: s.derived is not None and s.derived.review.robot == robot.name
        )
        assert calibrated.version == seen.snapshots[0].version  # the motion did not change
        studio.use_robot(None)
        seen.wait(lambda s: s.derived is not None and s.derived.review.robot == "nominal")
    finally:
        session.close()
