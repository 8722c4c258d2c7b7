"""The IXI-Play wire protocol: COBS frames with a CRC-16 around the messages (docs/protocol.md).

A frame on the wire is ``COBS(version, type, body, crc16) 0x00``. The CRC is CRC-16/CCITT-FALSE
(``binascii.crc_hqx`` from 0xFFFF) over version, type and body, sent little-endian. `encode`
makes the frame of a message (`studio.robot.messages`, its body packed by `studio.robot.bodies`),
and a `FrameDecoder` turns a byte stream back into messages, reporting every bad frame instead of
yielding it. docs/protocol.md documents every byte; the tests check the two agree. Also: the
link's rates, the wire unit of a setpoint and the bandwidth budget.
"""

from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from cobs import cobs

from engine.motion import CONTROL_RATE_HZ as MOTION_RATE_HZ
from studio.robot.bodies import FINGERPRINT_BYTES, MAX_BATCH_SETPOINTS, pack_body, unpack_body
from studio.robot.errors import ProtocolError
from studio.robot.messages import (
    IDENT_BATCH,
    MESSAGE_CLASSES,
    SETPOINT_UNIT_RAD,
    Ack,
    ErrorCode,
    Heartbeat,
    Hello,
    IdentData,
    Info,
    Message,
    Setpoints,
    Telemetry,
)

__all__ = [
    "BATCH_SETPOINTS",
    "BAUD_RATE",
    "BITS_PER_BYTE",
    "CONTROL_RATE_HZ",
    "CRC_INIT",
    "DELIMITER",
    "FINGERPRINT_BYTES",
    "MAX_BATCH_SETPOINTS",
    "MAX_ENCODED_BYTES",
    "MAX_PAYLOAD_BYTES",
    "PROTOCOL_VERSION",
    "TELEMETRY_DIVIDER",
    "WIRE_BYTES_PER_S",
    "BudgetLine",
    "FrameDecoder",
    "FrameError",
    "Received",
    "bandwidth_budget",
    "crc16",
    "decode_frame",
    "decode_payload",
    "encode",
    "payload_of",
    "to_units",
]
"""With the two sizes that `studio.robot.bodies` defines, so that callers keep one import."""

PROTOCOL_VERSION = 2
"""The version this studio speaks; the first byte of every frame. Version 2 added the
identification experiment (IDENTIFY, IDENT_DATA, the state IDENTIFYING, the error PARAMETER);
version 1's messages keep their layouts."""
BAUD_RATE = 921_600
"""The MBED's fastest UART rate (thesis §6.1)."""
BITS_PER_BYTE = 10
"""8N1 framing on the UART: a start bit, eight data bits, a stop bit."""
WIRE_BYTES_PER_S = BAUD_RATE // BITS_PER_BYTE
"""92,160 bytes/s in each direction at 921,600 baud."""
CONTROL_RATE_HZ = int(MOTION_RATE_HZ)
"""The controller's loop rate (thesis §6.1), the motions' as an integer: a setpoint every 2 ms."""
TELEMETRY_DIVIDER = 5
"""The robot sends telemetry every 5th control sample: 100 Hz."""
BATCH_SETPOINTS = 10
"""Setpoints the host packs into one frame: 20 ms of motion, 50 frames a second."""
CRC_INIT = 0xFFFF
"""CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR."""
DELIMITER = b"\x00"

_HEADER = struct.Struct("<BB")
_CRC = struct.Struct("<H")


MAX_PAYLOAD_BYTES = _HEADER.size + Setpoints.LAYOUT.size + 12 * MAX_BATCH_SETPOINTS + _CRC.size
"""The longest frame before COBS: a full SETPOINTS frame (203 bytes)."""
MAX_ENCODED_BYTES = MAX_PAYLOAD_BYTES + 1 + math.ceil(MAX_PAYLOAD_BYTES / 254)
"""The longest COBS-encoded frame without its delimiter; the decoder drops anything longer."""


