"""`build_studio`: the studio that `ixi-studio serve` and the tests' fixtures run on."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from engine.geometry import Geometry
from studio import workspace_cache
from studio.robot.cfirmware import CFirmwareError, library
from studio.robot.control import RobotControl
from studio.wiring import build_studio
from tests.studio.robot.conftest import available_firmware


def test_it_builds_the_studio_on_the_library_with_its_profile_and_plant(
    tmp_path: Path,
) -> None:
    geometry = Geometry.default()
    built = build_studio(tmp_path / "library", geometry, plant="identified", table="none")
    assert built.studio.store.folder == tmp_path / "library" and built.robot is None
    assert built.studio.geometry is geometry and built.studio.plant == "identified"
    assert built.studio.table_state()[0] == "absent"


def test_load_takes_the_table_from_the_cache_and_never_builds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(workspace_cache.CACHE_ENV, str(tmp_path / "cache"))
    built = build_studio(tmp_path / "library", table="load")
    assert built.studio.table_state() == ("absent", 0.0, "")


def test_a_robot_link_gets_a_robot_control_that_is_not_started(tmp_path: Path) -> None:
    built = build_studio(tmp_path / "library", table="none", robot="loop://")
    assert isinstance(built.robot, RobotControl)
    assert built.robot.studio is built.studio and built.robot.initial_url == "loop://"


def test_the_embedded_twin_runs_the_c_core_by_default(tmp_path: Path) -> None:
    available_firmware("c")
    built = build_studio(tmp_path / "library", table="none", robot="twin")
    assert built.robot is not None and built.robot.twin_config is not None
    assert built.robot.twin_config.firmware_kind == "c" and built.warning is None


def test_the_python_reference_needs_no_c_library(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(library.ENVIRONMENT, str(tmp_path / "missing.so"))
    built = build_studio(tmp_path / "library", table="none", robot="twin", firmware="python")
    assert built.robot is not None and built.robot.twin_config is not None
    assert built.robot.twin_config.firmware_kind == "python" and built.warning is None


def test_a_c_core_that_cannot_load_is_an_error_or_with_fallback_the_reference(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    missing = tmp_path / "missing.so"
    monkeypatch.setenv(library.ENVIRONMENT, str(missing))
    reason = rf"\$IXI_FIRMWARE_LIB = {re.escape(str(missing))}: no such file: point it at a built"
    with pytest.raises(CFirmwareError, match=f"^{reason}"):
        build_studio(tmp_path / "library", table="none", robot="twin")
    built = build_studio(tmp_path / "library", table="none", robot="twin", fallback=True)
    assert built.robot is not None and built.robot.twin_config is not None
    assert built.robot.twin_config.firmware_kind == "python"
    assert built.warning is not None
    assert re.match(f"the embedded twin runs the Python reference firmware, not the C core: "
                    f"{reason}", built.warning)  # fmt: skip
    summary = built.robot.summary()  # not started: the warning shows all the same
    assert summary["warning"] == built.warning and summary["twin_firmware"] is None


def test_another_link_checks_no_c_core_until_the_twin_is_connected(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(library.ENVIRONMENT, str(tmp_path / "missing.so"))
    built = build_studio(tmp_path / "library", table="none", robot="loop://")
    assert built.robot is not None and built.robot.twin_config is not None
    assert built.robot.twin_config.firmware_kind == "c" and built.warning is None
