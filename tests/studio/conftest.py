"""Fixtures shared by the studio's tests."""

from __future__ import annotations

import functools

import pytest

from studio.robot import control as robot_control
from studio.robot.firmware import FirmwareConfig
from studio.robot.twin import Twin, TwinConfig
from tests.studio.patience import PATIENT_WATCHDOG_TICKS


@pytest.fixture
def patient_twin(monkeypatch: pytest.MonkeyPatch) -> None:
    """`RobotControl`'s embedded twin (``"twin"``) with a patient watchdog, for the tests that
    are not about the watchdog: a process starved past 100 ms by a loaded machine would
    otherwise make it stop and hold mid-motion. (`RobotControl` takes no twin configuration,
    so this replaces the class it builds the twin from.)"""
    config = TwinConfig(firmware=FirmwareConfig(watchdog_ticks=PATIENT_WATCHDOG_TICKS))
    monkeypatch.setattr(robot_control, "Twin", functools.partial(Twin, config=config))