class FrameError(ProtocolError):
    """A frame that must not be used, and why (an `ErrorCode`)."""

    def __init__(
        self, code: ErrorCode, detail: str, version: int | None = None, kind: int | None = None
    ) -> None:
        super().__init__(f"{code.name}: {detail}")
        self.code = code
        self.version = version
        self.kind = kind
        """The frame's type byte, where it could be read and the CRC matched."""


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value 0x29B1 for b"123456789")."""
    return binascii.crc_hqx(data, CRC_INIT)


def to_units(angles_rad: object) -> npt.NDArray[np.int16]:
    """Wheel angles in rad → int16 wire units, rounded to the nearest 50 µrad.

    Raises `ProtocolError` for a value an int16 cannot carry (beyond ±1.638 rad) or NaN.
    """
    array = np.asarray(angles_rad, dtype=np.float64)
    units = np.rint(array / SETPOINT_UNIT_RAD)
    bad = ~np.isfinite(units) | (np.abs(units) > 32767)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ProtocolError(
            f"angles_rad{list(index)} = {float(array[index])!r}: a setpoint must be finite and "
            f"within ±{32767 * SETPOINT_UNIT_RAD:.4f} rad (int16 of "
            f"{SETPOINT_UNIT_RAD * 1e6:.0f} µrad)"
        )
    return units.astype(np.int16)


def encode(message: Message) -> bytes:
    """The frame of ``message`` as it goes on the wire: COBS of the payload, then 0x00."""
    payload = payload_of(message)
    return bytes(cobs.encode(payload)) + DELIMITER


def payload_of(message: Message, version: int = PROTOCOL_VERSION) -> bytes:
    """Header, body and CRC of ``message``: the frame before COBS."""
    body = pack_body(message)
    head = _HEADER.pack(version, int(message.TYPE)) + body
    return head + _CRC.pack(crc16(head))


def decode_payload(payload: bytes) -> Message:
    """The message of a COBS-decoded frame (header, body, CRC); `ProtocolError` with an
    `ErrorCode` in `.code` when the CRC, the version, the type or the length is wrong."""
    if len(payload) < _HEADER.size + _CRC.size:
        raise FrameError(ErrorCode.MALFORMED, f"frame of {len(payload)} bytes, at least 4")
    head, (crc,) = payload[:-2], _CRC.unpack(payload[-2:])
    if crc16(head) != crc:
        raise FrameError(ErrorCode.CRC, f"CRC 0x{crc:04x} ≠ computed 0x{crc16(head):04x}")
    version, kind = _HEADER.unpack(head[:2])
    body = head[2:]
    cls = MESSAGE_CLASSES.get(kind)
    if cls is None:
        raise FrameError(ErrorCode.MALFORMED, f"type 0x{kind:02x} is unknown", version, kind)
    # HELLO and INFO keep their layout in every version; the others need ours.
    if version != PROTOCOL_VERSION and cls not in (Hello, Info):
        raise FrameError(
            ErrorCode.VERSION, f"protocol version {version}, not {PROTOCOL_VERSION}", version, kind
        )
    _check_length(cls, body, version, kind)
    return unpack_body(cls, body)


def _check_length(cls: type[Message], body: bytes, version: int, kind: int) -> None:
    """Raise `FrameError` (MALFORMED) unless ``body`` is exactly as long as its layout says."""
    fixed = cls.LAYOUT.size
    if cls is Setpoints:
        count = body[6] if len(body) >= fixed else 0
        expected = fixed + 12 * count
        if not 1 <= count <= MAX_BATCH_SETPOINTS:
            raise FrameError(
                ErrorCode.MALFORMED,
                f"SETPOINTS count = {count}, must be 1 to {MAX_BATCH_SETPOINTS}",
                version,
                kind,
            )
    elif cls is IdentData:
        expected = fixed + IdentData.SAMPLES.size
    else:
        expected = fixed
    if len(body) != expected:
        raise FrameError(
            ErrorCode.MALFORMED,
            f"{cls.TYPE.name} body of {len(body)} bytes, its layout has {expected}",
            version,
            kind,
        )


@dataclass(frozen=True)
class Received:
    """One frame out of a byte stream: a message, or the reason it was refused."""

    message: Message | None
    """None when the frame was refused."""
    error: ErrorCode
    """NONE with a message; else why nothing of the frame may be used."""
    detail: str
    payload: bytes
    """The COBS-decoded bytes (header, body, CRC); the raw encoded bytes when COBS failed."""
    refused_type: int = 0
    """The type byte of a refused frame whose CRC matched (version or layout wrong), else 0."""


def decode_frame(encoded: bytes) -> Received:
    """One encoded frame (the bytes between two delimiters) → a `Received`."""
    if len(encoded) > MAX_ENCODED_BYTES:
        return Received(
            None,
            ErrorCode.OVERSIZE,
            f"{len(encoded)} bytes without a delimiter, at most {MAX_ENCODED_BYTES}",
            encoded,
        )
    try:
        payload = cobs.decode(encoded)
    except cobs.DecodeError as error:
        return Received(None, ErrorCode.CRC, f"COBS: {error}", encoded)
    try:
        message = decode_payload(payload)
    except FrameError as error:
        return Received(None, error.code, str(error), payload, error.kind or 0)
    return Received(message, ErrorCode.NONE, "", payload)


class FrameDecoder:
    """Splits a byte stream at the 0x00 delimiters and decodes each frame.

    Bytes before the first delimiter may be the tail of a frame whose start was missed; they
    are decoded like any frame and, having no valid CRC, refused. A run longer than
    `MAX_ENCODED_BYTES` without a delimiter is dropped as it arrives, so a noisy line cannot
    make the decoder hold more than that.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._overflowed = False

    def split(self, data: bytes) -> list[bytes]:
        """The complete encoded frames in ``data`` (delimiters removed, empty ones skipped)."""
        chunks: list[bytes] = []
        start = 0
        while True:
            end = data.find(DELIMITER, start)
            if end < 0:
                break
            piece = data[start:end]
            if self._overflowed:
                # The oversize run ends here: hand it on once, as a frame too long to decode,
                # so that it is counted and refused like any other bad frame.
                chunks.append(bytes(MAX_ENCODED_BYTES + 1))
                self._overflowed = False
                self._buffer.clear()
            elif self._buffer or piece:
                chunks.append(bytes(self._buffer) + piece)
                self._buffer.clear()
            start = end + 1
        rest = data[start:]
        if not self._overflowed:
            self._buffer += rest
            if len(self._buffer) > MAX_ENCODED_BYTES:
                self._overflowed = True
                self._buffer.clear()
        return chunks

    def feed(self, data: bytes) -> list[Received]:
        """Every frame that ``data`` completes, decoded."""
        return [decode_frame(chunk) for chunk in self.split(data)]


