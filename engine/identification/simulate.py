"""`simulate_experiment`: thesis figure 6.3 run on a `RobotModel` with the firmware's arithmetic.

Every reference is 0 and each wheel has the proportional controller of the identification; per
sample k, in the firmwares' integer wire units (docs/protocol.md):

    count   = ⌊θ / 0.005 + ½⌋                       the encoder (round half up)
    e_units = −100 · count                            50 µrad units
    c_units = round_half_away(kp_units · e_units / 20000)     0.01 % units; kp_units in 0.01 %/rad
    u_units = clamp(c_units + n_units, ±5000)         n on the excited wheel only
    duty    = u_units / 100 %, held for one sample by the plant

and the plant step is `studio.robot.cfirmware.plant.WheelPlant.advance` (the kernel's, operation
for operation in the same order): v = 0 where |duty| < dead band (held: the angle does not move,
the velocity state still evolves with v = 0) else g·duty; Δθ = E·z + F·v clipped to the top
speed; z⁺ = A·z + B·v; with each wheel's matrices from `engine.control.discrete.design`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from engine.control import ENCODER_STEP_RAD, RATE_HZ, SPEED_LIMIT_RAD_S, RobotModel
from engine.control.discrete import channel_system, design
from engine.errors import IdentificationError
from engine.geometry import N_WHEELS
from engine.identification.noise import MAX_AMPLITUDE_UNITS, noise_units
from engine.identification.record import Experiment

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

DUTY_UNIT_PCT = 0.01
"""The wire's duty unit: 0.01 % of the PWM period."""
ERROR_UNIT_RAD = 50e-6
"""The wire's error unit, 50 µrad: an encoder step is 100 of them."""
KP_UNIT_PCT_PER_RAD = 0.01
"""The wire's proportional gain unit, 0.01 %/rad: the thesis's 15 %/rad is 1500."""
MAX_KP_UNITS = 0xFFFF
"""IDENTIFY carries the gain in 16 bits: up to 655.35 %/rad."""
KP_DIVISOR = 20000
"""kp_units · e_units / 20000 is the duty in 0.01 % units: (0.01 %/rad)·(5e-5 rad)/(0.01 %)."""
ERROR_UNITS_PER_COUNT = round(ENCODER_STEP_RAD / ERROR_UNIT_RAD)
"""The encoder's 0.005 rad step in the wire's 50 µrad: 100."""


