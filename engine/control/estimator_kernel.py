"""Numba kernels of the chapter-8 time-stamping estimator: record events, fit them, estimate.

Channels (wheels of motions) are independent and keep their estimator state in rows of the
arrays of an `EstimatorState`: the event ring buffers, the fit's coefficients and the columns
`DIRECTION` … `FIT` of its (K, `TRACK`) `track`. `engine.control.estimator` allocates that
state and checks the inputs; docs/control.md ("Time stamping") gives the estimator's rules and
the reasons for each.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from engine.control.jit import jit

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@jit
def count_of(angle_rad: float, step_rad: float) -> float:
    """The encoder count of an angle: round half up, so count boundaries lie at (j + ½)·step."""
    return math.floor(angle_rad / step_rad + 0.5)


# The time-stamping estimator's per-channel state: columns of a (K, TRACK) float array.
DIRECTION = 0
"""+1 or −1: the direction of the newest encoder event; 0 before the first."""
REVERSALS = 1
"""Consecutive events that each reversed the direction of the one before."""
SPEED = 2
"""|θ̇| at the newest event from the latest fit, rad/s; 0 until a fit gives one."""
T_LAST = 3
"""Time of the newest event, s."""
EDGE = 4
"""Position of the newest event: the count boundary it crossed, rad."""
HORIZON = 5
"""Time up to which the fit is trusted, s (see `on_events`)."""
FIT = 6
"""0: no fit; `ROUGH`: a fit that holds at its horizon; `SMOOTH`: one that glides to the count."""
TRACK = 7
"""Columns of the estimator's state."""
ROUGH = 1.0
SMOOTH = 2.0

HOVER_REVERSALS = 3
"""After this many reversals in a row the wheel hovers on one edge: its events carry no speed,
and the estimate is the count (at standstill the loop then is the count loop)."""
ROUGH_HORIZON = 0.75
"""A rough fit is trusted for this share of an encoder step at its speed after the newest
event, and held there: extrapolating a jerky wheel further overshoots it when it slows."""
SMOOTH_RESIDUAL = 0.005
"""A fit whose RMS residual over its events is below this share of a step is smooth: the wheel
moves as the polynomial says, so it is trusted until the next event it predicts."""
TURN_RESIDUAL = 0.02
"""A fit through a direction change is kept (a smooth turn inside a cell) only when it is
overdetermined, moves the new way and misses its events by less than this share of a step;
otherwise the events before the reversal are discarded."""
STALE_GLIDE = 0.5
"""When a smooth fit's predicted event is overdue, the estimate glides to the count over this
share of the time the fit predicted."""


class EstimatorState(NamedTuple):
    """Every channel's estimator state, rows of arrays updated in place by the kernels.

    The kernels take it as a plain tuple (`plain`) and unpack it in this order.
    """

    event_t: FloatArray
    """(K, n) ring buffer of event times, s; n is the fit's event count."""
    event_x: FloatArray
    """(K, n) ring buffer of event positions: the count boundaries crossed, rad."""
    head: IntArray
    """(K,) the buffer slot the next event goes to."""
    stored: IntArray
    """(K,) events in the buffer that the fit uses."""
    track: FloatArray
    """(K, `TRACK`) the newest event and the fit's trust, by the columns above."""
    coef: FloatArray
    """(K, m + 1) the fit's coefficients, lowest power first, in samples and rad."""
    normal: FloatArray
    """(m + 1, m + 1) scratch for the normal equations, shared by the channels."""


@jit
def _polyval(tau: float, coef: FloatArray, ch: int) -> float:
    value = 0.0
    for a in range(coef.shape[1] - 1, -1, -1):
        value = value * tau + coef[ch, a]
    return value


@jit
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
) -> bool:
    """Least squares of order `order` through channel `ch`'s stored events (thesis eq. 8.3).

    Solves the normal equations into `coef[ch]` (lowest power first, higher powers of the row
    set to 0) with time counted in samples from the newest event and positions from its
    boundary, so that the system stays well conditioned however long ago the events were.
    Not ok (False) with fewer than order + 1 events or a singular system.
    """
    if stored <= order:
        return False
    capacity = event_t.shape[1]
    newest = head - 1 if head > 0 else capacity - 1
    t_ref = event_t[ch, newest]
    x_ref = event_x[ch, newest]
    size = order + 1
    for a in range(coef.shape[1]):
        coef[ch, a] = 0.0
    for a in range(size):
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
            return False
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
    return True


