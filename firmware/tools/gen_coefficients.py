"""Write firmware/core/coefficients.h: the wheel loop's discrete systems for the C firmware.

The controller C(z) (thesis eq. 7.2) and the feedforward F(z) (7.4, or the integrating plant's
inverse run on differenced references) are taken from `engine.control`'s own discrete design,
the state-space systems its kernel runs, so that the firmware executes exactly the review's
loop. Each system is handed to C in its balanced realisation (a similarity transform of the
engine's state: the same transfer function, states of equal controllability and
observability), because the engine's controllable canonical form loses about 0.01 % of duty
in single precision on the feedforward (poles at 0.96-0.98), the balanced one 5e-5 %
(firmware/README.md). Every float is written with full float32 precision (the shortest
literal that reads back as the same float32).

    .venv/bin/python firmware/tools/gen_coefficients.py            # rewrite the header
    .venv/bin/python firmware/tools/gen_coefficients.py --check    # exit 1 if it is stale
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import linalg, signal

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from engine import control  # noqa: E402
from studio.robot.firmware import STOP_TICKS, WATCHDOG_TICKS  # noqa: E402

FloatArray = npt.NDArray[np.float64]
HEADER = ROOT / "firmware" / "core" / "coefficients.h"
PLANT_NAMES = ("integrating", "identified")
"""The order of `ixi_plant` in the firmware: 0 integrating (the default), 1 identified."""


@dataclass(frozen=True)
class System:
    """A discrete SISO system x⁺ = A x + B u, y = C x + D u of order n."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: float

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    def response(self, z: complex) -> complex:
        n = self.order
        x = np.linalg.solve(z * np.eye(n) - self.A, self.B)
        return complex(self.C @ x + self.D)


def _trimmed(A: FloatArray, B: FloatArray, C: FloatArray, D: float) -> System:
    """The engine's zero-padded system cut to its true order."""
    n = A.shape[0]
    while n > 0 and not (A[n - 1, :].any() or A[:, n - 1].any() or B[n - 1] or C[n - 1]):
        n -= 1
    return System(A[:n, :n].copy(), B[:n].copy(), C[:n].copy(), float(D))


def engine_design(plant: str) -> tuple[System, System, bool]:
    """C(z), F(z) and whether F takes differenced references, as engine.control runs them.

    Reads `engine.control.discrete.design` (the package) or `engine.control._design` (the
    single module it replaced): the same numbers either way.
    """
    try:
        discrete = importlib.import_module("engine.control.discrete")
    except ImportError:
        d = getattr(control, "_design")(plant, float(control.RATE_HZ))  # noqa: B009
        ctrl, ff, differenced = d.controller, d.feedforward, bool(d.feedforward_differenced)
    else:
        d = discrete.design(plant, float(control.RATE_HZ))
        ctrl, ff, differenced = d.controller, d.feedforward, bool(d.system.ff_differenced)
    return (
        _trimmed(ctrl.A, ctrl.B, ctrl.C, ctrl.D),
        _trimmed(ff.A, ff.B, ff.C, ff.D),
        differenced,
    )


def balanced(system: System) -> tuple[System, FloatArray]:
    """The balanced realisation of `system` and the map T⁻¹ of its states (x_bal = T⁻¹ x).

    Signs are fixed so that every entry of B is ≥ 0, which makes the result unique.
    """
    A, B, C = system.A, system.B[:, None], system.C[None, :]
    Wc = linalg.solve_discrete_lyapunov(A, B @ B.T)
    Wo = linalg.solve_discrete_lyapunov(A.T, C.T @ C)
    Lc = linalg.cholesky(Wc, lower=True)
    Lo = linalg.cholesky(Wo, lower=True)
    U, s, Vt = linalg.svd(Lo.T @ Lc)
    T = Lc @ Vt.T @ np.diag(s**-0.5)
    T_inv = np.diag(s**-0.5) @ U.T @ Lo.T
    signs = np.where((T_inv @ B)[:, 0] < 0, -1.0, 1.0)
    T, T_inv = T * signs, signs[:, None] * T_inv
    result = System(T_inv @ A @ T, (T_inv @ B)[:, 0], (C @ T)[0], system.D)
    for z in np.exp(1j * np.linspace(0.01, np.pi, 7)):
        want, got = system.response(z), result.response(z)
        assert abs(got - want) <= 1e-9 * (abs(want) + abs(system.D)), (z, want, got)
    return result, T_inv


