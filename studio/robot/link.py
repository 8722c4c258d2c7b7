"""The studio's end of the robot link: the port, the handshake, playing, stopping, telemetry.

`RobotLink` opens any pyserial URL (a device path, ``socket://host:port``, ``loop://``) and
runs a background IO thread that decodes the robot's frames, keeps the latest telemetry,
calls subscribers, streams a `Stream`'s setpoints, resends unacknowledged commands, sends
heartbeats and notices a lost link. Every public method is thread-safe: a web service can
hold one link and call `play`, `stop` and `estop` from its request handlers while a
subscriber forwards telemetry to browsers. docs/protocol.md, "The host's side".
"""

from __future__ import annotations

import contextlib
import logging
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import serial

from engine.geometry import Geometry
from engine.motion import Motion
from engine.review import Review, review
from studio.listeners import Listeners
from studio.robot.errors import (
    HandshakeError,
    LinkLostError,
    NoRobotError,
    PortError,
    RobotError,
    RobotFaultError,
)
from studio.robot.messages import (
    Ack,
    Begin,
    ErrorCode,
    EStop,
    Heartbeat,
    Hello,
    Info,
    Message,
    MessageType,
    Nak,
    Start,
    State,
    Stop,
    Telemetry,
    type_of,
)
from studio.robot.plan import check_approved, plan_play
from studio.robot.playback import Playback
from studio.robot.ports import PortInfo, available_ports, vet_info
from studio.robot.protocol import (
    BAUD_RATE,
    FrameDecoder,
    encode,
)
from studio.robot.stream import Outcome, Phase, PlayResult, Stream
from studio.robot.telemetry import LinkCounters, TelemetrySample

__all__ = [
    "LINK_TIMEOUT_S",
    "LinkCounters",
    "Outcome",
    "PlayResult",
    "Playback",
    "PortInfo",
    "RobotLink",
    "TelemetrySample",
    "available_ports",
    "fault_of",
]
"""The link's public names, with those of the small modules it is made of, so that callers
need one import."""

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_log = logging.getLogger(__name__)

LINK_TIMEOUT_S = 0.15
"""No valid frame from the robot for this long and the link is lost: fifteen telemetry
periods, so that the host reports it within the promised 200 ms."""
HANDSHAKE_TIMEOUT_S = 1.0
HELLO_INTERVAL_S = 0.1
HEARTBEAT_INTERVAL_S = 0.04
"""Send a heartbeat when nothing else went out for this long: the robot's watchdog (100 ms)
then needs two of them in a row lost before it stops."""
COMMAND_RETRY_S = 0.03
"""BEGIN, START, STOP and ESTOP are sent again until acknowledged, this often..."""
COMMAND_ATTEMPTS = 8
"""...this many times (240 ms); then the run fails."""
READ_TIMEOUT_S = 0.002
"""The IO thread's longest wait for a byte: its service period when the line is quiet."""


@dataclass
class _Command:
    """A command frame waiting for its ACK."""

    message: Message
    sent_s: float
    attempts: int = 1


