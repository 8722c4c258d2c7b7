"""The robot controller's side of the protocol, one 2 ms tick at a time: queue, states, wheel loop.

This is what the MBED's firmware does, without its clock or its UART: `Twin` feeds it the frames
it receives and calls `tick` 500 times a second. It runs the wheel loops with
`engine.control.WheelLoop`, the same plant models the review simulates, and the identification
experiment with `studio.robot.firmware_identify`. docs/protocol.md ("The robot's side")
describes the states, the queue, the watchdog and the stops.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt

from engine.control import FeedforwardModel, LoopOptions, LoopStep, WheelLoop, quantize
from engine.geometry import N_WHEELS
from studio.robot.feedforward import feedforward_valid, installed_model, nominal_differenced
from studio.robot.firmware_config import (
    CAPTURE_TICKS_PER_SAMPLE,
    STOP_TICKS,
    WATCHDOG_TICKS,
    FirmwareConfig,
    TickRecord,
)
from studio.robot.firmware_identify import Identification, experiment_plant, parameters_valid
from studio.robot.firmware_report import Run, telemetry_of
from studio.robot.messages import (
    SETPOINT_UNIT_RAD,
    Ack,
    Begin,
    ErrorCode,
    EStop,
    Feedforward,
    Heartbeat,
    Hello,
    IdentData,
    Identify,
    Info,
    Message,
    MessageType,
    Nak,
    Setpoints,
    Start,
    State,
    Stop,
    Telemetry,
)
from studio.robot.protocol import CONTROL_RATE_HZ, PROTOCOL_VERSION, TELEMETRY_DIVIDER, Received
from studio.robot.stop_ramp import stop_ramp

__all__ = ["STOP_TICKS", "WATCHDOG_TICKS", "Firmware", "FirmwareConfig", "TickRecord"]

FloatArray = npt.NDArray[np.float64]


class Firmware:
    """The controller: answers frames, queues setpoints, runs the loop one tick at a time."""

    def __init__(
        self,
        fingerprint: str,
        wheel_limits_rad: tuple[float, float],
        initial_angles_rad: object,
        config: FirmwareConfig | None = None,
    ) -> None:
        self.config = config or FirmwareConfig()
        self.fingerprint = fingerprint
        low, high = wheel_limits_rad
        # Setpoints are rounded to the wire unit, so the limits are too: π/2 travels as 31416.
        self._limit_units = (
            int(np.rint(low / SETPOINT_UNIT_RAD)),
            int(np.rint(high / SETPOINT_UNIT_RAD)),
        )
        self._limits_rad = (low, high)
        angles = np.array(initial_angles_rad, dtype=np.float64).reshape(N_WHEELS)
        # Each wheel's feedforward installed by FEEDFORWARD (None: the nominal), in RAM.
        self._feedforwards: list[FeedforwardModel | None] = [None] * N_WHEELS
        self._loop: WheelLoop
        self._reference: FloatArray
        """The loop's reference: the setpoint executing, the stop ramp, or the hold."""
        self._previous_reference: FloatArray
        """The reference of the sample before `_reference`'s: their difference is its speed."""
        self._restart_loop(angles)
        self.tick = 0
        """Control samples run since power-up: the robot's clock."""
        self.state = State.IDLE
        self.error = ErrorCode.NONE
        self.crc_errors = 0
        self._run = Run(run_id=0, total=0)
        self._queue: deque[tuple[int, tuple[int, ...], FloatArray]] = deque()
        self._last_frame_tick = 0
        self._ramp: FloatArray | None = None
        self._ramp_index = 0
        self._after_ramp = (State.IDLE, ErrorCode.NONE)
        self._clamped: FloatArray | None = None
        self._identification: Identification | None = None
        self._last: TickRecord | None = None
        self._data: IdentData | None = None

    # --- frames -----------------------------------------------------------------------------

    def receive(self, item: Received) -> list[Message]:
        """Handle one frame taken off the wire; returns the answers to send."""
        message = item.message
        if message is None:
            if item.error in (ErrorCode.CRC, ErrorCode.OVERSIZE):
                self.crc_errors += 1
            # A NAK at once lets the host resend now instead of at its timeout.
            code = ErrorCode.CRC if item.error == ErrorCode.OVERSIZE else item.error
            return [self._nak(item.refused_type, code)]
        self._last_frame_tick = self.tick
        match message:
            case Hello(nonce=nonce):
                return [self._info(nonce)]
            case Heartbeat():
                return []
            case Begin():
                return [self._begin(message)]
            case Setpoints():
                return [self._setpoints(message)]
            case Start(run_id=run_id):
                return [self._start(run_id)]
            case Stop():
                self._stop()
                return [self._ack(MessageType.STOP)]
            case EStop():
                self._estop()
                return [self._ack(MessageType.ESTOP)]
            case Identify():
                return [self._identify(message)]
            case Feedforward():
                return [self._feedforward(message)]
        # Robot-to-host messages have no business arriving here.
        return [self._nak(int(message.TYPE), ErrorCode.MALFORMED)]

    def _info(self, nonce: int) -> Info:
        return Info(
            nonce=nonce,
            protocol_version=PROTOCOL_VERSION,
            capacity_setpoints=self.config.capacity_setpoints,
            rate_hz=CONTROL_RATE_HZ,
            telemetry_divider=TELEMETRY_DIVIDER,
            setpoint_unit_urad=round(SETPOINT_UNIT_RAD * 1e6),
            firmware_id=self.config.firmware_id,
            fingerprint=self.fingerprint,
        )

    def _begin(self, message: Begin) -> Ack | Nak:
        run = self._run
        if self.state in (State.LOADING, State.RUNNING) and message.run_id == run.run_id:
            # A BEGIN resent because its ACK was lost: the run goes on as it is.
            return self._ack(MessageType.BEGIN)
        if self.state in (State.RUNNING, State.STOPPING, State.IDENTIFYING):
            return self._nak(int(MessageType.BEGIN), ErrorCode.BAD_STATE)
        if self.state == State.ESTOPPED and self._clamped is not None:
            # Power the drive again, at rest where the wheels were clamped.
            self._restart_loop(self._clamped)
            self._clamped = None
        self._run = Run(run_id=message.run_id, total=message.total_setpoints)
        self._queue.clear()
        self.state = State.LOADING
        self.error = ErrorCode.NONE
        return self._ack(MessageType.BEGIN)

    def _setpoints(self, message: Setpoints) -> Ack | Nak:
        run = self._run
        kind = int(MessageType.SETPOINTS)
        if self.state not in (State.LOADING, State.RUNNING):
            return self._nak(kind, ErrorCode.BAD_STATE)
        if message.run_id != run.run_id:
            return self._nak(kind, ErrorCode.RUN_ID)
        first, count = message.first_seq, message.count
        if first > run.next_seq:
            return self._nak(kind, ErrorCode.GAP)
        values = message.array()
        low, high = self._limit_units
        if (values < low).any() or (values > high).any() or first + count > run.total:
            return self._nak(kind, ErrorCode.SETPOINT_RANGE)
        # Setpoints before next_seq are queued or executed already: a resent frame adds only
        # what is new, so no setpoint ever runs twice.
        skip = run.next_seq - first
        fresh = values[skip:]
        if len(self._queue) + len(fresh) > self.config.capacity_setpoints:
            return self._nak(kind, ErrorCode.BUFFER_FULL)
        for offset, row in enumerate(fresh):
            seq = run.next_seq + offset
            self._queue.append((seq, tuple(int(v) for v in row), row * SETPOINT_UNIT_RAD))
        run.next_seq += len(fresh)
        return self._ack(MessageType.SETPOINTS)

    def _start(self, run_id: int) -> Ack | Nak:
        kind = int(MessageType.START)
        if run_id != self._run.run_id:
            return self._nak(kind, ErrorCode.RUN_ID)
        if self.state == State.LOADING:
            self.state = State.RUNNING
        elif self.state != State.RUNNING:
            return self._nak(kind, ErrorCode.BAD_STATE)
        return self._ack(MessageType.START)

    def _identify(self, message: Identify) -> Ack | Nak:
        kind = int(MessageType.IDENTIFY)
        resend = message.run_id == self._run.run_id
        if resend and self.state in (State.IDENTIFYING, State.IDLE, State.HOLDING, State.ESTOPPED):
            # Resent because its ACK was lost: the experiment goes on, or, ended, is not run
            # again (nor an e-stop cleared) by a late copy.
            return self._ack(MessageType.IDENTIFY)
        if self.state not in (State.IDLE, State.HOLDING, State.ESTOPPED):
            return self._nak(kind, ErrorCode.BAD_STATE)
        if not parameters_valid(message):
            return self._nak(kind, ErrorCode.PARAMETER)
        # The experiment's wheels: the plant alone, at rest where the wheels are (clamped ones
        # included: the drive comes on again), its duties the experiment's, not the loop's.
        self._identification = Identification(
            message, experiment_plant(self.config, self.angles_rad)
        )
        self._clamped = None
        self._run = Run(run_id=message.run_id, total=0)
        self._queue.clear()
        self.state = State.IDENTIFYING
        self.error = ErrorCode.NONE
        return self._ack(MessageType.IDENTIFY)

    def _feedforward(self, message: Feedforward) -> Ack | Nak:
        kind = int(MessageType.FEEDFORWARD)
        if self.state not in (State.IDLE, State.HOLDING, State.ESTOPPED):
            return self._nak(kind, ErrorCode.BAD_STATE)
        if not feedforward_valid(message, nominal_differenced(self.config.plant)):
            return self._nak(kind, ErrorCode.PARAMETER)
        self._feedforwards[message.wheel] = installed_model(message)
        if self._clamped is None:  # else BEGIN or IDENTIFY restarts it, after the e-stop
            self._restart_loop(self.angles_rad)
        return self._ack(MessageType.FEEDFORWARD)

    def _end_identification(self) -> None:
        """The normal loop again, at rest where the experiment left the wheels."""
        if self._identification is not None:
            self._restart_loop(self._identification.plant.theta)
            self._identification = None

    def _stop(self) -> None:
        if self.state == State.RUNNING:
            self._begin_ramp(State.IDLE, ErrorCode.NONE)
        elif self.state in (State.LOADING, State.IDENTIFYING):
            self._end_identification()
            self._queue.clear()
            self.state = State.IDLE

    def _estop(self) -> None:
        if self.state != State.ESTOPPED:
            # The drive goes off between two samples: the wheels clamp where they are now.
            self._clamped = self.angles_rad
        self._identification = None
        self._queue.clear()
        self._ramp = None
        self.state = State.ESTOPPED
        self.error = ErrorCode.ESTOP

    def _ack(self, kind: MessageType) -> Ack:
        run = self._run
        return Ack(int(kind), run.run_id, run.next_seq, len(self._queue))

    def _nak(self, kind: int, code: ErrorCode) -> Nak:
        run = self._run
        return Nak(kind, int(code), run.run_id, run.next_seq, len(self._queue))

    # --- the control sample -----------------------------------------------------------------

    def step(self) -> tuple[TickRecord, Telemetry | None]:
        """Run one control sample; the telemetry frame when this tick sends one."""
        run = self._run
        if (
            self.state in (State.LOADING, State.RUNNING, State.IDENTIFYING)
            and self.tick - self._last_frame_tick >= self.config.watchdog_ticks
        ):
            if self.state == State.RUNNING:
                self._begin_ramp(State.HOLDING, ErrorCode.WATCHDOG)
            else:
                self._end_identification()  # hold where the wheels are: the reference is 0
                self._queue.clear()
                self.state = State.HOLDING
                self.error = ErrorCode.WATCHDOG
        executed: int | None = None
        setpoint: tuple[int, ...] | None = None
        state = self.state
        # The reference of the sample before this one: between steps it holds the one before
        # the latest, so that a stop ramp (above, or a STOP between steps) starts at its speed.
        self._previous_reference = self._reference
        if state == State.RUNNING:
            if self._queue:
                executed, setpoint, self._reference = self._queue.popleft()
                run.executed_seq = executed
                run.starved = False
                if executed == run.total - 1:
                    self.state = State.IDLE
            elif not run.starved:
                # Starved: hold the last setpoint until more arrive, and count it once.
                run.underruns += 1
                run.starved = True
        elif state == State.STOPPING and self._ramp is not None:
            self._reference = self._ramp[self._ramp_index]
            self._ramp_index += 1
            if self._ramp_index == len(self._ramp):
                self._ramp = None
                self.state, self.error = self._after_ramp
        self._data = None
        identification = self._identification
        if identification is not None:
            loop_step, self._data = identification.step()
            self._reference = np.zeros(N_WHEELS)
            if identification.done:
                self.state = State.IDLE
        elif self._clamped is not None:
            zeros = np.zeros(N_WHEELS)
            loop_step = LoopStep(
                angles=self._clamped.copy(),
                measured=quantize(self._clamped),
                duty=zeros,
                saturated=np.zeros(N_WHEELS, dtype=np.bool_),
            )
            self._reference = loop_step.measured
        else:
            loop_step = self._loop.step(self._reference)
        record = TickRecord(
            tick=self.tick,
            state=state,
            run_id=run.run_id,
            executed_seq=executed,
            setpoint=setpoint,
            reference_rad=self._reference,
            step=loop_step,
        )
        telemetry = None
        if self.tick % TELEMETRY_DIVIDER == 0:
            flags = sum(1 << w for w, m in enumerate(self._feedforwards) if m is not None)
            telemetry = telemetry_of(record, run, self.state, self.error, len(self._queue),
                                     self.crc_errors, flags)  # fmt: skip
        if identification is not None and identification.done:
            self._end_identification()
        self._last = record
        self.tick += 1
        return record, telemetry

    def _begin_ramp(self, then: State, error: ErrorCode) -> None:
        """Decelerate from the reference's current speed to rest in `STOP_TICKS`
        (`studio.robot.stop_ramp`), then `then`."""
        self._ramp = stop_ramp(self._reference, self._previous_reference, self._limits_rad)
        self._ramp_index = 0
        self._after_ramp = (then, error)
        self._queue.clear()
        self.state = State.STOPPING
        if error != ErrorCode.NONE:
            self.error = error

    def _restart_loop(self, angles: FloatArray) -> None:
        """A loop at rest at the true `angles`, holding their count (what the encoder says)."""
        self._reference = quantize(angles)
        self._previous_reference = self._reference
        self._loop = WheelLoop(
            self._reference,
            LoopOptions(
                plant=self.config.plant,
                timestamping=self.config.timestamping,
                gain_spread=self.config.gain_spread,
                pole_scale=self.config.pole_scale,
                dead_band_pct=self.config.dead_band_pct or 0.0,
                capture_ticks_per_sample=CAPTURE_TICKS_PER_SAMPLE,
                feedforward_models=tuple(self._feedforwards),
            ),
            initial_angles=angles,
        )

    # --- what the twin reads ----------------------------------------------------------------

    @property
    def run_id(self) -> int:
        return self._run.run_id

    @property
    def buffer_level(self) -> int:
        return len(self._queue)

    @property
    def angles_rad(self) -> FloatArray:
        """(6,) the true wheel angles now."""
        if self._identification is not None:
            return self._identification.plant.theta.copy()
        return self._clamped.copy() if self._clamped is not None else self._loop.angles

    @property
    def ident_data(self) -> IdentData | None:
        """The IDENT_DATA the latest sample sends (before its telemetry), or None."""
        return self._data

    @property
    def last(self) -> TickRecord | None:
        """The latest tick's record."""
        return self._last
