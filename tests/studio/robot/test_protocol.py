"""The wire format: every message round-trips, the layouts are the documented bytes, the budget."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest
import serial
from cobs import cobs

from studio.robot.errors import ProtocolError
from studio.robot.messages import (
    SETPOINT_UNIT_RAD,
    Ack,
    Begin,
    ErrorCode,
    EStop,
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
from studio.robot.protocol import (
    MAX_ENCODED_BYTES,
    PROTOCOL_VERSION,
    WIRE_BYTES_PER_S,
    FrameDecoder,
    bandwidth_budget,
    crc16,
    encode,
    payload_of,
    to_units,
)

DOC = Path(__file__).parents[3] / "docs" / "protocol.md"
FINGERPRINT = "0e089886517c11b8cfec4eeacb81385e71996b2f534f10fd4e07aa9bbeb0756f"

DATA = IdentData(9, 995, (-5000, 0, 1, -1, 5000), tuple(range(-15, 15)), tuple(range(100, 130)))
MESSAGES: list[Message] = [
    Hello(0xDEADBEEF),
    Info(7, PROTOCOL_VERSION, 512, 500, 5, 50, "ixi-twin/1", FINGERPRINT),
    Begin(65535, 1281),
    Setpoints(3, 120, tuple(range(-30, 30))),
    Setpoints(3, 0, (31416, -31416, 0, 1, -1, 32767)),
    Start(3),
    Stop(),
    EStop(),
    Heartbeat(),
    Ack(3, 3, 130, 150),
    Nak(3, int(ErrorCode.GAP), 3, 120, 0),
    Identify(9, 5, 0, 1500, 5000, (1 << 24) - 1, 0xFFFF_FFFF),
    DATA,
    Telemetry(
        123456, 3, 2, 0, 119, 130, 11, 1, 2, 0b100001, 0,
        (1, -2, 3, -4, 5, -6), (10, 20, 30, 40, 50, 60), (5000, -5000, 0, 1, -1, 250),
    ),
]  # fmt: skip


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: type(m).__name__)
def test_every_message_round_trips_through_a_frame(message: Message) -> None:
    frame = encode(message)
    assert frame.endswith(b"\x00") and b"\x00" not in frame[:-1]
    (received,) = FrameDecoder().feed(frame)
    assert received.error == ErrorCode.NONE and received.message == message


def test_the_crc_is_crc16_ccitt_false_little_endian_after_the_body() -> None:
    assert crc16(b"123456789") == 0x29B1
    payload = payload_of(Start(0x0102))
    assert payload[:4] == bytes([PROTOCOL_VERSION, 0x04, 0x02, 0x01])
    assert payload[4:] == struct.pack("<H", crc16(payload[:4]))


def test_setpoints_and_telemetry_have_the_documented_byte_layout() -> None:
    payload = payload_of(Setpoints(0x0A0B, 0x01020304, (1, -1, 2, -2, 3, -3)))
    assert payload[:2] == bytes([PROTOCOL_VERSION, 0x03])
    assert payload[2:9] == bytes([0x0B, 0x0A, 0x04, 0x03, 0x02, 0x01, 1])
    assert struct.unpack("<6h", payload[9:21]) == (1, -1, 2, -2, 3, -3)
    assert len(payload) == 2 + 7 + 12 + 2
    assert len(payload_of(MESSAGES[-1])) == 2 + 60 + 2
    assert len(payload_of(MESSAGES[1])) == 2 + 62 + 2


def test_identify_and_ident_data_have_the_documented_byte_layout() -> None:
    payload = payload_of(Identify(0x0A0B, 4, 0, 1500, 250, 30_000, 0x01020304))
    assert payload[:2] == bytes([PROTOCOL_VERSION, 0x08]) and len(payload) == 2 + 16 + 2
    assert payload[2:18] == struct.pack("<HBBHHII", 0x0A0B, 4, 0, 1500, 250, 30_000, 0x01020304)
    data = DATA
    payload = payload_of(data)
    assert payload[:2] == bytes([PROTOCOL_VERSION, 0x45]) and len(payload) == 2 + 136 + 2
    assert len(encode(data)) == 142
    assert payload[2:8] == struct.pack("<HI", 9, 995)
    for i in range(5):  # per sample: n, e of the six wheels, u of the six
        values = struct.unpack_from("<13h", payload, 8 + 26 * i)
        assert values == (data.noise[i], *data.error[6 * i : 6 * i + 6],
                          *data.duty[6 * i : 6 * i + 6])  # fmt: skip
    assert data.error_units()[4].tolist() == list(range(9, 15))
    with pytest.raises(ProtocolError, match=r"5, 6 × 5 and 6 × 5"):
        encode(IdentData(1, 0, (0,) * 4, (0,) * 30, (0,) * 30))


def test_a_frame_with_one_byte_changed_is_refused_and_reported() -> None:
    frame = bytearray(encode(Setpoints(1, 10, (100,) * 60)))
    frame[40] ^= 0x10
    (received,) = FrameDecoder().feed(bytes(frame))
    assert received.message is None and received.error == ErrorCode.CRC


def test_frames_split_anywhere_across_reads_decode_in_order() -> None:
    stream = b"".join(encode(m) for m in MESSAGES)
    decoder = FrameDecoder()
    out = []
    for start in range(0, len(stream), 7):
        out += decoder.feed(stream[start : start + 7])
    assert [r.message for r in out] == MESSAGES


def test_garbage_between_frames_costs_only_the_garbage() -> None:
    stream = b"\x13\x37junk\x00" + encode(Start(9)) + b"\xff" * 3 + b"\x00" + encode(Stop())
    out = FrameDecoder().feed(stream)
    assert [r.message for r in out if r.message] == [Start(9), Stop()]
    assert [r.error for r in out if not r.message] == [ErrorCode.CRC, ErrorCode.CRC]


def test_a_run_longer_than_any_frame_is_dropped_and_reported_once() -> None:
    decoder = FrameDecoder()
    assert decoder.feed(b"\x01" * (3 * MAX_ENCODED_BYTES)) == []
    out = decoder.feed(b"\x01" * 10 + b"\x00" + encode(Heartbeat()))
    assert [r.error for r in out] == [ErrorCode.OVERSIZE, ErrorCode.NONE]


def test_layout_errors_and_other_versions_name_the_problem() -> None:
    body = bytes([PROTOCOL_VERSION, 0x04, 0x01])  # START with one byte of its two
    short = cobs.encode(body + struct.pack("<H", crc16(body)))
    (received,) = FrameDecoder().feed(short + b"\x00")
    assert received.error == ErrorCode.MALFORMED
    assert received.detail == "MALFORMED: START body of 1 bytes, its layout has 2"
    future = cobs.encode(payload_of(Start(1), version=PROTOCOL_VERSION + 1)) + b"\x00"
    (received,) = FrameDecoder().feed(future)
    assert received.error == ErrorCode.VERSION and received.refused_type == 0x04
    # HELLO and INFO read in any version, so each side can say which one the other speaks.
    info = cobs.encode(payload_of(MESSAGES[1], version=PROTOCOL_VERSION + 1)) + b"\x00"
    assert FrameDecoder().feed(info)[0].message == MESSAGES[1]


def test_setpoint_units_round_to_50_microradians_and_refuse_what_int16_cannot_carry() -> None:
    angles = np.array([np.pi / 2, -np.pi / 2, 0.0, 1e-5, 0.1234567, -1.6])
    units = to_units(angles)
    assert units.tolist() == [31416, -31416, 0, 0, 2469, -32000]
    assert np.abs(units * SETPOINT_UNIT_RAD - angles).max() <= SETPOINT_UNIT_RAD / 2
    with pytest.raises(ProtocolError, match=r"angles_rad\[1\] = 1.7: a setpoint must be finite"):
        to_units([0.0, 1.7])
    with pytest.raises(ProtocolError, match=r"6 × 1 to 6 × 16"):
        encode(Setpoints(0, 0, (0,) * 7))


def test_frames_travel_through_pyserial_loop_url() -> None:
    port = serial.serial_for_url("loop://", timeout=0.1)
    try:
        port.write(b"".join(encode(m) for m in MESSAGES))
        data = port.read(4096)
    finally:
        port.close()
    assert [r.message for r in FrameDecoder().feed(data)] == MESSAGES


def test_the_streaming_budget_uses_under_half_the_link_and_the_doc_shows_the_sum() -> None:
    budget = bandwidth_budget()
    total = sum(line.bytes_per_s for line in budget)
    assert total <= 0.5 * WIRE_BYTES_PER_S  # both directions summed against one direction's rate
    telemetry = next(line for line in budget if line.message == "TELEMETRY")
    assert telemetry.frames_per_s >= 100
    text = DOC.read_text(encoding="utf-8")
    assert f"**{total:,.0f} bytes/s**" in text
    for line in budget:
        row = rf"\| {line.direction} \| {line.message} \| {line.frame_bytes} \| "
        assert re.search(row, text), row


def test_an_experiment_uses_under_half_the_link_and_the_doc_shows_its_sum() -> None:
    budget = bandwidth_budget(identifying=True)
    total = sum(line.bytes_per_s for line in budget)
    assert total <= 0.5 * WIRE_BYTES_PER_S
    data = next(line for line in budget if line.message == "IDENT_DATA")
    assert (data.frame_bytes, data.bytes_per_s) == (142, 14_200)
    robot = sum(line.bytes_per_s for line in budget if line.direction == "robot → host")
    text = DOC.read_text(encoding="utf-8")
    assert f"**{total:,.0f} bytes/s**" in text
    assert f"{robot:,.0f} bytes/s" in text
    percent = 100 * total * 10 / 921_600
    assert f"**{percent:.1f} % of 921,600 baud**" in text
    for line in budget:
        row = (rf"\| {line.direction} \| {line.message} \| {line.frame_bytes} \| "
               rf"{line.frames_per_s:g} \| {line.bytes_per_s:,.0f} \|")  # fmt: skip
        assert re.search(row, text), row
