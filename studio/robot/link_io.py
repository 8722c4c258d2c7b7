"""The robot link's IO thread: frames in; resent commands, setpoints and heartbeats out."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import serial

from studio.listeners import Listeners
from studio.robot.errors import IdentifyError, LinkLostError
from studio.robot.feedforward import FeedforwardError, FeedforwardRequest
from studio.robot.identify import Identification
from studio.robot.messages import (
    Ack,
    ErrorCode,
    Heartbeat,
    Hello,
    IdentData,
    Info,
    Message,
    MessageType,
    Nak,
    Start,
    Stop,
    Telemetry,
    type_of,
)
from studio.robot.outcome import Outcome, Phase
from studio.robot.playback import Playback
from studio.robot.protocol import FrameDecoder, encode
from studio.robot.stream import Stream
from studio.robot.telemetry import TelemetrySample

# Under the link's name: these are the link's messages, whichever of its modules logs them.
_log = logging.getLogger("studio.robot.link")

HEARTBEAT_INTERVAL_S = 0.04
"""Send a heartbeat when nothing else went out for this long: the robot's watchdog (100 ms)
then needs two of them in a row lost before it stops."""
COMMAND_RETRY_S = 0.03
"""BEGIN, START, STOP, ESTOP, IDENTIFY and FEEDFORWARD are sent again until acknowledged,
this often..."""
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


class LinkIO:
    """The state a `RobotLink` shares with its IO thread, and the thread's work: reading and
    dispatching the robot's frames, resending commands, streaming setpoints, heartbeats, and
    noticing a lost link."""

    def __init__(self, url: str, link_timeout_s: float) -> None:
        self.url = url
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
        self._identification: Identification | None = None
        self._feedforward: FeedforwardRequest | None = None
        self._bytes_out = self._bytes_in = self._frames_out = self._frames_in = 0
        self._bad_in = 0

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
            case IdentData():
                if self._identification is not None:
                    self._identification.on_data(message)
                    self._identified()
            case Telemetry():
                sample = TelemetrySample.of(message, now)
                self._latest = sample
                self._telemetry_seen.set()
                if self._identification is not None:
                    self._identification.on_telemetry(message)
                    self._identified()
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
        # A BEGIN, START or IDENTIFY counts as acknowledged only for its own run.
        if command is not None and (
            kind not in (MessageType.BEGIN, MessageType.START, MessageType.IDENTIFY)
            or ack.run_id == getattr(command.message, "run_id", None)
        ):
            del self._commands[command.message.TYPE]
        if kind == MessageType.FEEDFORWARD and self._feedforward is not None:
            self._feedforward.acknowledged()
        identification = self._identification
        if identification is not None and kind is not None:
            if kind == MessageType.IDENTIFY and ack.run_id == identification.run_id:
                identification.acknowledged()
            identification.on_stop_acked(kind)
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
        if nak.refused_type == MessageType.FEEDFORWARD and self._feedforward is not None:
            self._commands.pop(MessageType.FEEDFORWARD, None)
            self._feedforward.on_nak(nak)
        identification = self._identification
        if identification is not None and nak.refused_type == MessageType.IDENTIFY:
            self._commands.pop(MessageType.IDENTIFY, None)
            identification.on_nak(nak)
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
                reason = (
                    f"the robot did not acknowledge {kind.name} ({command.attempts} tries in "
                    f"{COMMAND_ATTEMPTS * COMMAND_RETRY_S:.2f} s)"
                )
                self._fail_stream(Outcome.FAULT, reason, now)
                if self._identification is not None:
                    self._identification.fail(IdentifyError(reason))
                if self._feedforward is not None and kind == MessageType.FEEDFORWARD:
                    self._feedforward.fail(FeedforwardError(reason))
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
            if self._identification is not None:
                self._identification.fail(LinkLostError(reason))
            if self._feedforward is not None:
                self._feedforward.fail(LinkLostError(reason))
        # Reported through `lost` and the run's result; the log is for a service's operators.
        _log.info("%s", reason)

    def _fail_stream(self, outcome: Outcome, reason: str, now: float) -> None:
        stream = self._stream
        if stream is not None and not stream.done:
            stream.fail(outcome, reason, now)
        self._check_done()

    def _identified(self) -> None:
        """Once the robot has the experiment (or it ended), IDENTIFY is not resent."""
        identification = self._identification
        if identification is not None and (identification.acked or identification.done):
            command = self._commands.get(MessageType.IDENTIFY)
            if command is not None and command.message == identification.message:
                del self._commands[MessageType.IDENTIFY]

    def _check_done(self) -> None:
        stream, playback = self._stream, self._playback
        if stream is not None and stream.done and playback is not None and not playback.done:
            for kind in (MessageType.BEGIN, MessageType.START):
                self._commands.pop(kind, None)
            playback._finished()
