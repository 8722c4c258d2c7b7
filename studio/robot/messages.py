"""The protocol's messages: their types, error codes, states and byte layouts (docs/protocol.md).

Each message is a frozen dataclass of wire values (integers in wire units) with its type byte
(`TYPE`) and its body's little-endian layout (`LAYOUT`); `studio.robot.protocol` frames them.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import ClassVar

import numpy as np
import numpy.typing as npt

SETPOINT_UNIT_RAD = 50e-6
"""One wire unit of a wheel angle: 50 µrad, a hundredth of the 0.005 rad encoder step, so that
an int16 spans ±1.638 rad, past the wheels' ±π/2."""
DUTY_UNIT_PCT = 0.01
"""One wire unit of a duty: 0.01 % of the PWM period; ±50 % is ±5000."""
NO_SEQUENCE = 0xFFFF_FFFF
"""`Telemetry.executed_seq` before the run has executed any setpoint."""
FIRMWARE_ID_BYTES = 16
"""Bytes of `Info.firmware_id`: ASCII, NUL-padded."""
IDENT_BATCH = 5
"""Samples an IDENT_DATA frame carries: the robot sends one every 5th sample of an experiment."""
MAX_IDENT_SAMPLES = 1 << 24
"""The longest experiment IDENTIFY asks for: 2²⁴ samples (9.3 hours at 500 Hz); a multiple of
`IDENT_BATCH`, so 2²⁴ − 1 in effect."""


class MessageType(IntEnum):
    """The second byte of a frame. Host to robot below 0x40, robot to host from 0x40."""

    HELLO = 0x01
    BEGIN = 0x02
    SETPOINTS = 0x03
    START = 0x04
    STOP = 0x05
    ESTOP = 0x06
    HEARTBEAT = 0x07
    IDENTIFY = 0x08
    FEEDFORWARD = 0x09
    INFO = 0x41
    ACK = 0x42
    NAK = 0x43
    TELEMETRY = 0x44
    IDENT_DATA = 0x45


class ErrorCode(IntEnum):
    """Why the robot refused a frame (NAK) or what stopped a run (telemetry's error byte)."""

    NONE = 0
    CRC = 1
    """The frame's CRC did not match (or COBS could not decode it): nothing of it was used."""
    MALFORMED = 2
    """Unknown type, or a body whose length does not fit the type."""
    VERSION = 3
    """The frame's protocol version is not the robot's."""
    GAP = 4
    """SETPOINTS start after `next_seq`: an earlier frame was lost. Resend from `next_seq`."""
    BUFFER_FULL = 5
    """The setpoints do not fit in the robot's buffer; nothing of the frame was queued."""
    BAD_STATE = 6
    """The command is not allowed in the robot's state (e.g. BEGIN while running)."""
    SETPOINT_RANGE = 7
    """A setpoint lies outside the wheels' range; nothing of the frame was queued."""
    WATCHDOG = 8
    """No valid frame for 100 ms while a run was loading or running: the robot stopped itself."""
    ESTOP = 9
    """An e-stop halted the robot."""
    RUN_ID = 10
    """The frame names another run than the robot's current one."""
    OVERSIZE = 11
    """More bytes than the longest frame before a delimiter (host side only: never NAKed)."""
    PARAMETER = 12
    """A command's parameter is outside its range (IDENTIFY: wheel, flags, gain, amplitude,
    samples, seed; FEEDFORWARD: wheel, flags, a model not finite, unstable or out of the
    fixed-point range)."""


class State(IntEnum):
    """The robot's state, in every telemetry frame."""

    IDLE = 0
    """No run: the wheels hold the last reference."""
    LOADING = 1
    """A run has begun: setpoints are queued, the wheels still hold."""
    RUNNING = 2
    """Executing one queued setpoint every 2 ms."""
    STOPPING = 3
    """Decelerating to rest (≤ 200 ms) after a STOP or the watchdog."""
    HOLDING = 4
    """Stopped by the watchdog or a fault; holding; the error byte says why."""
    ESTOPPED = 5
    """Drive off: the piezos clamp the wheels where they are."""
    IDENTIFYING = 6
    """Running the identification experiment (IDENTIFY): every reference 0, a proportional
    controller on each wheel, noise on one; every sample reported in IDENT_DATA."""


def state_of(value: int) -> State:
    """The `State` of a wire byte; an unknown one reads as HOLDING (stopped, cause unknown)."""
    try:
        return State(value)
    except ValueError:
        return State.HOLDING


def error_of(value: int) -> ErrorCode:
    """The `ErrorCode` of a wire byte; an unknown one reads as MALFORMED."""
    try:
        return ErrorCode(value)
    except ValueError:
        return ErrorCode.MALFORMED


def type_of(value: int) -> MessageType | None:
    """The `MessageType` of a wire byte, None when unknown."""
    try:
        return MessageType(value)
    except ValueError:
        return None


@dataclass(frozen=True)
class Hello:
    """Host → robot: who are you? The robot answers INFO with the same nonce."""

    TYPE: ClassVar[MessageType] = MessageType.HELLO
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<I")
    nonce: int


