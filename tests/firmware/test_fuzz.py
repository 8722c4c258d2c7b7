"""Fuzzing the C firmware built with AddressSanitizer and UndefinedBehaviorSanitizer.

Hypothesis draws byte streams (frames of every kind with fields that reach every state,
damaged frames, noise, lone delimiters, runs past the 205-byte bound, cut at random places)
and feeds them, with samples in between, to the sanitised build in its own process
(asan_driver.py) and to the Python reference. The sanitised firmware must never crash or
trip a sanitizer, must never take a frame whose CRC fails, and must answer as the reference
does, byte for byte, with its telemetry's fields that do not depend on the wheels' motion.
"""

from __future__ import annotations

import ctypes
import os
import struct
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from cobs import cobs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine import Geometry
from studio.robot.cfirmware.binding import Config
from studio.robot.firmware import Firmware, FirmwareConfig
from studio.robot.messages import (
    Ack,
    Begin,
    EStop,
    Heartbeat,
    Hello,
    IdentData,
    Identify,
    Message,
    Start,
    Stop,
    Telemetry,
)
from studio.robot.protocol import FrameDecoder, crc16, decode_frame, encode
from tests.firmware.harness import settings_of
from tests.firmware.strategies import frames, messages, setpoints, streams

DRIVER = Path(__file__).with_name("asan_driver.py")
CAPACITY = 48
small_runs = st.integers(0, 2)
identifies = st.builds(
    Identify, small_runs, st.integers(0, 7), st.integers(0, 1), st.integers(0, 4000),
    st.integers(0, 5001), st.integers(0, 12).map(lambda n: 5 * n), st.integers(0, 3),
)  # fmt: skip
"""Experiments short enough to end within a stream, and their refusals."""
host_messages: st.SearchStrategy[Message] = st.one_of(
    st.builds(Hello, st.integers(0, 0xFFFF_FFFF)),
    st.builds(Begin, small_runs, st.integers(0, 80)),
    setpoints(small_runs).map(lambda s: type(s)(s.run_id, s.first_seq % 64, s.values)),
    st.builds(Start, small_runs),
    identifies,
    st.just(Stop()),
    st.just(EStop()),
    st.just(Heartbeat()),
    messages,
)


