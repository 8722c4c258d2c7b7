"""The identification experiment in the C core (firmware/core/identify.c) and the Python
reference (studio/robot/firmware_identify.py), side by side on the same wheels: every IDENTIFY
answer and every IDENT_DATA byte for byte, and the data what docs/protocol.md's integers say."""

from __future__ import annotations

import numpy as np
import pytest

from engine import Geometry
from engine.identification.noise import noise_units
from studio.robot.cfirmware.binding import Library
from studio.robot.firmware import FirmwareConfig
from studio.robot.messages import (
    Ack,
    Begin,
    ErrorCode,
    EStop,
    IdentData,
    Identify,
    MessageType,
    Nak,
    State,
    Stop,
)
from studio.robot.protocol import FrameDecoder
from tests.firmware.conformance import Scenario
from tests.firmware.harness import Pair

START_ANGLES = (0.0013, -0.0121, 0.2004, -0.31, 0.0, 0.0775)
"""Off the encoder grid, both signs: every wheel's controller has an error to answer."""
IDENTIFY = int(MessageType.IDENTIFY)


def _scenario(library: Library, geometry: Geometry, **config: object) -> Scenario:
    s = Scenario(Pair(library, geometry, FirmwareConfig(**config), START_ANGLES))  # type: ignore[arg-type]
    s.heartbeat_every = 20
    return s


def _answer(frame: bytes) -> Ack | Nak:
    (item,) = FrameDecoder().feed(frame)
    assert isinstance(item.message, Ack | Nak), item
    return item.message


def _state(s: Scenario) -> State:
    return s.pair.reference.state


def _sent(s: Scenario, ticks: int) -> list[IdentData]:
    """Run `ticks` samples; the IDENT_DATA the Python side sent (the C side's is compared
    with it as they go)."""
    out: list[IdentData] = []
    for _ in range(ticks):
        s.run(1)
        data = s.pair.reference.ident_data
        if data is not None:
            out.append(data)
    return out