@dataclass(frozen=True)
class Info:
    """Robot → host: the answer to HELLO. Its layout (and HELLO's) never changes between
    protocol versions, so that each side can always tell the other which version it speaks."""

    TYPE: ClassVar[MessageType] = MessageType.INFO
    LAYOUT: ClassVar[struct.Struct] = struct.Struct(f"<IHHHHH{FIRMWARE_ID_BYTES}s32s")
    nonce: int
    protocol_version: int
    capacity_setpoints: int
    """Setpoints the robot's queue holds."""
    rate_hz: int
    telemetry_divider: int
    setpoint_unit_urad: int
    firmware_id: str
    """ASCII, at most 16 characters."""
    fingerprint: str
    """The robot profile's `Geometry.fingerprint()`, 64 hex digits."""


@dataclass(frozen=True)
class Begin:
    """Host → robot: a new run of `total_setpoints`; the robot empties its queue, next_seq = 0."""

    TYPE: ClassVar[MessageType] = MessageType.BEGIN
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<HI")
    run_id: int
    total_setpoints: int


@dataclass(frozen=True)
class Setpoints:
    """Host → robot: setpoints `first_seq`, `first_seq` + 1, ... of run `run_id`.

    `values` holds count × 6 wheel angles in `SETPOINT_UNIT_RAD`, setpoint by setpoint.
    """

    TYPE: ClassVar[MessageType] = MessageType.SETPOINTS
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<HIB")
    run_id: int
    first_seq: int
    values: tuple[int, ...]

    @property
    def count(self) -> int:
        return len(self.values) // 6

    def array(self) -> npt.NDArray[np.int16]:
        """(count, 6) wire units."""
        return np.array(self.values, dtype=np.int16).reshape(-1, 6)


@dataclass(frozen=True)
class Start:
    """Host → robot: start executing run `run_id` (it must be loading)."""

    TYPE: ClassVar[MessageType] = MessageType.START
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<H")
    run_id: int


@dataclass(frozen=True)
class Stop:
    """Host → robot: decelerate to rest within 200 ms, drop the queue, then idle."""

    TYPE: ClassVar[MessageType] = MessageType.STOP
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True)
class EStop:
    """Host → robot: drive off now; the wheels clamp where they are."""

    TYPE: ClassVar[MessageType] = MessageType.ESTOP
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True)
class Heartbeat:
    """Host → robot: nothing to say, but the host is there (feeds the 100 ms watchdog)."""

    TYPE: ClassVar[MessageType] = MessageType.HEARTBEAT
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<")


@dataclass(frozen=True)
class Identify:
    """Host → robot: run the identification experiment (thesis §6.2, figure 6.3) as run
    `run_id`: every reference 0, u = saturate(kp·e + n) on each wheel, the noise n on `wheel`."""

    TYPE: ClassVar[MessageType] = MessageType.IDENTIFY
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<HBBHHII")
    run_id: int
    wheel: int
    """The wheel the noise is injected on, 0–5."""
    flags: int
    """Reserved, 0."""
    kp_units: int
    """The proportional gain in 0.01 %/rad (1500: the thesis's 15 %/rad), 1 to 65,535."""
    amplitude_units: int
    """The noise's amplitude A in 0.01 % of duty: n is uniform on the integers in [−A, A]."""
    samples: int
    """The experiment's length M in control samples: a multiple of 5 in [5, 2²⁴]."""
    seed: int
    """The noise generator's seed (xorshift32), non-zero."""


FEEDFORWARD_NOMINAL = 0x01
"""`Feedforward.flags` bit 0: restore the nominal feedforward (the rest of the body ignored)."""


@dataclass(frozen=True)
class Feedforward:
    """Host → robot: wheel `wheel` runs this feedforward from now on (until power-off), or the
    nominal one again (`flags` `FEEDFORWARD_NOMINAL`). The continuous F(s) as float32 (the
    Python reference runs it) and its discrete form in the C core's fixed point
    (`studio.robot.fixed_point`, computed on the host from the same float32 values)."""

    TYPE: ClassVar[MessageType] = MessageType.FEEDFORWARD
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BBBB4f4f9i3i3ii3i")
    wheel: int
    flags: int
    """Bit 0 `FEEDFORWARD_NOMINAL`; the others 0."""
    steady_shift: int
    """The steady state's mantissas are of 2^-steady_shift per Q15 unit, 1 … 62."""
    reserved: int
    """0."""
    num: tuple[float, ...]
    """(4,) F(s)'s numerator, descending powers of s, duty % per rad (float32)."""
    den: tuple[float, ...]
    """(4,) its denominator, den[0] ≠ 0: third order."""
    a: tuple[int, ...]
    """(9,) F(z)'s balanced A, row by row, Q30."""
    b: tuple[int, ...]
    """(3,) B mantissas (2^-32), states in the design's LSB per Q15 unit."""
    c: tuple[int, ...]
    """(3,) C mantissas (2^-13), 2^-32 % per state LSB."""
    d: int
    """D mantissa (2^-15), 2^-32 % per Q15 unit."""
    steady: tuple[int, ...]
    """(3,) the state at rest under a unit input, (I − A)⁻¹ B."""