class Sanitised:
    """The sanitised library in a driver process."""

    def __init__(self, library: Path) -> None:
        found = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                               text=True).stdout.strip()  # fmt: skip
        if not os.path.isabs(found) or not os.path.exists(found):
            pytest.skip("gcc has no AddressSanitizer runtime (libasan): the fuzzing needs it")
        env = {
            **os.environ,
            "LD_PRELOAD": found,
            "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1",
            "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
        }
        self.process = subprocess.Popen(
            [sys.executable, str(DRIVER), str(library)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
        )  # fmt: skip

    def call(self, command: bytes, payload: bytes = b"") -> bytes:
        assert self.process.stdin is not None and self.process.stdout is not None
        try:
            self.process.stdin.write(command + struct.pack("<I", len(payload)) + payload)
            self.process.stdin.flush()
            head = self.process.stdout.read(4)
            (length,) = struct.unpack("<I", head)
            return self.process.stdout.read(length)
        except (BrokenPipeError, struct.error):
            self.process.wait(timeout=10)
            assert self.process.stderr is not None
            report = self.process.stderr.read().decode(errors="replace")
            raise AssertionError(f"the sanitised firmware died:\n{report[-4000:]}") from None

    def runtimes(self) -> str:
        """The sanitizer runtimes mapped into the driver process."""
        maps = Path(f"/proc/{self.process.pid}/maps").read_text(encoding="utf-8")
        return " ".join(sorted({n for n in ("libasan", "libubsan") if n in maps}))

    def close(self) -> None:
        if self.process.poll() is None:
            assert self.process.stdin is not None
            self.process.stdin.write(b"Q" + struct.pack("<I", 0))
            self.process.stdin.close()
            self.process.wait(timeout=10)
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


@pytest.fixture(scope="module")
def sanitised(asan_library_path: Path) -> Iterator[Sanitised]:
    driver = Sanitised(asan_library_path)
    yield driver
    driver.close()


def _init_payload(geometry: Geometry, timestamping: bool = False) -> bytes:
    firmware = FirmwareConfig(capacity_setpoints=CAPACITY, timestamping=timestamping)
    config = settings_of(geometry, firmware).config()
    return bytes(memoryview(config).cast("B")) + struct.pack("<6i", *([0] * 6))


def _comparable(frame: bytes, identified: bool) -> list[object]:
    """Each frame, with a TELEMETRY's and an IDENT_DATA's wheel-dependent fields blanked (the
    driver's wheels do not move; the reference's do, under an experiment's noise too, and the
    loops then hold where it left them: once one ran, the reference is the wheels')."""
    out: list[object] = []
    for chunk in frame.split(b"\0")[:-1]:
        message = decode_frame(chunk).message
        if isinstance(message, Telemetry):
            zeros = (0,) * 6
            message = replace(message, saturated=0, measured=zeros, duty=zeros)
            if identified:
                message = replace(message, reference=zeros)
        elif isinstance(message, IdentData):
            message = replace(message, error=(0,) * 30, duty=(0,) * 30)
        out.append(message)
    return out


@settings(max_examples=90, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(streams(host_messages), st.lists(st.integers(0, 40), min_size=12, max_size=12))
def test_any_stream_leaves_it_standing_and_answering_as_python(
    sanitised: Sanitised, geometry: Geometry, pieces: list[bytes], pauses: list[int]
) -> None:
    config = FirmwareConfig(capacity_setpoints=CAPACITY)
    reference = Firmware(geometry.fingerprint(), geometry.wheel_limits, np.zeros(6), config)
    decoder = FrameDecoder()
    assert sanitised.call(b"I", _init_payload(geometry)) == struct.pack("<i", 0)
    identified = False
    for piece, pause in zip(pieces, pauses, strict=False):
        answers = [a for c in decoder.split(piece) for a in reference.receive(decode_frame(c))]
        assert sanitised.call(b"F", piece) == b"".join(encode(a) for a in answers)
        identified |= any(isinstance(a, Ack) and a.acked_type == Identify.TYPE for a in answers)
        sent = b""
        for _ in range(pause):
            telemetry = reference.step()[1]
            for message in (reference.ident_data, telemetry):
                sent += encode(message) if message else b""
        ticked = sanitised.call(b"T", struct.pack("<I", pause))
        assert _comparable(ticked, identified) == _comparable(sent, identified)


@settings(max_examples=200, deadline=None)
@given(frames(host_messages))
def test_no_frame_with_a_bad_crc_is_ever_taken(sanitised: Sanitised, chunk: bytes) -> None:
    answer = sanitised.call(b"D", chunk)
    error, refused = answer[0], answer[1]
    item = decode_frame(chunk)
    assert (error, refused) == (int(item.error), item.refused_type)
    if error == 0:
        payload = cobs.decode(chunk)
        assert crc16(payload[:-2]) == int.from_bytes(payload[-2:], "little")
        assert item.message is not None and answer[2:] == encode(item.message)


@st.composite
def _readings(draw: st.DrawFn) -> bytes:
    """Encoder readings of 20 to 150 samples: wheels wandering, jumping, standing, with
    capture times inside the sample or anywhere, the timer wrapping. Hypothesis draws the
    recipe and a seed; numpy draws the samples (fast enough for many examples)."""
    n = draw(st.integers(20, 150))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    jumps = np.array(draw(st.lists(st.sampled_from([0, 1, -1, 2, -3, 40, -(2**20)]), min_size=1)))
    steps = rng.choice(jumps, size=(n, 6)) * (rng.random((n, 6)) < draw(st.floats(0.05, 1.0)))
    counts = np.clip(np.cumsum(steps, axis=0), -(2**31), 2**31 - 1)
    now = (draw(st.integers(0, 2**32 - 1)) + 48_000 * np.arange(1, n + 1)) % 2**32
    if draw(st.booleans()):
        first = (now[:, None] - rng.integers(0, 48_000, (n, 6))) % 2**32
        last = (first + rng.integers(0, 20_000, (n, 6))) % 2**32
    else:
        first, last = rng.integers(0, 2**32, (n, 6)), rng.integers(0, 2**32, (n, 6))
    rows = [
        struct.pack(
            "<6i6I6II", *counts[k].tolist(), *first[k].tolist(), *last[k].tolist(), int(now[k])
        )
        for k in range(n)
    ]
    return b"".join(rows)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_readings(), st.booleans())
def test_any_encoder_reading_gives_a_bounded_duty(
    sanitised: Sanitised, geometry: Geometry, readings: bytes, running: bool
) -> None:
    """The loops and the time-stamping estimator on whatever the encoders say: no crash, no
    undefined behaviour, and a finite duty within ±50 %."""
    assert sanitised.call(b"I", _init_payload(geometry, timestamping=True)) == b"\0" * 4
    if running:
        sanitised.call(b"F", encode(Begin(1, 5)) + encode(Start(1)))
    duties = np.frombuffer(sanitised.call(b"E", readings), dtype="<f4")
    assert np.all(np.isfinite(duties)) and np.all(np.abs(duties) <= 50.0)


def test_the_sanitizers_are_really_there(sanitised: Sanitised, geometry: Geometry) -> None:
    assert sanitised.call(b"I", _init_payload(geometry)) == struct.pack("<i", 0)
    if not Path("/proc/self/maps").exists():
        pytest.skip("no /proc here to see the driver's libraries")
    assert sanitised.runtimes() == "libasan libubsan"
    assert len(_init_payload(geometry)) == ctypes.sizeof(Config) + 24
