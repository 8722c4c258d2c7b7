"""The robot routes' answers as models: what `RobotStatus.to_json` gives, documented in OpenAPI."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

RobotStateName = Literal[
    "idle", "loading", "running", "stopping", "holding", "estopped", "unknown", "disconnected"
]
"""The robot's state by its fresh telemetry (`studio.robot.messages.State`, lower case);
"unknown" when connected but not heard from in 0.5 s; "disconnected" when not connected."""


class RunSummary(BaseModel):
    """The latest run, done or not."""

    motion: str
    phase: Literal["begin", "loading", "running", "stopping", "done"]
    progress: float = Field(description="Executed share of the run, 0 to 1.")
    outcome: Literal["completed", "stopped", "estopped", "link-lost", "fault"] | None = Field(
        description="How it ended; null while it plays."
    )
    error: str | None = Field(description="Why it did not complete, in the robot's words.")
    sent: int = Field(description="Distinct setpoints sent.")
    executed: int = Field(description="Setpoints the robot executed.")
    total: int = Field(description="Setpoints of the run, the approach's included.")
    approach_setpoints: int = Field(description="Setpoints of the approach from the rest pose.")
    retransmits: int
    underruns: int = Field(description="Ticks the robot ran with an empty queue.")


class RobotSummary(BaseModel):
    """The robot as the service sees it: connection, state, the run, the latest telemetry."""

    connected: bool
    url: str | None = Field(description='What was connected to: "twin", or the port\'s URL.')
    port: str | None = Field(description="The link's pyserial URL.")
    firmware: str | None = Field(description="The robot's firmware id, while connected.")
    twin_firmware: Literal["c", "python"] | None = Field(
        description='The firmware the embedded twin runs while connected to it: "c" (the C core '
        'of firmware/, the default) or "python" (the reference); null on any other link.'
    )
    state: RobotStateName
    warning: str | None = Field(
        description="What the service settled for that was not asked: the twin on the Python "
        "reference because the C core cannot be built or loaded here; null otherwise."
    )
    error: str | None = Field(description="Why the link was lost or could not be made.")
    motion: str | None = Field(description="The motion playing now; null when none plays.")
    run: RunSummary | None
    buffer_ms: float | None = Field(description="Setpoints queued in the robot, as time.")
    measured_rad: list[float] | None = Field(description="The six measured wheel angles, rad.")
    duty_pct: list[float] | None = Field(description="The six PWM duties, % of the period.")
    saturated: list[bool] | None = Field(description="Which wheels' duty is at its limit.")


class Port(BaseModel):
    """A serial port this machine lists."""

    device: str
    description: str
    hwid: str
