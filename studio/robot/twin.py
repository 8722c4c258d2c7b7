"""The robot twin: the controller's side of the protocol in real time, over TCP or a pty.

A `Twin` runs the firmware at 500 Hz against the wall clock in a thread of its own (the C core
of firmware/ as `CoreFirmware` by default, or the readable Python reference `Firmware`:
`TwinConfig.firmware_kind`), reading and writing a byte stream paced at the UART's byte rate,
with fault injection for tests and demos (dropped, corrupted and stalled frames, a
disconnect). `ixi-studio twin` runs one in a process; code can start one in-process on a free
loopback port. It logs what it executed, so that a test can compare that with what the host
sent (docs/protocol.md, "The twin").
"""

from __future__ import annotations

import contextlib
import json
import random
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Literal, get_args

import numpy as np

from engine.control import WheelLoop
from engine.geometry import Geometry
from studio.robot.cfirmware import CoreFirmware
from studio.robot.errors import RobotError
from studio.robot.firmware import Firmware, FirmwareConfig, TickRecord
from studio.robot.messages import EStop, Message, MessageType, Setpoints, State
from studio.robot.protocol import BITS_PER_BYTE, CONTROL_RATE_HZ, FrameDecoder, decode_frame, encode
from studio.robot.transports import Port, PtyPort, TcpPort

FirmwareKind = Literal["python", "c"]
"""Which firmware the twin runs: the Python reference, or the C core (its host library): the
default."""
FIRMWARE_KINDS: tuple[str, ...] = get_args(FirmwareKind)
TICK_S = 1.0 / CONTROL_RATE_HZ
RESYNC_S = 0.1
"""When the twin falls this far behind the wall clock (a stopped or starved process), it gives
up catching up and restarts its schedule from now; the log says so ("overrun")."""
LOG_AFTER_TICKS = 250
"""Ticks logged with the wheels' angles after each state change (0.5 s), so that a test sees
the wheels come to rest."""
OUT_QUEUE_LIMIT = 16_384
"""Bytes the twin queues for a host that does not read; beyond this it drops frames, as a UART
with nobody listening would."""
STALL_PERIOD_S = 1.0
"""With a stall configured, the link side freezes once a second of twin time."""


