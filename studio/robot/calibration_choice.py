"""Which calibration the reviews run on: the connected robot's own, found by its identity."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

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

    def __init__(self, studio: Studio, folder: Path | None) -> None:
        self.studio = studio
        self.folder = folder
        """The calibrations folder; None: none, the reviews stay nominal."""
        self._lock = threading.Lock()
        self._robot: str | None = None
        self._path: Path | None = None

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
            self.studio.use_robot(None if found is None else found.robot())

    def words(self) -> str | None:
        """What the previews run on, in words, while a robot is connected; None without one."""
        robot, path = self._robot, self._path
        if robot is None:
            return None
        if path is not None:
            return f"previews use {robot}'s calibration ({path.name})"
        return (
            f"previews use the nominal model: {robot} has no calibration; identify it with "
            "`ixi-studio identify --port URL` (docs/identification.md)"
        )
