"""The robot link: the wire protocol, streaming to the robot over pyserial, and the robot twin."""

from studio.robot.errors import (
    HandshakeError,
    IdentifyError,
    LinkLostError,
    NoRobotError,
    ProtocolError,
    RefusedError,
    RobotError,
    RobotFaultError,
)
from studio.robot.link import RobotLink
from studio.robot.playback import Playback
from studio.robot.ports import available_ports
from studio.robot.recording import Recording, load_recording, save_recording
from studio.robot.stream import Outcome, PlayResult, PlayStatus
from studio.robot.telemetry import TelemetrySample
from studio.robot.twin import Twin, TwinConfig

__all__ = [
    "HandshakeError",
    "IdentifyError",
    "LinkLostError",
    "NoRobotError",
    "Outcome",
    "PlayResult",
    "PlayStatus",
    "Playback",
    "ProtocolError",
    "Recording",
    "RefusedError",
    "RobotError",
    "RobotFaultError",
    "RobotLink",
    "TelemetrySample",
    "Twin",
    "TwinConfig",
    "available_ports",
    "load_recording",
    "save_recording",
]
