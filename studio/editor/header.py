"""The top of a tab's right panel: the e-stop, the motion's name, length, keyframe count and save
state, and undo and redo."""

from __future__ import annotations

from collections.abc import Callable
from urllib.parse import quote

import viser

from studio.editor.handles import Inbox
from studio.editor.library_panel import save_status
from studio.editor.session import Snapshot


class Header:
    """The handles; the buttons call ``on_estop``, ``on_undo`` and ``on_redo``. The e-stop is
    always there, disabled when the editor has no robot (``robot`` False)."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        robot: bool,
        on_estop: Callable[[], None],
        on_undo: Callable[[], None],
        on_redo: Callable[[], None],
    ) -> None:
        self.estop = gui.add_button(
            "E-STOP",
            color="red",
            icon=viser.Icon.HAND_STOP,
            disabled=not robot,
            hint="Stop the robot at once" if robot else "No robot connected",
        )
        self.text = gui.add_markdown("")
        self.undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP)
        self.redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP)
        inbox.on_click(self.estop, on_estop)
        inbox.on_click(self.undo, on_undo)
        inbox.on_click(self.redo, on_redo)

    def show(self, snapshot: Snapshot, api_url: str | None = None) -> None:
        """The motion's line, a link to its curves on the service at ``api_url`` (if any), and
        what undo and redo would do; call inside ``atomic()``."""
        curves = ""
        if api_url is not None:
            curves = f" · [curves ↗]({api_url}/curves?motion={quote(snapshot.name)})"
        self.text.content = (
            f"**{snapshot.name}** · {snapshot.motion.duration_s:.2f} s · "
            f"{len(snapshot.motion.times_s)} keyframes · {save_status(snapshot)}{curves}"
        )
        self.undo.disabled = snapshot.undo_label is None
        self.redo.disabled = snapshot.redo_label is None
        self.undo.hint = f"Undo {snapshot.undo_label}" if snapshot.undo_label else None
        self.redo.hint = f"Redo {snapshot.redo_label}" if snapshot.redo_label else None
