"""The C core answers as the Python reference answers, frame for frame, sample for sample.

Each scenario feeds `studio.robot.firmware.Firmware` and the C core the same bytes and runs
them sample by sample (conformance.py): every ACK, NAK and INFO byte for byte, every
telemetry frame byte for byte up to the loop's single-precision duty, every executed setpoint.
"""

from __future__ import annotations

import numpy as np
import pytest

from engine import Geometry
from studio.robot.cfirmware.binding import Library
from studio.robot.firmware import FirmwareConfig
from studio.robot.messages import (
    Ack,
    Begin,
    EStop,
    Hello,
    Info,
    Nak,
    Setpoints,
    Start,
    State,
    Stop,
    Telemetry,
)
from studio.robot.protocol import PROTOCOL_VERSION, encode, payload_of, to_units
from tests.firmware.conformance import Scenario, ramp_units
from tests.firmware.harness import Pair

START_ANGLES = (0.0013, -0.0121, 0.2004, -0.31, 0.0, 0.0775)
"""Off the encoder grid, both signs: the loops start holding the counts."""


def _scenario(library: Library, geometry: Geometry, **config: object) -> Scenario:
    return Scenario(Pair(library, geometry, FirmwareConfig(**config), START_ANGLES))  # type: ignore[arg-type]


def test_hello_and_a_foreign_version_hello_get_the_same_info(
    library: Library, geometry: Geometry
) -> None:
    s = _scenario(library, geometry, firmware_id="ixi-c/1")
    s.send(Hello(0xDEADBEEF))
    from cobs import cobs

    s.send(bytes(cobs.encode(payload_of(Hello(7), version=9))) + b"\0", "HELLO v9")
    s.send(bytes(cobs.encode(payload_of(Info(1, 1, 1, 1, 1, 1, "x", "00" * 32), version=3)))
           + b"\0", "INFO v3")  # fmt: skip
    s.run(12)
    s.assert_conforms()


@pytest.mark.parametrize(
    ("plant", "timestamping"),
    [("integrating", False), ("integrating", True), ("identified", False)],
)
def test_a_run_executes_every_setpoint_once_then_idles(
    library: Library, geometry: Geometry, plant: str, timestamping: bool
) -> None:
    s = _scenario(library, geometry, plant=plant, timestamping=timestamping)
    s.heartbeat_every = 20
    units = ramp_units(400) + to_units(np.array(START_ANGLES))
    s.play(units)
    s.run(440)
    s.assert_conforms()
    assert s.pair.reference.state == State.IDLE
    done = [r.executed_seq for r in s.pair.records if r.executed_seq is not None]
    assert done == list(range(400))
    assert s.seen.max_duty_units <= 10


