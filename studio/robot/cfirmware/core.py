"""The C firmware core with the wheels its duties move, behind the Python `Firmware`'s interface."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from cobs import cobs

from engine.control import DEFAULT_GAIN_SPREAD, ENCODER_STEP_RAD, LoopStep
from engine.geometry import N_WHEELS
from studio.robot.cfirmware.binding import (
    CFirmware,
    CFirmwareError,
    FirmwareSettings,
    Library,
    Status,
    encoders,
)
from studio.robot.cfirmware.library import load_library
from studio.robot.cfirmware.plant import WheelPlant, event_ticks
from studio.robot.firmware_config import CAPTURE_TICKS_PER_SAMPLE, FirmwareConfig, TickRecord
from studio.robot.messages import (
    SETPOINT_UNIT_RAD,
    ErrorCode,
    IdentData,
    Message,
    State,
    Telemetry,
)
from studio.robot.protocol import DELIMITER, Received, decode_frame

FloatArray = npt.NDArray[np.float64]

TICKS_PER_SAMPLE = CAPTURE_TICKS_PER_SAMPLE
"""The simulated capture timer's ticks in a 2 ms sample (the LPC1768's 24 MHz clock)."""
Q15_RAD = SETPOINT_UNIT_RAD / 32768
"""One unit of the core's references (1/32768 of the wire's 50 µrad)."""


def settings_of(
    fingerprint: str, wheel_limits_rad: tuple[float, float], config: FirmwareConfig
) -> FirmwareSettings:
    """The C build of a `FirmwareConfig` (`gain_spread` is the plant's, not the firmware's)."""
    return FirmwareSettings(
        fingerprint=fingerprint,
        wheel_limits_rad=wheel_limits_rad,
        capacity=config.capacity_setpoints,
        watchdog_ticks=config.watchdog_ticks,
        timestamping=config.timestamping,
        plant=config.plant,
        firmware_id=config.firmware_id,
        timer_ticks_per_sample=TICKS_PER_SAMPLE,
    )


def wire_frame(item: Received) -> bytes:
    """The encoded frame, with its delimiter, that `item` was decoded from.

    For every frame a host's encoder wrote these are its bytes on the wire (COBS is canonical);
    for a damaged one, bytes the C decoder gives the verdict of the original (the decoders
    agree on every frame, tests/firmware/test_frames.py). A run the splitter dropped as too
    long reaches the core as a run too long again."""
    if item.error == ErrorCode.OVERSIZE:
        return b"\xff" * len(item.payload) + DELIMITER
    if item.message is None and item.detail.startswith("COBS"):
        return item.payload + DELIMITER  # not COBS: `payload` holds the raw bytes
    return bytes(cobs.encode(item.payload)) + DELIMITER


class CoreFirmware:
    """The C core (firmware/, through its host library) in place of `Firmware`.

    The same calls as the Python reference: `receive(item)` hands the core the frame's bytes
    and returns what it answers; `step()` runs one sample: the encoders of a `WheelPlant`
    (counts and the capture times of their edges) in, the core's duties out, which move the
    wheels to the next sample; while the drive is off (an e-stop) the wheels clamp at rest."""

    def __init__(
        self,
        fingerprint: str,
        wheel_limits_rad: tuple[float, float],
        initial_angles_rad: object,
        config: FirmwareConfig | None = None,
        library: Library | None = None,
    ) -> None:
        self.config = config or FirmwareConfig()
        self.fingerprint = fingerprint
        angles = np.array(initial_angles_rad, dtype=np.float64).reshape(N_WHEELS)
        spread = self.config.gain_spread or DEFAULT_GAIN_SPREAD
        self.plant = WheelPlant(
            self.config.plant,
            angles,
            spread,
            pole_scale=self.config.pole_scale,
            dead_band_pct=self.config.dead_band_pct,
        )
        settings = settings_of(fingerprint, wheel_limits_rad, self.config)
        self.core = CFirmware(library or load_library(), settings, self.plant.counts)
        self._k = 0
        self._first = self._last_edge = np.zeros(N_WHEELS, dtype=np.int64)
        self._drive_offs = 0
        self._last: TickRecord | None = None
        self._data: IdentData | None = None

    def receive(self, item: Received) -> list[Message]:
        """Hand the core one frame taken off the wire; returns the answers to send."""
        self.core.receive(wire_frame(item))
        return [_message(frame) for frame in _frames(self.core.take())]

    def step(self) -> tuple[TickRecord, Telemetry | None]:
        """Run one control sample; the telemetry frame when this tick sends one."""
        angles = self.plant.theta.copy()
        now = self._k * TICKS_PER_SAMPLE
        self.core.tick(encoders(self.plant.counts, self._first, self._last_edge, now))
        status = self.core.status()
        duty = np.array(status.duty_pct[:], dtype=np.float64)
        if status.drive_offs != self._drive_offs:
            # The drive went off (an e-stop): the piezos clamp the wheels, at rest.
            self._drive_offs = status.drive_offs
            self.plant.rest()
        if status.drive_enabled:
            self.plant.advance(duty)
        self._first, self._last_edge = event_ticks(
            angles, self.plant.theta, self._k, TICKS_PER_SAMPLE
        )
        record = _record(self._k, status, angles, duty)
        self._last = record
        self._k += 1
        sent = [_message(frame) for frame in _frames(self.core.take())]
        data = [m for m in sent if isinstance(m, IdentData)]
        telemetry = [m for m in sent if isinstance(m, Telemetry)]
        if sent != [*data[:1], *telemetry[:1]]:
            raise CFirmwareError(
                f"the C firmware sent {sent} in one sample: an IDENT_DATA and a TELEMETRY at most"
            )
        self._data = data[0] if data else None
        return record, telemetry[0] if telemetry else None

    # --- what the twin reads ----------------------------------------------------------------

    @property
    def status(self) -> Status:
        """The core's status now (`ixi_host_status`)."""
        return self.core.status()

    @property
    def tick(self) -> int:
        """Control samples run since power-up: the robot's clock."""
        return self._k

    @property
    def state(self) -> State:
        return State(self.status.state)

    @property
    def error(self) -> ErrorCode:
        return ErrorCode(self.status.error)

    @property
    def crc_errors(self) -> int:
        return int(self.status.crc_errors)

    @property
    def run_id(self) -> int:
        return int(self.status.run_id)

    @property
    def buffer_level(self) -> int:
        return int(self.status.buffer_level)

    @property
    def angles_rad(self) -> FloatArray:
        """(6,) the true wheel angles now."""
        return self.plant.theta.copy()

    @property
    def ident_data(self) -> IdentData | None:
        """The IDENT_DATA the latest sample sent (before its telemetry), or None."""
        return self._data

    @property
    def last(self) -> TickRecord | None:
        """The latest tick's record."""
        return self._last


def _record(tick: int, status: Status, angles: FloatArray, duty: FloatArray) -> TickRecord:
    """The `TickRecord` of sample `tick`, which the core just ran, its wheels at `angles`."""
    executed = bool(status.last_executed)
    saturated = np.array([bool(status.saturated >> w & 1) for w in range(N_WHEELS)])
    return TickRecord(
        tick=tick,
        state=State(status.last_state),
        run_id=int(status.run_id),
        executed_seq=int(status.last_executed_seq) if executed else None,
        setpoint=tuple(int(v) for v in status.last_setpoint) if executed else None,
        reference_rad=np.array(status.reference_q15[:], dtype=np.float64) * Q15_RAD,
        step=LoopStep(
            angles=angles,
            measured=np.array(status.measured_steps[:], dtype=np.float64) * ENCODER_STEP_RAD,
            duty=duty,
            saturated=saturated,
        ),
    )


def _frames(sent: bytes) -> list[bytes]:
    """The encoded frames (delimiters removed) in what the core sent."""
    return sent.split(DELIMITER)[:-1]


def _message(frame: bytes) -> Message:
    item = decode_frame(frame)
    if item.message is None:
        raise CFirmwareError(f"the C firmware sent a frame the protocol refuses: {item.detail}")
    return item.message
