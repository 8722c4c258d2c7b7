"""Undo and redo: a line of versions with a cursor, a dropped redo branch, a bounded depth."""

from __future__ import annotations

import pytest

from studio.editor.history import STEPS_KEPT, History


def test_undo_and_redo_walk_the_versions_and_name_the_edits() -> None:
    h = History("a", "open")
    h.push("b", "edit 1")
    h.push("c", "edit 2")
    assert (h.current, h.undo_label, h.redo_label) == ("c", "edit 2", None)
    assert h.undo() == "b"
    assert (h.undo_label, h.redo_label) == ("edit 1", "edit 2")
    assert h.undo() == "a"
    assert not h.can_undo
    assert h.redo() == "b"
    assert h.redo() == "c"
    assert not h.can_redo


def test_an_edit_after_undo_drops_the_redo_branch() -> None:
    h = History(0)
    h.push(1, "one")
    h.undo()
    h.push(2, "two")
    assert (h.current, h.can_redo) == (2, False)
    assert h.undo() == 0


def test_at_least_fifty_steps_are_kept_and_the_oldest_fall_off() -> None:
    assert STEPS_KEPT >= 50
    h = History(0, kept=60)
    for i in range(1, 101):
        h.push(i, f"step {i}")
    assert h.depth == 60
    for _ in range(60):
        h.undo()
    assert h.current == 40
    assert not h.can_undo


def test_undo_and_redo_with_nothing_to_do_raise() -> None:
    h = History("a")
    with pytest.raises(IndexError, match="nothing to undo"):
        h.undo()
    with pytest.raises(IndexError, match="nothing to redo"):
        h.redo()
    with pytest.raises(ValueError, match="at least 1"):
        History("a", kept=0)
