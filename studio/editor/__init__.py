"""The 3D motion editor in the browser (viser): `Editor`, and the robot link's seam."""

from studio.editor.app import Editor
from studio.editor.robot_panel import RobotBackend, RobotEvent, RobotState, Telemetry

__all__ = ["Editor", "RobotBackend", "RobotEvent", "RobotState", "Telemetry"]
