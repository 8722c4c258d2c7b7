"""`build_studio`: the one place that puts a studio together, for `ixi-studio serve` and tests.

It sits beside the core, not in it: it may import `studio.robot`, which the core never does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from engine.control import DEFAULT_PLANT
from engine.geometry import Geometry
from studio.service import Studio

if TYPE_CHECKING:
    from studio.robot.control import RobotControl
    from studio.robot.twin import FirmwareKind

TableStart = Literal["build", "load", "none"]
"""What `build_studio` does about the workspace table: "build" loads it from the user cache or
builds it in the background (a few seconds, once per profile); "load" only loads it from the
cache; "none" leaves it until something asks (`Studio.ensure_table`)."""


@dataclass(frozen=True)
class Built:
    """What `build_studio` put together."""

    studio: Studio
    robot: RobotControl | None
    """The robot control on the link asked for, not started yet; None without one."""
    warning: str | None = None
    """What it settled for that was not asked: the embedded twin on the Python reference
    because the C core cannot run here (the robot's status says it too); None otherwise."""


def build_studio(
    library: Path,
    geometry: Geometry | None = None,
    plant: str = DEFAULT_PLANT,
    *,
    table: TableStart = "build",
    robot: str | None = None,
    firmware: FirmwareKind = "c",
    fallback: bool = False,
    calibrations: Path | None = None,
) -> Built:
    """The studio on the motion folder ``library``, reviewing against ``geometry`` (None: the
    default profile) with the ``plant`` model; its workspace table as ``table`` says; and, when
    ``robot`` names a link ("twin", a serial device, ``socket://host:port``), the robot control
    on it, which the app's lifespan starts and stops. Its embedded twin runs ``firmware``.

    With ``robot`` "twin" and ``firmware`` "c", the C core's library is built (if need be) and
    loaded here first: where it cannot be, `CFirmwareError` says what failed and how to mend it,
    unless ``fallback``, which runs the Python reference instead and says why in `Built.warning`
    and the robot's status. ``calibrations``: the folder where the connected robot's
    calibration is looked up (`studio.robot.calibration_choice`); None: reviews stay nominal."""
    warning = None
    if robot is not None:
        # Only when a robot is wanted: the link brings pyserial and the robot's process.
        from studio.robot.control import TWIN

        if robot == TWIN and firmware == "c":  # before anything starts: it may raise
            firmware, warning = _c_or_fallback(fallback)
    studio = Studio(library, geometry, plant=plant)
    if table != "none":
        studio.ensure_table(build=table == "build")
    if robot is None:
        return Built(studio, None)
    from studio.robot.control import RobotControl
    from studio.robot.twin import TwinConfig

    twin = TwinConfig(firmware_kind=firmware)
    control = RobotControl(
        studio, robot, twin_config=twin, warning=warning, calibrations=calibrations
    )
    return Built(studio, control, warning)


def _c_or_fallback(fallback: bool) -> tuple[FirmwareKind, str | None]:
    """ "c" where the C core's library loads (built first if need be); else "python" and why,
    with ``fallback``, or the `CFirmwareError` without."""
    from studio.robot.cfirmware import CFirmwareError, load_library

    try:
        load_library()
    except CFirmwareError as error:
        if not fallback:
            raise
        return "python", (
            f"the embedded twin runs the Python reference firmware, not the C core: {error}"
        )
    return "c", None