class RobotLink:
    """A connection to one robot (or twin) over a pyserial URL."""

    def __init__(
        self,
        url: str,
        geometry: Geometry | None = None,
        *,
        baudrate: int = BAUD_RATE,
        link_timeout_s: float = LINK_TIMEOUT_S,
    ) -> None:
        self.url = url
        self.geometry = geometry or Geometry.default()
        self.fingerprint = self.geometry.fingerprint()
        self._baudrate = baudrate
        self._link_timeout_s = link_timeout_s
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._port: serial.SerialBase | None = None
        self._thread: threading.Thread | None = None
        self._closing = threading.Event()
        self._decoder = FrameDecoder()
        self._info: Info | None = None
        self._hello_nonce: int | None = None
        self._hello_answer = threading.Event()
        self._echoed = False
        self._telemetry_seen = threading.Event()
        self._latest: TelemetrySample | None = None
        self._subscribers: Listeners[TelemetrySample] = Listeners()
        self._lost: str | None = None
        self._last_rx_s = 0.0
        self._last_tx_s = 0.0
        self._commands: dict[MessageType, _Command] = {}
        self._stream: Stream | None = None
        self._playback: Playback | None = None
        self._run_id = random.randrange(1, 0xFFFF)
        self._bytes_out = self._bytes_in = self._frames_out = self._frames_in = 0
        self._bad_in = 0

    # --- connection -------------------------------------------------------------------------

    def connect(self) -> Info:
        """Open the port, say hello and check the answer; the robot's `Info`.

        Raises `NoRobotError` (a `HandshakeError`) when nothing answers, and `HandshakeError`
        when the robot speaks another protocol version or carries another robot profile (the
        message says which, with both values).
        """
        self.close()
        try:
            port = serial.serial_for_url(
                self.url, baudrate=self._baudrate, timeout=READ_TIMEOUT_S, write_timeout=0.5
            )
        except (serial.SerialException, ValueError, OSError) as error:
            raise PortError(f"port {self.url!r} cannot be opened: {error}") from None
        with self._lock:
            self._port = port
            self._closing.clear()
            self._decoder = FrameDecoder()
            self._lost = None
            self._info = None
            self._latest = None
            self._echoed = False
            self._telemetry_seen.clear()
            self._hello_answer.clear()
            self._last_rx_s = time.monotonic()
        self._thread = threading.Thread(target=self._io_loop, name="ixi-link", daemon=True)
        self._thread.start()
        try:
            info = self._handshake()
        except BaseException:
            self.close()
            raise
        return info

    def _handshake(self) -> Info:
        # A delimiter first: the robot drops whatever half frame it may still hold.
        self._write_raw(b"\x00")
        deadline = time.monotonic() + HANDSHAKE_TIMEOUT_S
        while time.monotonic() < deadline:
            with self._lock:
                self._hello_nonce = random.getrandbits(32)
                self._send(Hello(self._hello_nonce))
            if self._hello_answer.wait(HELLO_INTERVAL_S):
                break
            if self._echoed:
                raise NoRobotError(
                    f"{self.url}: the port sends back what it is sent (loop://?): no robot "
                    "answers on it"
                )
            if self._lost:
                raise LinkLostError(self._lost)
        info = self._info
        if info is None:
            raise NoRobotError(
                f"{self.url}: no answer to HELLO in {HANDSHAKE_TIMEOUT_S:g} s: is the robot (or "
                "`ixi-studio twin`) on this port and powered?"
            )
        vet_info(self.url, info, self.geometry)
        if not self._telemetry_seen.wait(0.5):
            raise HandshakeError(f"{self.url}: the robot answered HELLO but sends no telemetry")
        return info

    def close(self) -> None:
        """Stop a run in progress (smoothly), end the IO thread and close the port."""
        with self._lock:
            stream = self._stream
            if stream is not None and not stream.done and self._port is not None:
                self._send(Stop())
                self._fail_stream(Outcome.STOPPED, "the link was closed", time.monotonic())
        self._closing.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None
        with self._lock:
            if self._port is not None:
                with contextlib.suppress(serial.SerialException, OSError):
                    self._port.close()
                self._port = None

    def __enter__(self) -> RobotLink:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def lock(self) -> threading.RLock:
        """The lock that guards the link's state; `Playback` reads its run under it."""
        return self._lock

    @property
    def info(self) -> Info | None:
        """The robot's answer to HELLO, once connected."""
        return self._info

    @property
    def firmware_id(self) -> str:
        return self._info.firmware_id if self._info else ""

    @property
    def connected(self) -> bool:
        return self._port is not None and self._info is not None and self._lost is None

    @property
    def lost(self) -> str | None:
        """Why the link was lost; None while it is up."""
        return self._lost

    def counters(self) -> LinkCounters:
        with self._lock:
            return LinkCounters(
                self._bytes_out, self._bytes_in, self._frames_out, self._frames_in, self._bad_in
            )

    # --- telemetry --------------------------------------------------------------------------

    def telemetry(self) -> TelemetrySample | None:
        """The latest telemetry, or None before the first."""
        return self._latest

    def subscribe(self, callback: Callable[[TelemetrySample], None]) -> Callable[[], None]:
        """Call ``callback`` with every telemetry sample (100 Hz, on the IO thread: keep it
        short, hand the sample on); returns the function that unsubscribes it."""
        return self._subscribers.subscribe(callback)

    def measured_angles(self) -> FloatArray:
        """(6,) the robot's measured wheel angles from the latest telemetry."""
        sample = self._latest
        if sample is None or not self.connected:
            raise LinkLostError(
                f"{self.url}: not connected" + (f": {self._lost}" if self._lost else "")
            )
        return sample.measured_rad.copy()

    # --- playing ----------------------------------------------------------------------------

    def play(self, motion: Motion, motion_review: Review | None = None) -> Playback:
        """Start playing ``motion`` and return at once; `Playback.wait` blocks until it ends.

        ``motion_review`` must approve exactly this motion for this robot's profile (None:
        review it now). Before the motion the robot travels from its measured pose to the
        first pose along a reviewed minimum-jerk approach. Raises `RefusedError` for an
        unapproved or changed motion or an infeasible approach, `RobotError` when the robot is
        busy, `LinkLostError` when the link is down.
        """
        if motion_review is None:
            motion_review = review(motion, self.geometry)
        check_approved(motion, motion_review, self.geometry)
        if not self.connected:
            raise LinkLostError(
                f"{self.url}: not connected" + (f": {self._lost}" if self._lost else "")
            )
        with self._lock:
            if self._stream is not None and not self._stream.done:
                raise RobotError(
                    f"a motion is playing ({self._stream.plan.motion.name!r}): stop it first"
                )
            sample = self._latest
        if sample is None or time.monotonic() - sample.received_s > self._link_timeout_s:
            raise LinkLostError(f"{self.url}: no recent telemetry to start from")
        if sample.state in (State.LOADING, State.RUNNING, State.STOPPING):
            raise RobotError(f"the robot is busy ({sample.state.name}): stop it first")
        plan = plan_play(motion, motion_review, self.geometry, sample.measured_rad)
        assert self._info is not None
        with self._lock:
            self._run_id = self._run_id % 0xFFFE + 1
            if self._run_id == sample.run_id:
                self._run_id = self._run_id % 0xFFFE + 1
            now = time.monotonic()
            stream = Stream(plan, self._run_id, self._info.capacity_setpoints, now)
            stream.host_crc_errors = 0
            self._stream = stream
            self._playback = Playback(self, stream)
            self._command(Begin(self._run_id, plan.total), now)
            return self._playback

    def stop(self) -> None:
        """Stop smoothly now: the robot decelerates and is at rest within 200 ms."""
        with self._lock:
            now = time.monotonic()
            if self._stream is not None:
                self._stream.request_stop()
            self._commands.pop(MessageType.BEGIN, None)
            self._commands.pop(MessageType.START, None)
            if self._port is not None and self._lost is None:
                self._command(Stop(), now)

    def estop(self) -> None:
        """E-stop: the robot's drive goes off now and the wheels clamp where they are."""
        with self._lock:
            now = time.monotonic()
            if self._stream is not None:
                self._stream.request_stop()
            self._commands.clear()
            if self._port is not None and self._lost is None:
                self._command(EStop(), now)

    # --- the IO thread ----------------------------------------------------------------------

    def _io_loop(self) -> None:
        port = self._port
        assert port is not None
        while not self._closing.is_set():
            try:
                # Returns what arrived within READ_TIMEOUT_S: the thread's 2 ms service beat.
                data = port.read(4096)
            except (serial.SerialException, OSError, TypeError, AttributeError) as error:
                # pyserial raises TypeError/AttributeError from a port closed under it.
                if not self._closing.is_set():
                    self._lose(f"{self.url}: the port failed: {error}")
                return
            now = time.monotonic()
            samples: list[TelemetrySample] = []
            with self._lock:
                if data:
                    self._bytes_in += len(data)
                    for item in self._decoder.feed(data):
                        sample = self._dispatch(item.message, item.error, now)
                        if sample is not None:
                            samples.append(sample)
                self._service(now)
                subscribers = self._subscribers.current()
            for sample in samples:
                for callback in subscribers:
                    try:
                        callback(sample)
                    except Exception:
                        _log.exception("a telemetry subscriber failed")
            if self._lost is not None:
                return

    def _dispatch(
        self, message: Message | None, error: ErrorCode, now: float
    ) -> TelemetrySample | None:
        stream = self._stream
        if message is None:
            self._bad_in += 1
            if (
                stream is not None
                and not stream.done
                and error in (ErrorCode.CRC, ErrorCode.OVERSIZE)
            ):
                stream.host_crc_errors += 1
            return None
        self._frames_in += 1
        self._last_rx_s = now
        sample: TelemetrySample | None = None
        match message:
            case Info(nonce=nonce) if nonce == self._hello_nonce:
                self._info = message
                self._hello_answer.set()
            case Hello():
                self._echoed = True
            case Ack():
                self._on_ack(message, now)
            case Nak():
                self._on_nak(message, now)
            case Telemetry():
                sample = TelemetrySample.of(message, now)
                self._latest = sample
                self._telemetry_seen.set()
                if stream is not None and not stream.done:
                    stream.on_telemetry(message, now)
                    if stream.phase != Phase.BEGIN:
                        self._commands.pop(MessageType.BEGIN, None)
                    if stream.phase not in (Phase.BEGIN, Phase.LOADING):
                        self._commands.pop(MessageType.START, None)
                    self._check_done()
        return sample

    def _on_ack(self, ack: Ack, now: float) -> None:
        kind = type_of(ack.acked_type)
        command = self._commands.get(kind) if kind is not None else None
        stream = self._stream
        # A BEGIN or START counts as acknowledged only for its own run.
        if command is not None and (
            kind not in (MessageType.BEGIN, MessageType.START)
            or ack.run_id == getattr(command.message, "run_id", None)
        ):
            del self._commands[command.message.TYPE]
        if stream is None or stream.done:
            return
        if kind == MessageType.BEGIN and ack.run_id == stream.run_id:
            stream.begin_acked(now)
        elif kind == MessageType.START and ack.run_id == stream.run_id:
            stream.start_acked(now)
        elif kind == MessageType.ESTOP:
            stream.estop_acked(now)
        stream.on_report(ack.run_id, ack.next_seq, ack.buffer_level, now)
        self._check_done()

    def _on_nak(self, nak: Nak, now: float) -> None:
        stream = self._stream
        if stream is None or stream.done:
            return
        reason = stream.on_nak(nak, now)
        if reason is not None:
            self._send(Stop())
            self._fail_stream(Outcome.FAULT, reason, now)

    def _service(self, now: float) -> None:
        if self._port is None or self._lost is not None:
            return
        if self._info is not None and now - self._last_rx_s > self._link_timeout_s:
            self._lose(
                f"{self.url}: no frame from the robot for {now - self._last_rx_s:.3f} s: the link "
                "is lost (the robot's watchdog stops it by itself: 100 ms without frames, in the "
                "protocol)"
            )
            return
        for kind, command in list(self._commands.items()):
            if now - command.sent_s < COMMAND_RETRY_S:
                continue
            if command.attempts >= COMMAND_ATTEMPTS:
                del self._commands[kind]
                self._fail_stream(
                    Outcome.FAULT,
                    f"the robot did not acknowledge {kind.name} ({command.attempts} tries in "
                    f"{COMMAND_ATTEMPTS * COMMAND_RETRY_S:.2f} s)",
                    now,
                )
                continue
            command.attempts += 1
            command.sent_s = now
            self._send(command.message)
        stream = self._stream
        if stream is not None and stream.expire(now) is not None:
            # The robot refused the run and its telemetry did not say why in time.
            self._send(Stop())
            self._check_done()
        if stream is not None and not stream.done:
            for frame in stream.due_setpoints(now):
                self._send(frame)
            if stream.start_due() and stream.started_s is None:
                stream.started_s = now
                self._command(Start(stream.run_id), now)
        if self._info is not None and now - self._last_tx_s > HEARTBEAT_INTERVAL_S:
            self._send(Heartbeat())

    def _command(self, message: Message, now: float) -> None:
        self._commands[message.TYPE] = _Command(message, now)
        self._send(message)

    def _send(self, message: Message) -> None:
        frame = encode(message)
        self._write_raw(frame)
        self._frames_out += 1

    def _write_raw(self, data: bytes) -> None:
        port = self._port
        if port is None or self._lost is not None:
            return
        try:
            with self._write_lock:
                port.write(data)
        except (serial.SerialException, OSError) as error:
            self._lose(f"{self.url}: writing failed: {error}")
            return
        self._bytes_out += len(data)
        self._last_tx_s = time.monotonic()

    def _lose(self, reason: str) -> None:
        with self._lock:
            if self._lost is not None:
                return
            self._lost = reason
            self._commands.clear()
            self._fail_stream(Outcome.LINK_LOST, reason, time.monotonic())
        # Reported through `lost` and the run's result; the log is for a service's operators.
        _log.info("%s", reason)

    def _fail_stream(self, outcome: Outcome, reason: str, now: float) -> None:
        stream = self._stream
        if stream is not None and not stream.done:
            stream.fail(outcome, reason, now)
        self._check_done()

    def _check_done(self) -> None:
        stream, playback = self._stream, self._playback
        if stream is not None and stream.done and playback is not None and not playback.done:
            for kind in (MessageType.BEGIN, MessageType.START):
                self._commands.pop(kind, None)
            playback._finished()


def fault_of(result: PlayResult) -> RobotError | None:
    """The exception that stands for how a run ended; None when it completed."""
    if result.outcome == Outcome.COMPLETED:
        return None
    if result.outcome == Outcome.LINK_LOST:
        return LinkLostError(result.status.error or "the link was lost")
    return RobotFaultError(result.status.error or str(result.outcome))
