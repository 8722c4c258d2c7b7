"""The emulated Cortex-M3 and the host library reproduce the conformance vectors exactly, and
the 2 ms budget measured in QEMU.

firmware/m3 (the core cross-compiled with arm-none-eabi-gcc, soft float) runs in
`qemu-system-arm -M lm3s6965evb` and replays firmware/vectors/*.ixv through `ixi_service`;
the host library replays them the same way through ctypes. Both must give every sample's
result (bytes sent, the duties' float32 bits, the drive, the state, the setpoint executed)
byte for byte; the vectors themselves are current with the Python reference
(firmware/tools/gen_vectors.py regenerates them here and they must equal the committed files).
The budget: firmware/tools/measure_budget.py's bench under -icount (instruction counts,
deterministic). Skips only without arm-none-eabi-gcc or qemu-system-arm (or gcc for the host).
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from engine import Geometry
from studio.robot.cfirmware.binding import Library
from tests.firmware.conftest import FIRMWARE

sys.path.insert(0, str(FIRMWARE / "tools"))
import gen_vectors
import measure_budget

VECTORS = dict(gen_vectors.committed())
QEMU_TIMEOUT_S = 60
WORST_INSTRUCTIONS = 17_200
"""The worst sample measured today (17,010 instructions, the fast case), with a little room: a
change to the core that makes the sample longer fails here and must say so in docs/firmware.md's
budget table (and raise this, up to 17,454: 20 % of the tick at the CPI bound of 2.2)."""


def _replay(qemu: str, image: Path, pairs: list[tuple[Path, str]], folder: Path) -> tuple[int, str]:
    """Run the image's replay of (vector, result file) pairs in `folder` (the vectors copied
    there, so that the command line stays short): exit status and console."""
    args = []
    for vector, out in pairs:
        if vector.parent != folder:
            shutil.copyfile(vector, folder / vector.name)
        args += [vector.name, out]
    command = measure_budget.qemu_command(image, "replay", *args, icount=False)
    command[0] = qemu
    done = subprocess.run(command, cwd=folder, capture_output=True, text=True,
                          timeout=QEMU_TIMEOUT_S)  # fmt: skip
    return done.returncode, done.stdout + done.stderr


@pytest.fixture(scope="module")
def qemu_replay(
    qemu_arm: str, m3_image: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[int, str, Path]:
    """Every committed vector replayed in one QEMU run: status, console, the results' folder."""
    folder = tmp_path_factory.mktemp("qemu_replay")
    pairs = [(path, f"{name}.out") for name, path in VECTORS.items()]
    status, console = _replay(qemu_arm, m3_image, pairs, folder)
    return status, console, folder


@pytest.fixture(scope="module")
def bench(qemu_arm: str, m3_image: Path) -> measure_budget.Bench:
    return measure_budget.run_bench(m3_image, timeout_s=QEMU_TIMEOUT_S)


def test_the_vectors_are_committed_small_and_well_formed() -> None:
    total = 0
    for name, path in VECTORS.items():
        data = path.read_bytes()
        total += len(data)
        vector = gen_vectors.parse(data)
        assert len(vector.results) >= 10, name
    assert total < 200_000, f"firmware/vectors holds {total:,} bytes"


@pytest.mark.parametrize("name", list(VECTORS))
def test_the_qemu_build_reproduces_each_vector(
    qemu_replay: tuple[int, str, Path], name: str
) -> None:
    status, console, folder = qemu_replay
    vector = gen_vectors.parse(VECTORS[name].read_bytes())
    line = f"vector {name}.ixv: {len(vector.results)} samples, 0 mismatched"
    assert line in console, console
    results = (folder / f"{name}.out").read_bytes()
    assert results == b"".join(vector.results), gen_vectors.first_difference(
        vector.results, _split_results(results, len(vector.results))
    )
    assert status == 0, console


@pytest.mark.parametrize("name", list(VECTORS))
def test_the_host_library_reproduces_each_vector(library: Library, name: str) -> None:
    vector = gen_vectors.parse(VECTORS[name].read_bytes())
    problem = gen_vectors.first_difference(vector.results, gen_vectors.replay_host(library, vector))
    assert problem is None, problem


