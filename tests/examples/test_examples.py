"""The scripts of examples/: each one's `main` runs in this process, and what it prints is
checked (a real check, not only that it ran)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def load(name: str) -> ModuleType:
    """examples/NAME.py as a module (not as __main__: its `main` is called by the test)."""
    spec = importlib.util.spec_from_file_location(f"examples_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(name: str, capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    """The exit status of examples/NAME.py's `main(argv)` and what it printed."""
    status = load(name).main(list(argv))
    return status, capsys.readouterr().out


def number(pattern: str, text: str) -> float:
    """The number that ``pattern``'s one group matches in ``text`` (thousands commas allowed)."""
    found = re.search(pattern, text)
    assert found is not None, f"{pattern!r} not in:\n{text}"
    return float(found.group(1).replace(",", ""))


def test_every_example_is_tested_and_listed() -> None:
    scripts = {path.stem for path in EXAMPLES.glob("*.py")}
    tested = {name.removeprefix("test_") for name in globals() if name.startswith("test_")}
    assert scripts <= tested
    readme = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    for script in scripts:
        assert f"`{script}.py`" in readme
        assert f"python examples/{script}.py" in (EXAMPLES / f"{script}.py").read_text()


def test_ik_fk(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run("ik_fk", capsys)
    assert status == 0
    angles = re.search(r"wheel angles \(deg\):((?:\s+-?\d+\.\d+){6})$", out, re.MULTILINE)
    assert angles is not None, out
    assert all(abs(float(a)) < 90 for a in angles.group(1).split())
    assert "converged: True" in out
    assert number(r"round-trip position error: (\S+) mm", out) < 1e-9
    assert number(r"round-trip rotation error: (\S+) rad", out) < 1e-9


def test_check_pose(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run("check_pose", capsys)  # 9 mm to the right: 1 mm past the tubes' travel
    assert status == 1
    assert "infeasible: fails TUBES" in out
    assert "TUBES: support tube 0 leaves its hole in the ring by 1.00 mm" in out

    status, out = run("check_pose", capsys, "0", "0", "0", "0", "0", "20")
    assert status == 0 and out.startswith("feasible")
    assert number(r"(\d+\.\d+) mm from the nearest limit", out) > 0


def test_write_and_review(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    status, out = run("write_and_review", capsys, str(tmp_path))
    assert status == 0
    assert out.startswith("nod-and-turn: approved\n")
    assert "1501 samples over 3.00 s" in out
    assert number(r"position error p95 (\S+) mm", out) < 1.0
    assert "warnings: 0" in out
    png = tmp_path / "nod-and-turn.png"
    assert f"plot: {png}" in out
    assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


def test_retime(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run("retime", capsys)
    assert status == 0
    assert "quick-nod: 0.500 s, 3 warnings" in out
    assert "wheel 1 saturates" in out
    assert number(r"retimed in \d+ rounds: (\S+) s", out) > 0.5
    assert ", 0 warnings\n" in out and "cleared: True" in out
    assert number(r"-> (\S+) mm", out) < 1.0 < number(r"p95: (\S+) mm ->", out)


def test_push_to_twin(capsys: pytest.CaptureFixture[str]) -> None:
    # Patient timeouts: a loaded machine that starves this process for a moment must not
    # lose the link or trip the twin's watchdog (tests/studio/patience.py).
    status, out = run("push_to_twin", capsys, "--link-timeout-s", "10", "--watchdog-ms", "5000")
    assert "gentle-nod: approved" in out
    assert re.search(r"twin listening on socket://127\.0\.0\.1:\d+", out), out
    assert "outcome: completed" in out, out
    assert status == 0
    executed = re.search(r"(\d+) of (\d+) setpoints executed", out)
    assert executed is not None and executed.group(1) == executed.group(2)


def test_workspace_dask(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = run("workspace_dask", capsys)
    assert status == 0
    assert "cluster: 2 workers" in out
    assert "117,649 poses in 8 tasks" in out
    assert number(r"feasible poses: ([\d,]+)", out) > 0
    assert "home feasible: True" in out
    assert "same as the build in this process: True" in out
