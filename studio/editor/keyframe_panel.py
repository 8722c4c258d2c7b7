"""The keyframe folder: pick a keyframe, its exact time and pose (mm, degrees), the interpolation
of its segment, and the buttons that add, duplicate, delete and mirror keyframes."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import viser

from engine.motion import Interpolation, Motion
from studio.editor.handles import Inbox, push_value, set_value

FloatArray = npt.NDArray[np.float64]

FIELDS = (
    ("x_mm", "x: to its right (mm)", 0.01),
    ("y_mm", "y: forward (mm)", 0.01),
    ("z_mm", "z: up (mm)", 0.01),
    ("roll_deg", "roll: nod up (°)", 0.1),
    ("pitch_deg", "pitch: tilt right (°)", 0.1),
    ("yaw_deg", "yaw: turn left (°)", 0.1),
)
"""The pose's fields as the panel shows them: the file's names and units, with what each does
to the head (docs/conventions.md), for someone who has never seen the robot."""
TO_POSE = np.array([1.0, 1.0, 1.0, math.pi / 180, math.pi / 180, math.pi / 180])
"""Multiplies the fields (mm, deg) into a pose (mm, rad)."""


def _component(on_pose: Callable[[int, float], None], j: int) -> Callable[[float], None]:
    """The action of field j: its value in a pose's units."""
    return lambda value: on_pose(j, float(value) * float(TO_POSE[j]))


def option(k: int, t_s: float) -> str:
    """A keyframe's entry in the list: its index and time."""
    return f"{k} · {t_s:.2f} s"


def index_of(option_text: str) -> int:
    return int(option_text.split(" ", 1)[0])


class KeyframePanel:
    """The folder's handles. Field edits call ``on_pose``/``on_time``/``on_kind``; the buttons
    call the named actions. ``on_pose(j, value)`` gets one pose component (column j of a pose,
    mm or rad) as the person typed it: the rest of the pose is the motion's, not the fields'
    (which may show another keyframe by the time the edit runs)."""

    def __init__(
        self,
        gui: viser.GuiApi,
        inbox: Inbox,
        on_pick: Callable[[int], None],
        on_pose: Callable[[int, float], None],
        on_time: Callable[[float], None],
        on_kind: Callable[[str], None],
        actions: dict[str, Callable[[], None]],
    ) -> None:
        with gui.add_folder("Keyframe"):
            self.pick = gui.add_dropdown("Keyframe", (option(0, 0.0),))
            self.time = gui.add_number("Time (s)", 0.0, step=0.01, min=0.0)
            self.fields = {
                name: gui.add_number(label, 0.0, step=step) for name, label, step in FIELDS
            }
            self.kind = gui.add_dropdown(
                "Then", tuple(k.value for k in Interpolation), hint="How the next segment moves"
            )
            self.buttons = {
                name: gui.add_button(name, icon=icon)
                for name, icon in (
                    ("Add at playhead", viser.Icon.PLUS),
                    ("Duplicate", viser.Icon.COPY),
                    ("Delete", viser.Icon.TRASH),
                    ("Mirror left/right", viser.Icon.FLIP_VERTICAL),
                    ("Mirror whole motion", viser.Icon.FLIP_VERTICAL),
                    ("Pull inside", viser.Icon.ARROWS_MINIMIZE),
                )
            }
        inbox.on_value(self.pick, lambda value: on_pick(index_of(str(value))))
        inbox.on_value(self.time, lambda value: on_time(float(value)))
        for j, handle in enumerate(self.fields.values()):
            inbox.on_value(handle, _component(on_pose, j))
        inbox.on_value(self.kind, lambda value: on_kind(str(value)))
        for name, button in self.buttons.items():
            inbox.on_click(button, actions[name])

    def show(self, motion: Motion, selected: int | None, push: bool = False) -> None:
        """The list and the selected keyframe's values; call it inside ``atomic()``. ``push``:
        send the values even where the server holds them already (after a person's edit: see
        `push_value`)."""
        assign = push_value if push else set_value
        options = tuple(option(k, float(t)) for k, t in enumerate(motion.times_s))
        if tuple(self.pick.options) != options:
            self.pick.options = options
        has = selected is not None and 0 <= selected < len(options)
        for handle in (self.time, self.kind, *self.fields.values()):
            handle.disabled = not has
        for name in ("Duplicate", "Delete", "Mirror left/right", "Pull inside"):
            self.buttons[name].disabled = not has
        if not has:
            return
        assert selected is not None
        assign(self.pick, options[selected])
        assign(self.time, float(motion.times_s[selected]))
        self.time.disabled = selected == 0
        values = motion.poses[selected] / TO_POSE
        for (name, _, _), value in zip(FIELDS, values, strict=True):
            assign(self.fields[name], round(float(value), 9))
        assign(self.kind, motion.interpolations[selected].value)
