"""The studio's end of the robot link: the port, the handshake, playing, stopping, telemetry.

`RobotLink` opens any pyserial URL (a device path, ``socket://host:port``, ``loop://``) and
runs a background IO thread that decodes the robot's frames, keeps the latest telemetry,
calls subscribers, streams a `Stream`'s setpoints, collects an identification experiment's
data (`studio.robot.identify`), resends unacknowledged commands, sends heartbeats and notices
a lost link. Every public method is thread-safe: a web service can
hold one link and call `play`, `stop` and `estop` from its request handlers while a
subscriber forwards telemetry to browsers. docs/protocol.md, "The host's side".
"""

from __future__ import annotations

import contextlib
import random
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import serial

from engine.control import FeedforwardModel, RobotModel
from engine.geometry import Geometry
from engine.identification.record import Experiment
from engine.motion import Motion
from engine.review import Review, review
from studio.robot.errors import (
    HandshakeError,
    IdentifyError,
    LinkLostError,
    NoRobotError,
    PortError,
    RobotError,
)
from studio.robot.feedforward import FeedforwardRequest, feedforward_message
from studio.robot.identify import Identification, Progress, identify_message
from studio.robot.link_io import COMMAND_ATTEMPTS, COMMAND_RETRY_S, READ_TIMEOUT_S, LinkIO
from studio.robot.messages import (
    Begin,
    EStop,
    Hello,
    Info,
    MessageType,
    State,
    Stop,
)
from studio.robot.outcome import Outcome, PlayResult, fault_of
from studio.robot.plan import check_approved, plan_play
from studio.robot.playback import Playback
from studio.robot.ports import PortInfo, available_ports, vet_info
from studio.robot.protocol import BAUD_RATE, FrameDecoder
from studio.robot.stream import Stream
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

LINK_TIMEOUT_S = 0.15
"""No valid frame from the robot for this long and the link is lost: fifteen telemetry
periods, so that the host reports it within the promised 200 ms."""
WRITE_TIMEOUT_S = 0.5
"""A write that blocks this long (the robot stopped reading and the port's buffer is full)
loses the link; a link given a longer `link_timeout_s` waits that long instead."""
HANDSHAKE_TIMEOUT_S = 1.0
HELLO_INTERVAL_S = 0.1


