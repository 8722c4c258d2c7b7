"""FEEDFORWARD on both firmwares: the same ACK and NAK byte for byte, every refusal, and a run
on an installed feedforward whose telemetry conforms within the single-precision tolerance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from engine import Geometry
from engine.control import FeedforwardModel, plant
from studio.robot.cfirmware.binding import Library
from studio.robot.feedforward import feedforward_message
from studio.robot.firmware import FirmwareConfig
from studio.robot.messages import Begin, ErrorCode, EStop, Feedforward, Nak, Stop
from studio.robot.protocol import decode_frame, to_units
from tests.firmware.conformance import Scenario, ramp_units
from tests.firmware.harness import Pair, telemetry_of

START_ANGLES = (0.0013, -0.0121, 0.2004, -0.31, 0.0, 0.0775)


def refit(name: str = "integrating", pole_scale: float = 0.8) -> FeedforwardModel:
    """A wheel's exact feedforward: the inverse of the plant with its resonance moved."""
    inverse = plant(name, pole_scale=pole_scale).inverse
    return FeedforwardModel(tuple(np.ravel(inverse.num)), tuple(np.ravel(inverse.den)))


def _scenario(library: Library, geometry: Geometry, name: str = "integrating") -> Scenario:
    config = FirmwareConfig(plant=name, watchdog_ticks=10_000)
    return Scenario(Pair(library, geometry, config, START_ANGLES))


def _nak_code(answer: bytes) -> int | None:
    message = decode_frame(answer[:-1]).message
    return message.error if isinstance(message, Nak) else None


def _flags(s: Scenario) -> int:
    s.run(5)
    python, _ = s.pair.tick()
    return telemetry_of(python).flags if python else _flags(s)


def test_every_refusal_and_the_flags_alike(library: Library, geometry: Geometry) -> None:
    s = _scenario(library, geometry)
    good = feedforward_message(2, refit(), "integrating")
    bad = {
        "wheel 6": dataclasses.replace(good, wheel=6),
        "flags 2": dataclasses.replace(good, flags=2),
        "reserved": dataclasses.replace(good, reserved=1),
        "NaN": dataclasses.replace(good, num=(math.nan, *good.num[1:])),
        "infinite den": dataclasses.replace(good, den=(*good.den[:3], math.inf)),
        "den[0] = 0": dataclasses.replace(good, den=(0.0, *good.den[1:])),
        "a pole at +": dataclasses.replace(good, den=(1.0, -31.0, 7941.0, 62910.0)),
        "a1 a2 < a0 a3": dataclasses.replace(good, den=(1.0, 1.0, 1.0, 2.0)),
        "no zero at 0": dataclasses.replace(good, num=(*good.num[:3], 1.0)),
        "shift 0": dataclasses.replace(good, steady_shift=0),
        "shift 63": dataclasses.replace(good, steady_shift=63),
        "A past 2^30": dataclasses.replace(good, a=(2**30, *good.a[1:])),
        "d past -2^30": dataclasses.replace(good, d=-(2**30)),
    }
    for what, message in bad.items():
        assert _nak_code(s.send(message, what)) == ErrorCode.PARAMETER, what
    assert _flags(s) == 0
    assert _nak_code(s.send(good)) is None
    assert _flags(s) == 0b100
    units = ramp_units(200) + to_units(np.array(START_ANGLES))
    s.load(units, run_id=3)
    assert _nak_code(s.send(good, "loading")) == ErrorCode.BAD_STATE
    s.send(feedforward_message(2, None, "integrating"), "nominal, loading")
    s.send(Stop())
    s.play(units, run_id=4)
    s.run(40)
    assert _nak_code(s.send(good, "running")) == ErrorCode.BAD_STATE
    s.send(Stop())
    s.run(2)
    assert _nak_code(s.send(good, "stopping")) == ErrorCode.BAD_STATE
    s.run(60)
    s.send(feedforward_message(2, None, "integrating"), "nominal, idle")
    assert _flags(s) == 0
    s.send(EStop())
    s.send(feedforward_message(5, refit(pole_scale=1.2), "integrating"), "e-stopped")
    assert _flags(s) == 0b100000
    s.send(Begin(9, 10))
    s.run(20)
    s.assert_conforms()
    assert s.seen.answers >= 24


def test_a_run_on_installed_feedforwards_conforms(library: Library, geometry: Geometry) -> None:
    for name in ("integrating", "identified"):
        s = _scenario(library, geometry, name)
        for wheel, scale in enumerate((0.8, 1.25, 0.9)):
            message = feedforward_message(wheel, refit(name, scale), name)
            assert isinstance(message, Feedforward) and _nak_code(s.send(message)) is None
        s.run(7)
        units = ramp_units(400) + to_units(np.array(START_ANGLES))
        s.play(units)
        s.run(440)
        s.assert_conforms()
        assert s.seen.max_duty_units <= 10
        python, _ = s.pair.tick()
        assert not python or telemetry_of(python).flags == 0b111