def f32(value: float) -> str:
    """A C float literal that reads back as exactly float32(value)."""
    single = np.float32(value)
    if single == 0:
        return "0.0f"
    text = np.format_float_scientific(single, unique=True)
    assert np.float32(text) == single
    return f"{text}f"


UNIT_RAD = 5e-5 / 32768
"""A Q15 wire unit in rad: every input of the loops is an int32 in these units."""
DUTY_BITS = 32
"""The filters' outputs are int64 in 2⁻³² % of duty."""
STATE_HEADROOM_BITS = 31
"""Each state's bound, as `peak_gains` or `telescoped_gains` gives it, stays below 2³¹ LSBs."""
REFERENCE_LIMIT_UNITS = 2**30
"""The loops clip references to ±2³⁰ Q15 units (±1.6384 rad, the wire's int16 of 50 µrad):
every reference the protocol can express is within, and it bounds the feedforward's states."""
SHIFTS = {"B": 32, "C": 13, "D": 15}
"""The shifts of B's, C's and D's mantissas, the same for the three systems: constants in the C
code (a 64-bit shift by a constant is 3 Cortex-M3 instructions, by a variable 8 or more)."""
ERROR_LIMIT_UNITS = 2**31
"""The controller's input, the error, is an int32 (clipped): ±3.2768 rad."""


def peak_gains(system: System, samples: int = 60_000) -> FloatArray:
    """Each state's ℓ1 gain Σ|(AᵏB)ᵢ|: its largest magnitude under any input of magnitude ≤ 1."""
    x, total = system.B.copy(), np.abs(system.B)
    for _ in range(samples):
        x = system.A @ x
        total += np.abs(x)
    assert np.max(np.abs(x)) < 1e-12, "the filter is not stable enough to bound"
    return total


def telescoped_gains(system: System, samples: int = 60_000) -> FloatArray:
    """Each state's largest magnitude when the input is the difference r_k − r_(k−1) of a
    reference |r| ≤ 1, from rest: by summation by parts x_n = B r_n + Σ (Aᵏ − Aᵏ⁻¹) B r_(n−k)
    − Aⁿ⁻¹ B r_0, so |B| + Σ|(Aᵏ − Aᵏ⁻¹)B| + maxₖ|AᵏB| bounds it (8× below the ℓ1 gain of the
    differences for the integrating feedforward, whose poles are near 1)."""
    x, total, largest = system.B.copy(), np.abs(system.B), np.abs(system.B)
    for _ in range(samples):
        after = system.A @ x
        total += np.abs(after - x)
        x = after
        largest = np.maximum(largest, np.abs(x))
    assert np.max(np.abs(x)) < 1e-12, "the filter is not stable enough to bound"
    return total + largest


def mantissas(values: FloatArray, shift: int | None = None) -> tuple[list[int], int]:
    """One shared shift for `values` putting the largest mantissa in [2²⁹, 2³⁰), or the
    `shift` given (the same for every system, so that the C code shifts by a constant), which
    must keep it within [2²⁵, 2³⁰): 25 bits or more."""
    largest = float(np.max(np.abs(values)))
    if shift is None:
        shift = 29 - int(np.floor(np.log2(largest)))
    assert 1 <= shift <= 62, (values, shift)
    ints = [int(np.rint(v * 2.0**shift)) for v in values]
    assert all(abs(i) < 2**30 for i in ints)
    assert max(abs(i) for i in ints) >= 2**25, (values, shift)
    return ints, shift


def whole(value: float) -> int:
    """`value` as an int, which it must be."""
    assert float(value).is_integer(), value
    return int(value)


def _ints(values: list[int], width: int) -> str:
    return "{" + ", ".join(f"{v}" for v in values + [0] * (width - len(values))) + "}"