def test_every_identify_refusal_and_the_resend(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    s.run(2)
    bad = [
        Identify(5, 6, 0, 1500, 1000, 40, 1),  # wheel 6
        Identify(5, 0, 1, 1500, 1000, 40, 1),  # flags
        Identify(5, 0, 0, 0, 1000, 40, 1),  # kp 0
        Identify(5, 0, 0, 1500, 5001, 40, 1),  # amplitude past 50 %
        Identify(5, 0, 0, 1500, 1000, 0, 1),  # no samples
        Identify(5, 0, 0, 1500, 1000, 42, 1),  # not a multiple of 5
        Identify(5, 0, 0, 1500, 1000, (1 << 24) + 5, 1),  # past 2^24
        Identify(5, 0, 0, 1500, 1000, 40, 0),  # seed 0
    ]
    for message in bad:
        assert _answer(s.send(message)) == Nak(IDENTIFY, ErrorCode.PARAMETER, 0, 0, 0), message
    # The longest (2^24 is not a multiple of 5: 2^24 - 1 is), A at its largest, kp too.
    good = Identify(5, 2, 0, 0xFFFF, 5000, (1 << 24) - 1, 77)
    assert _answer(s.send(good)) == Ack(IDENTIFY, 5, 0, 0)
    assert _answer(s.send(good)) == Ack(IDENTIFY, 5, 0, 0)  # resent: only acknowledged
    another = Identify(6, 2, 0, 1500, 5000, 40, 77)
    assert _answer(s.send(another)) == Nak(IDENTIFY, ErrorCode.BAD_STATE, 5, 0, 0)
    assert _answer(s.send(Begin(9, 10))) == Nak(0x02, ErrorCode.BAD_STATE, 5, 0, 0)
    s.run(12)
    s.send(Stop())
    s.send(Begin(9, 10))
    assert _answer(s.send(another)) == Nak(IDENTIFY, ErrorCode.BAD_STATE, 9, 0, 0)  # loading
    s.run(3)
    s.assert_conforms()


@pytest.mark.parametrize(
    ("plant", "timestamping"),
    [("integrating", False), ("integrating", True), ("identified", False)],
)
def test_an_experiment_sends_every_sample_as_the_integers_say(
    library: Library, geometry: Geometry, plant: str, timestamping: bool
) -> None:
    s = _scenario(library, geometry, plant=plant, timestamping=timestamping)
    s.run(3)
    samples, kp, amplitude, seed = 400, 1500, 1500, 2024
    s.send(Identify(11, 3, 0, kp, amplitude, samples, seed))
    start = len(s.pair.records)
    data = _sent(s, samples + 30)
    s.assert_conforms()
    assert s.seen.ident_data == samples // 5 and len(data) == samples // 5
    assert [d.first_sample for d in data] == list(range(0, samples, 5))
    noise = np.concatenate([d.noise_units() for d in data])
    error = np.concatenate([d.error_units() for d in data])
    duty = np.concatenate([d.duty_units() for d in data])
    assert np.array_equal(noise, noise_units(seed, amplitude, samples))
    # e from the wheels' true angles at each sample (their encoder counts), u from e and n.
    angles = np.array([r.step.angles for r in s.pair.records[start : start + samples]])
    counts = np.floor(angles / 0.005 + 0.5).astype(np.int64)
    assert np.array_equal(error, -100 * counts)
    command = np.sign(error) * ((np.abs(kp * error) + 10_000) // 20_000)
    command[:, 3] += noise
    assert np.array_equal(duty, np.clip(command, -5000, 5000))
    states = [int(r.state) for r in s.pair.records[start:]]
    assert states[:samples] == [State.IDENTIFYING] * samples
    assert set(states[samples:]) == {State.IDLE}
    # After it the loops hold where the experiment left the wheels, within a count.
    left = s.pair.records[start + samples].step.angles
    assert np.all(np.abs(s.pair.reference.angles_rad - left) <= 0.005)


def test_a_saturating_experiment_stopped_early_holds(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    s.send(Identify(7, 3, 0, 65535, 5000, 1000, 0xFFFF_FFFF))
    _sent(s, 40)
    assert any(r.step.saturated.any() for r in s.pair.records)
    assert _answer(s.send(Stop())) == Ack(int(MessageType.STOP), 7, 0, 0)
    assert s.pair.reference.state == State.IDLE
    assert _sent(s, 60) == []
    s.assert_conforms()


def test_an_estop_ends_it_and_another_starts_from_the_clamp(
    library: Library, geometry: Geometry
) -> None:
    s = _scenario(library, geometry, timestamping=True)
    s.send(Identify(8, 4, 0, 1500, 2500, 100, 12345))
    _sent(s, 9)
    s.send(EStop())
    assert _state(s) == State.ESTOPPED and _sent(s, 6) == []
    assert _answer(s.send(Identify(9, 5, 0, 800, 3000, 50, 4242))) == Ack(IDENTIFY, 9, 0, 0)
    assert len(_sent(s, 60)) == 10
    s.assert_conforms()
    assert _state(s) == State.IDLE


def test_a_late_resend_neither_runs_it_again_nor_clears_an_estop(
    library: Library, geometry: Geometry
) -> None:
    s = _scenario(library, geometry)
    first = Identify(4, 1, 0, 1500, 1000, 20, 5)
    s.send(first)
    assert len(_sent(s, 30)) == 4 and _state(s) == State.IDLE
    assert _answer(s.send(first)) == Ack(IDENTIFY, 4, 0, 0)  # ended: only acknowledged
    assert _sent(s, 10) == [] and _state(s) == State.IDLE
    second = Identify(5, 1, 0, 1500, 1000, 20, 5)
    s.send(second)
    s.send(EStop())
    assert _answer(s.send(second)) == Ack(IDENTIFY, 5, 0, 0)
    assert _sent(s, 10) == [] and _state(s) == State.ESTOPPED
    s.assert_conforms()


def test_the_watchdog_ends_it_holding(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    s.send(Identify(9, 5, 0, 800, 3000, 1000, 4242))
    s.heartbeat_every = 0  # the host goes quiet
    data = _sent(s, 80)
    s.assert_conforms()
    assert s.pair.reference.state == State.HOLDING
    assert s.pair.reference.error == ErrorCode.WATCHDOG
    assert len(data) == 10  # 50 samples, then HOLDING
