"""The robot link's exceptions: each message names the field or robot, the value and the limit."""

from __future__ import annotations

from engine.errors import IxiError


class RobotError(IxiError):
    """Base class of every error of the robot link, the protocol and the twin."""


class PortError(RobotError):
    """The port cannot be opened: no such device, no permission, a URL pyserial cannot read."""


class ProtocolError(RobotError):
    """A message or a frame breaks the wire format of docs/protocol.md."""


class HandshakeError(RobotError):
    """The robot answered with another protocol version or robot profile, or not at all."""


class NoRobotError(HandshakeError):
    """Nothing answered the hello on the port: no robot there, or a port that echoes."""


class RefusedError(RobotError):
    """A motion may not be played: not approved, changed since its review, or no safe approach."""


class LinkLostError(RobotError):
    """No frame arrived from the robot within the link timeout, or the port failed."""


class RobotFaultError(RobotError):
    """The robot refused a frame or stopped a run by itself (watchdog, e-stop, bad setpoint)."""


class IdentifyError(RobotFaultError):
    """An identification experiment did not complete: stopped, e-stopped, refused, stopped by
    the robot itself, a frame of its data lost, or its data not what the seed gives."""
