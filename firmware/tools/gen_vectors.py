"""Write firmware/vectors/*.ixv: conformance vectors from the Python reference firmware.

Each vector is a scenario of tests/firmware (conformance.py's `Scenario` on harness.py's `Pair`):
`studio.robot.firmware.Firmware` and the C core fed the same frames sample by sample, the C
core's wheels a plant moved by its duties. The scenario runs only if the two conform (every
ACK, NAK and INFO byte for byte, every executed setpoint, telemetry byte for byte up to the
single-precision duty); then the C side's samples are written down: per sample the bytes
received since the previous one and the encoders (the inputs), and the bytes sent, the duties
set (their float32 bits), the drive's enable, the state and the setpoint executed (the
result). Format: firmware/m3/vectors.h.

So a vector's answers and executed setpoints are the Python reference's, byte for byte; its
duties are the C core's own, which any build of it must reproduce bit for bit: the host
library (tests/firmware/test_qemu.py) and the emulated Cortex-M3 (firmware/m3/replay.c, run in
qemu-system-arm) replay the inputs through `ixi_service` as a board does and must give every
result exactly.

    .venv/bin/python firmware/tools/gen_vectors.py            # rewrite firmware/vectors/
    .venv/bin/python firmware/tools/gen_vectors.py --check    # exit 1 if they are stale
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from cobs import cobs  # noqa: E402

from engine import Geometry  # noqa: E402
from studio.robot.cfirmware.binding import (  # noqa: E402
    WHEELS,
    CFirmware,
    Config,
    Encoders,
    FirmwareSettings,
    Library,
    encoders,
)
from studio.robot.firmware import FirmwareConfig  # noqa: E402
from studio.robot.messages import (  # noqa: E402
    Ack,
    Begin,
    EStop,
    Hello,
    Identify,
    Info,
    Message,
    Setpoints,
    Start,
    Stop,
)
from studio.robot.protocol import PROTOCOL_VERSION, encode, payload_of, to_units  # noqa: E402
from tests.firmware.conformance import Scenario, ramp_units  # noqa: E402
from tests.firmware.harness import Pair, settings_of  # noqa: E402

VECTORS = ROOT / "firmware" / "vectors"
MAGIC = b"IXIV"
FORMAT = 1
MAX_RX = 2048
MAX_OUT = 4096
FLAG_ENABLED = 1
FLAG_EXECUTED = 2
START_ANGLES = (0.0013, -0.0121, 0.2004, -0.31, 0.0, 0.0775)
"""Off the encoder grid, both signs (as tests/firmware/test_conformance.py starts)."""


@dataclass(frozen=True)
class Sample:
    """One sample of a vector: its inputs and the C core's result."""

    received: bytes
    counts: tuple[int, ...]
    first_edge: tuple[int, ...]
    last_edge: tuple[int, ...]
    now: int
    sent: bytes
    duty_bits: tuple[int, ...]
    enabled: bool
    state: int
    executed_seq: int | None
    setpoint: tuple[int, ...] | None

    def input_bytes(self) -> bytes:
        back = [(self.now - t) & 0xFFFF_FFFF for t in (*self.first_edge, *self.last_edge)]
        if max(back) > 0xFFFF:
            raise ValueError("an edge more than 65,535 timer ticks before its sample")
        if len(self.received) > MAX_RX:
            raise ValueError(f"{len(self.received)} bytes received in one sample (> {MAX_RX})")
        return b"".join(
            (
                struct.pack("<H", len(self.received)),
                self.received,
                struct.pack("<6h", *self.counts),
                struct.pack("<12H", *back),
                struct.pack("<I", self.now & 0xFFFF_FFFF),
            )
        )

    def result_bytes(self) -> bytes:
        if len(self.sent) > MAX_OUT:
            raise ValueError(f"{len(self.sent)} bytes sent in one sample (> {MAX_OUT})")
        flags = (FLAG_ENABLED if self.enabled else 0) | (
            FLAG_EXECUTED if self.executed_seq is not None else 0
        )
        out = [struct.pack("<H", len(self.sent)), self.sent, struct.pack("<6I", *self.duty_bits)]
        out.append(bytes((flags, self.state)))
        if self.executed_seq is not None:
            assert self.setpoint is not None
            out.append(struct.pack("<I6h", self.executed_seq, *self.setpoint))
        return b"".join(out)


