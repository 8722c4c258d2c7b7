"""The compiled step loop of the wheel control simulation: numba kernels over channels.

`engine.control` designs the discrete systems and checks the inputs; this module only runs them.
Every discrete system arrives in state-space form x⁺ = A x + B u, y = C x + D u (SISO: B and C
are vectors, D a scalar), zero-padded to `STATES`. Channels (wheels of motions) are independent
and keep their states in rows of (K, n) arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_F = TypeVar("_F", bound=Callable[..., object])

STATES = 4
"""State dimension of every system `run_loop` takes; smaller systems come zero-padded."""


def _jit(func: _F) -> _F:
    # numba ships no type information; keep the Python signature visible to mypy.
    return cast(_F, numba.njit(cache=True, nogil=True, error_model="numpy")(func))


@_jit
def count_of(angle_rad: float, step_rad: float) -> float:
    """The encoder count of an angle: round half up, so count boundaries lie at (j + ½)·step."""
    return math.floor(angle_rad / step_rad + 0.5)


@_jit
def record_crossings(
    c_from: float,
    c_to: float,
    from_rad: float,
    to_rad: float,
    t0_s: float,
    dt_s: float,
    step_rad: float,
    event_t: FloatArray,
    event_x: FloatArray,
    ch: int,
    head: int,
    stored: int,
) -> tuple[int, int]:
    """Store channel `ch`'s encoder events of one sample interval in its ring buffer row.

    The angle moves linearly from `from_rad` (count `c_from`) at `t0_s` to `to_rad` (count
    `c_to`) at `t0_s + dt_s`; an event is each instant it crosses a count boundary, with the
    boundary itself as the position: that is where the wheel exactly was at the edge, so the fit
    carries no half-count bias. Returns the new (head, stored).
    """
    capacity = event_t.shape[1]
    direction = 1.0 if c_to > c_from else -1.0
    crossings = int(abs(c_to - c_from))
    # Only the newest `capacity` events can survive in the buffer.
    first = max(0, crossings - capacity)
    span = to_rad - from_rad
    for j in range(first, crossings):
        boundary = (c_from + direction * (j + 0.5)) * step_rad
        event_t[ch, head] = t0_s + dt_s * (boundary - from_rad) / span
        event_x[ch, head] = boundary
        head = head + 1 if head + 1 < capacity else 0
        stored = min(stored + 1, capacity)
    return head, stored


@_jit
def fit(
    dt_s: float,
    order: int,
    event_t: FloatArray,
    event_x: FloatArray,
    ch: int,
    head: int,
    stored: int,
    normal: FloatArray,
    coef: FloatArray,
) -> tuple[bool, float, float]:
    """Least squares of order `order` through channel `ch`'s stored events (thesis eq. 8.3).

    Solves the normal equations into `coef[ch]` (lowest power first) with time counted in
    samples from the newest event and positions from its boundary, so that the (order+1)²
    system stays well conditioned however long the wheel has stood still. Returns (ok, t_ref_s,
    x_ref_rad): not ok with fewer than order + 1 events or a singular system.
    """
    if stored <= order:
        return False, 0.0, 0.0
    capacity = event_t.shape[1]
    newest = head - 1 if head > 0 else capacity - 1
    t_ref = event_t[ch, newest]
    x_ref = event_x[ch, newest]
    size = order + 1
    for a in range(size):
        coef[ch, a] = 0.0
        for b in range(size):
            normal[a, b] = 0.0
    k = newest
    for _ in range(stored):
        tau = (event_t[ch, k] - t_ref) / dt_s
        dx = event_x[ch, k] - x_ref
        power_a = 1.0
        for a in range(size):
            coef[ch, a] += power_a * dx
            power_ab = power_a
            for b in range(size):
                normal[a, b] += power_ab
                power_ab *= tau
            power_a *= tau
        k = k - 1 if k > 0 else capacity - 1
    # Gaussian elimination with partial pivoting on the tiny system.
    for col in range(size):
        pivot = col
        for row in range(col + 1, size):
            if abs(normal[row, col]) > abs(normal[pivot, col]):
                pivot = row
        if abs(normal[pivot, col]) < 1e-12 * normal[0, 0]:
            return False, 0.0, 0.0
        if pivot != col:
            for b in range(size):
                normal[col, b], normal[pivot, b] = normal[pivot, b], normal[col, b]
            coef[ch, col], coef[ch, pivot] = coef[ch, pivot], coef[ch, col]
        for row in range(col + 1, size):
            factor = normal[row, col] / normal[col, col]
            for b in range(col, size):
                normal[row, b] -= factor * normal[col, b]
            coef[ch, row] -= factor * coef[ch, col]
    for row in range(size - 1, -1, -1):
        acc = coef[ch, row]
        for b in range(row + 1, size):
            acc -= normal[row, b] * coef[ch, b]
        coef[ch, row] = acc / normal[row, row]
    return True, t_ref, x_ref


@_jit
def evaluate(
    t_s: float,
    raw_rad: float,
    step_rad: float,
    dt_s: float,
    coef: FloatArray,
    ch: int,
    t_ref_s: float,
    x_ref_rad: float,
) -> float:
    """Channel `ch`'s fitted polynomial at `t_s` (eq. 8.4), bounded to the raw count's cell."""
    tau = (t_s - t_ref_s) / dt_s
    value = 0.0
    for a in range(coef.shape[1] - 1, -1, -1):
        value = value * tau + coef[ch, a]
    value += x_ref_rad
    # The true angle lies in the raw count's cell; extrapolation must not leave it.
    half = 0.5 * step_rad
    bounded: float = min(max(value, raw_rad - half), raw_rad + half)
    return bounded


@_jit
def run_loop(
    references: FloatArray,
    theta0: FloatArray,
    gains: FloatArray,
    ctrl_a: FloatArray,
    ctrl_b: FloatArray,
    ctrl_c: FloatArray,
    ctrl_d: float,
    ctrl_x0: FloatArray,
    ff_a: FloatArray,
    ff_b: FloatArray,
    ff_c: FloatArray,
    ff_d: float,
    ff_x0: FloatArray,
    use_ff: bool,
    ff_differenced: bool,
    plant_a: FloatArray,
    plant_b: FloatArray,
    plant_e: FloatArray,
    plant_f: float,
    plant_x0: FloatArray,
    dt_s: float,
    step_rad: float,
    max_step_rad: float,
    duty_limit_pct: float,
    timestamping: bool,
    n_events: int,
    order: int,
    angles: FloatArray,
    measured: FloatArray,
    duty: FloatArray,
    saturated: BoolArray,
) -> None:
    """Run the loop of every channel (column) of `references` (M, K), writing the outputs.

    Per sample k: measure (count, or time-stamped estimate), e = r − measured, command =
    feedforward(r) + controller(e), saturate, then advance the plant by one held-duty step. The
    plant state is the velocity model's state; the angle advances by the exact ZOH integral of
    the velocity over the step, clipped to ±`max_step_rad`. Initial states come in (K, n).
    """
    n_channels = references.shape[1]
    xc = ctrl_x0.copy()
    xf = ff_x0.copy()
    xz = plant_x0.copy()
    theta = theta0.copy()
    counts = np.empty(n_channels)
    for ch in range(n_channels):
        counts[ch] = count_of(theta[ch], step_rad)
    capacity = max(n_events, 1)
    event_t = np.zeros((n_channels, capacity))
    event_x = np.zeros((n_channels, capacity))
    head = np.zeros(n_channels, dtype=np.int64)
    stored = np.zeros(n_channels, dtype=np.int64)
    fitted = np.zeros(n_channels, dtype=np.bool_)
    t_ref = np.zeros(n_channels)
    x_ref = np.zeros(n_channels)
    coef = np.zeros((n_channels, order + 1))
    # Before the first sample the reference was r_0: the differenced feedforward starts at 0.
    r_prev = references[0].copy()
    advance(
        references, 0, r_prev, gains,
        ctrl_a, ctrl_b, ctrl_c, ctrl_d, ff_a, ff_b, ff_c, ff_d, use_ff, ff_differenced,
        plant_a, plant_b, plant_e, plant_f, dt_s, step_rad, max_step_rad, duty_limit_pct,
        timestamping, order,
        xc, xf, xz, theta, counts, event_t, event_x, head, stored, fitted, t_ref, x_ref, coef,
        angles, measured, duty, saturated,
    )  # fmt: skip


@_jit
def advance(
    references: FloatArray,
    k0: int,
    r_prev: FloatArray,
    gains: FloatArray,
    ctrl_a: FloatArray,
    ctrl_b: FloatArray,
    ctrl_c: FloatArray,
    ctrl_d: float,
    ff_a: FloatArray,
    ff_b: FloatArray,
    ff_c: FloatArray,
    ff_d: float,
    use_ff: bool,
    ff_differenced: bool,
    plant_a: FloatArray,
    plant_b: FloatArray,
    plant_e: FloatArray,
    plant_f: float,
    dt_s: float,
    step_rad: float,
    max_step_rad: float,
    duty_limit_pct: float,
    timestamping: bool,
    order: int,
    xc: FloatArray,
    xf: FloatArray,
    xz: FloatArray,
    theta: FloatArray,
    counts: FloatArray,
    event_t: FloatArray,
    event_x: FloatArray,
    head: npt.NDArray[np.int64],
    stored: npt.NDArray[np.int64],
    fitted: BoolArray,
    t_ref: FloatArray,
    x_ref: FloatArray,
    coef: FloatArray,
    angles: FloatArray,
    measured: FloatArray,
    duty: FloatArray,
    saturated: BoolArray,
) -> None:
    """Advance every channel by the M samples of `references` (M, K), from sample index `k0`.

    The loop's state lives in the arrays from `xc` to `coef`, updated in place, and `r_prev`
    (K,) is the reference of the sample before `k0`: `run_loop` runs all samples in one call,
    `engine.control.WheelLoop` one sample a call, through this same code, so that the two
    agree bit for bit.
    """
    n_samples, n_channels = references.shape
    # Literal loop bounds: LLVM unrolls the tiny matrix-vector products.
    n = STATES
    tmp = np.empty(n)
    normal = np.empty((order + 1, order + 1))
    # Time outside, channels inside: each sample's channels are independent, so their
    # dependency chains overlap in the CPU instead of running one long chain after another.
    for k in range(n_samples):
        t_s = (k0 + k) * dt_s
        for ch in range(n_channels):
            th = theta[ch]
            raw = counts[ch] * step_rad
            seen = raw
            if fitted[ch]:
                seen = evaluate(t_s, raw, step_rad, dt_s, coef, ch, t_ref[ch], x_ref[ch])
            r = references[k, ch]
            e = r - seen
            command = ctrl_d * e
            for i in range(n):
                command += ctrl_c[i] * xc[ch, i]
            for i in range(n):
                acc = ctrl_b[i] * e
                for j in range(n):
                    acc += ctrl_a[i, j] * xc[ch, j]
                tmp[i] = acc
            for i in range(n):
                xc[ch, i] = tmp[i]
            if use_ff:
                # The differenced form takes r_k − r_(k−1).
                rf = r - (references[k - 1, ch] if k > 0 else r_prev[ch]) if ff_differenced else r
                command += ff_d * rf
                for i in range(n):
                    command += ff_c[i] * xf[ch, i]
                for i in range(n):
                    acc = ff_b[i] * rf
                    for j in range(n):
                        acc += ff_a[i, j] * xf[ch, j]
                    tmp[i] = acc
                for i in range(n):
                    xf[ch, i] = tmp[i]
            u = min(max(command, -duty_limit_pct), duty_limit_pct)
            angles[k, ch] = th
            measured[k, ch] = seen
            duty[k, ch] = u
            saturated[k, ch] = abs(command) > duty_limit_pct
            v = gains[ch] * u
            delta = plant_f * v
            for i in range(n):
                delta += plant_e[i] * xz[ch, i]
            # The piezo slips beyond its top speed: the wheel gains no more than that.
            delta = min(max(delta, -max_step_rad), max_step_rad)
            for i in range(n):
                acc = plant_b[i] * v
                for j in range(n):
                    acc += plant_a[i, j] * xz[ch, j]
                tmp[i] = acc
            for i in range(n):
                xz[ch, i] = tmp[i]
            th_next = th + delta
            c_next = count_of(th_next, step_rad)
            # The fit changes only with new events; between them it is only re-evaluated.
            if timestamping and c_next != counts[ch]:
                h, m = record_crossings(
                    counts[ch], c_next, th, th_next, t_s, dt_s, step_rad,
                    event_t, event_x, ch, head[ch], stored[ch],
                )  # fmt: skip
                head[ch] = h
                stored[ch] = m
                ok, t0, x0 = fit(dt_s, order, event_t, event_x, ch, h, m, normal, coef)
                fitted[ch] = ok
                t_ref[ch] = t0
                x_ref[ch] = x0
            theta[ch] = th_next
            counts[ch] = c_next
    if n_samples > 0:
        for ch in range(n_channels):
            r_prev[ch] = references[n_samples - 1, ch]


@_jit
def run_estimator(
    angles: FloatArray,
    dt_s: float,
    step_rad: float,
    n_events: int,
    order: int,
    out: FloatArray,
) -> None:
    """Time-stamp sampled true angles (M, K) offline, as the loop does, writing `out` (M, K)."""
    n_samples, n_channels = angles.shape
    event_t = np.zeros((n_channels, n_events))
    event_x = np.zeros((n_channels, n_events))
    normal = np.empty((order + 1, order + 1))
    coef = np.zeros((n_channels, order + 1))
    for ch in range(n_channels):
        head = 0
        stored = 0
        fitted = False
        t_ref = 0.0
        x_ref = 0.0
        count = count_of(angles[0, ch], step_rad)
        for k in range(n_samples):
            t_s = k * dt_s
            theta = angles[k, ch]
            c_now = count_of(theta, step_rad)
            if c_now != count:
                head, stored = record_crossings(
                    count, c_now, angles[k - 1, ch], theta, t_s - dt_s, dt_s, step_rad,
                    event_t, event_x, ch, head, stored,
                )  # fmt: skip
                fitted, t_ref, x_ref = fit(
                    dt_s, order, event_t, event_x, ch, head, stored, normal, coef
                )
                count = c_now
            raw = c_now * step_rad
            out[k, ch] = (
                evaluate(t_s, raw, step_rad, dt_s, coef, ch, t_ref, x_ref) if fitted else raw
            )
