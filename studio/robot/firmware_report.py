"""The Python firmware's run counters, and the TELEMETRY frame a tick reports them in."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.geometry import N_WHEELS
from studio.robot.firmware_config import TickRecord
from studio.robot.messages import (
    DUTY_UNIT_PCT,
    NO_SEQUENCE,
    SETPOINT_UNIT_RAD,
    ErrorCode,
    State,
    Telemetry,
)

FloatArray = npt.NDArray[np.float64]


@dataclass
class Run:
    """The current run's queue and counters (mutable: the firmware's RAM)."""

    run_id: int
    total: int
    next_seq: int = 0
    executed_seq: int = NO_SEQUENCE
    underruns: int = 0
    starved: bool = False


def telemetry_of(
    record: TickRecord,
    run: Run,
    state: State,
    error: ErrorCode,
    buffer_level: int,
    crc_errors: int,
    flags: int = 0,
) -> Telemetry:
    """The TELEMETRY of the tick `record`, the firmware in `state` after it; `flags` bit w:
    wheel w runs a feedforward the host installed."""
    step = record.step
    bits = sum(1 << i for i in range(N_WHEELS) if step.saturated[i])
    return Telemetry(
        tick=record.tick & 0xFFFF_FFFF,
        run_id=run.run_id,
        state=int(state),
        error=int(error),
        executed_seq=run.executed_seq,
        next_seq=run.next_seq,
        buffer_level=buffer_level,
        underruns=run.underruns & 0xFFFF,
        crc_errors=crc_errors & 0xFFFF,
        saturated=bits,
        flags=flags,
        measured=_units(step.measured / SETPOINT_UNIT_RAD),
        reference=_units(record.reference_rad / SETPOINT_UNIT_RAD),
        duty=_units(step.duty / DUTY_UNIT_PCT),
    )


def _units(values: FloatArray) -> tuple[int, int, int, int, int, int]:
    a, b, c, d, e, f = (int(v) for v in np.clip(np.rint(values), -32768, 32767))
    return a, b, c, d, e, f
