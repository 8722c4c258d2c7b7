"""The library folder: which motion this tab edits, new, save as, import and export, and
whether the library holds what is shown (autosave)."""

from __future__ import annotations

from collections.abc import Callable

import viser

from studio.editor.handles import Inbox, set_value
from studio.editor.session import Snapshot


def save_status(snapshot: Snapshot) -> str:
    """The autosave state in words."""
    if snapshot.save_error:
        return f"⚠ not saved: {snapshot.save_error}"
    if snapshot.saved:
        return "✓ saved in the library"
    if snapshot.dragging:
        return "editing…"
    return "saving…"


class LibraryPanel:
    """The folder's handles; actions go to the tab's callbacks."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_open: Callable[[str], None],
        on_new: Callable[[str], None],
        on_save_as: Callable[[str], None],
        on_import: Callable[[str, bytes], None],
        on_export: Callable[[], None],
    ) -> None:
        with gui.add_folder("Library", expand_by_default=False):
            self.motion = gui.add_dropdown("Motion", ("",), hint="Open a motion of the library")
            self.name = gui.add_text("Name", "", hint="For New and Save as: letters, digits, - _")
            self.new = gui.add_button("New", icon=viser.Icon.FILE_PLUS)
            self.save_as = gui.add_button("Save as", icon=viser.Icon.DEVICE_FLOPPY)
            self.upload = gui.add_upload_button(
                "Import", icon=viser.Icon.UPLOAD, mime_type="application/json"
            )
            self.export = gui.add_button("Export", icon=viser.Icon.DOWNLOAD)
        inbox.on_value(self.motion, lambda value: on_open(str(value)))
        inbox.on_click(self.new, lambda: on_new(self.name.value.strip()))
        inbox.on_click(self.save_as, lambda: on_save_as(self.name.value.strip()))
        inbox.on_upload(self.upload, on_import)
        inbox.on_click(self.export, on_export)

    def show(self, names: list[str], current: str) -> None:
        """The library's motions and the one open here."""
        options = tuple(names) if current in names else (*names, current)
        if tuple(self.motion.options) != options:
            self.motion.options = options
        set_value(self.motion, current)
