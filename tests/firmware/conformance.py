"""Scenario steps for `Pair`: send frames, run samples, and compare the two sides as they go.

Answers (INFO, ACK, NAK) and an experiment's IDENT_DATA must be byte for byte the same.
Telemetry must be too, except its
duty, where the single-precision loop may differ from the double-precision one by up to
`DUTY_UNITS` (0.01 % each), and its time-stamped measurement (`MEASURED_UNITS`);
`Comparison` counts how many telemetry frames were identical and the largest differences
seen, for the report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from studio.robot.messages import Begin, Heartbeat, Message, Setpoints, Start
from studio.robot.protocol import encode, to_units
from tests.firmware.harness import Pair, split_sent, telemetry_of

DUTY_UNITS = 10
"""0.1 % of duty in telemetry units."""
MEASURED_UNITS = 1
"""The time-stamped estimate, rounded to the wire's 50 µrad: one unit where the two sides'
values straddle a rounding tie (the count itself is always exact)."""


@dataclass
class Comparison:
    """What a scenario saw, both sides."""

    answers: int = 0
    ident_data: int = 0
    telemetry: int = 0
    telemetry_identical: int = 0
    max_duty_units: int = 0
    max_measured_units: int = 0
    problems: list[str] = field(default_factory=list)

    def check_answers(self, what: str, python: bytes, c: bytes) -> None:
        self.answers += 1
        if python != c:
            self.problems.append(f"{what}: python {python.hex()} != c {c.hex()}")

    def check_sent(self, tick: int, python: bytes, c: bytes) -> None:
        """A sample's frames: its IDENT_DATA byte for byte, then its telemetry."""
        (python_data, python_rest), (c_data, c_rest) = split_sent(python), split_sent(c)
        if python_data + python_rest != python or c_data + c_rest != c:
            self.problems.append(f"tick {tick}: IDENT_DATA sent after the telemetry")
        if python_data or c_data:
            self.ident_data += 1
            if python_data != c_data:
                self.problems.append(
                    f"tick {tick}: IDENT_DATA python {python_data.hex()} != c {c_data.hex()}"
                )
        self.check_telemetry(tick, python_rest, c_rest)

    def check_telemetry(self, tick: int, python: bytes, c: bytes) -> None:
        if not python and not c:
            return
        self.telemetry += 1
        if python == c:
            self.telemetry_identical += 1
            return
        if not python or not c:
            self.problems.append(f"tick {tick}: telemetry from one side only")
            return
        p, q = telemetry_of(python), telemetry_of(c)
        duty = int(np.max(np.abs(np.subtract(p.duty, q.duty))))
        measured = int(np.max(np.abs(np.subtract(p.measured, q.measured))))
        self.max_duty_units = max(self.max_duty_units, duty)
        self.max_measured_units = max(self.max_measured_units, measured)
        rest = {"duty": None, "measured": None}
        same = {**vars(p), **rest} == {**vars(q), **rest}
        if not same or duty > DUTY_UNITS or measured > MEASURED_UNITS:
            self.problems.append(f"tick {tick}: telemetry {p} != {q}")


class Scenario:
    """A `Pair` and its `Comparison`, with the host's moves."""

    def __init__(self, pair: Pair) -> None:
        self.pair = pair
        self.seen = Comparison()
        self.heartbeat_every = 0

    def send(self, data: bytes | Message, what: str = "") -> bytes:
        python, c = self.pair.send(data)
        self.seen.check_answers(what or repr(data)[:80], python, c)
        return python

    def run(self, ticks: int) -> None:
        for _ in range(ticks):
            tick = len(self.pair.records)
            if self.heartbeat_every and tick % self.heartbeat_every == 0:
                self.send(Heartbeat())
            python, c = self.pair.tick()
            self.seen.check_sent(tick, python, c)
            record, sample = self.pair.records[-1], self.pair.samples[-1]
            if (record.executed_seq, record.setpoint, int(record.state)) != (
                sample.executed_seq, sample.setpoint, sample.state,
            ):  # fmt: skip
                self.seen.problems.append(f"tick {tick}: executed {record} vs {sample}")

    def load(self, units: npt.NDArray[np.int16], run_id: int = 1, batch: int = 10) -> None:
        """BEGIN and every setpoint, `batch` to a frame."""
        self.send(Begin(run_id, len(units)))
        for i in range(0, len(units), batch):
            rows = units[i : i + batch]
            self.send(Setpoints(run_id, i, tuple(int(v) for v in rows.ravel())))

    def play(self, units: npt.NDArray[np.int16], run_id: int = 1) -> None:
        self.load(units, run_id)
        self.send(Start(run_id))

    def assert_conforms(self) -> None:
        assert not self.seen.problems, "\n".join(self.seen.problems[:8])


def ramp_units(n: int, speed_rad_s: float = 0.6, start: float = 0.0) -> npt.NDArray[np.int16]:
    """Wheel setpoints that speed up smoothly to `speed_rad_s` (alternating signs)."""
    t = np.arange(n) / 500
    angle = start + np.cumsum(speed_rad_s * np.clip(t / 0.3, 0, 1) ** 2) / 500
    return to_units(angle[:, None] * np.array([1, -1, 1, -1, 1, -1]))


def frame_of(message: Message) -> bytes:
    return encode(message)