@dataclass(frozen=True)
class BudgetLine:
    """One message's share of the wire while a motion streams (or an experiment runs)."""

    direction: str
    """"host → robot" or "robot → host"."""
    message: str
    frame_bytes: int
    """On the wire: COBS-encoded payload and the delimiter."""
    frames_per_s: float
    why: str

    @property
    def bytes_per_s(self) -> float:
        return self.frame_bytes * self.frames_per_s


def bandwidth_budget(identifying: bool = False) -> list[BudgetLine]:
    """The bytes a second of streaming, message by message (docs/protocol.md shows the sum);
    with `identifying`, of an identification experiment instead."""
    zeros = (0, 0, 0, 0, 0, 0)
    telemetry = Telemetry(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, zeros, zeros, zeros)
    heartbeat = len(encode(Heartbeat()))
    telemetry_line = BudgetLine(
        "robot → host", "TELEMETRY", len(encode(telemetry)), CONTROL_RATE_HZ / TELEMETRY_DIVIDER,
        "every 5th control sample",
    )  # fmt: skip
    if identifying:
        data = IdentData(0, 0, (0,) * IDENT_BATCH, zeros * IDENT_BATCH, zeros * IDENT_BATCH)
        return [
            BudgetLine("host → robot", "HEARTBEAT", heartbeat, 25.0,
                       "every 40 ms: nothing else goes out during an experiment"),
            BudgetLine("robot → host", "IDENT_DATA", len(encode(data)),
                       CONTROL_RATE_HZ / IDENT_BATCH, f"{IDENT_BATCH} samples a frame at "
                       f"{CONTROL_RATE_HZ} Hz"),
            telemetry_line,
            BudgetLine("robot → host", "ACK", len(encode(Ack(0, 0, 0, 0))), 1.0,
                       "the IDENTIFY's, once (counted once a second)"),
        ]  # fmt: skip
    setpoint_frames = CONTROL_RATE_HZ / BATCH_SETPOINTS
    batch = Setpoints(0, 0, (0,) * (6 * BATCH_SETPOINTS))
    return [
        BudgetLine("host → robot", "SETPOINTS", len(encode(batch)), setpoint_frames,
                   f"{BATCH_SETPOINTS} setpoints a frame at {CONTROL_RATE_HZ} Hz"),
        BudgetLine("host → robot", "HEARTBEAT", heartbeat, 25.0,
                   "at most every 40 ms (none while setpoints flow)"),
        telemetry_line,
        BudgetLine("robot → host", "ACK", len(encode(Ack(0, 0, 0, 0))), setpoint_frames,
                   "one per SETPOINTS frame"),
    ]  # fmt: skip
