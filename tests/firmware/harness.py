"""The Python reference firmware and the C core side by side, fed the same bytes.

`Pair` drives `studio.robot.firmware.Firmware` the way `studio.robot.twin.Twin` does (frames
split off the byte stream, each `receive`d, then `step` once a sample, telemetry sent after
the step) and the C core through its host ABI. Both see the same wheels: the reference's,
moved by its duties, whose encoders (counts and capture times) the C core reads, so that every
difference is one of the two firmwares' rules or arithmetic, never of two plants drifting apart
(two closed loops part for good where a wheel crosses an edge within their arithmetic's
difference: tests/firmware/test_loop.py checks the C core's own closed loop that way). Each
call returns both sides' bytes, for the tests to compare.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from engine import Geometry
from studio.robot.cfirmware import core
from studio.robot.cfirmware.binding import (
    CFirmware,
    Encoders,
    FirmwareSettings,
    Library,
    Status,
    encoders,
)
from studio.robot.cfirmware.plant import WheelPlant, event_ticks
from studio.robot.firmware import Firmware, FirmwareConfig, TickRecord
from studio.robot.messages import IdentData, Message, Telemetry
from studio.robot.protocol import FrameDecoder, decode_frame, encode

FloatArray = npt.NDArray[np.float64]
TICKS_PER_SAMPLE = core.TICKS_PER_SAMPLE


def settings_of(geometry: Geometry, config: FirmwareConfig) -> FirmwareSettings:
    """The C build of a `FirmwareConfig` (as the twin's `CoreFirmware` builds it)."""
    return core.settings_of(geometry.fingerprint(), geometry.wheel_limits, config)


@dataclass
class CSample:
    """What the C side did at one sample."""

    angles: FloatArray
    """The true angles at the sample (before the plant advanced)."""
    duty: FloatArray
    reference_rad: FloatArray
    measured_rad: FloatArray
    state: int
    executed_seq: int | None
    setpoint: tuple[int, ...] | None


@dataclass
class CSide:
    """The C core and the plant its duties move."""

    firmware: CFirmware
    plant: WheelPlant
    k: int = 0
    first: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(6, dtype=np.int64))
    last: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(6, dtype=np.int64))
    drive_offs: int = 0

    def encoders_now(self) -> Encoders:
        now = self.k * TICKS_PER_SAMPLE
        return encoders(self.plant.counts, self.first, self.last, now)

    def after_tick(self, status: Status, wheels: FloatArray | None = None) -> CSample:
        """Record the sample and move the plant by its duty (or clamp it: drive off); given
        `wheels`, put the plant there instead (the wheels another firmware moved)."""
        angles = self.plant.theta.copy()
        duty = np.array(status.duty_pct[:], dtype=np.float64)
        if status.drive_offs != self.drive_offs:
            # The drive went off (an e-stop): the piezos clamp the wheels, at rest.
            self.drive_offs = status.drive_offs
            self.plant.rest()
        if wheels is not None:
            self.plant.theta = np.array(wheels, dtype=np.float64)
        elif status.drive_enabled:
            self.plant.advance(duty)
        self.first, self.last = event_ticks(angles, self.plant.theta, self.k, TICKS_PER_SAMPLE)
        self.k += 1
        return CSample(
            angles=angles,
            duty=duty,
            reference_rad=np.array(status.reference_q15[:], dtype=np.float64) / 32768 * 50e-6,
            measured_rad=np.array(status.measured_steps[:], dtype=np.float64) * 0.005,
            state=status.last_state,
            executed_seq=status.last_executed_seq if status.last_executed else None,
            setpoint=tuple(status.last_setpoint[:]) if status.last_executed else None,
        )


class Pair:
    """The reference and the C core with the same configuration, wheels and inputs."""

    def __init__(
        self,
        library: Library,
        geometry: Geometry,
        config: FirmwareConfig | None = None,
        initial_angles: object = None,
    ) -> None:
        self.config = config or FirmwareConfig()
        angles = np.zeros(6) if initial_angles is None else np.array(initial_angles, float)
        self.reference = Firmware(geometry.fingerprint(), geometry.wheel_limits, angles,
                                  self.config)  # fmt: skip
        self.decoder = FrameDecoder()
        plant = WheelPlant(self.config.plant, angles)
        self.c = CSide(CFirmware(library, settings_of(geometry, self.config), plant.counts), plant)
        self.records: list[TickRecord] = []
        self.samples: list[CSample] = []

    def send(self, data: bytes | Message) -> tuple[bytes, bytes]:
        """Bytes (or a message's frame) off the wire: the answers of each side."""
        raw = encode(data) if not isinstance(data, bytes | bytearray) else bytes(data)
        answers: list[Message] = []
        for chunk in self.decoder.split(raw):
            answers += self.reference.receive(decode_frame(chunk))
        self.c.firmware.receive(raw)
        return b"".join(encode(a) for a in answers), self.c.firmware.take()

    def tick(self) -> tuple[bytes, bytes]:
        """One sample on each side: what each sends (an experiment's IDENT_DATA, then the
        telemetry, either or both or nothing)."""
        record, telemetry = self.reference.step()
        self.records.append(record)
        self.c.firmware.tick(self.c.encoders_now())
        status = self.c.firmware.status()
        self.samples.append(self.c.after_tick(status, wheels=self.reference.angles_rad))
        sent = [m for m in (self.reference.ident_data, telemetry) if m is not None]
        return b"".join(encode(m) for m in sent), self.c.firmware.take()


def telemetry_of(frame: bytes) -> Telemetry:
    item = decode_frame(frame[:-1])
    assert isinstance(item.message, Telemetry), item
    return item.message


def split_sent(sent: bytes) -> tuple[bytes, bytes]:
    """What a sample sent: its IDENT_DATA frames, and the rest (its TELEMETRY, or nothing)."""
    frames = [f + b"\0" for f in sent.split(b"\0")[:-1]]
    data = [f for f in frames if isinstance(decode_frame(f[:-1]).message, IdentData)]
    return b"".join(data), b"".join(f for f in frames if f not in data)
