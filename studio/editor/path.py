"""The motion's path in the scene: the ring centre at every 500 Hz sample, coloured per sample
(green feasible, amber caution, red infeasible), the keyframes as markers on it, and a legend.

A long motion is drawn with at most `MAX_SEGMENTS` segments, each through every k-th sample and
coloured by the worst class among the samples it spans: a 30 s motion's 15,000 segments would
send 450 KB per path and per edit for more segments than a view has pixels, while a single red
sample still turns its segment red."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import viser

from studio.editor import meshes
from studio.editor.derived import CAUTION, FEASIBLE, INFEASIBLE

FloatArray = npt.NDArray[np.float64]
UInt8Array = npt.NDArray[np.uint8]

PALETTE = np.zeros((3, 3), dtype=np.uint8)
PALETTE[FEASIBLE] = (34, 160, 70)
PALETTE[CAUTION] = (240, 160, 0)
PALETTE[INFEASIBLE] = (220, 30, 30)
"""The path's colours by sample class (`studio.editor.derived`)."""
MARKER_COLOR = (70, 70, 78)
SELECTED_COLOR = (30, 110, 255)
MARKER_RADIUS_MM = 0.55
PATH_WIDTH_PX = 4.0
MAX_SEGMENTS = 2_000
"""The most segments a path is drawn with: every k-th sample, k the least that fits."""

LEGEND_HTML = """
<div style="font-size: 0.8em; line-height: 1.6">
<span style="color: rgb(34,160,70)">━━</span> feasible &nbsp;
<span style="color: rgb(240,160,0)">━━</span> caution: a wheel saturates, or within 0.2 mm of
the workspace's edge &nbsp;
<span style="color: rgb(220,30,30)">━━</span> outside the workspace<br>
<span style="color: rgb(70,70,78)">●</span> keyframe &nbsp;
<span style="color: rgb(30,110,255)">●</span> selected (drag its gizmo) &nbsp;
<span style="color: rgb(90,140,255)">▮</span> ghost: as the control loop would track it &nbsp;
<span style="color: rgb(220,38,38)">▮</span> a part at its limit
</div>
"""


