"""Thread-safe listener lists: subscribe gives the unsubscribe; emit calls each outside the lock."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class Listeners(Generic[T]):
    """Callbacks of one event type. Callbacks run in the emitting thread, never under the lock,
    so that a callback may subscribe or unsubscribe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._callbacks: list[Callable[[T], None]] = []

    def subscribe(self, callback: Callable[[T], None]) -> Callable[[], None]:
        """Add ``callback``; returns the function that removes it (twice is harmless)."""
        with self._lock:
            self._callbacks.append(callback)

        def unsubscribe() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)

        return unsubscribe

    def current(self) -> list[Callable[[T], None]]:
        """The callbacks now, as a list a caller may iterate while others change."""
        with self._lock:
            return list(self._callbacks)

    def emit(self, event: T) -> None:
        for callback in self.current():
            callback(event)
