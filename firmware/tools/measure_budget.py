"""The 2 ms budget of the firmware's sample, measured on the emulated Cortex-M3.

`firmware/m3/bench.c` runs the sample a board runs (`ixi_service`: a full SETPOINTS frame
received, the six loops with feedforward and, but in the first case, time stamping, telemetry
sent) in six cases of encoder input, and each of its parts alone; SysTick times them in
QEMU's virtual time. Under `-icount shift=0` QEMU advances virtual time by exactly 1 ns per
guest instruction, so the counts are instruction counts (the bench's calibration loop checks
the scale: 5 instructions a SysTick count) and they are deterministic: the same binary gives
the same numbers on any host, so a test can assert them.

Instructions become time at 96 MHz between a cycles-per-instruction floor and bound (below).
With `--profile` the script also traces every instruction of the worst case (or `--case`'s;
`-singlestep -d exec,nochain`):
where they go (function by function, the soft-float library's share), and the CPI two
models give on that exact instruction stream, with the Cortex-M3's instruction timings (ARM
DDI 0337, Table 18-1: loads 2 cycles, pipelined ones 1, taken branches 1 + 2, LDM/STM/PUSH/POP
1 + N, UMULL 5, UDIV 12): with no wait states (code in SRAM), and with the LPC1768's flash at
96 MHz (5 clocks a 16-byte line, UM10360 ch. 5: the next line prefetched while one executes,
and every branch to another line taken to miss the accelerator's buffers).

    .venv/bin/python firmware/tools/measure_budget.py              # build, measure, the table
    .venv/bin/python firmware/tools/measure_budget.py --profile    # ... and where they go
"""

from __future__ import annotations

import argparse
import bisect
import re
import subprocess
import sys
import tempfile
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"

CPU_HZ = 96_000_000
SAMPLE_CYCLES = CPU_HZ // 500
"""192,000 cycles in the 2 ms sample at 96 MHz."""
BUDGET_CYCLES = SAMPLE_CYCLES // 5
"""The target: 20 % of the sample (38,400 cycles), the rest for the UART and margin."""
CPI_BOUND = 2.2
"""Cycles per instruction on the LPC1768 at 96 MHz, an upper bound: the flash model below
gives 2.00-2.08 on the six cases' own instruction streams (it moves with the code's layout,
by a few hundredths). The model takes every branch to another flash line to miss the
accelerator's buffers, so the real CPI is lower; a board's cycle counter measures it
(docs/firmware.md, "On a bench")."""
CPI_FLOOR = 1.5
"""A lower bound: the same streams with no wait states give 1.54-1.59 (code in SRAM; the
integer estimator's long multiplies and divisions take more cycles than the soft float's
adds and shifts did, which gave 1.32-1.48)."""
INSTRUCTIONS_PER_COUNT = 5
"""QEMU's lm3s6965evb clocks SysTick at 200 MHz / (SYSDIV + 1); bench.c sets SYSDIV 0."""
PHASES = ("service", "receive", "decode", "tick", "loops", "estimator", "telemetry-encode")
QEMU_MACHINE = ["-M", "lm3s6965evb", "-nographic", "-monitor", "none", "-serial", "none"]
FLASH_WAIT_STATES = 4
"""FLASHCFG FLASHTIM = 4: 5 CPU clocks a flash access, up to 100 MHz (UM10360 ch. 5)."""


def qemu_command(elf: Path, *args: str, icount: bool = True) -> list[str]:
    """qemu-system-arm running `elf` with semihosting and `args` as its command line."""
    config = "enable=on,target=native" + "".join(f",arg={a}" for a in args)
    command = ["qemu-system-arm", *QEMU_MACHINE]
    if icount:
        command += ["-icount", "shift=0,align=off,sleep=off"]
    return [*command, "-semihosting-config", config, "-kernel", str(elf)]


@dataclass(frozen=True)
class Bench:
    """The bench's SysTick counts, as instructions."""

    instructions: dict[tuple[str, str], int]
    """(case, phase) -> instructions."""
    cases: tuple[str, ...]
    scale: float
    """Instructions a SysTick count, from the calibration (5)."""

    def worst_case(self) -> str:
        return max(self.cases, key=lambda c: self.instructions[c, "service"])

    def worst(self) -> int:
        return self.instructions[self.worst_case(), "service"]


