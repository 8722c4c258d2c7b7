"""The ghost: the robot as the control simulation predicts it, beside the commanded robot."""

from __future__ import annotations

import numpy as np
import viser

from engine.geometry import Geometry
from studio.editor.derived import INFEASIBLE
from studio.editor.robot_scene import RobotPose, RobotScene, Style
from studio.editor.session import Snapshot

GHOST_OFFSET_MM = (78.0, 0.0, 0.0)
"""The ghost stands beside the commanded robot, to its right, where both are seen at once."""
GHOST = Style("/ghost", GHOST_OFFSET_MM, tint=(90, 140, 255), opacity=0.45)
NOTE_AT_MM = (GHOST_OFFSET_MM[0], GHOST_OFFSET_MM[1], GHOST_OFFSET_MM[2] + 20.0)
"""Where the ghost says why it is not there: at its head's height."""


class Ghost:
    """One tab's ghost."""

    def __init__(self, scene: viser.SceneApi, geometry: Geometry) -> None:
        self.robot = RobotScene(scene, geometry, GHOST)
        self.note = scene.add_label("/ghost_note", "", position=NOTE_AT_MM, visible=False)

    def show(self, snapshot: Snapshot, t_s: float, wanted: bool) -> None:
        """The simulated robot at ``t_s`` when it is ``wanted`` and the review is the motion
        shown's (an older one's would mislead); hidden otherwise, and where the simulated head
        has no pose, with a note in its place that says why. Call inside ``atomic()``."""
        d = snapshot.derived
        shown = wanted and snapshot.review_current
        note = ""
        if shown and d is not None:
            k = d.at(t_s)
            simulated = d.review.simulated_poses[k]
            shown = bool(np.isfinite(simulated).all())
            if shown:
                self.robot.show(RobotPose(simulated, d.review.simulation.angles[k]))
            elif d.classes[k] == INFEASIBLE:
                note = f"ghost: no pose at t = {t_s:.2f} s, the commanded pose is out of reach"
            else:
                note = (
                    f"ghost: no pose at t = {t_s:.2f} s, the simulated wheels hold the head nowhere"
                )
        self.robot.visible = shown
        self.note.text = note
        self.note.visible = bool(note)
