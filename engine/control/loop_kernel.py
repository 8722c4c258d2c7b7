"""The compiled step loop of the wheel control simulation: numba kernels over channels.

`engine.control.discrete` discretises the systems, `engine.control.loop` checks the inputs and
allocates the state; this module only runs them. Every discrete system arrives in state-space
form x⁺ = A x + B u, y = C x + D u (SISO: B and C are vectors, D a scalar), zero-padded to
`STATES`. Channels (wheels of motions) are independent and keep their states in rows of (K, n)
arrays, the time-stamping estimator's in an `EstimatorState`. The named tuples below say what
`advance` takes; it takes them as plain tuples (`plain`, which says why) and unpacks them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from engine.control import estimator_kernel
from engine.control.estimator_kernel import EstimatorState, count_of, estimate, on_events
from engine.control.jit import jit
from engine.kernel_stamp import code_stamp

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

STATES = 4
"""State dimension of every system `advance` takes; smaller systems come zero-padded."""


class LoopSystem(NamedTuple):
    """The discretised loop of K channels at one rate: what `engine.control.discrete` designs.

    The controller is every channel's; the feedforward and the plant are per channel (rows),
    since each wheel of a calibrated robot has its own (docs/identification.md)."""

    ctrl_a: FloatArray
    """(`STATES`, `STATES`) the controller C(z)'s A."""
    ctrl_b: FloatArray
    ctrl_c: FloatArray
    ctrl_d: float
    ff_a: FloatArray
    """(K, `STATES`, `STATES`) each channel's feedforward F(z)'s A."""
    ff_b: FloatArray
    ff_c: FloatArray
    ff_d: FloatArray
    """(K,) each channel's feedforward D."""
    ff_differenced: bool
    """The feedforward is F(z)·z/(z − 1) and takes r_k − r_(k−1): F's zero at z = 1 exactly."""
    plant_a: FloatArray
    """(K, `STATES`, `STATES`) ZOH step of each channel's plant velocity-model state."""
    plant_b: FloatArray
    plant_e: FloatArray
    """(K, `STATES`) angle increment over one step: Δθ = E·z + F·v, the exact ZOH integral."""
    plant_f: FloatArray
    """(K,)"""


class LoopSettings(NamedTuple):
    """One run's per-channel plant parameters, limits and switches."""

    gains: FloatArray
    """(K,) plant gain factor of each channel."""
    dead_band_pct: FloatArray
    """(K,) duty below which each channel's drive does not move its wheel."""
    dt_s: float
    step_rad: float
    """Encoder resolution."""
    max_step_rad: float
    """Largest angle increment in one sample: the top speed times `dt_s`."""
    duty_limit_pct: float
    feedforward: bool
    timestamping: bool
    """Feed back the time-stamped estimate instead of the count."""
    order: int
    """Order of the time-stamping fit."""
    capture_ticks: int
    """The capture timer's ticks a sample (0: events timed exactly)."""


class LoopState(NamedTuple):
    """Every channel's loop state, rows of arrays updated in place by `advance`."""

    xc: FloatArray
    """(K, `STATES`) controller states."""
    xf: FloatArray
    """(K, `STATES`) feedforward states."""
    xz: FloatArray
    """(K, `STATES`) plant velocity-model states."""
    theta_rad: FloatArray
    """(K,) true wheel angles, rad."""
    counts: FloatArray
    """(K,) encoder counts of `theta_rad`."""
    r_prev_rad: FloatArray
    """(K,) the reference of the sample before the next one, for the differenced feedforward."""
    estimator: EstimatorState


class LoopOutputs(NamedTuple):
    """The loop's signals (M, K), written by `advance`; see `engine.control.Simulation`."""

    angles: FloatArray
    measured: FloatArray
    duty: FloatArray
    saturated: BoolArray


@jit
def _output(c: FloatArray, x: FloatArray, ch: int, y: float) -> float:
    """y + C·x of channel `ch`, summed term by term in the order the loop always has."""
    for i in range(STATES):
        y += c[i] * x[ch, i]
    return y


@jit
def _update(
    a: FloatArray, b: FloatArray, x: FloatArray, ch: int, u: float, tmp: FloatArray
) -> None:
    """x ← A x + B u for channel `ch`, through the scratch vector `tmp`."""
    # Literal loop bounds (`STATES` is a compile-time constant): LLVM unrolls the tiny products.
    for i in range(STATES):
        acc = b[i] * u
        for j in range(STATES):
            acc += a[i, j] * x[ch, j]
        tmp[i] = acc
    for i in range(STATES):
        x[ch, i] = tmp[i]