@dataclass(frozen=True)
class Ack:
    """Robot → host: the frame of type `acked_type` was taken."""

    TYPE: ClassVar[MessageType] = MessageType.ACK
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BHIH")
    acked_type: int
    run_id: int
    next_seq: int
    """The next setpoint the robot expects: every one before it is queued or executed."""
    buffer_level: int
    """Setpoints queued, not yet executed."""


@dataclass(frozen=True)
class Nak:
    """Robot → host: a frame was refused (`refused_type` 0 when it could not be read)."""

    TYPE: ClassVar[MessageType] = MessageType.NAK
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<BBHIH")
    refused_type: int
    error: int
    """An `ErrorCode`."""
    run_id: int
    next_seq: int
    buffer_level: int


@dataclass(frozen=True)
class Telemetry:
    """Robot → host, every `TELEMETRY_DIVIDER` control samples: the loop's state at `tick`."""

    TYPE: ClassVar[MessageType] = MessageType.TELEMETRY
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<IHBBIIHHHBB6h6h6h")
    tick: int
    """Control samples since power-up (2 ms each): the robot's clock, "twin time"."""
    run_id: int
    state: int
    """A `State`."""
    error: int
    """An `ErrorCode`: what stopped the last run, NONE while all is well."""
    executed_seq: int
    """The setpoint executed at this tick or last (`NO_SEQUENCE`: none yet)."""
    next_seq: int
    buffer_level: int
    underruns: int
    """Times the queue ran empty while running, this run (mod 65,536)."""
    crc_errors: int
    """Frames the robot dropped for a bad CRC since power-up (mod 65,536)."""
    saturated: int
    """Bit i set: wheel i's duty saturated at this tick."""
    flags: int
    """Bit i set: wheel i runs a feedforward the host installed (FEEDFORWARD), not the nominal."""
    measured: tuple[int, int, int, int, int, int]
    """What the controller saw, wire units (`SETPOINT_UNIT_RAD`)."""
    reference: tuple[int, int, int, int, int, int]
    """The reference the loop ran at this tick: the setpoint, the stop ramp or the hold."""
    duty: tuple[int, int, int, int, int, int]
    """Duty after saturation, `DUTY_UNIT_PCT`."""

    def measured_rad(self) -> npt.NDArray[np.float64]:
        return np.array(self.measured, dtype=np.float64) * SETPOINT_UNIT_RAD

    def reference_rad(self) -> npt.NDArray[np.float64]:
        return np.array(self.reference, dtype=np.float64) * SETPOINT_UNIT_RAD

    def duty_pct(self) -> npt.NDArray[np.float64]:
        return np.array(self.duty, dtype=np.float64) * DUTY_UNIT_PCT


@dataclass(frozen=True)
class IdentData:
    """Robot → host, after every 5th sample of an experiment: samples `first_sample` to
    `first_sample` + 4, each the noise n, and the error e and plant input u of every wheel."""

    TYPE: ClassVar[MessageType] = MessageType.IDENT_DATA
    LAYOUT: ClassVar[struct.Struct] = struct.Struct("<HI")
    SAMPLES: ClassVar[struct.Struct] = struct.Struct(f"<{IDENT_BATCH * 13}h")
    """After the header: per sample n, then e of wheels 0–5, then u of wheels 0–5."""
    run_id: int
    first_sample: int
    """The experiment's sample k of the first of the five (0, 5, 10, ...)."""
    noise: tuple[int, ...]
    """(5,) the injected noise n, `DUTY_UNIT_PCT`."""
    error: tuple[int, ...]
    """(5 × 6) the error e = 0 − count of each wheel, sample by sample, `SETPOINT_UNIT_RAD`."""
    duty: tuple[int, ...]
    """(5 × 6) the plant input u after saturation, sample by sample, `DUTY_UNIT_PCT`."""

    def noise_units(self) -> npt.NDArray[np.int64]:
        """(5,) wire units."""
        return np.array(self.noise, dtype=np.int64)

    def error_units(self) -> npt.NDArray[np.int64]:
        """(5, 6) wire units."""
        return np.array(self.error, dtype=np.int64).reshape(IDENT_BATCH, 6)

    def duty_units(self) -> npt.NDArray[np.int64]:
        """(5, 6) wire units."""
        return np.array(self.duty, dtype=np.int64).reshape(IDENT_BATCH, 6)


Message = (
    Hello | Info | Begin | Setpoints | Start | Stop | EStop | Heartbeat | Identify | Feedforward
    | Ack | Nak | Telemetry | IdentData
)  # fmt: skip
"""Every message of the protocol."""

MESSAGE_CLASSES: dict[int, type[Message]] = {
    int(cls.TYPE): cls
    for cls in (Hello, Info, Begin, Setpoints, Start, Stop, EStop, Heartbeat, Identify,
                Feedforward, Ack, Nak, Telemetry, IdentData)
}  # fmt: skip
"""Each message class by its type byte."""