def run_bench(elf: Path, timeout_s: float = 30) -> Bench:
    """Run the bench under -icount and read its console."""
    done = subprocess.run(
        qemu_command(elf, "bench"), capture_output=True, text=True, timeout=timeout_s
    )
    if done.returncode != 0:
        raise RuntimeError(f"the bench failed ({done.returncode}): {done.stdout}{done.stderr}")
    counts: dict[tuple[str, str], int] = {}
    cases: list[str] = []
    console = done.stdout + done.stderr  # QEMU writes semihosting's console to stderr
    for case, phase, value in re.findall(r"^bench (\S+) (\S+) (\d+)$", console, re.M):
        if phase == "not-the-intended-sample":
            raise RuntimeError(f"case {case}: the measured sample is not the intended one")
        counts[case, phase] = int(value)
        if case != "calibration" and case not in cases:
            cases.append(case)
    spin = counts["calibration", "spin-20000"]
    scale = 20_000 / spin
    if abs(scale - INSTRUCTIONS_PER_COUNT) > 0.01:
        raise RuntimeError(f"SysTick counts {scale:.3f} instructions, not 5: is -icount on?")
    instructions = {k: round(v * scale) for k, v in counts.items() if k[0] != "calibration"}
    return Bench(instructions, tuple(cases), scale)


def cycles(instructions: int, cpi: float = CPI_BOUND) -> int:
    return round(instructions * cpi)


def percent_of_sample(instructions: int, cpi: float = CPI_BOUND) -> float:
    return 100.0 * instructions * cpi / SAMPLE_CYCLES


# --- the profile: every instruction of one case ----------------------------------------------


@dataclass(frozen=True)
class Instruction:
    size: int
    mnemonic: str
    operands: str