def _float_bits(value: float) -> int:
    bits: int = struct.unpack("<I", struct.pack("<f", value))[0]
    return bits


class RecordingPair(Pair):
    """A `Pair` that writes down the C side's samples: what it received since the previous
    sample, its encoders, and what it sent, set and executed."""

    def __init__(
        self,
        library: Library,
        geometry: Geometry,
        config: FirmwareConfig,
        initial_angles: object = START_ANGLES,
    ) -> None:
        super().__init__(library, geometry, config, initial_angles)
        self.settings = settings_of(geometry, self.config)
        self.initial_counts = tuple(int(c) for c in self.c.plant.counts)
        self._received = bytearray()
        self._sent = bytearray()
        self.recorded: list[Sample] = []

    def send(self, data: bytes | Message) -> tuple[bytes, bytes]:
        python, c = super().send(data)
        self._received += data if isinstance(data, bytes | bytearray) else encode(data)
        self._sent += c
        return python, c

    def tick(self) -> tuple[bytes, bytes]:
        e = self.c.encoders_now()  # what Pair.tick gives the C side: the plant has not moved
        python, c = super().tick()
        s = self.c.firmware.status()
        executed = bool(s.last_executed)
        self.recorded.append(
            Sample(
                received=bytes(self._received),
                counts=tuple(e.count),
                first_edge=tuple(e.first_edge),
                last_edge=tuple(e.last_edge),
                now=int(e.now),
                sent=bytes(self._sent) + c,
                duty_bits=tuple(_float_bits(d) for d in s.duty_pct),
                enabled=bool(s.drive_enabled),
                state=int(s.last_state),
                executed_seq=int(s.last_executed_seq) if executed else None,
                setpoint=tuple(s.last_setpoint) if executed else None,
            )
        )
        self._received.clear()
        self._sent.clear()
        return python, c

    def vector(self) -> bytes:
        """The vector file of everything recorded."""
        if self._received:
            raise ValueError("bytes sent after the last sample: end the scenario with a run")
        config = self.settings.config()
        header = b"".join(
            (
                MAGIC,
                struct.pack("<HH", FORMAT, 0),
                struct.pack(
                    "<IIIii4B",
                    config.capacity,
                    config.watchdog_ticks,
                    config.timer_ticks_per_sample,
                    config.wheel_min_nrad,
                    config.wheel_max_nrad,
                    config.timestamping,
                    config.feedforward,
                    config.plant,
                    0,
                ),
                bytes(config.firmware_id),
                bytes(config.fingerprint),
                struct.pack("<6i", *self.initial_counts),
                struct.pack("<I", len(self.recorded)),
            )
        )
        body = b"".join(s.input_bytes() + s.result_bytes() for s in self.recorded)
        return header + body


# --- the scenarios -----------------------------------------------------------------------------


def _rows(units: np.ndarray, first: int, n: int) -> tuple[int, ...]:
    return tuple(int(v) for v in units[first : first + n].ravel())


