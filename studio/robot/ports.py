"""Finding a robot and vetting it: the serial ports, and what its INFO must say."""

from __future__ import annotations

from dataclasses import dataclass

from serial.tools import list_ports

from engine.geometry import Geometry
from studio.robot.errors import HandshakeError
from studio.robot.messages import SETPOINT_UNIT_RAD, Info
from studio.robot.protocol import BATCH_SETPOINTS, CONTROL_RATE_HZ, PROTOCOL_VERSION
from studio.robot.stream import START_FILL


@dataclass(frozen=True)
class PortInfo:
    """A serial port the system lists (`serial.tools.list_ports`)."""

    device: str
    description: str
    hwid: str


def available_ports() -> list[PortInfo]:
    """The serial ports of this machine, by device name."""
    ports = sorted(list_ports.comports(), key=lambda p: p.device)
    return [PortInfo(p.device, p.description or "", p.hwid or "") for p in ports]


def vet_info(url: str, info: Info, geometry: Geometry) -> None:
    """Raise `HandshakeError` unless the robot at ``url`` speaks this protocol, carries the
    profile of ``geometry``, runs at 500 Hz with 50 µrad setpoints and can queue 200 ms."""
    if info.protocol_version != PROTOCOL_VERSION:
        update = (
            f"the robot's firmware ({info.firmware_id}) must be updated to version "
            f"{PROTOCOL_VERSION}"
            if info.protocol_version < PROTOCOL_VERSION
            else "update the studio, or flash the robot with this studio's firmware"
        )
        raise HandshakeError(
            f"{url}: the robot speaks protocol version {info.protocol_version}, this "
            f"studio speaks {PROTOCOL_VERSION}: {update}"
        )
    if info.fingerprint != geometry.fingerprint():
        raise HandshakeError(
            f"{url}: the robot's profile fingerprint is {info.fingerprint[:12]}…, the "
            f"studio's ({geometry.name}) is {geometry.fingerprint()[:12]}…: load the robot's "
            "profile (--profile) and review the motion for it"
        )
    unit_urad = round(SETPOINT_UNIT_RAD * 1e6)
    if info.rate_hz != CONTROL_RATE_HZ or info.setpoint_unit_urad != unit_urad:
        raise HandshakeError(
            f"{url}: the robot runs at {info.rate_hz} Hz with setpoints of "
            f"{info.setpoint_unit_urad} µrad; the studio streams {CONTROL_RATE_HZ} Hz "
            f"setpoints of {unit_urad} µrad"
        )
    if info.capacity_setpoints < START_FILL + BATCH_SETPOINTS:
        raise HandshakeError(
            f"{url}: the robot's buffer holds {info.capacity_setpoints} setpoints; the "
            f"link keeps 200 ms ({START_FILL}) queued and needs at least "
            f"{START_FILL + BATCH_SETPOINTS}"
        )
