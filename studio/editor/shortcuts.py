"""The editor's keyboard shortcuts, as viser's commands with hotkeys: Space plays or pauses,
Ctrl+Z and Ctrl+Shift+Z undo and redo, Delete deletes the selected keyframe, the arrows step
from keyframe to keyframe (with Shift, one frame of the timeline). viser's page ignores them
while a text or number field has the focus, so typing is never taken for a command."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, Protocol

import viser

from studio.editor.handles import Inbox
from studio.editor.timeline import STEP_S

Key = Literal["space", "Z", "delete", "arrowleft", "arrowright"]
Modifier = Literal["cmd/ctrl", "shift", "cmd/ctrl+shift"] | None


class ShortcutHost(Protocol):
    """What the shortcuts act on: `studio.editor.tab.Tab`."""

    inbox: Inbox
    selected: int | None
    playhead_s: float

    def toggle_play(self) -> None: ...

    def undo(self) -> None: ...

    def redo(self) -> None: ...

    def delete_selected(self) -> None: ...

    def pick_next(self, step: int) -> None: ...

    def seek(self, t_s: float) -> None: ...


def add_shortcuts(gui: viser.GuiApi, tab: ShortcutHost) -> list[viser.CommandHandle]:
    """Register the shortcuts of one tab (its client's `gui`); each posts to the tab's inbox."""
    table: tuple[tuple[str, str, Key, Modifier, Callable[[], None]], ...] = (
        ("Play / pause", "Play the motion from the playhead, or pause it", "space", None,
         tab.toggle_play),
        ("Undo", "Undo the last edit", "Z", "cmd/ctrl", tab.undo),
        ("Redo", "Redo the edit undone last", "Z", "cmd/ctrl+shift", tab.redo),
        ("Delete keyframe", "Delete the selected keyframe", "delete", None, tab.delete_selected),
        ("Previous keyframe", "Select the keyframe before", "arrowleft", None,
         lambda: tab.pick_next(-1)),
        ("Next keyframe", "Select the keyframe after", "arrowright", None,
         lambda: tab.pick_next(1)),
        ("Frame back", "Move the playhead one step back", "arrowleft", "shift",
         lambda: tab.seek(max(0.0, tab.playhead_s - STEP_S))),
        ("Frame forward", "Move the playhead one step on", "arrowright", "shift",
         lambda: tab.seek(tab.playhead_s + STEP_S)),
    )  # fmt: skip
    handles = []
    for label, description, key, modifier, action in table:
        command = gui.add_command(label, description=description, hotkey=key, modifier=modifier)
        _post_on_trigger(command, tab.inbox, action)
        handles.append(command)
    return handles


def _post_on_trigger(
    command: viser.CommandHandle, inbox: Inbox, action: Callable[[], None]
) -> None:
    """``action`` posted to ``inbox`` when a person triggers ``command``: in order with the
    tab's other inputs, on the tab's thread."""

    async def triggered(event: viser.CommandEvent) -> None:
        if event.client is not None:
            inbox.post(action)

    command.on_trigger(triggered)