# `advance` compiles in the estimator's kernels from another module (`engine.kernel_stamp`); a
# change in this file numba's cache notices by itself.
STAMP = code_stamp(estimator_kernel)
"""What the cached `advance` was compiled from."""

_Advance = Callable[[FloatArray, int, LoopSystem, LoopSettings, LoopState, LoopOutputs], None]


def _compile(stamp: str) -> _Advance:
    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def advance(
        references: FloatArray,
        k0: int,
        system: LoopSystem,
        settings: LoopSettings,
        state: LoopState,
        out: LoopOutputs,
    ) -> None:
        """Advance every channel by the M samples of `references` (M, K), from sample index `k0`.

        Per sample: measure (count, or time-stamped estimate), e = r − measured, command =
        feedforward(r) + controller(e), saturate, then advance the plant by one held-duty step;
        where |duty| is below the channel's dead band the drive does not move the wheel. `state`
        is updated in place and row k of `out` gets sample k: `engine.control.simulate` runs all
        samples in one call, `engine.control.WheelLoop` one sample a call, through this same code,
        so that the two agree bit for bit.
        """
        _ = stamp  # read, so that it is in the closure (see above)
        n_samples, n_channels = references.shape
        # Unpacked once: each read of a tuple's array costs a reference count, here none per sample.
        ctrl_a, ctrl_b, ctrl_c, ctrl_d, ff_a, ff_b, ff_c, ff_d, ff_differenced = system[:9]
        plant_a, plant_b, plant_e, plant_f = system[9:]
        gains, dead_band, dt_s, step_rad, max_step_rad = settings[:5]
        limit, use_ff, timestamping, order, ticks = settings[5:]
        xc, xf, xz, theta, counts, r_prev, est = state
        _, _, _, _, track, coef, _ = est
        angles, measured, duty, saturated = out
        tmp = np.empty(STATES)
        # Time outside, channels inside: each sample's channels are independent, so their
        # dependency chains overlap in the CPU instead of running one long chain after another.
        for k in range(n_samples):
            t_s = (k0 + k) * dt_s
            for ch in range(n_channels):
                th = theta[ch]
                seen = raw = counts[ch] * step_rad
                if timestamping:
                    seen = estimate(t_s, raw, step_rad, dt_s, coef, ch, track)
                r = references[k, ch]
                e = r - seen
                command = _output(ctrl_c, xc, ch, ctrl_d * e)
                _update(ctrl_a, ctrl_b, xc, ch, e, tmp)
                if use_ff:
                    # The differenced form takes r_k − r_(k−1).
                    rf = (
                        r - (references[k - 1, ch] if k > 0 else r_prev[ch])
                        if ff_differenced
                        else r
                    )
                    command = _output(ff_c[ch], xf, ch, command + ff_d[ch] * rf)
                    _update(ff_a[ch], ff_b[ch], xf, ch, rf, tmp)
                u = min(max(command, -limit), limit)
                angles[k, ch] = th
                measured[k, ch] = seen
                duty[k, ch] = u
                saturated[k, ch] = abs(command) > limit
                # Below its dead band the drive does not move the wheel: it holds it, as a piezo
                # friction drive holds unpowered, while the drive's own state relaxes unforced.
                held = abs(u) < dead_band[ch]
                v = 0.0 if held else gains[ch] * u
                delta = _output(plant_e[ch], xz, ch, plant_f[ch] * v)
                # The piezo slips beyond its top speed: the wheel gains no more than that.
                delta = 0.0 if held else min(max(delta, -max_step_rad), max_step_rad)
                _update(plant_a[ch], plant_b[ch], xz, ch, v, tmp)
                th_next = th + delta
                c_next = count_of(th_next, step_rad)
                # The fit changes only with new events; between them it is only re-evaluated.
                if timestamping and c_next != counts[ch]:
                    on_events(
                        counts[ch], c_next, th, th_next, t_s, dt_s, step_rad, order, ticks, ch, est
                    )
                theta[ch] = th_next
                counts[ch] = c_next
        if n_samples > 0:
            for ch in range(n_channels):
                r_prev[ch] = references[n_samples - 1, ch]

    return advance


advance = _compile(STAMP)