def vertices(samples: int, max_segments: int = MAX_SEGMENTS) -> npt.NDArray[np.intp]:
    """The samples the drawn path passes through: every k-th of ``samples`` (k the least that
    keeps to ``max_segments``) and the last; all of them when they fit."""
    step = max(1, -(-(samples - 1) // max_segments))
    index = np.arange(0, samples, step)
    if index[-1] != samples - 1:
        index = np.append(index, samples - 1)
    return index


def worst_classes(classes: UInt8Array, index: npt.NDArray[np.intp]) -> UInt8Array:
    """(V − 1,) the worst class (red over amber over green) of the samples between each two
    consecutive `vertices` ``index``, both ends included."""
    within = np.maximum.reduceat(classes, index[:-1]) if len(index) > 1 else classes[:0]
    worst: UInt8Array = np.maximum(within, classes[index[1:]])
    return worst


def polyline(points: FloatArray) -> npt.NDArray[np.float32]:
    """(V − 1, 2, 3) line segments joining consecutive points (V, 3), mm."""
    p = points.astype(np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def colored(worst: UInt8Array) -> UInt8Array:
    """(S, 2, 3) each segment's colour at both ends, from its class (S,)."""
    c = PALETTE[worst]
    colors: UInt8Array = np.stack([c, c], axis=1)
    return colors


def segments(poses: FloatArray, max_segments: int = MAX_SEGMENTS) -> npt.NDArray[np.float32]:
    """(S, 2, 3) line segments between the ring-centre positions at `vertices`, mm."""
    return polyline(poses[vertices(len(poses), max_segments), :3])


def segment_colors(classes: UInt8Array, max_segments: int = MAX_SEGMENTS) -> UInt8Array:
    """(S, 2, 3) each segment's colour at both ends: the worst class of the samples it spans
    (`worst_classes`)."""
    return colored(worst_classes(classes, vertices(len(classes), max_segments)))


class PathView:
    """The path, the keyframe markers and the click that selects a keyframe."""

    def __init__(
        self,
        scene: viser.SceneApi,
        on_pick: Callable[[int], None],
        name: str = "/path",
        markers: str = "/keyframes",
        width_px: float = PATH_WIDTH_PX,
        marker_radius_mm: float = MARKER_RADIUS_MM,
    ) -> None:
        """``on_pick(k)`` runs on viser's event loop when keyframe k's marker is clicked: it
        must only hand the index on. ``name`` and ``markers``: the scene nodes (the magnified
        path has its own)."""
        self._scene, self._on_pick = scene, on_pick
        self._name, self._markers_name, self._width_px = name, markers, width_px
        self.line = self._line(np.zeros((1, 2, 3), np.float32), np.zeros((1, 2, 3), np.uint8))
        self._sphere = meshes.sphere(marker_radius_mm, 6, 10)
        self._markers: viser.BatchedMeshHandle | None = None
        self._count = 0

    def _line(
        self, points: npt.NDArray[np.float32], colors: UInt8Array
    ) -> viser.LineSegmentsHandle:
        return self._scene.add_line_segments(
            self._name, points, colors, thickness=self._width_px, thickness_units="screen"
        )

    def show_path(self, poses: FloatArray, classes: UInt8Array) -> None:
        """Points and colours for samples (M, 6); viser resends only the arrays that changed."""
        # The module's limit read here, not bound as a default: the benchmark changes it to
        # measure what every sample would cost.
        index = vertices(len(poses), MAX_SEGMENTS)
        self.show_polyline(poses[index, :3], worst_classes(classes, index))

    def show_polyline(self, points_mm: FloatArray, worst: UInt8Array) -> None:
        """A path already reduced to its vertices (V, 3) and their segments' classes (V − 1,)."""
        points, colors = polyline(points_mm), colored(worst)
        if points.shape != self.line.points.shape:
            # The browser sizes a line's buffers when it is made: another sample count (another
            # duration) needs a new node, or it draws the old count of segments.
            self.line.remove()
            self.line = self._line(points, colors)
            return
        self.line.points = points
        self.line.colors = colors

    @property
    def visible(self) -> bool:
        return bool(self.line.visible)

    @visible.setter
    def visible(self, visible: bool) -> None:
        self.line.visible = visible
        if self._markers is not None:
            self._markers.visible = visible

    def show_keyframes(self, positions: FloatArray, selected: int | None) -> None:
        """Markers at the keyframes' positions (K, 3) mm, the selected one bigger and blue."""
        count = len(positions)
        colors = np.tile(np.array(MARKER_COLOR, dtype=np.uint8), (count, 1))
        scales = np.ones(count)
        if selected is not None and 0 <= selected < count:
            colors[selected] = SELECTED_COLOR
            scales[selected] = 1.8
        if self._markers is None or count != self._count:
            # A new instance count: a fresh node, so that positions, orientations and colours
            # never reach the browser with different lengths.
            if self._markers is not None:
                self._markers.remove()
            self._markers = self._scene.add_batched_meshes_simple(
                self._markers_name,
                self._sphere.vertices,
                self._sphere.faces,
                batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)),
                batched_positions=positions,
                batched_scales=scales,
                batched_colors=colors,
                lod="off",
                cast_shadow=False,
                receive_shadow=False,
            )
            self._count = count

            @self._markers.on_click
            async def _(event: viser.SceneNodePointerEvent[viser.BatchedMeshHandle]) -> None:
                if event.instance_index is not None:
                    self._on_pick(int(event.instance_index))

            return
        self._markers.batched_positions = positions.astype(np.float32)
        self._markers.batched_colors = colors
        self._markers.batched_scales = scales.astype(np.float32)
