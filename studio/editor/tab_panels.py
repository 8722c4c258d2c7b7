"""A tab's panels, built top to bottom and wired to the tab: each one's inputs go to the tab's
`Actions` (or the tab itself) through its inbox."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import viser

from engine.geometry import Geometry
from studio.editor.actions import Actions
from studio.editor.context import EditorContext
from studio.editor.derived import Derived
from studio.editor.handles import Inbox
from studio.editor.header import Header
from studio.editor.keyframe_panel import KeyframePanel
from studio.editor.library_panel import LibraryPanel
from studio.editor.magnified import MagnifiedView
from studio.editor.plots import Plots
from studio.editor.review_panel import ReviewPanel
from studio.editor.robot_panel import RobotPanel
from studio.editor.session import Session
from studio.editor.side_panel import SidePanel
from studio.editor.sound_panel import SoundPanel
from studio.editor.sound_wiring import SoundWiring
from studio.editor.timeline import TimelinePanel
from studio.editor.workspace_view import WorkspaceView

FloatArray = npt.NDArray[np.float64]

MAIN_WIDTH_PX = 380.0


class TabHost(Protocol):
    """What the panels call back into: `studio.editor.tab.Tab`."""

    client: viser.ClientHandle
    context: EditorContext
    geometry: Geometry
    actions: Actions
    inbox: Inbox
    selected: int | None
    playhead_s: float
    sound: SoundWiring

    @property
    def session(self) -> Session: ...

    def seek(self, t_s: float) -> None: ...

    def toggle_play(self) -> None: ...

    def set_loop(self, loop: bool) -> None: ...

    def mark_pose(self) -> None: ...

    def pick(self, k: int) -> None: ...

    def drag(self, phase: str, position_mm: FloatArray, wxyz: FloatArray | None) -> None: ...

    def edited(self, applied: bool) -> None: ...

    def step(self, step: Callable[[], None]) -> None: ...

    def select_after_edit(self, k: int | None) -> None: ...

    def redraw_motion(self, derived: bool = False) -> None: ...

    def show_retime(self, preview: Derived | None) -> None: ...

    def show_session(self, session: Session | None) -> None: ...


@dataclass(frozen=True)
class Panels:
    """A tab's panels and views, top to bottom."""

    header: Header
    timeline: TimelinePanel
    keyframes: KeyframePanel
    workspace: WorkspaceView
    magnified: MagnifiedView
    review: ReviewPanel
    plots: Plots
    sound: SoundPanel
    library: LibraryPanel
    robot_panel: RobotPanel


def build_panels(tab: TabHost) -> Panels:
    """Every panel of ``tab``, wired; call inside the client's ``atomic()``."""
    gui, a, robot, inbox = tab.client.gui, tab.actions, tab.context.robot, tab.inbox
    header = Header(
        gui,
        inbox,
        robot is not None,
        on_estop=a.estop,
        on_undo=lambda: tab.step(a.undo),
        on_redo=lambda: tab.step(a.redo),
    )
    timeline = TimelinePanel(gui, inbox, tab.seek, tab.toggle_play, tab.set_loop)
    keyframes = keyframe_panel(tab, gui)
    w = WorkspaceView(tab.client.scene, gui)
    for toggle in (w.show_positions, w.show_orientations, w.show_ghost):
        inbox.on_value(toggle, lambda _: tab.mark_pose())
    magnified = MagnifiedView(
        tab.client.scene,
        gui,
        inbox,
        on_pick=lambda k: inbox.post(lambda: tab.pick(k)),
        on_drag=lambda phase, p: tab.drag(phase, p, None),
        on_view=lambda: tab.redraw_motion(derived=True),
    )
    side = SidePanel(
        gui,
        inbox,
        on_make_feasible=lambda: a.make_feasible(tab.show_retime),
        on_pull_inside=lambda: a.pull_inside(None, tab.show_retime),
        on_timestamping=lambda on: tab.session.set_timestamping(on),
        timestamping=tab.session.timestamping,
        measured=robot is not None,
    )
    # Docked, not floating: the scene gets the space between the panels, and the robot is
    # never hidden behind one.
    gui.main_panel.dock_right()
    gui.main_panel.set_width(MAIN_WIDTH_PX)
    sound = SoundPanel(
        gui,
        inbox,
        on_upload=lambda filename, data: tab.sound.upload(filename, data),
        on_tempo=lambda bpm: tab.sound.set_tempo(bpm),
        on_estimate=lambda: tab.sound.estimate(),
        on_snap=lambda: tab.sound.snap(),
    )
    library = LibraryPanel(
        gui,
        inbox,
        on_open=lambda name: tab.show_session(a.open(name)),
        on_new=lambda name: tab.show_session(a.new(name)),
        on_save_as=lambda name: tab.show_session(a.save_as(name)),
        on_import=lambda filename, data: tab.show_session(a.import_file(filename, data)),
        on_export=a.export,
    )
    robot_panel = RobotPanel(
        gui,
        tab.client.scene,
        tab.geometry,
        inbox,
        robot,
        on_connect=a.connect,
        on_disconnect=a.disconnect,
        on_play=lambda: a.play_on_robot(robot_panel.blocker_of),
        on_stop=a.stop,
    )
    return Panels(
        header,
        timeline,
        keyframes,
        w,
        magnified,
        side.review,
        side.plots,
        sound,
        library,
        robot_panel,
    )


def keyframe_panel(tab: TabHost, gui: viser.GuiApi) -> KeyframePanel:
    """The keyframe folder: its edits act on the keyframe selected when they run."""
    a = tab.actions
    return KeyframePanel(
        gui,
        tab.inbox,
        on_pick=tab.pick,
        on_pose=lambda j, value: tab.edited(a.set_component(tab.selected, j, value)),
        on_time=lambda t_s: tab.edited(a.set_time(tab.selected, t_s)),
        on_kind=lambda kind: tab.edited(a.set_interpolation(tab.selected, kind)),
        actions={
            "Add at playhead": lambda: tab.select_after_edit(a.add_keyframe(tab.playhead_s)),
            "Duplicate": lambda: tab.select_after_edit(a.duplicate_keyframe(tab.selected)),
            "Delete": lambda: tab.select_after_edit(a.delete_keyframe(tab.selected)),
            "Mirror left/right": lambda: tab.edited(a.mirror_keyframe(tab.selected)),
            "Mirror whole motion": a.mirror_motion,
            "Pull inside": lambda: a.pull_inside(tab.selected, tab.show_retime),
        },
    )