@jit
def _residual(
    dt_s: float,
    event_t: FloatArray,
    event_x: FloatArray,
    ch: int,
    head: int,
    stored: int,
    coef: FloatArray,
) -> float:
    """RMS distance of channel `ch`'s stored events from its fit, rad."""
    capacity = event_t.shape[1]
    newest = head - 1 if head > 0 else capacity - 1
    k = newest
    acc = 0.0
    for _ in range(stored):
        tau = (event_t[ch, k] - event_t[ch, newest]) / dt_s
        miss = event_x[ch, k] - event_x[ch, newest] - _polyval(tau, coef, ch)
        acc += miss * miss
        k = k - 1 if k > 0 else capacity - 1
    return math.sqrt(acc / stored)


@jit
def _next_event(coef: FloatArray, ch: int, direction: float, step_rad: float) -> float:
    """Samples from the newest event until the fit (order ≤ 2) crosses the cell's far edge, or
    comes back to its near edge after turning: the next event it predicts; inf if none."""
    c0 = direction * coef[ch, 0]
    c1 = direction * coef[ch, 1]
    c2 = direction * coef[ch, 2] if coef.shape[1] > 2 else 0.0
    best = math.inf
    for target in (step_rad, 0.0):
        c = c0 - target
        disc = c1 * c1 - 4.0 * c2 * c
        if disc < 0.0:
            continue
        # The cancellation-free form: a near-linear fit (c2 ≈ 0) keeps its one finite root.
        q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
        for num, den in ((q, c2), (c, q)):
            if den == 0.0:
                continue
            root = num / den
            # Crossing outwards through the far edge, or inwards through the near one.
            if root > 1e-9 and ((c1 + 2.0 * c2 * root > 0.0) == (target > 0.0)):
                best = min(best, root)
    return best