def disassemble(elf: Path) -> tuple[dict[int, Instruction], list[tuple[int, str]]]:
    """Each instruction of `elf` by address, and the functions' start addresses."""
    text = subprocess.run(
        ["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    code: dict[int, Instruction] = {}
    functions: list[tuple[int, str]] = []
    pattern = re.compile(r"^\s*([0-9a-f]+):\t([0-9a-f]{4})(?: ([0-9a-f]{4}))? *\t(\S+)\s*(.*)$")
    for line in text.splitlines():
        head = re.match(r"^([0-9a-f]+) <([^>]+)>:$", line)
        if head:
            functions.append((int(head.group(1), 16), head.group(2)))
            continue
        m = pattern.match(line)
        if m:
            code[int(m.group(1), 16)] = Instruction(
                4 if m.group(3) else 2, m.group(4).split(".")[0], m.group(5)
            )
    functions.sort()
    return code, functions


def trace(elf: Path, case: str, folder: Path, timeout_s: float = 120) -> list[list[int]]:
    """The program counters of every instruction of each part of `case`, in order: the
    bench's parts (PHASES) each between two calls of ixi_bench_mark."""
    log = folder / "trace.log"
    command = qemu_command(elf, "profile", case, icount=False)
    command[1:1] = ["-singlestep", "-d", "exec,nochain", "-D", str(log)]
    subprocess.run(command, capture_output=True, check=True, timeout=timeout_s)
    _, functions = disassemble(elf)
    mark = next(a for a, name in functions if name == "ixi_bench_mark")
    pcs: list[int] = []
    with log.open("rb") as f:
        for line in f:
            if line.startswith(b"Trace"):
                pcs.append(int(line.split(b"/", 2)[1], 16))
    entries = [i for i, pc in enumerate(pcs) if pc == mark]
    # Each mark is `nop; bx lr`: a part runs from after one mark's return to the next mark.
    return [pcs[entries[k] + 2 : entries[k + 1]] for k in range(0, len(entries) - 1, 2)]


_FLOAT = re.compile(
    r"^(__aeabi_(f|d|cf|cd)\w*|__aeabi_u?[il]2[fd]|__aeabi_u?l2[fd]|__(float|fix|extend|trunc)"
    r"\w*|__\w*[sd]f[23]|__\w*[sd]f2\w*|__ieee754_sqrtf|sqrtf)$"
)
_INT64 = re.compile(r"^(__aeabi_u?ldivmod|__u?divmoddi4|__aeabi_l\w+|__u?divdi3)$")


def kind_of(function: str) -> str:
    """'float' for the soft-float library (libgcc's and newlib's sqrtf), 'int64' for 64-bit
    integer division, else 'code'."""
    if _FLOAT.match(function):
        return "float"
    if _INT64.match(function):
        return "int64"
    return "code"


def _cycles_of(i: Instruction, taken: bool, after_memory: bool) -> int:
    """Cortex-M3 cycles of one instruction with no wait states (ARM DDI 0337 Table 18-1)."""
    m = i.mnemonic
    if m in ("push", "pop") or m.startswith(("ldm", "stm")):
        registers = i.operands.split("}")[0]
        n = len(re.findall(r"\b(r\d+|lr|pc|ip|sp|fp|sl|sb)\b", registers))
        n += sum(int(b) - int(a) - 1 for a, b in re.findall(r"r(\d+)-r(\d+)", registers))
        return 1 + max(n, 1) + (2 if "pc" in registers else 0)
    if m in ("ldrd", "strd"):
        c = 3
    elif m.startswith(("ldr", "str")):
        c = 1 if after_memory else 2
    elif m in ("umull", "smull", "umlal", "smlal"):
        c = 5
    elif m in ("udiv", "sdiv"):
        c = 12
    elif m in ("mla", "mls"):
        c = 2
    else:
        c = 1
    return c + (2 if taken else 0)


@dataclass(frozen=True)
class Profile:
    """One part's instructions, where they went, and its modelled cycles."""

    instructions: int
    by_function: Counter[str]
    by_kind: Counter[str]
    cycles_no_wait: int
    cycles_flash: int
    calls: Counter[str]

    @property
    def cpi_no_wait(self) -> float:
        return self.cycles_no_wait / self.instructions

    @property
    def cpi_flash(self) -> float:
        return self.cycles_flash / self.instructions


def profile(
    pcs: Sequence[int], code: dict[int, Instruction], functions: list[tuple[int, str]]
) -> Profile:
    """Attribute `pcs` to functions, and model its cycles without and with flash waits."""
    starts = [a for a, _ in functions]
    names = [n for _, n in functions]
    entry = {a: n for a, n in functions}
    by_function: Counter[str] = Counter()
    calls: Counter[str] = Counter()
    no_wait = flash = 0
    spent = 0
    line = -1
    after_memory = previous_taken = False
    for k, pc in enumerate(pcs):
        i = code.get(pc, Instruction(2, "?", ""))
        name = names[bisect.bisect_right(starts, pc) - 1]
        by_function[name] += 1
        if pc in entry:
            calls[entry[pc]] += 1
        following = pcs[k + 1] if k + 1 < len(pcs) else pc + i.size
        taken = following != pc + i.size
        c = _cycles_of(i, taken, after_memory)
        after_memory = i.mnemonic.startswith(("ldr", "str")) and i.mnemonic not in ("ldrd", "strd")
        no_wait += c
        # Flash: a literal load reads a flash line; a new line costs the wait states unless it
        # is the one prefetched while the previous line executed (5 clocks a line).
        stall = FLASH_WAIT_STATES if i.mnemonic.startswith("ldr") and "[pc" in i.operands else 0
        here = pc // 16
        if here != line:
            if line >= 0 and here == line + 1 and not previous_taken:
                stall += max(0, FLASH_WAIT_STATES + 1 - spent)
            elif line >= 0:
                stall += FLASH_WAIT_STATES
            spent = 0
            line = here
        previous_taken = taken
        spent += c
        flash += c + stall
    by_kind: Counter[str] = Counter()
    for name, n in by_function.items():
        by_kind[kind_of(name)] += n
    return Profile(len(pcs), by_function, by_kind, no_wait, flash, calls)


def profile_case(elf: Path, case: str) -> dict[str, Profile]:
    """Each part of `case`, traced and profiled."""
    code, functions = disassemble(elf)
    with tempfile.TemporaryDirectory() as folder:
        parts = trace(elf, case, Path(folder))
    if len(parts) != len(PHASES):
        raise RuntimeError(f"the trace has {len(parts)} parts, not {len(PHASES)}")
    return {phase: profile(pcs, code, functions) for phase, pcs in zip(PHASES, parts, strict=True)}


# --- the report --------------------------------------------------------------------------------


def _row(cells: Iterable[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def budget_table(bench: Bench) -> list[str]:
    """Every case's sample: instructions, and cycles and share of the 2 ms at the CPI floor
    (no wait states) and at the bound (the LPC1768's flash)."""
    lines = [
        _row(("case", "instructions", f"cycles at CPI {CPI_FLOOR}", "of the 2 ms",
              f"cycles at CPI {CPI_BOUND}", "of the 2 ms", f"of the {BUDGET_CYCLES:,} target")),
        _row(("---",) + ("---:",) * 6),
    ]  # fmt: skip
    for case in bench.cases:
        n = bench.instructions[case, "service"]
        low, high = cycles(n, CPI_FLOOR), cycles(n)
        lines.append(_row((case, f"{n:,}", f"{low:,}", f"{percent_of_sample(n, CPI_FLOOR):.0f} %",
                           f"{high:,}", f"{percent_of_sample(n):.0f} %",
                           f"{high / BUDGET_CYCLES:.1f}x")))  # fmt: skip
    return lines


def parts_table(bench: Bench, case: str, parts: dict[str, Profile] | None) -> list[str]:
    """Where `case`'s sample goes, part by part."""
    names = {
        "service": "the whole sample (ixi_service)",
        "receive": "receive: the SETPOINTS frame (decoder, checks, queue, ACK)",
        "decode": "  of which decoding the frame (COBS, CRC, fields)",
        "tick": "the sample (ixi_fw_tick)",
        "loops": "  of which the six loops (ixi_loop_step)",
        "estimator": "    of which the time-stamping estimator (six wheels)",
        "telemetry-encode": "  of which encoding the telemetry frame",
    }
    head = ["part", "instructions", f"cycles at CPI {CPI_BOUND}", "of the 2 ms"]
    if parts:
        head += ["soft float", "64-bit division", "CPI, no wait", "CPI, flash"]
    lines = [_row(head), _row(("---",) + ("---:",) * (len(head) - 1))]
    for phase in PHASES:
        n = bench.instructions[case, phase]
        row: list[object] = [names[phase], f"{n:,}", f"{cycles(n):,}",
                             f"{percent_of_sample(n):.1f} %"]  # fmt: skip
        if parts:
            p = parts[phase]
            row += [f"{100 * p.by_kind['float'] / p.instructions:.0f} %",
                    f"{100 * p.by_kind['int64'] / p.instructions:.0f} %",
                    f"{p.cpi_no_wait:.2f}", f"{p.cpi_flash:.2f}"]  # fmt: skip
        lines.append(_row(row))
    return lines


def functions_table(p: Profile, top: int = 14) -> list[str]:
    lines = [_row(("function", "instructions", "share", "calls", "per call")),
             _row(("---", "---:", "---:", "---:", "---:"))]  # fmt: skip
    for name, n in p.by_function.most_common(top):
        calls = p.calls.get(name, 0)
        per = f"{n / calls:.0f}" if calls else ""
        lines.append(_row((f"`{name}`", f"{n:,}", f"{100 * n / p.instructions:.1f} %",
                           calls or "", per)))  # fmt: skip
    return lines


def build(folder: Path) -> Path:
    """The M3 image, built by firmware/Makefile into `folder`."""
    command = ["make", "-s", "-C", str(FIRMWARE), f"BUILD={folder}", "m3"]
    subprocess.run(command, check=True)
    return folder / "ixi_m3.elf"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elf", type=Path, help="the M3 image (default: build it)")
    parser.add_argument("--profile", action="store_true", help="trace the worst case too")
    parser.add_argument("--case", help="the case to break down (default: the worst)")
    args = parser.parse_args()
    elf = args.elf or build(FIRMWARE / "build")
    bench = run_bench(elf)
    worst = args.case or bench.worst_case()
    print(f"The sample on the emulated Cortex-M3 (QEMU -icount), at 96 MHz and CPI {CPI_FLOOR} to "
          f"{CPI_BOUND}:")  # fmt: skip
    print()
    print("\n".join(budget_table(bench)))
    print()
    parts = profile_case(elf, worst) if args.profile else None
    print(f"Where the case {worst} goes:")
    print()
    print("\n".join(parts_table(bench, worst, parts)))
    if parts:
        p = parts["service"]
        counted = bench.instructions[worst, "service"]
        if abs(p.instructions - counted) > 2 * INSTRUCTIONS_PER_COUNT:
            print(f"\n(the trace counts {p.instructions:,} instructions, icount {counted:,})")
        print()
        print("\n".join(functions_table(p)))
        print()
        print(
            f"Soft float: {p.by_kind['float']:,} of {p.instructions:,} instructions "
            f"({100 * p.by_kind['float'] / p.instructions:.0f} %). CPI on this stream: "
            f"{p.cpi_no_wait:.2f} with no wait states, {p.cpi_flash:.2f} from the LPC1768's "
            f"flash at 96 MHz (bound used: {CPI_BOUND})."
        )
    verdict = "within" if cycles(bench.worst()) <= BUDGET_CYCLES else "OVER"
    print(f"\nWorst sample: {cycles(bench.worst()):,} cycles, {verdict} the target of "
          f"{BUDGET_CYCLES:,} (20 % of 2 ms).")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