def test_resends_overlaps_and_gaps(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    units = ramp_units(60)
    s.send(Begin(5, 60))
    s.send(Begin(5, 60))  # a resend while loading: only acknowledged
    frame = Setpoints(5, 0, tuple(int(v) for v in units[:10].ravel()))
    s.send(frame)
    s.send(frame)  # the same again: nothing new
    s.send(Setpoints(5, 5, tuple(int(v) for v in units[5:15].ravel())))  # overlap
    s.send(Setpoints(5, 20, tuple(int(v) for v in units[20:30].ravel())))  # gap
    s.send(Setpoints(5, 15, tuple(int(v) for v in units[15:31].ravel())))  # 16 at once
    s.send(Start(5))
    s.send(Start(5))  # resent START while running: acknowledged
    s.run(20)
    s.send(Begin(5, 60))  # resent BEGIN while running: acknowledged
    s.send(Begin(6, 60))  # another run while running: BAD_STATE
    s.run(40)  # runs out of setpoints: one underrun, held
    s.send(Setpoints(5, 31, tuple(int(v) for v in units[31:41].ravel())))
    s.run(30)
    s.assert_conforms()


def test_every_refusal(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry, capacity_setpoints=32)
    units = ramp_units(80)
    row = tuple(int(v) for v in units[:10].ravel())
    s.send(Setpoints(1, 0, row))  # idle: BAD_STATE
    s.send(Start(0))  # idle, current run: BAD_STATE
    s.send(Start(9))  # another run: RUN_ID
    s.send(Begin(1, 40))
    s.send(Setpoints(2, 0, row))  # RUN_ID
    s.send(Setpoints(1, 0, (31417, *row[1:])))  # past pi/2: SETPOINT_RANGE
    s.send(Setpoints(1, 0, (-31416, *row[1:])))  # exactly -pi/2: taken
    s.send(Setpoints(1, 10, row))
    s.send(Setpoints(1, 20, row))
    s.send(Setpoints(1, 30, row))  # 40 > capacity 32: BUFFER_FULL
    s.send(Setpoints(1, 30, row[:6] * 11))  # past total_setpoints: SETPOINT_RANGE
    s.send(Ack(0x03, 1, 2, 3))  # robot-to-host messages: MALFORMED
    s.send(Nak(0x03, 4, 1, 2, 3))
    s.send(Telemetry(*(0,) * 11, (0,) * 6, (0,) * 6, (0,) * 6))
    s.send(Info(1, 1, 1, 1, 1, 1, "x", "ab" * 32))
    s.run(3)
    s.send(Stop())  # loading: idle, the queue dropped
    s.send(Stop())  # idle: only acknowledged
    s.run(7)
    s.assert_conforms()


def test_damaged_truncated_and_oversize_frames(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    good = encode(Begin(3, 100))
    flipped = bytearray(good)
    flipped[4] ^= 0x21
    s.send(bytes(flipped), "a changed byte: CRC")
    s.send(good[:5] + b"\0", "cut short")
    s.send(good[:2] + b"\0", "shorter than a header")
    s.send(b"\x03\x07\xff\x00", "unknown type")
    s.send(b"\0\0\0", "lone delimiters")
    s.send(bytes(range(1, 250)) + bytes(range(1, 100)) + b"\0", "past the 205-byte bound")
    s.send(b"\x05" * 205 + b"\0", "205 bytes: decoded, refused")
    s.send(bytes(range(1, 220)), "an oversize run, no delimiter yet")
    s.send(b"\x17\x42" + b"\0", "the run ends")
    s.send(good[:3], "a frame split")
    s.send(good[3:], "across two reads")
    for cut in range(1, len(good)):
        s.send(b"\0" + good[:cut], f"cut at {cut}")
        s.send(good[cut:])
    from cobs import cobs

    wrong_length = payload_of(Begin(3, 100))[:-3] + b"\x00"
    s.send(bytes(cobs.encode(wrong_length)) + b"\0", "a frame of the wrong length (bad CRC)")
    another = payload_of(Begin(3, 100), version=PROTOCOL_VERSION + 1)
    s.send(bytes(cobs.encode(another)) + b"\0", "another version")
    s.run(11)
    s.assert_conforms()
    assert s.pair.reference.crc_errors >= 4


def test_stop_while_running_ramps_then_idles(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    s.heartbeat_every = 20
    s.play(ramp_units(500))
    s.run(120)
    s.send(Stop())
    s.send(Stop())  # stopping: only acknowledged
    s.run(150)
    s.assert_conforms()
    assert s.pair.reference.state == State.IDLE


def test_estop_clamps_and_a_new_run_restarts_the_drive(
    library: Library, geometry: Geometry
) -> None:
    s = _scenario(library, geometry, timestamping=True)
    s.heartbeat_every = 20
    s.play(ramp_units(300))
    s.run(90)
    s.send(EStop())
    s.send(EStop())
    s.send(Setpoints(1, 0, (0,) * 6))  # e-stopped: BAD_STATE
    s.run(30)
    s.play(ramp_units(200, speed_rad_s=-0.4), run_id=2)
    s.run(60)
    s.send(EStop())
    s.play(ramp_units(100), run_id=3)  # in the same read: the drive restarts at once
    s.run(140)
    s.assert_conforms()


@pytest.mark.parametrize("running", [False, True])
def test_the_watchdog_holds_and_says_why(
    library: Library, geometry: Geometry, running: bool
) -> None:
    s = _scenario(library, geometry)
    s.load(ramp_units(300))
    if running:
        s.send(Start(1))
    s.run(170)  # no frame for 100 ms: STOPPING then HOLDING, or HOLDING
    s.send(Begin(2, 10))  # a new run from HOLDING
    s.run(60)
    s.assert_conforms()
    assert s.pair.reference.state == State.HOLDING