@jit
def _record(
    c_from: float, direction: float, crossings: int, from_rad: float, to_rad: float,
    t0_s: float, dt_s: float, step_rad: float, ticks: int, ch: int, est: EstimatorState,
) -> tuple[int, int]:  # fmt: skip
    """Record the newest `capacity` of a sample's `crossings` events (`on_events`); the
    buffer's new head and stored count. With `ticks`, as the capture timer times them: its
    first and last edge as plant.event_ticks rounds them, those between evenly spaced in whole
    ticks, as firmware/core/estimator.c does."""
    event_t, event_x, head, stored = est[0], est[1], est[2], est[3]
    capacity = event_t.shape[1]
    h, m = head[ch], stored[ch]
    span = to_rad - from_rad
    first = last = gaps = 0
    if ticks > 0:
        first = int(np.rint(ticks * ((c_from + direction * 0.5) * step_rad - from_rad) / span))
        last_edge = (c_from + direction * (crossings - 0.5)) * step_rad
        last, gaps = int(np.rint(ticks * (last_edge - from_rad) / span)), crossings - 1
    for j in range(max(0, crossings - capacity), crossings):
        edge = (c_from + direction * (j + 0.5)) * step_rad
        if ticks > 0:
            back = (last - first) * (crossings - 1 - j)
            event_t[ch, h] = t0_s + dt_s * (last - (back + gaps // 2) // max(gaps, 1)) / ticks
        else:
            event_t[ch, h] = t0_s + dt_s * (edge - from_rad) / span
        event_x[ch, h] = edge
        h = h + 1 if h + 1 < capacity else 0
        m = min(m + 1, capacity)
    head[ch] = h
    return h, m


@jit
def on_events(
    c_from: float,
    c_to: float,
    from_rad: float,
    to_rad: float,
    t0_s: float,
    dt_s: float,
    step_rad: float,
    order: int,
    ticks: int,
    ch: int,
    est: EstimatorState,
) -> None:
    """Record channel `ch`'s encoder events of one sample interval and refit (chapter 8).

    The angle moves linearly from `from_rad` (count `c_from`) at `t0_s` to `to_rad` (count
    `c_to`) at `t0_s + dt_s`: an event is each instant it crosses a count boundary, timed by
    interpolation (the capture timer's stamp) and placed at the boundary itself, where the
    wheel exactly was. A direction change discards the older events unless a smooth turn
    explains them (`TURN_RESIDUAL`). The fit has order min(`order`, events − 1); it is trusted
    up to a horizon: the event it predicts for a smooth fit, `ROUGH_HORIZON` of a step at its
    speed for a rough one. With `ticks` > 0 the events are timed as a capture timer of `ticks`
    a sample times them (the firmware's): the first and the last edge to the nearest tick, those
    between evenly spaced in whole ticks (rounded half up), as `firmware/core/estimator.c`.
    """
    event_t, event_x, _, stored, track, coef, normal = est
    direction = 1.0 if c_to > c_from else -1.0
    reversed_ = direction != track[ch, DIRECTION]
    if reversed_:
        track[ch, REVERSALS] += 1.0
    else:
        track[ch, REVERSALS] = 0.0
    track[ch, DIRECTION] = direction
    capacity = event_t.shape[1]
    crossings = int(abs(c_to - c_from))
    h, m = _record(c_from, direction, crossings, from_rad, to_rad, t0_s, dt_s, step_rad, ticks,
                   ch, est)  # fmt: skip
    track[ch, T_LAST] = event_t[ch, h - 1 if h > 0 else capacity - 1]
    track[ch, EDGE] = event_x[ch, h - 1 if h > 0 else capacity - 1]
    used = min(order, m - 1)
    ok = used >= 1 and fit(dt_s, used, event_t, event_x, ch, h, m, normal, coef)
    # The residual says how well the polynomial explains the events; an exact fit (as many
    # events as coefficients) says nothing, and counts as rough.
    residual = math.inf
    if ok and m > used + 1:
        residual = _residual(dt_s, event_t, event_x, ch, h, m, coef)
    # A fit that moves against the newest event is wrong; through a reversal, only a smooth,
    # overdetermined turn may keep the events from before it.
    keep = ok and coef[ch, 1] * direction > 0.0
    if reversed_:
        keep = keep and residual < TURN_RESIDUAL * step_rad
    if not keep and (ok or reversed_):
        m = min(crossings, capacity)
        used = min(order, m - 1)
        ok = used >= 1 and fit(dt_s, used, event_t, event_x, ch, h, m, normal, coef)
        residual = math.inf
        if ok and m > used + 1:
            residual = _residual(dt_s, event_t, event_x, ch, h, m, coef)
    stored[ch] = m
    if not ok:
        # No fit: the speed of the last one stays, for the glide from the edge (a turn is
        # left about as fast as it was entered).
        track[ch, FIT] = 0.0
        return
    speed = abs(coef[ch, 1]) / dt_s
    track[ch, SPEED] = speed
    if residual < SMOOTH_RESIDUAL * step_rad:
        track[ch, FIT] = SMOOTH
        track[ch, HORIZON] = track[ch, T_LAST] + _next_event(coef, ch, direction, step_rad) * dt_s
    else:
        track[ch, FIT] = ROUGH
        track[ch, HORIZON] = track[ch, T_LAST] + ROUGH_HORIZON * step_rad / max(speed, 1e-300)


@jit
def estimate(
    t_s: float,
    raw_rad: float,
    step_rad: float,
    dt_s: float,
    coef: FloatArray,
    ch: int,
    track: FloatArray,
) -> float:
    """Channel `ch`'s time-stamped angle at `t_s` (eq. 8.4), in the raw count's cell.

    The count itself before the first event, while the wheel hovers on an edge
    (`HOVER_REVERSALS`), and after a reversal while no speed is known; after a reversal with a
    known speed, a glide from the edge to the count at that speed; else the fit, up to its
    horizon: a rough fit then holds, a smooth one glides to the count (`STALE_GLIDE`).
    """
    direction = track[ch, DIRECTION]
    if direction == 0.0 or track[ch, REVERSALS] >= HOVER_REVERSALS:
        return raw_rad
    t_last = track[ch, T_LAST]
    horizon = track[ch, HORIZON]
    kind = track[ch, FIT]
    half = 0.5 * step_rad
    if kind == 0.0:
        speed = track[ch, SPEED]
        if speed == 0.0:
            return raw_rad
        progress = min(speed * (t_s - t_last), half)
    else:
        tau = (min(t_s, horizon) - t_last) / dt_s
        progress = min(max(direction * _polyval(tau, coef, ch), 0.0), step_rad)
        if kind == SMOOTH and t_s > horizon:
            share = (t_s - horizon) / (STALE_GLIDE * max(horizon - t_last, dt_s))
            progress += min(share, 1.0) * (half - progress)
    progress = min(max(progress, 0.0), step_rad)
    value: float = track[ch, EDGE] + direction * progress
    return value


@jit
def run_estimator(
    angles: FloatArray,
    dt_s: float,
    step_rad: float,
    order: int,
    ticks: int,
    est: EstimatorState,
    out: FloatArray,
) -> None:
    """Time-stamp sampled true angles (M, K) offline, as the loop does, writing `out` (M, K);
    `ticks` as `on_events` takes it."""
    n_samples, n_channels = angles.shape
    _, _, _, _, track, coef, _ = est
    for ch in range(n_channels):
        count = count_of(angles[0, ch], step_rad)
        for k in range(n_samples):
            t_s = k * dt_s
            c_now = count_of(angles[k, ch], step_rad)
            if c_now != count:
                on_events(
                    count, c_now, angles[k - 1, ch], angles[k, ch], t_s - dt_s, dt_s, step_rad,
                    order, ticks, ch, est,
                )  # fmt: skip
                count = c_now
            out[k, ch] = estimate(t_s, c_now * step_rad, step_rad, dt_s, coef, ch, track)
