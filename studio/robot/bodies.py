"""Message bodies to bytes and back: each message's fields in its little-endian `LAYOUT`."""

from __future__ import annotations

import struct

from studio.robot.errors import ProtocolError
from studio.robot.messages import (
    FIRMWARE_ID_BYTES,
    IDENT_BATCH,
    Ack,
    Begin,
    EStop,
    Feedforward,
    Heartbeat,
    Hello,
    IdentData,
    Identify,
    Info,
    Message,
    Nak,
    Setpoints,
    Start,
    Stop,
    Telemetry,
)

MAX_BATCH_SETPOINTS = 16
"""Most setpoints a SETPOINTS frame may carry (the robot's receive buffer per frame)."""
FINGERPRINT_BYTES = 32
"""The robot profile's fingerprint travels as the raw 32 bytes of its SHA-256."""


def pack_body(message: Message) -> bytes:
    """The body of ``message``: its fields in its layout; `ProtocolError` for a field that the
    layout cannot carry."""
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
            case Identify():
                return Identify.LAYOUT.pack(
                    message.run_id,
                    message.wheel,
                    message.flags,
                    message.kp_units,
                    message.amplitude_units,
                    message.samples,
                    message.seed,
                )
            case IdentData():
                return _ident_data_body(message)
            case Feedforward():
                return _feedforward_body(message)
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


def _ident_data_body(message: IdentData) -> bytes:
    """IDENT_DATA's header, then per sample n, e of the six wheels, u of the six wheels."""
    noise, error, duty = message.noise, message.error, message.duty
    if (len(noise), len(error), len(duty)) != (IDENT_BATCH, 6 * IDENT_BATCH, 6 * IDENT_BATCH):
        raise ProtocolError(
            f"IDENT_DATA: {len(noise)} noise, {len(error)} error and {len(duty)} duty values "
            f"given, a frame carries {IDENT_BATCH}, 6 × {IDENT_BATCH} and 6 × {IDENT_BATCH}"
        )
    values: list[int] = []
    for i in range(IDENT_BATCH):
        values += [noise[i], *error[6 * i : 6 * i + 6], *duty[6 * i : 6 * i + 6]]
    return IdentData.LAYOUT.pack(message.run_id, message.first_sample) + IdentData.SAMPLES.pack(
        *values
    )


def _feedforward_body(m: Feedforward) -> bytes:
    """FEEDFORWARD's fields in order: four bytes, num, den, A, B, C, D, the steady state."""
    sizes = (len(m.num), len(m.den), len(m.a), len(m.b), len(m.c), len(m.steady))
    if sizes != (4, 4, 9, 3, 3, 3):
        raise ProtocolError(f"FEEDFORWARD: num, den, a, b, c, steady of {sizes} values, "
                            "a frame carries (4, 4, 9, 3, 3, 3)")  # fmt: skip
    try:
        return Feedforward.LAYOUT.pack(
            m.wheel, m.flags, m.steady_shift, m.reserved, *m.num, *m.den, *m.a, *m.b, *m.c,
            m.d, *m.steady,
        )  # fmt: skip
    except OverflowError as error:  # a float beyond float32's range
        raise ProtocolError(f"FEEDFORWARD: {error}") from None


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


def unpack_body(cls: type[Message], body: bytes) -> Message:
    """The message of class ``cls`` that ``body`` carries; the caller has checked that the
    body's length fits the class's layout (and, for SETPOINTS, its count; for IDENT_DATA, its
    samples)."""
    fixed = cls.LAYOUT.size
    fields = cls.LAYOUT.unpack(body[:fixed])
    if cls is Setpoints:
        run_id, first, count = fields
        values = struct.unpack(f"<{6 * count}h", body[fixed:])
        return Setpoints(run_id=run_id, first_seq=first, values=values)
    if cls is IdentData:
        run_id, first = fields
        values = IdentData.SAMPLES.unpack(body[fixed:])
        rows = [values[13 * i : 13 * i + 13] for i in range(IDENT_BATCH)]
        return IdentData(
            run_id=run_id,
            first_sample=first,
            noise=tuple(row[0] for row in rows),
            error=tuple(v for row in rows for v in row[1:7]),
            duty=tuple(v for row in rows for v in row[7:13]),
        )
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
    if cls is Feedforward:
        f = fields
        return Feedforward(f[0], f[1], f[2], f[3], f[4:8], f[8:12], f[12:21], f[21:24], f[24:27],
                           f[27], f[28:31])  # fmt: skip
    # The remaining layouts list their fields in the dataclasses' order.
    return cls(*fields)


def _six(values: tuple[int, ...]) -> tuple[int, int, int, int, int, int]:
    a, b, c, d, e, f = values
    return a, b, c, d, e, f
