"""The IXI-Play wire protocol: COBS frames with a CRC-16 around the messages (docs/protocol.md).

A frame on the wire is ``COBS(version, type, body, crc16) 0x00``. The CRC is CRC-16/CCITT-FALSE
(``binascii.crc_hqx`` from 0xFFFF) over version, type and body, sent little-endian. `encode`
makes the frame of a message (`studio.robot.messages`), and a `FrameDecoder` turns a byte stream
back into messages, reporting every bad frame instead of yielding it. docs/protocol.md documents
every byte; the tests check the two agree. Also: the link's rates and the bandwidth budget.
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
from studio.robot.errors import ProtocolError
from studio.robot.messages import (
    FIRMWARE_ID_BYTES,
    MESSAGE_CLASSES,
    SETPOINT_UNIT_RAD,
    Ack,
    Begin,
    ErrorCode,
    EStop,
    Heartbeat,
    Hello,
    Info,
    Message,
    Nak,
    Setpoints,
    Start,
    Stop,
    Telemetry,
)

PROTOCOL_VERSION = 1
"""The version this studio speaks; the first byte of every frame."""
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
MAX_BATCH_SETPOINTS = 16
"""Most setpoints a SETPOINTS frame may carry (the robot's receive buffer per frame)."""
CRC_INIT = 0xFFFF
"""CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR."""
DELIMITER = b"\x00"
FINGERPRINT_BYTES = 32
"""The robot profile's fingerprint travels as the raw 32 bytes of its SHA-256."""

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
    body = _body(message)
    head = _HEADER.pack(version, int(message.TYPE)) + body
    return head + _CRC.pack(crc16(head))


def _body(message: Message) -> bytes:
    try:
        match message:
            case Hello(nonce=nonce):
                return Hello.LAYOUT.pack(nonce)
            case Info():
                return Info.LAYOUT.pack(
                    message.nonce,
                    message.protocol_version,
                    message.capacity_setpoints,
                    message.rate_hz,
                    message.telemetry_divider,
                    message.setpoint_unit_urad,
                    _firmware_bytes(message.firmware_id),
                    _fingerprint_bytes(message.fingerprint),
                )
            case Begin(run_id=run_id, total_setpoints=total):
                return Begin.LAYOUT.pack(run_id, total)
            case Setpoints(run_id=run_id, first_seq=first, values=values):
                count = len(values) // 6
                if len(values) % 6 or not 1 <= count <= MAX_BATCH_SETPOINTS:
                    raise ProtocolError(
                        f"setpoints: {len(values)} values given, a frame carries 6 × 1 to "
                        f"6 × {MAX_BATCH_SETPOINTS}"
                    )
                return Setpoints.LAYOUT.pack(run_id, first, count) + struct.pack(
                    f"<{len(values)}h", *values
                )
            case Start(run_id=run_id):
                return Start.LAYOUT.pack(run_id)
            case Stop() | EStop() | Heartbeat():
                return b""
            case Ack():
                return Ack.LAYOUT.pack(
                    message.acked_type, message.run_id, message.next_seq, message.buffer_level
                )
            case Nak():
                return Nak.LAYOUT.pack(
                    message.refused_type,
                    message.error,
                    message.run_id,
                    message.next_seq,
                    message.buffer_level,
                )
            case Telemetry():
                return Telemetry.LAYOUT.pack(
                    message.tick,
                    message.run_id,
                    message.state,
                    message.error,
                    message.executed_seq,
                    message.next_seq,
                    message.buffer_level,
                    message.underruns,
                    message.crc_errors,
                    message.saturated,
                    message.flags,
                    *message.measured,
                    *message.reference,
                    *message.duty,
                )
    except struct.error as error:
        raise ProtocolError(f"{type(message).__name__}: a field is out of range: {error}") from None
    raise ProtocolError(f"{message!r} is not a protocol message")


def _firmware_bytes(text: str) -> bytes:
    data = text.encode("ascii", errors="replace")
    if len(data) > FIRMWARE_ID_BYTES:
        raise ProtocolError(
            f"firmware_id = {text!r} has {len(data)} bytes, at most {FIRMWARE_ID_BYTES}"
        )
    return data


def _fingerprint_bytes(text: str) -> bytes:
    try:
        data = bytes.fromhex(text)
    except ValueError:
        data = b""
    if len(data) != FINGERPRINT_BYTES:
        raise ProtocolError(f"fingerprint = {text!r} must be 64 hex digits (a SHA-256)")
    return data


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
    else:
        expected = fixed
    if len(body) != expected:
        raise FrameError(
            ErrorCode.MALFORMED,
            f"{cls.TYPE.name} body of {len(body)} bytes, its layout has {expected}",
            version,
            kind,
        )
    fields = cls.LAYOUT.unpack(body[:fixed])
    if cls is Setpoints:
        run_id, first, count = fields
        values = struct.unpack(f"<{6 * count}h", body[fixed:])
        return Setpoints(run_id=run_id, first_seq=first, values=values)
    if cls is Info:
        nonce, proto, capacity, rate, divider, unit, firmware, fingerprint = fields
        return Info(
            nonce=nonce,
            protocol_version=proto,
            capacity_setpoints=capacity,
            rate_hz=rate,
            telemetry_divider=divider,
            setpoint_unit_urad=unit,
            firmware_id=firmware.rstrip(b"\x00").decode("ascii", errors="replace"),
            fingerprint=fingerprint.hex(),
        )
    if cls is Telemetry:
        tick, run_id, state, error, executed, next_seq, level, underruns, crcs, sat, flags = fields[
            :11
        ]
        return Telemetry(
            tick=tick,
            run_id=run_id,
            state=state,
            error=error,
            executed_seq=executed,
            next_seq=next_seq,
            buffer_level=level,
            underruns=underruns,
            crc_errors=crcs,
            saturated=sat,
            flags=flags,
            measured=_six(fields[11:17]),
            reference=_six(fields[17:23]),
            duty=_six(fields[23:29]),
        )
    # The remaining layouts list their fields in the dataclasses' order.
    return cls(*fields)


def _six(values: tuple[int, ...]) -> tuple[int, int, int, int, int, int]:
    a, b, c, d, e, f = values
    return a, b, c, d, e, f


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
    """One message's share of the wire while a motion streams."""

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


def bandwidth_budget() -> list[BudgetLine]:
    """The bytes a second of streaming, message by message (docs/protocol.md shows the sum)."""
    setpoint_frames = CONTROL_RATE_HZ / BATCH_SETPOINTS
    batch = Setpoints(0, 0, (0,) * (6 * BATCH_SETPOINTS))
    zeros = (0, 0, 0, 0, 0, 0)
    telemetry = Telemetry(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, zeros, zeros, zeros)
    return [
        BudgetLine("host → robot", "SETPOINTS", len(encode(batch)), setpoint_frames,
                   f"{BATCH_SETPOINTS} setpoints a frame at {CONTROL_RATE_HZ} Hz"),
        BudgetLine("host → robot", "HEARTBEAT", len(encode(Heartbeat())), 25.0,
                   "at most every 40 ms (none while setpoints flow)"),
        BudgetLine("robot → host", "TELEMETRY", len(encode(telemetry)),
                   CONTROL_RATE_HZ / TELEMETRY_DIVIDER, "every 5th control sample"),
        BudgetLine("robot → host", "ACK", len(encode(Ack(0, 0, 0, 0))), setpoint_frames,
                   "one per SETPOINTS frame"),
    ]  # fmt: skip
