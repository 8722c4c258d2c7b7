"""Undo and redo of a value's versions: a pure data structure, with a label per step."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")

STEPS_KEPT = 200
"""Undo steps kept: the issue asks for at least 50; a motion version costs a few kB."""


@dataclass(frozen=True)
class Step(Generic[T]):
    """One version and the edit that made it."""

    value: T
    label: str
    """What the edit was, for people: "move keyframe 3", "add keyframe at 1.20 s"."""


class History(Generic[T]):
    """A line of versions with a cursor: `push` drops the redo branch, as in every editor.

    Not thread-safe: its owner (`studio.editor.session.Session`) holds a lock around it.
    """

    def __init__(self, initial: T, label: str = "open", kept: int = STEPS_KEPT) -> None:
        if kept < 1:
            raise ValueError(f"kept = {kept} must be at least 1")
        self._past: deque[Step[T]] = deque(maxlen=kept + 1)
        self._past.append(Step(initial, label))
        self._future: list[Step[T]] = []

    @property
    def current(self) -> T:
        return self._past[-1].value

    @property
    def can_undo(self) -> bool:
        return len(self._past) > 1

    @property
    def can_redo(self) -> bool:
        return bool(self._future)

    @property
    def undo_label(self) -> str | None:
        """The edit `undo` would take back, or None."""
        return self._past[-1].label if self.can_undo else None

    @property
    def redo_label(self) -> str | None:
        """The edit `redo` would make again, or None."""
        return self._future[-1].label if self._future else None

    @property
    def depth(self) -> int:
        """How many steps `undo` can take back."""
        return len(self._past) - 1

    def push(self, value: T, label: str) -> None:
        """Make ``value`` the current version; the oldest step falls off past `kept`."""
        self._past.append(Step(value, label))
        self._future.clear()

    def undo(self) -> T:
        """Step back and return the version now current; IndexError when there is none."""
        if not self.can_undo:
            raise IndexError("nothing to undo")
        self._future.append(self._past.pop())
        return self.current

    def redo(self) -> T:
        """Step forward again and return the version now current; IndexError when none."""
        if not self._future:
            raise IndexError("nothing to redo")
        self._past.append(self._future.pop())
        return self.current
