"""The CLI's tests share the robot tests' twins: ``ixi-studio twin`` processes, started once."""

from tests.studio.robot.conftest import twin_factory

__all__ = ["twin_factory"]