class RobotLink(LinkIO):
    """A connection to one robot (or twin) over a pyserial URL; its IO thread's work is in
    `LinkIO`."""

    def __init__(
        self,
        url: str,
        geometry: Geometry | None = None,
        *,
        baudrate: int = BAUD_RATE,
        link_timeout_s: float = LINK_TIMEOUT_S,
    ) -> None:
        super().__init__(url, link_timeout_s)
        self.geometry = geometry or Geometry.default()
        self.fingerprint = self.geometry.fingerprint()
        self._baudrate = baudrate
        self._run_id = random.randrange(1, 0xFFFF)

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
                self.url,
                baudrate=self._baudrate,
                timeout=READ_TIMEOUT_S,
                write_timeout=max(WRITE_TIMEOUT_S, self._link_timeout_s),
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
        """Stop a run or an experiment in progress (smoothly), end the IO thread, close the port."""
        with self._lock:
            stream = self._stream
            if stream is not None and not stream.done and self._port is not None:
                self._send(Stop())
                self._fail_stream(Outcome.STOPPED, "the link was closed", time.monotonic())
            identification = self._identification
            if identification is not None and not identification.done:
                if self._port is not None:
                    self._send(Stop())
                identification.fail(IdentifyError("the link was closed during the experiment"))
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
        sample = self._idle_robot()
        plan = plan_play(motion, motion_review, self.geometry, sample.measured_rad)
        assert self._info is not None
        with self._lock:
            self._new_run_id(sample.run_id)
            now = time.monotonic()
            stream = Stream(plan, self._run_id, self._info.capacity_setpoints, now)
            stream.host_crc_errors = 0
            self._stream = stream
            self._playback = Playback(self, stream)
            self._command(Begin(self._run_id, plan.total), now)
            return self._playback

    def _idle_robot(self) -> TelemetrySample:
        """The latest telemetry, recent, of a robot free for a run or an experiment; else
        `RobotError` (a motion playing, an experiment running, the robot busy) or
        `LinkLostError`."""
        with self._lock:
            if self._stream is not None and not self._stream.done:
                raise RobotError(
                    f"a motion is playing ({self._stream.plan.motion.name!r}): stop it first"
                )
            if self._identification is not None and not self._identification.done:
                raise RobotError("an identification experiment is running: stop it first")
            sample = self._latest
        if sample is None or time.monotonic() - sample.received_s > self._link_timeout_s:
            raise LinkLostError(f"{self.url}: no recent telemetry to start from")
        if sample.state in (State.LOADING, State.RUNNING, State.STOPPING, State.IDENTIFYING):
            raise RobotError(f"the robot is busy ({sample.state.name}): stop it first")
        return sample

    def _new_run_id(self, robots: int) -> int:
        """The next run id: never 0, nor the robot's current one (`robots`)."""
        self._run_id = self._run_id % 0xFFFE + 1
        if self._run_id == robots:
            self._run_id = self._run_id % 0xFFFE + 1
        return self._run_id

    # --- identifying ------------------------------------------------------------------------

    def identify(
        self,
        wheel: int,
        *,
        kp_pct_per_rad: float = 15.0,
        amplitude_pct: float,
        samples: int,
        seed: int,
        progress: Progress | None = None,
    ) -> Experiment:
        """Run the identification experiment (thesis §6.2, figure 6.3) and return its record.

        Every reference 0, a proportional controller of `kp_pct_per_rad` on each wheel, noise
        uniform on ±`amplitude_pct` (in 0.01 % steps, from `seed`) added on `wheel`, `samples`
        control samples (2 ms each, a multiple of 5). Blocks until the robot has sent every
        sample and is idle again, calling `progress(samples_received, samples)` now and then.
        Raises `IdentificationError` for a parameter out of its range, `RobotError` when a
        motion plays or the robot is busy, `LinkLostError`, and `IdentifyError` when the
        experiment does not complete (stopped, e-stopped, refused, the robot's watchdog, a
        frame of its data lost, its noise not the seed's). `stop` or `estop` from another
        thread ends it.
        """
        identify_message(1, wheel, kp_pct_per_rad, amplitude_pct, samples, seed)  # checks
        if not self.connected:
            raise LinkLostError(
                f"{self.url}: not connected" + (f": {self._lost}" if self._lost else "")
            )
        sample = self._idle_robot()
        with self._lock:
            run_id = self._new_run_id(sample.run_id)
            message = identify_message(run_id, wheel, kp_pct_per_rad, amplitude_pct, samples, seed)
            identification = Identification(message)
            self._identification = identification
            self._command(message, time.monotonic())
        try:
            return identification.wait(self.stop, progress)
        finally:
            with self._lock:
                if self._identification is identification:
                    self._identification = None

    # --- feedforward ------------------------------------------------------------------------

    def set_feedforward(
        self, wheel: int, model: FeedforwardModel | None, plant_name: str | None = None
    ) -> None:
        """Wheel `wheel` runs `model` (None: the nominal one) until power-off, once the robot
        acknowledges FEEDFORWARD; `FeedforwardError` for a model that cannot go (checked
        against `plant_name`'s loop where given) or its refusal; `RobotError` if it is busy."""
        message = feedforward_message(wheel, model, plant_name)
        self._idle_robot()
        with self._lock:
            self._feedforward = request = FeedforwardRequest(message)
            self._command(message, time.monotonic())
        try:
            request.wait(COMMAND_ATTEMPTS * COMMAND_RETRY_S + 0.2)
        finally:
            with self._lock:
                self._feedforward = None
                self._commands.pop(MessageType.FEEDFORWARD, None)

    def install_calibration(self, robot: RobotModel) -> None:
        """Every wheel runs `robot`'s own feedforward (the nominal one where it has none)."""
        models = [w.feedforward for w in robot.wheels]
        if all(feedforward_message(w, m, robot.plant) for w, m in enumerate(models)):
            for wheel, model in enumerate(models):  # each checked above, before any goes
                self.set_feedforward(wheel, model, robot.plant)

    # --- stopping ---------------------------------------------------------------------------

    def stop(self) -> None:
        """Stop smoothly now: the robot decelerates and is at rest within 200 ms (an
        identification experiment ends, the wheels held where they are)."""
        with self._lock:
            now = time.monotonic()
            if self._stream is not None:
                self._stream.request_stop()
            if self._identification is not None:
                self._identification.request_stop("stopped")
            for kind in (MessageType.BEGIN, MessageType.START, MessageType.IDENTIFY):
                self._commands.pop(kind, None)
            if self._port is not None and self._lost is None:
                self._command(Stop(), now)

    def estop(self) -> None:
        """E-stop: the robot's drive goes off now and the wheels clamp where they are."""
        with self._lock:
            now = time.monotonic()
            if self._stream is not None:
                self._stream.request_stop()
            if self._identification is not None:
                self._identification.request_stop("e-stopped")
            self._commands.clear()
            if self._port is not None and self._lost is None:
                self._command(EStop(), now)
