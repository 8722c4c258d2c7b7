"""A tab's inbox: a person's inputs, taken in the order they were made, on one thread.

viser runs ``def`` callbacks in a thread pool, concurrently and possibly out of order: a seek
and the "Add at playhead" right after it could run the other way round. The inbox registers
``async`` callbacks instead, which viser runs in order on its event loop; each one only reads
the input's value and posts the action to the tab's own thread, which runs them in order.
Callbacks that a server-side assignment fires carry no client and are ignored: only people's
inputs are actions.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

import viser

log = logging.getLogger(__name__)


def set_value(handle: Any, value: object) -> None:
    """``handle.value = value``: viser's stubs declare ``value`` read-only on the input
    handles (the props dataclass shadows the property's setter), though it is assignable."""
    handle.value = value


def push_value(handle: Any, value: object) -> None:
    """``handle.value = value``, sent to the browser even when the server holds that value
    already. viser skips an assignment equal to the server's copy, which is the last value the
    browser *sent*; but a value the server sent while the person was typing can cross theirs on
    the wire, and the page then shows the server's old value while both ends hold the typed
    one. After an edit, the fields are pushed: the page shows the motion whichever way it went."""
    unchanged = handle.value == value
    set_value(handle, value)
    if unchanged:
        # viser's own update message for one property: what its setter sends on a change
        handle._queue_update("value", handle.value)


class Inbox:
    """One thread that runs a tab's actions in the order they were posted."""

    def __init__(self, name: str) -> None:
        self._queue: queue.SimpleQueue[Callable[[], None] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def post(self, action: Callable[[], None]) -> None:
        self._queue.put(action)

    def close(self) -> None:
        """Run what is posted, then stop (without waiting when called from the inbox itself)."""
        self._queue.put(None)
        if threading.current_thread() is not self._thread:
            self._thread.join(5.0)

    def drain(self, timeout_s: float = 5.0) -> None:
        """Wait until everything posted so far has run (tests, the benchmark)."""
        done = threading.Event()
        self.post(done.set)
        done.wait(timeout_s)

    def _run(self) -> None:
        while (action := self._queue.get()) is not None:
            try:
                action()
            except Exception:  # one failed action must not stop the tab's later inputs
                log.exception("an editor action failed")

    def on_value(self, handle: Any, action: Callable[[Any], None]) -> None:
        """``action(value)`` when a person changes ``handle``'s value."""

        async def changed(event: viser.GuiEvent[Any]) -> None:
            if event.client is not None:
                value = handle.value
                self.post(lambda: action(value))

        handle.on_update(changed)

    def on_click(self, button: viser.GuiButtonHandle, action: Callable[[], None]) -> None:
        """``action()`` when a person clicks ``button``."""

        async def clicked(event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
            if event.client is not None:
                self.post(action)

        button.on_click(clicked)

    def on_upload(
        self, button: viser.GuiUploadButtonHandle, action: Callable[[str, bytes], None]
    ) -> None:
        """``action(file name, content)`` when a person uploads a file."""

        async def uploaded(event: viser.GuiEvent[viser.GuiUploadButtonHandle]) -> None:
            if event.client is not None:
                file = button.value
                self.post(lambda: action(file.name, file.content))

        button.on_upload(uploaded)
