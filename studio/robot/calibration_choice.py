"""Which calibration the reviews run on: the connected robot's own, found by its identity."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path

from engine.control import RobotModel
from studio.robot.errors import RobotError
from studio.robot.feedforward import installable
from studio.robot_file import (
    Identity,
    RobotFile,
    RobotFileError,
    calibration_path,
    find_calibration,
)
from studio.service import Studio

_log = logging.getLogger(__name__)


class CalibrationChoice:
    """Looks the connected robot up in the calibrations folder once per robot, and sets the
    studio's reviews on its calibration (`Studio.use_robot`), or on the nominal model."""

    def __init__(
        self,
        studio: Studio,
        folder: Path | None,
        install: Callable[[RobotModel], None] | None = None,
    ) -> None:
        """``install``: sends a calibration's feedforwards to the connected robot (None: they
        are not sent, and the reviews run the nominal feedforward the robot runs)."""
        self.studio = studio
        self.folder = folder
        """The calibrations folder; None: none, the reviews stay nominal."""
        self.install = install
        self._lock = threading.Lock()
        self._robot: str | None = None
        self._path: Path | None = None
        self._feedforwards = ""
        """What the robot runs of the calibration's feedforwards, in words."""

    @property
    def path(self) -> Path | None:
        """The calibration file the reviews run on now; None: the nominal model."""
        return self._path

    def robot_connected(self, firmware_id: str | None) -> None:
        """The robot ``firmware_id`` is connected now (None: none is)."""
        with self._lock:
            if firmware_id == self._robot:
                return
            self._robot = firmware_id
            found: RobotFile | None = None
            path = None
            if firmware_id is not None and self.folder is not None:
                identity = Identity(firmware_id=firmware_id, fingerprint=self.studio.fingerprint)
                try:
                    found = find_calibration(self.folder, identity)
                except RobotFileError as error:
                    _log.warning("the calibration of %s cannot be used: %s", firmware_id, error)
                if found is not None:
                    path = calibration_path(self.folder, identity)
            self._path = path
            self._feedforwards = ""
            if found is None:
                self.studio.use_robot(None)
                return
            robot = found.robot()
            # Until the robot runs the calibration's feedforwards, it runs its nominal ones.
            self.studio.use_robot(robot.without_feedforwards())
            if self.install is not None and robot.feedforwards is not None:
                threading.Thread(
                    target=self._install, args=(firmware_id, robot), daemon=True
                ).start()

    def _install(self, firmware_id: str, robot: RobotModel) -> None:
        """Send what the robot can take of ``robot``'s feedforwards; then review on them."""
        ready, refused = installable(robot)
        assert self.install is not None
        try:
            self.install(ready)
        except RobotError as error:
            words = f"its own feedforwards could not be installed: {error}"
            _log.warning("%s: %s", firmware_id, words)
            ready = robot.without_feedforwards()
        else:
            own = sum(w.feedforward is not None for w in ready.wheels)
            words = f"its own feedforward on {own} of 6 wheels" + (
                f" ({'; '.join(refused)})" if refused else ""
            )
        with self._lock:
            if self._robot != firmware_id:
                return  # another robot meanwhile
            self._feedforwards = words
            self.studio.use_robot(ready)

    def words(self) -> str | None:
        """What the previews run on, in words, while a robot is connected; None without one."""
        robot, path = self._robot, self._path
        if robot is None:
            return None
        if path is not None:
            extra = f", {self._feedforwards}" if self._feedforwards else ""
            return f"previews use {robot}'s calibration ({path.name}){extra}"
        return (
            f"previews use the nominal model: {robot} has no calibration; identify it with "
            "`ixi-studio identify --port URL` (docs/identification.md)"
        )