def _filter(name: str, system: System, comment: str, bound: float) -> tuple[str, int]:
    """The fixed-point system: states int32 of LSB 2⁻ᵏ (k from the states' `bound`, rad), A in
    Q30, B, C and D as int32 mantissas of the shifts `SHIFTS`."""
    n = system.order
    state_bits = STATE_HEADROOM_BITS - int(np.ceil(np.log2(bound)))
    lsb = 2.0**-state_bits
    a = [[int(np.rint(v * 2**30)) for v in row] for row in system.A]
    assert all(abs(v) < 2**30 for row in a for v in row), "an entry of A beyond ±1"
    b, _ = mantissas(system.B * UNIT_RAD / lsb, SHIFTS["B"])
    c, _ = mantissas(system.C * lsb * 2**DUTY_BITS, SHIFTS["C"])
    d, _ = mantissas(np.array([system.D * UNIT_RAD * 2**DUTY_BITS]), SHIFTS["D"])
    rows = [_ints(a[i], 3) for i in range(n)] + [_ints([], 3)] * (3 - n)
    num, den = signal.ss2tf(system.A, system.B[:, None], system.C[None, :], system.D)
    text = (
        f"/* {comment}\n"
        f" * z-domain: num {np.array2string(num[0], precision=9)}\n"
        f" *           den {np.array2string(den, precision=9)}\n"
        f" * States in 2^-{state_bits} (bound {bound:.4g} rad). */\n"
        f"#define {name} {{ {n}, \\\n"
        f"    {{{', '.join(rows)}}}, \\\n"
        f"    {_ints(b, 3)}, \\\n"
        f"    {_ints(c, 3)}, \\\n"
        f"    {d[0]} }}\n"
    )
    return text, state_bits


def _ramp_tables() -> tuple[FloatArray, FloatArray]:
    """The stop ramp's two profiles (docs/protocol.md): travel per unit of the last reference
    step, and the smoothstep blend onto the encoder grid, at τ = 1/N … 1."""
    tau = np.arange(1, STOP_TICKS + 1) / STOP_TICKS
    return STOP_TICKS * (tau - tau**3 + tau**4 / 2), 3 * tau**2 - 2 * tau**3


def _table(name: str, values: FloatArray) -> str:
    lines = [", ".join(f32(v) for v in values[i : i + 6]) for i in range(0, len(values), 6)]
    return f"#define {name} {{ \\\n    " + ", \\\n    ".join(lines) + " }\n"


