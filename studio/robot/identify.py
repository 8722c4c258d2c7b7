"""An identification experiment on the host's side: IDENTIFY out, IDENT_DATA in, the record checked.

`RobotLink.identify` builds the IDENTIFY frame (`identify_message`, which refuses a parameter
out of its range), and an `Identification` is told on the link's IO thread what arrives (the
ACK or NAK, every IDENT_DATA, telemetry), with the link's lock held. The caller's thread waits
in `Identification.wait`, reports progress, and builds the `engine.identification.Experiment`
once every sample has arrived and the robot says it is idle again, after checking the
recorded noise against the seed's (`noise_units`). Anything else ends it with an error:
a frame lost (a gap in `first_sample`), the link lost, the robot stopping it or refusing it,
`RobotLink.stop` or `estop`. docs/protocol.md, "IDENTIFY".
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from engine.errors import IdentificationError
from engine.identification.noise import MAX_AMPLITUDE_UNITS, noise_units
from engine.identification.record import Experiment
from studio.robot.errors import IdentifyError, LinkLostError, RobotError
from studio.robot.messages import (
    DUTY_UNIT_PCT,
    IDENT_BATCH,
    MAX_IDENT_SAMPLES,
    SETPOINT_UNIT_RAD,
    ErrorCode,
    IdentData,
    Identify,
    MessageType,
    Nak,
    State,
    Telemetry,
    error_of,
    state_of,
)
from studio.robot.protocol import CONTROL_RATE_HZ

STALL_TICKS = 50
"""The robot reports IDENTIFYING for this many samples (100 ms) with no IDENT_DATA, which
it sends every 5th: the experiment has stalled."""
WATCHDOG_TEXT = (
    "the robot stopped the experiment itself (watchdog: no valid frame reached it within its "
    "watchdog period, 100 ms in the protocol)"
)
PER_PERCENT = round(1 / DUTY_UNIT_PCT)
"""Duty units in 1 %: 100."""
PROGRESS_S = 0.05
"""The waiting thread reports progress at most this often."""

Progress = Callable[[int, int], None]
"""`progress(samples_received, samples)`."""


def identify_message(
    run_id: int,
    wheel: int,
    kp_pct_per_rad: float,
    amplitude_pct: float,
    samples: int,
    seed: int,
) -> Identify:
    """The IDENTIFY frame of an experiment; `IdentificationError` names a parameter out of
    its range and the range."""
    kp_units = round(kp_pct_per_rad * 100)
    amplitude_units = round(amplitude_pct * 100)
    limits = [
        (0 <= wheel < 6, f"wheel = {wheel}: must be 0 to 5"),
        (1 <= kp_units <= 0xFFFF,
         f"kp_pct_per_rad = {kp_pct_per_rad!r}: must be 0.01 to 655.35 %/rad (0.01 steps)"),
        (0 <= amplitude_units <= MAX_AMPLITUDE_UNITS,
         f"amplitude_pct = {amplitude_pct!r}: must be 0 to {MAX_AMPLITUDE_UNITS / 100:g} %"),
        (IDENT_BATCH <= samples <= MAX_IDENT_SAMPLES and samples % IDENT_BATCH == 0,
         f"samples = {samples}: must be a multiple of {IDENT_BATCH} in [{IDENT_BATCH}, 2^24]"),
        (0 < seed < 1 << 32, f"seed = {seed}: must be in [1, 2^32)"),
    ]  # fmt: skip
    for ok, problem in limits:
        if not ok:
            raise IdentificationError(problem)
    return Identify(run_id, wheel, 0, kp_units, amplitude_units, samples, seed)


class Identification:
    """The host's state of one experiment (its `on_*` methods are called under the link's
    lock, on its IO thread)."""

    def __init__(self, message: Identify) -> None:
        self.message = message
        self.acked = False
        """The robot took the IDENTIFY (its ACK, or telemetry or data of this run)."""
        self.received = 0
        """Samples received, in order."""
        self.stop_requested: str | None = None
        """"stopped" or "e-stopped" once `RobotLink.stop` or `estop` was called."""
        self.failure: RobotError | None = None
        self._done = threading.Event()
        m = message.samples
        self._noise = np.zeros(m, dtype=np.int16)
        self._error = np.zeros((m, 6), dtype=np.int16)
        self._duty = np.zeros((m, 6), dtype=np.int16)
        self._data_tick: int | None = None
        self._tick: int | None = None

    @property
    def run_id(self) -> int:
        return self.message.run_id

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def _where(self) -> str:
        return f"after {self.received} of {self.message.samples} samples"

    # --- what arrives -----------------------------------------------------------------------

    def acknowledged(self) -> None:
        self.acked = True

    def on_nak(self, nak: Nak) -> None:
        code = error_of(nak.error)
        why = {
            ErrorCode.PARAMETER: "a parameter is out of its range",
            ErrorCode.BAD_STATE: "it is busy: stop it first",
        }.get(code, "")
        self.fail(IdentifyError(f"the robot refused IDENTIFY: {code.name}" + (why and f" ({why})")))

    def on_data(self, data: IdentData) -> None:
        if self.done or data.run_id != self.run_id:
            return
        self.acked = True
        self._data_tick = self._tick
        first = data.first_sample
        if first != self.received or first + IDENT_BATCH > self.message.samples:
            self.fail(
                IdentifyError(
                    f"an IDENT_DATA frame was lost: samples {first}–{first + IDENT_BATCH - 1} "
                    f"arrived {self._where()} (the link dropped or damaged a frame)"
                )
            )
            return
        rows = slice(first, first + IDENT_BATCH)
        self._noise[rows] = data.noise_units()
        self._error[rows] = data.error_units()
        self._duty[rows] = data.duty_units()
        self.received = first + IDENT_BATCH

    def on_telemetry(self, frame: Telemetry) -> None:
        if self.done:
            return
        state = state_of(frame.state)
        self._tick = frame.tick
        if frame.run_id != self.run_id:
            if self.acked:
                self._robot_ended(f"the robot no longer has this experiment: it reports run "
                                  f"{frame.run_id}, {state.name}")  # fmt: skip
            return
        if state == State.IDENTIFYING:
            self.acked = True
            if self._data_tick is None:
                self._data_tick = frame.tick
            elif (frame.tick - self._data_tick) % (1 << 32) > STALL_TICKS:
                self._robot_ended(f"the robot sent no IDENT_DATA for {STALL_TICKS} samples")
        elif self.stop_requested is not None:
            self.stopped()
        elif state == State.IDLE and self.received == self.message.samples:
            self._done.set()  # complete
        elif state == State.IDLE:
            self._robot_ended("the robot ended the experiment (the rest of its IDENT_DATA was "
                              "lost, or another host stopped it)")  # fmt: skip
        elif state == State.ESTOPPED:
            self._robot_ended("the robot e-stopped")
        elif state == State.HOLDING and frame.error == ErrorCode.WATCHDOG:
            self._robot_ended(WATCHDOG_TEXT)
        else:
            self._robot_ended(f"the robot stopped the experiment: it reports {state.name} "
                              f"({error_of(frame.error).name})")  # fmt: skip

    def _robot_ended(self, what: str) -> None:
        self.fail(IdentifyError(f"{what}, {self._where()}"))

    def request_stop(self, how: str) -> None:
        """`RobotLink.stop` ("stopped") or `estop` ("e-stopped") was called: the experiment
        ends when the robot acknowledges, or says it no longer identifies."""
        if not self.done and self.stop_requested is None:
            self.stop_requested = how

    def on_stop_acked(self, kind: MessageType) -> None:
        if self.stop_requested is not None and kind in (MessageType.STOP, MessageType.ESTOP):
            self.stopped()

    def stopped(self) -> None:
        how = self.stop_requested or "stopped"
        call = "estop" if how == "e-stopped" else "stop"
        self.fail(IdentifyError(f"the identification was {how} (RobotLink.{call}) {self._where()}"))

    def fail(self, error: RobotError) -> None:
        """End the experiment with `error` (the first one stands)."""
        if not self.done:
            self.failure = error
            self._done.set()

    # --- the caller's side ------------------------------------------------------------------

    def wait(self, stop: Callable[[], None], progress: Progress | None) -> Experiment:
        """Block until the experiment ends, calling `progress` now and then; its record, or
        the error that ended it. An interrupted wait (Ctrl-C) stops the robot first."""
        total = self.message.samples
        reported = -1
        try:
            while not self._done.wait(PROGRESS_S):
                if progress is not None and self.received != reported:
                    reported = self.received
                    progress(reported, total)
        except BaseException:
            stop()
            raise
        if progress is not None and self.received != reported:
            progress(self.received, total)
        if self.failure is not None:
            if (
                self.acked
                and self.stop_requested is None
                and not isinstance(self.failure, LinkLostError)
            ):
                stop()  # the robot may still be identifying: end it there too
            raise self.failure
        return self.experiment()

    def experiment(self) -> Experiment:
        """The record in rad and %, once complete; `IdentifyError` if the robot's noise is
        not the seed's (its firmware's generator differs from `noise_units`)."""
        m = self.message
        expected = noise_units(m.seed, m.amplitude_units, m.samples)
        wrong = np.flatnonzero(self._noise != expected)
        if wrong.size:
            k = int(wrong[0])
            raise IdentifyError(
                f"the robot's noise is not the seed's: sample {k} has n = {self._noise[k]}, "
                f"noise_units(seed={m.seed}, ...) gives {expected[k]} ({wrong.size} of "
                f"{m.samples} differ): its firmware generates another sequence"
            )
        return Experiment(
            wheel=m.wheel,
            kp_pct_per_rad=m.kp_units / 100,
            # Duty units / 100, the nearest double to each percentage (× 0.01 is not always).
            noise_pct=self._noise / PER_PERCENT,
            error_rad=self._error.astype(np.float64) * SETPOINT_UNIT_RAD,
            input_pct=self._duty / PER_PERCENT,
            rate_hz=float(CONTROL_RATE_HZ),
        )
