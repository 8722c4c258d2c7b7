"""The motion at the robot's scale: the ring centre's path magnified about home, coloured per
sample, with keyframe markers and a gizmo that moves a keyframe by the unscaled amount; and the
head's gaze, a ray from the head, with the trace of where it points."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import viser

from engine.rotations import place, rotation_matrices
from studio.editor import path
from studio.editor.handles import Inbox
from studio.editor.path import PathView

FloatArray = npt.NDArray[np.float64]
UInt8Array = npt.NDArray[np.uint8]

FACTORS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 75.0, 100.0,
           150.0, 200.0, 300.0, 500.0)  # fmt: skip
"""The magnifications offered (and the automatic one's choices): round numbers read at a glance."""
CENTRE_MM = np.array([0.0, 0.0, 12.0])
"""Where home is drawn on the magnified path: the middle of the head's dome (see-through), above
the ring's plate, so that nothing of the robot hides it from the first view."""
MAX_MARKERS = 40
"""More keyframes than this (a sampled circle has 176) get no markers on the magnified path and
the gaze's trace, but the selected one: they would hide the colours."""
TARGET_RADIUS_MM = 32.0
"""The automatic factor is the largest of `FACTORS` that keeps the magnified path within this
distance of home: about the head's own radius, so the path fills the head in the first view."""
AUTO = "auto"
GAZE_ORIGIN_MM = np.array([0.0, 0.0, 12.0])
"""Where the gaze starts, in the ring's frame: the middle of the head's dome."""
GAZE_LENGTH_MM = 60.0
"""The gaze ray's length: at this distance one degree of turn moves its tip about 1 mm."""
GAZE_COLOR = (40, 40, 48)
GIZMO_SCALE_MM = 14.0


def auto_factor(positions_mm: FloatArray) -> float:
    """The largest of `FACTORS` whose magnification of ``positions_mm`` (M, 3), displacements
    from home, stays within `TARGET_RADIUS_MM`; the smallest for a path that does not move."""
    radius = float(np.max(np.linalg.norm(positions_mm, axis=1), initial=0.0))
    fitting = [f for f in FACTORS if f * radius <= TARGET_RADIUS_MM]
    return fitting[-1] if fitting else FACTORS[0]


def gaze_tips(poses: FloatArray) -> FloatArray:
    """(M, 3) the gaze ray's tip for each pose (M, 6), mm: IXI-Play looks along the ring's +y."""
    ray = np.array([[0.0, GAZE_LENGTH_MM, 0.0]]) + GAZE_ORIGIN_MM
    tips: FloatArray = place(ray, poses)[:, 0, :]
    return tips


def gaze_ray(pose: FloatArray) -> npt.NDArray[np.float32]:
    """(1, 2, 3) the gaze ray of one pose (6,), from the head to its tip, mm."""
    R = rotation_matrices(pose[None, 3:])[0]
    start = pose[:3] + R @ GAZE_ORIGIN_MM
    return np.stack([start, gaze_tips(pose[None])[0]])[None].astype(np.float32)


def choice_factor(choice: str, positions_mm: FloatArray) -> float:
    """The factor a dropdown ``choice`` ("auto" or "×20") gives for a path."""
    if choice == AUTO or not choice.startswith("×"):
        return auto_factor(positions_mm)
    return float(choice[1:])


class MagnifiedView:
    """One tab's magnified path, gaze and their controls. ``on_drag(phase, position_mm)`` gets
    the selected keyframe's unscaled position as the magnified gizmo moves it (from viser's
    event loop: it must only hand it on); ``on_pick(k)`` a click on a magnified marker;
    ``on_view()`` a change of the controls (the tab draws the path again)."""

    def __init__(
        self,
        scene: viser.SceneApi,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_pick: Callable[[int], None],
        on_drag: Callable[[str, FloatArray], None],
        on_view: Callable[[], None],
    ) -> None:
        self._on_drag, self.factor = on_drag, 1.0
        self._shown = np.zeros(0, dtype=np.intp)
        """The keyframes that have markers, by marker: a click names a marker."""

        def picked(marker: int) -> None:
            if 0 <= marker < len(self._shown):
                on_pick(int(self._shown[marker]))

        self.path = PathView(scene, picked, "/magnified/path", "/magnified/keyframes", 5.0, 1.2)
        self.label = scene.add_label("/magnified/label", "", position=(0.0, 0.0, 0.0))
        self.gaze = scene.add_line_segments(
            "/gaze/ray", np.zeros((1, 2, 3), np.float32), GAZE_COLOR, thickness=2.0,
            thickness_units="screen",
        )  # fmt: skip
        self.trace = PathView(scene, picked, "/gaze/trace", "/gaze/keyframes", 3.0, 0.8)
        self.gizmo = scene.add_transform_controls(
            "/magnified/gizmo", scale=GIZMO_SCALE_MM, disable_rotations=True, depth_test=False,
            line_width=2.5, visible=False,
        )  # fmt: skip
        self.gizmo.on_update(self._dragged)
        with gui.add_folder("View"):
            self.choice = gui.add_dropdown(
                "Magnify path", (AUTO, *(f"×{f:g}" for f in FACTORS)), initial_value=AUTO,
                hint="The ring centre's path, its displacement from home scaled up: drag its "
                "gizmo to move a keyframe by the unscaled amount",
            )  # fmt: skip
            self.show_gaze = gui.add_checkbox(
                "Gaze", True, hint="Where IXI-Play looks: a ray from the head, and its trace"
            )
        inbox.on_value(self.choice, lambda _: on_view())
        inbox.on_value(self.show_gaze, lambda _: on_view())
        self._keyframes: tuple[FloatArray, int | None] | None = None
        self.dragging = False

    def show_path(self, poses: FloatArray, classes: UInt8Array) -> None:
        """The magnified path and the gaze's trace of samples (M, 6); inside ``atomic()``."""
        factor = choice_factor(str(self.choice.value), poses[:, :3])
        changed, self.factor = factor != self.factor, factor
        # Reduced to the drawn vertices first: the gaze's tips cost a rotation each.
        index = path.vertices(len(poses), path.MAX_SEGMENTS)
        drawn, worst = poses[index], path.worst_classes(classes, index)
        self.path.show_polyline(CENTRE_MM + self.factor * drawn[:, :3], worst)
        self.trace.show_polyline(gaze_tips(drawn), worst)
        self.trace.visible = self.gaze.visible = bool(self.show_gaze.value)
        top = float(np.max(self.factor * poses[:, 2], initial=0.0))
        x, y, z = CENTRE_MM
        self.label.position = (float(x), float(y), float(z) + max(top, 0.0) + 30.0)
        self.label.text = f"path ×{self.factor:g}" + (
            " (auto)" if self.choice.value == AUTO else ""
        )
        if changed and self._keyframes is not None:
            self.show_keyframes(*self._keyframes)

    def show_keyframes(self, poses: FloatArray, selected: int | None) -> None:
        """Markers at the keyframes (K, 6), magnified and on the trace; the gizmo on the
        selected one's magnified position."""
        self._keyframes = (poses, selected)
        has = selected is not None and 0 <= selected < len(poses)
        shown = np.arange(len(poses)) if len(poses) <= MAX_MARKERS else np.array([], np.intp)
        if has and len(poses) > MAX_MARKERS:
            assert selected is not None
            shown = np.array([selected])
        self._shown = shown
        mark = None if not has else int(np.flatnonzero(shown == selected)[0])
        self.path.show_keyframes(CENTRE_MM + self.factor * poses[shown, :3], mark)
        self.trace.show_keyframes(gaze_tips(poses[shown]), mark)
        self.trace.visible = bool(self.show_gaze.value)
        if not has:
            self.gizmo.visible = False
        elif not self.dragging:  # while dragged, the browser moves it: no fight with the pointer
            assert selected is not None
            self.gizmo.position = CENTRE_MM + self.factor * poses[selected, :3]
            self.gizmo.visible = True

    def show_pose(self, pose: FloatArray) -> None:
        """The gaze ray at the playhead's pose (6,)."""
        self.gaze.points = gaze_ray(pose)

    async def _dragged(self, event: viser.TransformControlsEvent) -> None:
        """On viser's event loop: the unscaled position handed on at once."""
        position = np.asarray(event.target.position, dtype=np.float64)
        self.dragging = event.phase != "end"
        self._on_drag(event.phase, (position - CENTRE_MM) / self.factor)
