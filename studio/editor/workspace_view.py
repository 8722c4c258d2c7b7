"""The workspace in the scene, from the precomputed table (thesis figure 5.5): the reachable
positions at the current orientation, and the feasible orientations at the current position."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import viser

from engine.workspace_table import WorkspaceError, WorkspaceTable
from studio.service import Studio

FloatArray = npt.NDArray[np.float64]

POSITIONS_COLOR = (60, 150, 255)
ORIENTATIONS_COLOR = (150, 80, 220)
NORMAL_LENGTH_MM = 32.0
"""The orientation cloud puts each feasible orientation's up direction (the ring's normal) this
far above the ring's centre: a cap of points over the head shows where it may face."""


def table_state(studio: Studio) -> str:
    """The studio's workspace table's state in words; asking starts its build on first use."""
    state, progress, error = studio.table_state()
    if state == "absent":
        studio.ensure_table(build=True)
        return "building… 0 %"
    if state == "building":
        return f"building… {100 * progress:.0f} % (once per robot profile)"
    if state == "failed":
        return f"failed: {error}"
    return state


class WorkspaceView:
    """Both clouds and the checkboxes that show them, in one tab."""

    def __init__(self, scene: viser.SceneApi, gui: viser.GuiApi) -> None:
        empty = np.zeros((1, 3), dtype=np.float32)
        self.positions = scene.add_point_cloud(
            "/workspace/positions",
            empty,
            POSITIONS_COLOR,
            point_size=0.45,
            point_shape="circle",
            visible=False,
        )
        self.orientations = scene.add_point_cloud(
            "/workspace/orientations",
            empty,
            ORIENTATIONS_COLOR,
            point_size=0.8,
            point_shape="circle",
            visible=False,
        )
        with gui.add_folder("Workspace", expand_by_default=False):
            self.show_positions = gui.add_checkbox(
                "Reachable positions",
                False,
                hint="Where the ring's centre can go at the current orientation (from the table)",
            )
            self.show_orientations = gui.add_checkbox(
                "Feasible orientations",
                False,
                hint="Where the head can face at the current position: the ring's up direction",
            )
            self.show_ghost = gui.add_checkbox(
                "Ghost", True, hint="The robot as the control simulation predicts it, beside"
            )
            self.status = gui.add_markdown("")
        self._keys: tuple[object, object] = (None, None)

    @property
    def wanted(self) -> bool:
        return bool(self.show_positions.value or self.show_orientations.value)

    def show_studio(self, studio: Studio, pose: FloatArray) -> None:
        """Both clouds for ``pose`` from the studio's table: asking for a cloud starts the
        table's build on first use, and the folder says how far it has got."""
        if self.wanted:
            state = table_state(studio)
            self.show(studio.table(), pose, state)
        else:
            self.show(None, pose, "")

    def show(self, table: WorkspaceTable | None, pose: FloatArray, state: str) -> None:
        """Both clouds for ``pose`` (6,); recomputed only when it moves to another grid cell.
        Call inside ``atomic()``."""
        self.positions.visible = bool(self.show_positions.value) and table is not None
        self.orientations.visible = bool(self.show_orientations.value) and table is not None
        if table is None:
            self.status.content = f"*Workspace table: {state}*" if self.wanted else ""
            return
        steps = np.array(table.grid.steps)
        lows = np.array(table.grid.lows)
        cell = tuple(np.round((pose - lows) / steps).astype(int).tolist())
        notes = []
        if self.positions.visible and cell[3:] != self._keys[0]:
            try:
                points = table.slice_positions(pose[3:])
                self.positions.points = points.astype(np.float32)
                self.positions.colors = np.tile(
                    np.array(POSITIONS_COLOR, np.uint8), (len(points), 1)
                )
                self._keys = (cell[3:], self._keys[1])
            except WorkspaceError as exc:
                notes.append(str(exc))
                self.positions.visible = False
        if self.orientations.visible and cell[:3] != self._keys[1]:
            try:
                found = table.slice_rotations(pose[:3])
                points = NORMAL_LENGTH_MM * found.normals
                self.orientations.points = points.astype(np.float32)
                self.orientations.colors = np.tile(
                    np.array(ORIENTATIONS_COLOR, np.uint8), (len(points), 1)
                )
                self._keys = (self._keys[0], cell[:3])
            except WorkspaceError as exc:
                notes.append(str(exc))
                self.orientations.visible = False
        # The cap rides on the ring's centre; its points are directions, relative to it.
        self.orientations.position = pose[:3]
        if self.wanted:
            self.status.content = "\n\n".join(
                ["*Grid points of the thesis's table (15 per axis), nearest to the pose.*", *notes]
            )
        else:
            self.status.content = ""