@dataclass(frozen=True)
class TwinConfig:
    """How the twin behaves: its firmware, its wire speed and the faults it injects."""

    firmware: FirmwareConfig = field(default_factory=FirmwareConfig)
    firmware_kind: FirmwareKind = "c"
    """Run the C core (firmware/, the code a robot runs, built on first use:
    `studio.robot.cfirmware`) or the Python reference (`studio.robot.firmware`)."""
    initial_angles_rad: tuple[float, ...] = (0.0,) * 6
    """Where the wheels are at power-up."""
    baud: int = 921_600
    """Pace both directions at this UART rate (8N1: a tenth of it in bytes/s); 0: unpaced."""
    drop: float = 0.0
    """Probability that a frame, either way, is lost."""
    corrupt: float = 0.0
    """Probability that a frame, either way, gets one byte changed on the wire."""
    stall_ms: int = 0
    """Once a second of twin time the link side stops reading and sending for this long; the
    control loop keeps running."""
    disconnect_after_s: float | None = None
    """Seconds of twin time after the host's first frame: then the twin cuts the link (a pty
    falls silent for good, a TCP connection is closed)."""
    seed: int | None = None
    """Seed of the fault injection's random numbers."""
    log_path: Path | None = None
    """Write the JSON-lines execution log here."""

    def __post_init__(self) -> None:
        if self.firmware_kind not in FIRMWARE_KINDS:
            raise RobotError(f"firmware_kind = {self.firmware_kind!r}: one of {FIRMWARE_KINDS}")
        for name in ("drop", "corrupt"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise RobotError(f"{name} = {value!r}: must be a probability in [0, 1]")
        if self.stall_ms < 0 or self.stall_ms >= 1000 * STALL_PERIOD_S:
            raise RobotError(
                f"stall_ms = {self.stall_ms}: must be in [0, 1000) (the stall repeats every second)"
            )
        if self.baud < 0:
            raise RobotError(f"baud = {self.baud}: must be ≥ 0 (0: unpaced)")
        if self.disconnect_after_s is not None and not self.disconnect_after_s > 0:
            raise RobotError(f"disconnect_after_s = {self.disconnect_after_s!r}: must be > 0")
        if len(self.initial_angles_rad) != 6:
            raise RobotError(
                f"initial_angles_rad has {len(self.initial_angles_rad)} angles, 6 are needed"
            )


class Twin:
    """A simulated IXI-Play controller on a byte stream, running in a thread of its own.

    ``with Twin() as twin: url = twin.start_tcp()`` gives ``socket://127.0.0.1:PORT`` for
    `RobotLink`; ``start_pty()`` gives a device path. `stop` ends the thread and closes the port.
    """

    def __init__(self, geometry: Geometry | None = None, config: TwinConfig | None = None) -> None:
        self.geometry = geometry or Geometry.default()
        self.config = config or TwinConfig()
        args = (self.geometry.fingerprint(), self.geometry.wheel_limits,
                np.array(self.config.initial_angles_rad), self.config.firmware)  # fmt: skip
        self.firmware: Firmware | CoreFirmware
        if self.config.firmware_kind == "c":
            self.firmware = CoreFirmware(*args)  # the library is built here if need be
        else:
            self.firmware = Firmware(*args)
            # Load the compiled loop now: its first call costs ~0.2 s, which the real-time
            # loop would pay as a late tick.
            WheelLoop(np.zeros(6)).step(np.zeros(6))
        self.url: str | None = None
        self._port: Port | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._failure: BaseException | None = None
        self._lock = threading.Lock()
        self._random = random.Random(self.config.seed)
        self._decoder = FrameDecoder()
        self._out = bytearray()
        self._budget_rx = 0.0
        self._budget_tx = 0.0
        self._log: IO[str] | None = None
        self._log_until = 0
        self._first_frame_tick: int | None = None
        self._cut_done = False
        """`disconnect_after_s` cuts the link once in the twin's life..."""
        self._silent = False
        """...and the twin stays silent until a new host connects (TCP; a pty never does)."""
        self._stall_until = -1
        self._next_stall: int | None = None
        self._last_state = self.firmware.state
        self._write_after = 0
        self.overruns = 0

    # --- lifecycle --------------------------------------------------------------------------

    def start_tcp(self, host: str = "127.0.0.1", port: int = 0) -> str:
        """Listen on ``host:port`` (0: a free port) and start; returns ``socket://host:port``."""
        tcp = TcpPort(host, port)
        bound_host, bound_port = tcp.address
        return self._start(tcp, f"socket://{bound_host}:{bound_port}")

    def start_pty(self) -> str:
        """Open a pseudo-terminal and start; returns the device path a host opens."""
        pty_port = PtyPort()
        return self._start(pty_port, pty_port.path)

    def _start(self, port: Port, url: str) -> str:
        if self._thread is not None:
            port.close()
            raise RuntimeError("this twin is already running")
        self._port = port
        self.url = url
        if self.config.log_path is not None:
            self._log = open(self.config.log_path, "w", encoding="utf-8")  # noqa: SIM115
        fingerprint, kind = self.firmware.fingerprint, self.config.firmware_kind
        self._event("start", url=url, fingerprint=fingerprint, firmware=kind)
        self._thread = threading.Thread(target=self._run, name="ixi-twin", daemon=True)
        self._thread.start()
        return url

    def stop(self) -> None:
        """Stop the loop, close the port and the log."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._port is not None:
            self._port.close()
        if self._log is not None:
            self._log.close()
            self._log = None

    def wait(self, timeout_s: float | None = None) -> None:
        """Block until the twin stops (or `timeout_s` passes); re-raise what killed its thread."""
        if self._thread is not None:
            self._thread.join(timeout_s)
        if self._failure is not None:
            raise self._failure

    def __enter__(self) -> Twin:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def snapshot(self) -> dict[str, Any]:
        """The firmware's state now, for in-process inspection: tick, state, error, angles."""
        with self._lock:
            fw = self.firmware
            return {
                "tick": fw.tick,
                "state": fw.state.name,
                "error": fw.error.name,
                "run_id": fw.run_id,
                "buffer_level": fw.buffer_level,
                "angles_rad": fw.angles_rad.tolist(),
            }

    # --- the real-time loop -----------------------------------------------------------------

    def _run(self) -> None:
        try:
            deadline = time.monotonic()
            while not self._stopping.is_set():
                now = time.monotonic()
                if now < deadline:
                    time.sleep(min(deadline - now, TICK_S))
                    continue
                if now - deadline > RESYNC_S:
                    self.overruns += 1
                    self._event("overrun", late_s=round(now - deadline, 4))
                    deadline = now
                with self._lock:
                    self._tick()
                deadline += TICK_S
        except BaseException as error:  # the thread's death must reach `wait`, not vanish
            self._failure = error
            self._event("failed", error=repr(error))
        finally:
            if self._log is not None:
                self._log.flush()

    def _tick(self) -> None:
        assert self._port is not None
        port = self._port
        fw = self.firmware
        if port.poll():
            # A new host: whatever a previous one left half-sent is not its frame.
            self._decoder = FrameDecoder()
            self._out.clear()
            self._silent = False
            self._event("connect")
        per_tick = self.config.baud / BITS_PER_BYTE / CONTROL_RATE_HZ if self.config.baud else 0
        link_up = port.connected() and not self._silent and not self._stalled(fw.tick)
        if link_up:
            limit = 1 << 16
            if per_tick:
                self._budget_rx = min(self._budget_rx + per_tick, 4 * per_tick)
                limit = int(self._budget_rx)
            data = port.read(limit)
            if per_tick:
                self._budget_rx -= len(data)
            for chunk in self._decoder.split(data):
                self._receive(chunk)
        record, telemetry = fw.step()
        for message in (fw.ident_data, telemetry):  # an experiment's data first, as the robot
            if message is not None and link_up:
                self._send(message)
        self._log_tick(record)
        if link_up and self._out and fw.tick >= self._write_after:
            limit = len(self._out)
            if per_tick:
                self._budget_tx = min(self._budget_tx + per_tick, 4 * per_tick)
                limit = min(limit, int(self._budget_tx))
            written = port.write(bytes(self._out[:limit])) if limit else 0
            if per_tick:
                self._budget_tx -= written
            del self._out[:written]
            if limit and not written:
                # Nobody reads (a pty no host has open): try again in 20 ms, not every tick.
                self._write_after = fw.tick + 10
        self._maybe_disconnect(fw.tick)
        if fw.tick % 50 == 0 and self._log is not None:
            self._log.flush()

    def _stalled(self, tick: int) -> bool:
        """Whether the link side is frozen at ``tick``: once a second from the host's first
        frame on, for `stall_ms`."""
        stall_ms = self.config.stall_ms
        if not stall_ms or self._first_frame_tick is None:
            return False
        period = round(STALL_PERIOD_S * CONTROL_RATE_HZ)
        if self._next_stall is None:
            self._next_stall = self._first_frame_tick + period
        if tick >= self._next_stall:
            self._stall_until = tick + round(stall_ms * CONTROL_RATE_HZ / 1000)
            self._next_stall += period
            self._event("stall", ms=stall_ms, until_tick=self._stall_until)
        return tick < self._stall_until

    def _maybe_disconnect(self, tick: int) -> None:
        after = self.config.disconnect_after_s
        if after is None or self._cut_done or self._first_frame_tick is None:
            return
        if tick - self._first_frame_tick >= after * CONTROL_RATE_HZ:
            assert self._port is not None
            self._cut_done = self._silent = True
            self._port.cut()
            self._event("disconnect")

    def _receive(self, chunk: bytes) -> None:
        fw = self.firmware
        if self.config.drop and self._random.random() < self.config.drop:
            self._event("fault", kind="drop", direction="rx")
            return
        if self.config.corrupt and self._random.random() < self.config.corrupt:
            chunk = self._corrupted(chunk)
            self._event("fault", kind="corrupt", direction="rx")
        item = decode_frame(chunk)
        message = item.message
        if message is None:
            self._event("bad_frame", error=item.error.name, detail=item.detail)
        else:
            if self._first_frame_tick is None:
                self._first_frame_tick = fw.tick
            if not isinstance(message, Setpoints) and message.TYPE != MessageType.HEARTBEAT:
                self._event("frame", type=message.TYPE.name, **_fields(message))
        for answer in fw.receive(item):
            self._send(answer)
        if isinstance(message, EStop):
            self._log_until = fw.tick + LOG_AFTER_TICKS

    def _send(self, message: Message) -> None:
        frame = encode(message)
        if self.config.drop and self._random.random() < self.config.drop:
            self._event("fault", kind="drop", direction="tx", type=message.TYPE.name)
            return
        if self.config.corrupt and self._random.random() < self.config.corrupt:
            frame = self._corrupted(frame[:-1]) + frame[-1:]
            self._event("fault", kind="corrupt", direction="tx", type=message.TYPE.name)
        if len(self._out) + len(frame) <= OUT_QUEUE_LIMIT:
            self._out += frame

    def _corrupted(self, chunk: bytes) -> bytes:
        """One byte changed to another non-zero value (a zero would split the frame in two)."""
        if not chunk:
            return chunk
        data = bytearray(chunk)
        i = self._random.randrange(len(data))
        data[i] = self._random.choice([v for v in range(1, 256) if v != data[i]])
        return bytes(data)

    # --- the log ----------------------------------------------------------------------------

    def _log_tick(self, record: TickRecord) -> None:
        if self._log is None:
            return
        fw = self.firmware
        if fw.state != self._last_state:
            self._event(
                "state", previous=self._last_state.name, state=fw.state.name, error=fw.error.name
            )
            self._last_state = fw.state
            self._log_until = record.tick + LOG_AFTER_TICKS
        busy = record.state in (State.RUNNING, State.STOPPING)
        if not busy and record.tick > self._log_until:
            return
        entry: dict[str, Any] = {
            "event": "tick",
            "tick": record.tick,
            "state": record.state.name,
            "run_id": record.run_id,
            "angles_rad": [round(float(a), 9) for a in record.step.angles],
        }
        if record.executed_seq is not None:
            entry["seq"] = record.executed_seq
            entry["setpoint"] = list(record.setpoint or ())
        self._log.write(json.dumps(entry) + "\n")

    def _event(self, event: str, **data: Any) -> None:
        if self._log is None:
            return
        entry = {"event": event, "tick": self.firmware.tick, "monotonic_s": time.monotonic()}
        entry.update(data)
        self._log.write(json.dumps(entry) + "\n")


def _fields(message: Message) -> dict[str, Any]:
    return {k: v for k, v in vars(message).items() if isinstance(v, int | str)}


def read_log(path: Path) -> list[dict[str, Any]]:
    """The twin's log as a list of entries (a partial last line is skipped)."""
    entries = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        with contextlib.suppress(json.JSONDecodeError):
            entries.append(json.loads(line))
    return entries