def header() -> str:
    """The text of coefficients.h."""
    try:
        est: Any = importlib.import_module("engine.control.estimator_kernel")
    except ImportError:
        est = importlib.import_module("engine.control_kernel")
    parts = [
        "/*\n * GENERATED by firmware/tools/gen_coefficients.py from engine.control: do not edit.\n"
        " *\n * The wheel loop's discrete systems at 500 Hz in balanced realisations (the same\n"
        " * transfer functions as the engine's kernel runs), the loop's constants and the stop\n"
        " * ramp's profiles, as float32. Rerun the script when engine/control changes; a test\n"
        " * checks that this file is current.\n */\n",
        "#ifndef IXI_COEFFICIENTS_H\n#define IXI_COEFFICIENTS_H\n\n#include <stdint.h>\n\n",
        f"#define IXI_ENCODER_STEP_RAD {f32(control.ENCODER_STEP_RAD)}\n",
        f"#define IXI_DUTY_LIMIT_PCT {f32(control.DUTY_LIMIT_PCT)}\n",
        f"#define IXI_DUTY_LIMIT_WHOLE_PCT {whole(control.DUTY_LIMIT_PCT)}\n",
        f"#define IXI_REFERENCE_LIMIT_Q15 {REFERENCE_LIMIT_UNITS}\n",
        "/* The filters' mantissa shifts (design.h), the same for every system. */\n",
        *(f"#define IXI_{k}_SHIFT {v}\n" for k, v in SHIFTS.items()),
        f"#define IXI_TS_EVENTS {control.TIMESTAMP_EVENTS}\n",
        f"#define IXI_TS_ORDER {control.TIMESTAMP_ORDER}\n",
        f"#define IXI_TS_HOVER_REVERSALS {est.HOVER_REVERSALS}\n",
        f"#define IXI_TS_ROUGH_HORIZON {f32(est.ROUGH_HORIZON)}\n",
        f"#define IXI_TS_SMOOTH_RESIDUAL {f32(est.SMOOTH_RESIDUAL)}\n",
        f"#define IXI_TS_TURN_RESIDUAL {f32(est.TURN_RESIDUAL)}\n",
        f"#define IXI_TS_STALE_GLIDE {f32(est.STALE_GLIDE)}\n",
        "/* The same in the fixed-point estimator's units: Q26 steps, Q26, Q52 steps^2. */\n",
        f"#define IXI_TS_ROUGH_HORIZON_Q26 {round(est.ROUGH_HORIZON * 2**26)}\n",
        f"#define IXI_TS_STALE_GLIDE_Q26 {round(est.STALE_GLIDE * 2**26)}\n",
        f"#define IXI_TS_SMOOTH_MISSES_Q52 INT64_C({round(est.SMOOTH_RESIDUAL**2 * 2**52)})\n",
        f"#define IXI_TS_TURN_MISSES_Q52 INT64_C({round(est.TURN_RESIDUAL**2 * 2**52)})\n",
        f"#define IXI_STOP_TICKS {STOP_TICKS}\n",
        f"#define IXI_WATCHDOG_TICKS {WATCHDOG_TICKS}\n\n",
    ]
    ctrl, _, _ = engine_design(PLANT_NAMES[0])
    ctrl_bal = balanced(ctrl)[0]
    bound = float(np.max(peak_gains(ctrl_bal))) * ERROR_LIMIT_UNITS * UNIT_RAD
    text, _ = _filter("IXI_CONTROLLER", ctrl_bal, "C(z), eq. (7.2), of the error.", bound)
    parts.append(text)
    for index, plant in enumerate(PLANT_NAMES):
        _, ff, differenced = engine_design(plant)
        ff_bal, T_inv = balanced(ff)
        unit = T_inv @ np.linalg.solve(np.eye(ff.order) - ff.A, ff.B)
        what = "F(z)·z/(z − 1) of r_k − r_(k−1)" if differenced else "F(z) of r"
        macro = f"IXI_FEEDFORWARD_{plant.upper()}"
        gains = telescoped_gains(ff_bal) if differenced else peak_gains(ff_bal)
        bound = float(np.max(gains)) * REFERENCE_LIMIT_UNITS * UNIT_RAD
        comment = f"The {plant} plant's feedforward: {what}."
        text, state_bits = _filter(macro, ff_bal, comment, bound)
        steady, steady_shift = mantissas(unit * UNIT_RAD * 2.0**state_bits)
        parts.append("\n" + text)
        parts.append(f"#define {macro}_DIFFERENCED {int(differenced)}\n")
        parts.append("/* Its state at rest under a unit input, (I − A)⁻¹ B, per Q15 unit. */\n")
        parts.append(f"#define {macro}_STEADY {_ints(steady, 3)}, {steady_shift}\n")
        parts.append(f"#define IXI_PLANT_{plant.upper()} {index}\n")
    travel, blend = _ramp_tables()
    parts.append("\n/* The stop ramp at tick i of IXI_STOP_TICKS (τ = (i + 1) / N). */\n")
    parts.append(_table("IXI_RAMP_TRAVEL", travel))
    parts.append(_table("IXI_RAMP_BLEND", blend))
    parts.append("\n#endif\n")
    return "".join(parts)


_FLOAT = re.compile(r"-?\d+\.\d*(?:e[+-]\d+)?f")
_MANTISSA = re.compile(r"(?<![\d.])-?\d{7,}(?![\d.e])")
"""A fixed-point coefficient: an integer of seven digits or more (shifts and orders are less)."""


def same_header(a: str, b: str) -> bool:
    """Whether two headers agree: the same text around the numbers, each float literal within
    two float32 units in the last place and each fixed-point mantissa within 4 (of ~2^30)
    (LAPACK builds differ in the last bits)."""

    def skeleton(text: str) -> str:
        return _MANTISSA.sub("#", _FLOAT.sub("#", text))

    if skeleton(a) != skeleton(b):
        return False
    x = np.array([float(v[:-1]) for v in _FLOAT.findall(a)], dtype=np.float32)
    y = np.array([float(v[:-1]) for v in _FLOAT.findall(b)], dtype=np.float32)
    i = np.array([int(v) for v in _MANTISSA.findall(_FLOAT.sub("#", a))], dtype=np.int64)
    j = np.array([int(v) for v in _MANTISSA.findall(_FLOAT.sub("#", b))], dtype=np.int64)
    if x.shape != y.shape or i.shape != j.shape:
        return False
    ulp = np.spacing(np.maximum(np.abs(x), np.abs(y)))
    return bool(np.all(np.abs(x - y) <= 2 * ulp) and np.all(np.abs(i - j) <= 4))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=HEADER)
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is stale")
    args = parser.parse_args(argv)
    text = header()
    if args.check:
        current = args.output.read_text(encoding="utf-8") if args.output.exists() else ""
        if not same_header(current, text):
            print(f"{args.output} is stale: rerun {Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    args.output.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