def test_the_vectors_are_current_with_the_python_reference(
    library: Library, geometry: Geometry
) -> None:
    """Regenerated from the Python reference and the core as they are now (the scenarios also
    check that the two conform), the vectors are the committed files, byte for byte."""
    files = gen_vectors.generate(library, geometry)
    stale = [name for name, path in VECTORS.items() if path.read_bytes() != files[name]]
    assert not stale, (
        f"firmware/vectors is stale ({', '.join(stale)}): run .venv/bin/python "
        "firmware/tools/gen_vectors.py and say in the commit why the results changed"
    )


def test_a_changed_duty_bit_is_caught_in_qemu(
    qemu_arm: str, m3_image: Path, tmp_path: Path
) -> None:
    """The image compares, not only copies: one duty's lowest bit flipped in sample 40 of a
    vector is reported there, and the replay exits 1."""
    data = bytearray(VECTORS["run_timestamping"].read_bytes())
    vector = gen_vectors.parse(bytes(data))
    before = zip(vector.inputs[:40], vector.results[:40], strict=True)
    at = 108 + sum(len(i) + len(r) for i, r in before) + len(vector.inputs[40])
    (sent,) = struct.unpack_from("<H", data, at)
    data[at + 2 + sent] ^= 1
    changed = tmp_path / "changed.ixv"
    changed.write_bytes(data)
    status, console = _replay(qemu_arm, m3_image, [(changed, "changed.out")], tmp_path)
    assert status == 1, console
    assert "1 mismatched (first: sample 40)" in console, console


def _split_results(data: bytes, samples: int) -> tuple[bytes, ...]:
    out, at = [], 0
    for _ in range(samples):
        n = gen_vectors._result_length(data, at)
        out.append(data[at : at + n])
        at += n
    return tuple(out)


# --- the 2 ms budget ---------------------------------------------------------------------------


def test_the_bench_counts_instructions_deterministically(
    bench: measure_budget.Bench, qemu_arm: str, m3_image: Path
) -> None:
    """Under -icount a SysTick count is 5 instructions exactly (the calibration loop), and a
    second run gives the same counts: the budget is a count, not a timing."""
    assert bench.scale == measure_budget.INSTRUCTIONS_PER_COUNT
    again = measure_budget.run_bench(m3_image, timeout_s=QEMU_TIMEOUT_S)
    assert again.instructions == bench.instructions
    assert set(bench.cases) >= {"count", "steady", "fast-reversal"}
    for case in bench.cases:
        n = {p: bench.instructions[case, p] for p in measure_budget.PHASES}
        assert n["receive"] + n["tick"] <= n["service"], case
        assert n["decode"] < n["receive"] and n["loops"] < n["tick"], case
        assert n["estimator"] < n["loops"] and n["telemetry-encode"] < n["tick"], case


def test_the_worst_sample_does_not_grow(bench: measure_budget.Bench) -> None:
    assert bench.worst() <= WORST_INSTRUCTIONS, (
        f"the worst sample ({bench.worst_case()}) takes {bench.worst():,} instructions: "
        "update docs/firmware.md's budget table and WORST_INSTRUCTIONS"
    )


def test_the_count_loop_is_within_20_percent_of_the_tick(bench: measure_budget.Bench) -> None:
    """The LPC1768 build's default (the count fed back): its sample, a full SETPOINTS frame in
    and telemetry out, within the target at the flash's CPI bound."""
    n = bench.instructions["count", "service"]
    assert measure_budget.cycles(n) <= measure_budget.BUDGET_CYCLES, (
        f"count: {n:,} instructions, {measure_budget.cycles(n):,} cycles at CPI "
        f"{measure_budget.CPI_BOUND} > {measure_budget.BUDGET_CYCLES:,}"
    )


def test_the_worst_sample_is_within_20_percent_of_the_tick(bench: measure_budget.Bench) -> None:
    """Time stamping on, every wheel crossing five edges after a turn and refitting, a full
    SETPOINTS frame in and telemetry out: within the target at the flash's CPI bound."""
    worst = measure_budget.cycles(bench.worst())
    assert worst <= measure_budget.BUDGET_CYCLES, (
        f"{bench.worst_case()}: {bench.worst():,} instructions, {worst:,} cycles at CPI "
        f"{measure_budget.CPI_BOUND} > {measure_budget.BUDGET_CYCLES:,}"
    )
