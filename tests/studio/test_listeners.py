"""Listener lists: every listener hears each event, until it unsubscribes, even from inside."""

from __future__ import annotations

from studio.listeners import Listeners


def test_listeners_hear_until_they_leave_even_from_inside_a_callback() -> None:
    heard: list[tuple[str, int]] = []
    listeners: Listeners[int] = Listeners()
    leave_a = listeners.subscribe(lambda n: heard.append(("a", n)))

    def b(n: int) -> None:
        heard.append(("b", n))
        leave_b()  # unsubscribing from inside a callback must not deadlock

    leave_b = listeners.subscribe(b)
    listeners.emit(1)
    listeners.emit(2)
    leave_a()
    leave_a()  # twice is harmless
    listeners.emit(3)
    assert heard == [("a", 1), ("b", 1), ("a", 2)]
    assert listeners.current() == []
