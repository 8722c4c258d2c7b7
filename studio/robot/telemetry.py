"""What the robot reports, as the host keeps it: telemetry samples and the link's counters."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from studio.robot.messages import NO_SEQUENCE, ErrorCode, State, Telemetry, error_of, state_of

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class TelemetrySample:
    """One telemetry frame from the robot, in SI units, stamped with the host's clock."""

    received_s: float
    """`time.monotonic()` when it arrived."""
    tick: int
    run_id: int
    state: State
    error: ErrorCode
    executed_seq: int | None
    next_seq: int
    buffer_level: int
    underruns: int
    crc_errors: int
    measured_rad: FloatArray
    """(6,) what the robot's controller measured."""
    reference_rad: FloatArray
    """(6,) what its loop ran towards."""
    duty_pct: FloatArray
    saturated: BoolArray
    own_feedforward: BoolArray = field(default_factory=lambda: np.zeros(6, dtype=np.bool_))
    """(6,) wheel w runs a feedforward the host installed (FEEDFORWARD), not the nominal."""

    @classmethod
    def of(cls, frame: Telemetry, received_s: float) -> TelemetrySample:
        return cls(
            received_s=received_s,
            tick=frame.tick,
            run_id=frame.run_id,
            state=state_of(frame.state),
            error=error_of(frame.error),
            executed_seq=None if frame.executed_seq == NO_SEQUENCE else frame.executed_seq,
            next_seq=frame.next_seq,
            buffer_level=frame.buffer_level,
            underruns=frame.underruns,
            crc_errors=frame.crc_errors,
            measured_rad=frame.measured_rad(),
            reference_rad=frame.reference_rad(),
            duty_pct=frame.duty_pct(),
            saturated=np.array([bool(frame.saturated >> i & 1) for i in range(6)]),
            own_feedforward=np.array([bool(frame.flags >> i & 1) for i in range(6)]),
        )


@dataclass(frozen=True)
class LinkCounters:
    """What went over the wire since `connect`."""

    bytes_out: int
    bytes_in: int
    frames_out: int
    frames_in: int
    bad_frames_in: int
    """Frames from the robot refused for a bad CRC, version or layout."""