def protocol(s: Scenario) -> None:
    """HELLO of any version, every refusal, resends, damaged, split and oversize frames."""
    s.send(Hello(0xDEADBEEF))
    s.send(bytes(cobs.encode(payload_of(Hello(7), version=9))) + b"\0", "HELLO v9")
    s.send(bytes(cobs.encode(payload_of(Info(1, 1, 1, 1, 1, 1, "x", "00" * 32), version=3)))
           + b"\0", "INFO v3")  # fmt: skip
    s.run(3)
    units = ramp_units(80)
    row = _rows(units, 0, 10)
    s.send(Setpoints(1, 0, row))  # idle: BAD_STATE
    s.send(Start(9))  # another run: RUN_ID
    s.send(Begin(1, 40))
    s.send(Begin(1, 40))  # resent while loading: only acknowledged
    s.send(Setpoints(2, 0, row))  # RUN_ID
    s.send(Setpoints(1, 0, (31417, *row[1:])))  # past pi/2: SETPOINT_RANGE
    s.send(Setpoints(1, 0, row))
    s.send(Setpoints(1, 0, row))  # the same again: nothing new
    s.send(Setpoints(1, 5, _rows(units, 5, 10)))  # overlap
    s.send(Setpoints(1, 20, row))  # gap
    s.send(Setpoints(1, 15, _rows(units, 15, 16)))  # 16 at once
    s.send(Setpoints(1, 31, _rows(units, 31, 16)))  # 47 > capacity 32: BUFFER_FULL
    s.send(Ack(0x03, 1, 2, 3))  # robot-to-host: MALFORMED
    s.run(2)
    good = encode(Begin(3, 100))
    flipped = bytearray(good)
    flipped[4] ^= 0x21
    s.send(bytes(flipped), "a changed byte: CRC")
    s.send(good[:5] + b"\0", "cut short")
    s.send(b"\x03\x07\xff\x00", "unknown type")
    s.send(bytes(range(1, 250)) + bytes(range(1, 100)) + b"\0", "past the 205-byte bound")
    s.send(b"\x05" * 205 + b"\0", "205 bytes: decoded, refused")
    s.send(bytes(cobs.encode(payload_of(Begin(3, 100), version=PROTOCOL_VERSION + 1))) + b"\0",
           "another version")  # fmt: skip
    s.run(1)
    s.send(good[:3], "a frame split")
    s.run(1)
    s.send(good[3:], "across two samples")
    for cut in (1, 4, 7):
        s.send(b"\0" + good[:cut], f"cut at {cut}")
        s.send(good[cut:])
    s.run(2)
    s.send(Stop())  # loading: idle, the queue dropped
    s.send(Stop())  # idle: only acknowledged
    s.run(6)


def stream(s: Scenario, units: np.ndarray, run_id: int = 1, lead: int = 10) -> None:
    """BEGIN, then one SETPOINTS frame of ten a sample (131 bytes: the wire carries 184 in
    2 ms), START after the first `lead` frames, as a host streams a motion."""
    s.send(Begin(run_id, len(units)))
    s.run(1)
    for n, first in enumerate(range(0, len(units), 10)):
        s.send(Setpoints(run_id, first, _rows(units, first, 10)))
        if n + 1 == lead:
            s.send(Start(run_id))
        s.run(1)


def run_timestamping(s: Scenario) -> None:
    """A run with time stamping, STOP in the middle: the ramp, then idle."""
    s.heartbeat_every = 20
    stream(s, ramp_units(300) + to_units(np.array(START_ANGLES)))
    s.run(100)
    s.send(Stop())
    s.send(Stop())  # stopping: only acknowledged
    s.run(70)


def run_identified(s: Scenario) -> None:
    """A whole run on the identified plant's feedforward, to its end, then idle."""
    s.heartbeat_every = 20
    stream(s, ramp_units(150, speed_rad_s=-0.8) + to_units(np.array(START_ANGLES)))
    s.run(160)


def estop_watchdog(s: Scenario) -> None:
    """E-stop while running, a new run that restarts the drive, then the watchdog."""
    s.heartbeat_every = 20
    stream(s, ramp_units(200), lead=5)
    s.run(40)
    s.send(EStop())
    s.send(Setpoints(1, 0, (0,) * 6))  # e-stopped: BAD_STATE
    s.run(15)
    stream(s, ramp_units(120, speed_rad_s=-0.4), run_id=2, lead=4)
    s.run(20)
    s.heartbeat_every = 0  # the host goes quiet: STOPPING after 100 ms, then HOLDING
    s.run(110)


