"""Pull inside, in the editor: the selected keyframe (or every keyframe too close to the
workspace's edge) moved to the nearest pose that keeps the library's margin
(`engine.workspace.pull_inside`), previewed in a dialog that says how far each one moves and
what stops it, applied as one undo step."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import viser

from engine.geometry import Geometry
from engine.motion import Motion
from engine.workspace import PullInside, check, pull_inside
from engine.workspace_pull import LIBRARY_MARGIN_MM
from engine.workspace_specs import TESTS, Angle, Clearance
from studio.editor.edits import EditError, set_pose
from studio.editor.handles import Inbox

FloatArray = npt.NDArray[np.float64]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class PullPlan:
    """Which keyframes a pull moves, the motion they give, and the dialog's words."""

    keyframes: tuple[int, ...]
    """The keyframes that kept less than the margin, in order."""
    result: PullInside
    """`pull_inside` of those keyframes' poses, in the same order."""
    motion: Motion
    """The motion with every keyframe that could be pulled, pulled."""

    @property
    def moved_any(self) -> bool:
        return bool(self.result.succeeded.any())


def part_words(column: str) -> str:
    """A detail column (``hole0_top_mm``) as a person reads it: "hole 0 of the ring hits the
    top stop"."""
    for spec in TESTS:
        for part in spec.parts:
            if part.column != column:
                continue
            reading = part.reading
            if isinstance(reading, Clearance):
                return reading.words.replace(" by {overlap}", "")
            if isinstance(reading, Angle):
                return f"{reading.what} at its limit"
            return f"{spec.name.replace('_', ' ')}: {column.rsplit('_', 1)[0]}"
    return column


def plan_pull(geometry: Geometry, motion: Motion, k: int | None) -> PullPlan:
    """The pull of keyframe ``k`` (None: of every keyframe that keeps less than the margin)."""
    margins = check(geometry, motion.poses).margin
    short = np.flatnonzero(margins < LIBRARY_MARGIN_MM)
    which = short if k is None else np.array([k])[margins[[k]] < LIBRARY_MARGIN_MM]
    if which.size == 0:
        raise EditError(
            f"keyframe {k} keeps {margins[k]:.2f} mm from the workspace's edge already"
            if k is not None
            else f"every keyframe keeps {LIBRARY_MARGIN_MM} mm from the workspace's edge already"
        )
    result = pull_inside(geometry, motion.poses[which], LIBRARY_MARGIN_MM)
    pulled = motion
    for i, key in enumerate(which.tolist()):
        if result.succeeded[i]:
            pulled = set_pose(pulled, key, result.poses[i])
    return PullPlan(tuple(which.tolist()), result, pulled)


def describe(plan: PullPlan, before: Motion) -> str:
    """The dialog's text: each keyframe's move, component by component, and what stops it."""
    r, lines = plan.result, []
    for i, k in enumerate(plan.keyframes):
        if not r.succeeded[i]:
            blocker = r.blocking[i]
            why = f"the limit where {part_words(blocker)}" if blocker else "no part"
            keeps = f"no pose near it keeps {r.target_mm} mm"
            lines.append(f"- **keyframe {k}**: {keeps}: {why} blocks")
            continue
        old, new = before.poses[k], r.poses[i]
        moves = [_component(j, old[j], new[j]) for j in range(6) if abs(new[j] - old[j]) > 1e-6]
        stop = r.limiting[i]
        at = f", {r.margin_mm[i]:.2f} mm inside the limit where {part_words(stop)}" if stop else ""
        lines.append(f"- **keyframe {k}** moves {r.distance_mm[i]:.2f} mm: {', '.join(moves)}{at}")
    lines.append(
        f"\nThe distance weighs a degree of turn as {math.radians(r.mm_per_rad):.2f} mm "
        '(docs/workspace.md, "Pull inside"). The path between keyframes may still leave the '
        "workspace: the review after says."
    )
    return "\n".join(lines)


def _component(j: int, old: float, new: float) -> str:
    if j < 3:
        return f"{AXES[j]} {old:.2f} → {new:.2f} mm"
    return f"{AXES[j]} {math.degrees(old):.1f} → {math.degrees(new):.1f}°"


def confirm_pull(
    gui: viser.GuiApi,
    inbox: Inbox,
    text: str,
    on_apply: Callable[[], None] | None,
    on_close: Callable[[], None],
) -> None:
    """A modal with the pull's preview: Apply (one undo step) or Cancel; only Close where
    ``on_apply`` is None (nothing could be pulled)."""
    with gui.add_modal("Pull inside") as modal:
        gui.add_markdown(text)
        apply = gui.add_button("Apply", color="green") if on_apply is not None else None
        cancel = gui.add_button("Cancel" if apply is not None else "Close")

    def close(applied: bool) -> None:
        if applied and on_apply is not None:
            on_apply()
        modal.close()
        on_close()

    if apply is not None:
        inbox.on_click(apply, lambda: close(True))
    inbox.on_click(cancel, lambda: close(False))
