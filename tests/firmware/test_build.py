"""How the core is built: strict C99 with every compiler here, no double, no heap, no
recursion (gcc's call graph), a bounded stack, and coefficients.h current with engine.control."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tests.firmware.conftest import FIRMWARE, gcc, makefile_variable

CORE = [FIRMWARE / s for s in makefile_variable("CORE_SOURCES")]
HOST = [FIRMWARE / s for s in makefile_variable("HOST_SOURCES")]
CLANG = Path("/usr/bin/clang")
STACK_LIMIT_BYTES = 2048
"""The deepest call chain of a sample may use (x86-64 frames; the Cortex-M3's are smaller)."""


def _compile(compiler: str, folder: Path, *extra: str) -> None:
    command = [compiler, *makefile_variable("STRICT"), "-O2", "-c", *extra]
    done = subprocess.run([*command, *map(str, CORE + HOST)], cwd=folder, capture_output=True,
                          text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr


def test_the_core_is_strict_c99_with_gcc(tmp_path: Path) -> None:
    _compile(gcc(), tmp_path)  # the robot's queue (512), as a board builds it


def test_the_core_is_strict_c99_with_clang(tmp_path: Path) -> None:
    if not CLANG.exists():
        pytest.skip(f"{CLANG} is not installed: only gcc checked the core")
    _compile(str(CLANG), tmp_path)


def _code(path: Path) -> str:
    """The source without its comments."""
    text = path.read_text(encoding="utf-8")
    return re.sub(r"/\*.*?\*/|//[^\n]*", " ", text, flags=re.DOTALL)


@pytest.mark.parametrize("path", sorted(FIRMWARE.glob("core/*.[ch]")), ids=lambda p: p.name)
def test_no_double_and_no_heap(path: Path) -> None:
    code = _code(path)
    assert not re.search(r"\bdouble\b", code), f"{path.name} uses double"
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", code), f"{path.name} allocates"


def _call_graph(folder: Path) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Each function's own stack bytes and its callees, from gcc -fcallgraph-info=su."""
    done = subprocess.run(
        [gcc(), "-std=c99", "-O2", "-fcallgraph-info=su", "-c", *map(str, CORE)],
        cwd=folder, capture_output=True, text=True,
    )  # fmt: skip
    # gcc has had -fcallgraph-info since 10; Debian 12's is 12.
    assert done.returncode == 0, f"gcc -fcallgraph-info failed: {done.stderr.strip()[:400]}"
    stack: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    for ci in folder.glob("*.ci"):
        text = ci.read_text(encoding="utf-8")
        for name, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
            used = re.search(r"(\d+) bytes", label)
            if used:
                stack[name] = int(used.group(1))
        for a, b in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            calls.setdefault(a, set()).add(b)
    return stack, calls


def test_no_recursion_and_a_bounded_stack(tmp_path: Path) -> None:
    stack, calls = _call_graph(tmp_path)
    assert "ixi_service" in stack

    def deepest(name: str, path: tuple[str, ...]) -> int:
        assert name not in path, f"recursion: {' -> '.join((*path, name))}"
        below = [deepest(c, (*path, name)) for c in calls.get(name, ()) if c in stack]
        return stack[name] + max(below, default=0)

    worst = max(deepest(f, ()) for f in ("ixi_service", "ixi_fw_receive", "ixi_fw_tick"))
    assert worst <= STACK_LIMIT_BYTES, f"a sample's deepest calls use {worst} bytes of stack"


def _generator() -> ModuleType:
    path = FIRMWARE / "tools" / "gen_coefficients.py"
    spec = importlib.util.spec_from_file_location("gen_coefficients", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("gen_coefficients", module)
    spec.loader.exec_module(module)
    return module


def test_coefficients_h_is_current_with_engine_control() -> None:
    generator = _generator()
    committed = (FIRMWARE / "core" / "coefficients.h").read_text(encoding="utf-8")
    assert generator.same_header(committed, generator.header()), (
        "firmware/core/coefficients.h is stale: run .venv/bin/python "
        "firmware/tools/gen_coefficients.py"
    )


def test_crc_tables_h_is_current_with_its_generator() -> None:
    """The slicing tables are generated (tools/gen_crc_tables.py) and checked against a bitwise
    CRC there; the C CRC itself is held against the Python reference in test_frames.py."""
    path = FIRMWARE / "tools" / "gen_crc_tables.py"
    spec = importlib.util.spec_from_file_location("gen_crc_tables", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    committed = (FIRMWARE / "core" / "crc_tables.h").read_text(encoding="utf-8")
    assert committed == module.header(), (
        "firmware/core/crc_tables.h is stale: run .venv/bin/python firmware/tools/gen_crc_tables.py"
    )


def test_the_makefile_builds_with_gcc(tmp_path: Path) -> None:
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    command = ["make", "-n", "-B", "-C", str(FIRMWARE), f"BUILD={tmp_path}", "all"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "gcc" in done.stdout and "libixi_firmware_asan.so" in done.stdout