def identify(s: Scenario) -> None:
    """IDENTIFY: its refusals, an experiment to its end (the loops hold there; a late resend
    does not run it again), one that saturates stopped early, one e-stopped (a late resend does
    not clear it), one from the e-stop that the watchdog ends."""
    s.heartbeat_every = 20
    s.run(2)
    s.send(Identify(5, 6, 0, 1500, 1000, 40, 1))  # wheel 6: PARAMETER
    s.send(Identify(5, 0, 1, 1500, 1000, 40, 1))  # flags: PARAMETER
    s.send(Identify(5, 0, 0, 0, 1000, 40, 1))  # kp 0: PARAMETER
    s.send(Identify(5, 0, 0, 1500, 5001, 40, 1))  # past 50 %: PARAMETER
    s.send(Identify(5, 0, 0, 1500, 1000, 42, 1))  # not a multiple of 5: PARAMETER
    s.send(Identify(5, 0, 0, 1500, 1000, 40, 0))  # seed 0: PARAMETER
    s.send(Identify(5, 2, 0, 1500, 1000, 40, 77))
    s.send(Identify(5, 2, 0, 1500, 1000, 40, 77))  # resent: only acknowledged
    s.send(Identify(6, 2, 0, 1500, 1000, 40, 77))  # another, while identifying: BAD_STATE
    s.send(Begin(9, 10))  # BAD_STATE
    s.run(45)
    s.send(Identify(5, 2, 0, 1500, 1000, 40, 77))  # a late resend: only acknowledged
    s.run(2)
    s.send(Identify(7, 3, 0, 65535, 5000, 1000, 0xFFFF_FFFF))  # saturates
    s.run(12)
    s.send(Stop())
    s.run(6)
    s.send(Identify(8, 4, 0, 1500, 2500, 100, 12345))
    s.run(9)
    s.send(EStop())
    s.run(2)
    s.send(Identify(8, 4, 0, 1500, 2500, 100, 12345))  # a late resend: still e-stopped
    s.run(2)
    s.send(Identify(9, 5, 0, 800, 3000, 1000, 4242))  # from the e-stop
    s.heartbeat_every = 0  # the host goes quiet: HOLDING after 100 ms
    s.run(60)


@dataclass(frozen=True)
class Vector:
    name: str
    config: FirmwareConfig
    scenario: Callable[[Scenario], None]


VECTOR_SET = (
    Vector("protocol", FirmwareConfig(capacity_setpoints=32, firmware_id="ixi-c/1"), protocol),
    Vector("run_timestamping", FirmwareConfig(timestamping=True), run_timestamping),
    Vector("run_identified", FirmwareConfig(plant="identified"), run_identified),
    Vector("estop_watchdog", FirmwareConfig(timestamping=True), estop_watchdog),
    Vector("identify", FirmwareConfig(timestamping=True), identify),
)


def record(library: Library, geometry: Geometry, vector: Vector) -> bytes:
    """Run `vector`'s scenario on both firmwares, check that they conform, return the file."""
    pair = RecordingPair(library, geometry, vector.config)
    scenario = Scenario(pair)
    vector.scenario(scenario)
    scenario.assert_conforms()
    return pair.vector()


def generate(library: Library, geometry: Geometry | None = None) -> dict[str, bytes]:
    """Every vector's file, by name."""
    g = geometry or Geometry.default()
    return {v.name: record(library, g, v) for v in VECTOR_SET}


# --- reading and replaying ---------------------------------------------------------------------


@dataclass(frozen=True)
class VectorFile:
    """A vector's header and its samples' raw input and result bytes."""

    config: bytes
    """The ixi_config fields, as written (72 bytes)."""
    counts: tuple[int, ...]
    inputs: tuple[bytes, ...]
    results: tuple[bytes, ...]


def _result_length(data: bytes, at: int) -> int:
    (n,) = struct.unpack_from("<H", data, at)
    length = 2 + n + 4 * WHEELS + 2
    flags = data[at + length - 2]
    executed = 4 + 2 * WHEELS if flags & FLAG_EXECUTED else 0
    return int(length + executed)


def parse(data: bytes) -> VectorFile:
    if data[:4] != MAGIC or struct.unpack_from("<H", data, 4)[0] != FORMAT:
        raise ValueError("not a format-1 vector file")
    config = data[8:80]
    counts = struct.unpack_from("<6i", data, 80)
    (samples,) = struct.unpack_from("<I", data, 104)
    at = 108
    inputs, results = [], []
    for _ in range(samples):
        (rx,) = struct.unpack_from("<H", data, at)
        length = 2 + rx + 2 * WHEELS * 3 + 4
        inputs.append(data[at : at + length])
        at += length
        length = _result_length(data, at)
        results.append(data[at : at + length])
        at += length
    if at != len(data):
        raise ValueError(f"{len(data) - at} bytes after the last sample")
    return VectorFile(config, tuple(counts), tuple(inputs), tuple(results))


