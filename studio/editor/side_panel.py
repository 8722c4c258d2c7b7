"""A tab's left panel: the path's legend, the review and its charts, docked beside the scene."""

from __future__ import annotations

from collections.abc import Callable

import viser

from studio.editor.handles import Inbox
from studio.editor.path import LEGEND_HTML
from studio.editor.plots import Plots
from studio.editor.review_panel import ReviewPanel

SIDE_WIDTH_PX = 360.0


class SidePanel:
    """The panel's `review` folder and its `plots`; ``measured``: the charts have room for the
    robot's measured wheel angles (the editor has a robot)."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_make_feasible: Callable[[], None],
        on_pull_inside: Callable[[], None],
        on_timestamping: Callable[[bool], None],
        timestamping: bool,
        measured: bool,
    ) -> None:
        # A second panel, on the left: the scene stays between it and the main panel.
        self.panel = gui.add_panel()
        with self.panel.add_tab("Review", viser.Icon.CHART_LINE):
            gui.add_html(LEGEND_HTML)
            self.review = ReviewPanel(
                gui, inbox, on_make_feasible, on_pull_inside, on_timestamping, timestamping
            )
            self.plots = Plots(gui, measured=measured)
        self.panel.dock_left()
        self.panel.set_width(SIDE_WIDTH_PX)