def controller_units(kp_units: int, error_units: IntArray) -> IntArray:
    """kp · e / 20,000 rounded half away from zero: the controller's output, 0.01 % of duty,
    in integers as the firmwares compute it (`_run_wheel` inlines the same, per sample)."""
    magnitude = (np.abs(kp_units * error_units) + KP_DIVISOR // 2) // KP_DIVISOR
    out: IntArray = np.sign(error_units) * magnitude
    return out


def wire_units(name: str, value: float, unit: float, limit: int) -> int:
    """`value` in whole wire units of `unit`, in [0, limit]; anything else names the field."""
    units = float(value) / unit
    whole = round(units) if math.isfinite(units) else 0
    if not (math.isfinite(units) and abs(units - whole) < 1e-6 and 0 <= whole <= limit):
        raise IdentificationError(
            f"{name} = {value!r}: must be a whole multiple of {unit:g} in [0, {limit * unit:g}]"
        )
    return int(whole)


def simulate_experiment(
    robot: RobotModel,
    wheel: int,
    *,
    kp_pct_per_rad: float = 15.0,
    amplitude_pct: float,
    samples: int,
    seed: int,
    initial_angles_rad: object = None,
) -> Experiment:
    """The identification experiment with noise on `wheel`, as the robot's firmware runs it.

    The wheels start at rest at `initial_angles_rad` ((6,), default 0; the state that holds
    them there, as `WheelPlant.rest`). The model has no coupling between wheels, so each wheel's
    loop is run alone; a wheel at rest at 0 with no noise stays exactly there (its count, error
    and duty stay 0), so it is not stepped at all.
    """
    if not (isinstance(wheel, int | np.integer) and 0 <= wheel < N_WHEELS):
        raise IdentificationError(f"wheel = {wheel!r}: must be an integer in [0, {N_WHEELS})")
    if not (isinstance(samples, int | np.integer) and samples >= 0):
        raise IdentificationError(f"samples = {samples!r}: must be an integer >= 0")
    kp_units = wire_units("kp_pct_per_rad", kp_pct_per_rad, KP_UNIT_PCT_PER_RAD, MAX_KP_UNITS)
    amplitude_units = wire_units("amplitude_pct", amplitude_pct, DUTY_UNIT_PCT, MAX_AMPLITUDE_UNITS)
    start = _initial_angles(initial_angles_rad)
    noise = noise_units(seed, amplitude_units, int(samples))
    designs = [design(robot.plant, float(RATE_HZ), w.pole_scale) for w in robot.wheels]
    system, rest, hold = channel_system(designs)
    error_units = np.zeros((samples, N_WHEELS), dtype=np.int64)
    input_units = np.zeros((samples, N_WHEELS), dtype=np.int64)
    for w in range(N_WHEELS):
        if w != wheel and start[w] == 0.0:
            continue
        wheel_model = robot.wheels[w]
        # WheelPlant.rest: the velocity state that holds the wheel where it starts.
        z0 = (start[w] * hold[w]) * rest[w]
        error_units[:, w], input_units[:, w] = _run_wheel(
            noise if w == wheel else np.zeros(samples, dtype=np.int64),
            kp_units,
            float(start[w]),
            [float(v) for v in z0],
            (system.plant_a[w], system.plant_b[w], system.plant_e[w], float(system.plant_f[w])),
            wheel_model.gain,
            wheel_model.dead_band_pct,
        )
    return Experiment(
        wheel=int(wheel),
        # As the host builds it from the robot's report (studio.robot.identify): units / 100
        # is the nearest double to each percentage, × 0.01 not always.
        kp_pct_per_rad=kp_units / 100,
        noise_pct=noise / 100,
        error_rad=error_units.astype(np.float64) * ERROR_UNIT_RAD,
        input_pct=input_units / 100,
        rate_hz=float(RATE_HZ),
    )


def _initial_angles(value: object) -> FloatArray:
    if value is None:
        return np.zeros(N_WHEELS)
    angles = np.asarray(value, dtype=np.float64)
    if angles.shape != (N_WHEELS,) or not np.all(np.isfinite(angles)):
        raise IdentificationError(
            f"initial_angles_rad = {value!r}: must be {N_WHEELS} finite angles (rad)"
        )
    if np.any(np.abs(angles) > math.pi / 2):
        raise IdentificationError(
            f"initial_angles_rad = {value!r}: each must be within ±π/2 rad (the wheel's range)"
        )
    return angles


def _run_wheel(
    noise: IntArray,
    kp_units: int,
    theta: float,
    z: list[float],
    matrices: tuple[FloatArray, FloatArray, FloatArray, float],
    gain: float,
    dead_band_pct: float,
) -> tuple[IntArray, IntArray]:
    """One wheel's loop, sample by sample, in Python floats and ints: the same IEEE operations,
    in the same order, as `WheelPlant.advance`'s numpy ones, so bit for bit the same angles.

    Unrolled over the kernel's four states (`STATES`): 30,000 samples take about 0.1 s, where
    numpy on six-element arrays, as WheelPlant steps them, takes about 0.5 s (its per-call
    overhead, not the arithmetic)."""
    a_matrix, b_vector, e_vector, f = matrices
    a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33 = (
        float(v) for v in np.ravel(a_matrix)
    )
    b0, b1, b2, b3 = (float(v) for v in b_vector)
    e0, e1, e2, e3 = (float(v) for v in e_vector)
    z0, z1, z2, z3 = z
    limit = SPEED_LIMIT_RAD_S / RATE_HZ
    step = ENCODER_STEP_RAD
    per_count = ERROR_UNITS_PER_COUNT
    divisor = KP_DIVISOR
    half = divisor // 2
    top = MAX_AMPLITUDE_UNITS
    errors = [0] * len(noise)
    inputs = [0] * len(noise)
    for k, n_units in enumerate(noise.tolist()):
        e_units = -per_count * math.floor(theta / step + 0.5)
        product = kp_units * e_units
        # Round half away from zero, in integers as the firmwares do.
        c_units = (product + half) // divisor if product >= 0 else -((half - product) // divisor)
        u_units = min(max(c_units + n_units, -top), top)
        errors[k] = e_units
        inputs[k] = u_units
        duty = u_units / 100.0
        held = abs(duty) < dead_band_pct
        v = 0.0 if held else gain * duty
        # WheelPlant's order: Δθ = (((F·v + E0 z0) + E1 z1) + E2 z2) + E3 z3, z⁺_i likewise.
        delta = f * v + e0 * z0 + e1 * z1 + e2 * z2 + e3 * z3
        delta = 0.0 if held else min(max(delta, -limit), limit)
        z0, z1, z2, z3 = (
            v * b0 + z0 * a00 + z1 * a01 + z2 * a02 + z3 * a03,
            v * b1 + z0 * a10 + z1 * a11 + z2 * a12 + z3 * a13,
            v * b2 + z0 * a20 + z1 * a21 + z2 * a22 + z3 * a23,
            v * b3 + z0 * a30 + z1 * a31 + z2 * a32 + z3 * a33,
        )
        theta = theta + delta
    return np.array(errors, dtype=np.int64), np.array(inputs, dtype=np.int64)