def _encoders_of(raw: bytes) -> tuple[bytes, Encoders]:
    (rx,) = struct.unpack_from("<H", raw, 0)
    received = raw[2 : 2 + rx]
    counts = struct.unpack_from("<6h", raw, 2 + rx)
    back = struct.unpack_from("<12H", raw, 2 + rx + 12)
    (now,) = struct.unpack_from("<I", raw, 2 + rx + 36)
    first = [now - b for b in back[:WHEELS]]
    last = [now - b for b in back[WHEELS:]]
    return received, encoders(counts, first, last, now)


def replay_host(library: Library, vector: VectorFile) -> tuple[bytes, ...]:
    """Each sample's result from the host library, replayed through `ixi_service` as
    firmware/m3/replay.c replays it."""
    instance = _HostReplay(library, Config.from_buffer_copy(vector.config), vector.counts)
    return tuple(instance.sample(raw) for raw in vector.inputs)


class _HostReplay:
    """One host-library instance configured from a vector's header."""

    def __init__(self, library: Library, config: Config, counts: tuple[int, ...]) -> None:
        settings = FirmwareSettings(fingerprint="00" * 32, wheel_limits_rad=(-1.0, 1.0))
        self.firmware = CFirmware(library, settings, counts)
        code = self.firmware.init(config, counts)
        if code != 0:
            raise ValueError(f"the vector's configuration was refused: {code}")

    def sample(self, raw: bytes) -> bytes:
        received, e = _encoders_of(raw)
        sent = self.firmware.service(received, e)
        s = self.firmware.status()
        executed = bool(s.last_executed)
        return Sample(
            received=received,
            counts=tuple(e.count),
            first_edge=tuple(e.first_edge),
            last_edge=tuple(e.last_edge),
            now=int(e.now),
            sent=sent,
            duty_bits=tuple(_float_bits(d) for d in s.duty_pct),
            enabled=bool(s.drive_enabled),
            state=int(s.last_state),
            executed_seq=int(s.last_executed_seq) if executed else None,
            setpoint=tuple(s.last_setpoint) if executed else None,
        ).result_bytes()


def first_difference(expected: tuple[bytes, ...], actual: tuple[bytes, ...]) -> str | None:
    """Where two streams of results part, in words; None when they are equal."""
    for k, (a, b) in enumerate(zip(expected, actual, strict=False)):
        if a != b:
            return f"sample {k}: expected {a.hex()}, got {b.hex()}"
    if len(expected) != len(actual):
        return f"{len(expected)} samples expected, {len(actual)} replayed"
    return None


def committed() -> Iterator[tuple[str, Path]]:
    for v in VECTOR_SET:
        yield v.name, VECTORS / f"{v.name}.ixv"


def _host_library(folder: Path) -> Library:
    """The host library, built by firmware/Makefile into `folder`."""
    command = ["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={folder}", "host"]
    subprocess.run(command, check=True)
    return Library(folder / "libixi_firmware.so")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the files are stale")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        library = _host_library(Path(folder))
        files = generate(library)
        for name, data in files.items():
            vector = parse(data)
            problem = first_difference(vector.results, replay_host(library, vector))
            if problem:
                raise SystemExit(f"{name}: the host's ixi_service does not reproduce it: {problem}")
    stale = [n for n, p in committed() if not p.exists() or p.read_bytes() != files[n]]
    if args.check:
        if stale:
            print("stale: " + ", ".join(stale) + " (run firmware/tools/gen_vectors.py)")
            return 1
        print("firmware/vectors: current")
        return 0
    VECTORS.mkdir(exist_ok=True)
    for name, path in committed():
        path.write_bytes(files[name])
        samples = len(parse(files[name]).results)
        print(f"{path.relative_to(ROOT)}: {samples} samples, {len(files[name]):,} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
