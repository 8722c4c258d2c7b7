"""The wheel loops run: `simulate` over whole motions, `WheelLoop` one sample at a time."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from engine.control import loop_kernel
from engine.control.checks import checked_per_motion, checked_references, checked_wheel_vector
from engine.control.design import (
    DUTY_LIMIT_PCT,
    ENCODER_STEP_RAD,
    SPEED_LIMIT_RAD_S,
    quantize,
)
from engine.control.discrete import Design, channel_system, design
from engine.control.estimator import estimator_state
from engine.control.jit import plain
from engine.control.loop_kernel import LoopOutputs, LoopSettings, LoopState, LoopSystem
from engine.control.options import LoopOptions
from engine.geometry import N_WHEELS

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_S = TypeVar("_S", bound=np.generic)

_DEFAULT_OPTIONS = LoopOptions()


@dataclass(frozen=True)
class Simulation:
    """The loop's signals, sample by sample, shaped like the references: (M, 6) or (B, M, 6)."""

    angles: FloatArray
    """True wheel angles in rad."""
    measured: FloatArray
    """What the controller saw, rad: the quantized count, or the time-stamped estimate."""
    duty: FloatArray
    """Duty in percent after saturation, held from this sample to the next."""
    saturated: BoolArray
    """True where the unsaturated command exceeded ±`DUTY_LIMIT_PCT`."""


@dataclass(frozen=True)
class LoopStep:
    """One sample of the six wheel loops: row k of a `Simulation`, each (6,)."""

    angles: FloatArray
    """True wheel angles at this sample, rad (before the plant advances)."""
    measured: FloatArray
    """What the controller saw, rad."""
    duty: FloatArray
    """Duty in percent after saturation, held until the next sample."""
    saturated: BoolArray
    """True where the unsaturated command exceeded ±`DUTY_LIMIT_PCT`."""


def simulate(
    references: object, options: LoopOptions | None = None, initial_angles: object = None
) -> Simulation:
    """Run the wheel loops on wheel-angle references (M, 6) rad, or (B, M, 6) for B motions.

    `options` (None: `LoopOptions()`, the review's loop) say how; their per-wheel values are
    (6,) or (B, 6). `initial_angles` (6,) or (B, 6) are the true angles at the first sample
    (None: the first references). At the start the wheel is at rest: the plant's state is the
    one that holds the initial angle, and the controller and feedforward states are at steady
    state for their first inputs, so a constant reference on the encoder grid gives zero error
    and a steady duty (zero for the integrating plant).
    """
    refs = checked_references(references)
    batch, n_samples = refs.shape[0], refs.shape[1]
    theta0 = (
        refs[:, 0, :].copy()
        if initial_angles is None
        else checked_per_motion("initial_angles", initial_angles, batch)
    )
    channels = batch * N_WHEELS
    # (B, M, 6) → (M, B·6): one column per wheel of every motion.
    ref_cols = np.ascontiguousarray(refs.transpose(1, 0, 2).reshape(n_samples, channels))
    loop = plain(_start(options, batch, ref_cols[0], theta0.reshape(channels)))
    out = _outputs(n_samples, channels)
    loop_kernel.advance(ref_cols, 0, *loop, plain(out))
    single = np.asarray(references).ndim == 2
    return Simulation(
        angles=_unflattened(out.angles, batch, single),
        measured=_unflattened(out.measured, batch, single),
        duty=_unflattened(out.duty, batch, single),
        saturated=_unflattened(out.saturated, batch, single),
    )


class WheelLoop:
    """The six wheel loops of `simulate`, stepped one sample at a time: a real-time controller.

    ``WheelLoop(r0, options)`` starts at rest exactly as ``simulate(references, options)`` does
    with ``references[0] == r0``, and ``step(references[k])`` for k = 0, 1, ... returns row k of
    that simulation, bit for bit: both run the same compiled kernel on the same discretised
    systems from the same state. The options' per-wheel values are (6,) here.
    """

    def __init__(
        self,
        first_references: object,
        options: LoopOptions | None = None,
        initial_angles: object = None,
    ) -> None:
        r_first = checked_wheel_vector("first_references", first_references)
        theta = (
            r_first.copy()
            if initial_angles is None
            else checked_per_motion("initial_angles", initial_angles, 1)[0]
        )
        loop = _start(options, 1, r_first, theta)
        self._state = loop[2]
        self._loop = plain(loop)
        self._k = 0

    @property
    def samples(self) -> int:
        """Samples stepped so far."""
        return self._k

    @property
    def angles(self) -> FloatArray:
        """(6,) the true wheel angles now, rad: where the next `step` starts."""
        return self._state.theta_rad.copy()

    def step(self, references: object) -> LoopStep:
        """Run one sample towards the wheel-angle references (6,) rad; the plant advances."""
        row = np.ascontiguousarray(checked_wheel_vector("references", references)[np.newaxis])
        # One buffer for the three float signals: this runs at 500 Hz, every µs shows.
        values = np.empty((3, 1, N_WHEELS))
        saturated = np.empty((1, N_WHEELS), dtype=np.bool_)
        out = LoopOutputs(values[0], values[1], values[2], saturated)
        loop_kernel.advance(row, self._k, *self._loop, plain(out))
        self._k += 1
        return LoopStep(
            angles=values[0, 0], measured=values[1, 0], duty=values[2, 0], saturated=saturated[0]
        )


def _start(
    options: LoopOptions | None, batch: int, r0: FloatArray, theta0: FloatArray
) -> tuple[LoopSystem, LoopSettings, LoopState]:
    """The kernel's system, settings and state for `batch` motions at rest: the wheels (B·6,)
    at `theta0`, the controller settled on its first error r0 − count(θ0), the feedforward on
    r0. The one place that sets up a loop, so that `simulate` and `WheelLoop` start alike."""
    options = _DEFAULT_OPTIONS if options is None else options
    system, rest, hold = _systems(options, batch)
    settings = LoopSettings(
        gains=options.gains(batch).reshape(-1),
        dead_band_pct=options.dead_band(batch).reshape(-1),
        dt_s=1.0 / options.rate_hz,
        step_rad=ENCODER_STEP_RAD,
        max_step_rad=SPEED_LIMIT_RAD_S / options.rate_hz,
        duty_limit_pct=DUTY_LIMIT_PCT,
        feedforward=options.feedforward,
        timestamping=options.timestamping,
        order=options.timestamp_order,
        capture_ticks=options.capture_ticks_per_sample,
    )
    nominal = design(options.plant, options.rate_hz)
    ff_inputs = np.zeros_like(r0) if system.ff_differenced else r0
    state = LoopState(
        xc=nominal.controller.steady(r0 - quantize(theta0)),
        xf=_steady(system.ff_a, system.ff_b, ff_inputs),
        # Plant input v = gain·duty; the state that holds θ0 is the nominal one for v = θ0/P(0).
        xz=np.ascontiguousarray((theta0 * hold)[:, np.newaxis] * rest),
        theta_rad=theta0.copy(),
        counts=np.floor(theta0 / ENCODER_STEP_RAD + 0.5),
        # Before the first sample the reference was r0: the differenced feedforward starts at 0.
        r_prev_rad=r0.copy(),
        estimator=estimator_state(r0.size, options.timestamp_events, options.timestamp_order),
    )
    return system, settings, state


def _systems(options: LoopOptions, batch: int) -> tuple[LoopSystem, FloatArray, FloatArray]:
    """Every channel's system (`channel_system`), designed once per distinct wheel."""
    scales = options.pole_scales(batch).reshape(-1)
    models = options.feedforward_models or (None,) * N_WHEELS
    cache: dict[tuple[float, int], Design] = {}
    designs = []
    for ch, scale in enumerate(scales.tolist()):
        wheel = ch % N_WHEELS
        key = (scale, wheel if models[wheel] is not None else -1)
        if key not in cache:
            cache[key] = design(options.plant, options.rate_hz, scale, models[wheel])
        designs.append(cache[key])
    return channel_system(designs)


def _steady(a: FloatArray, b: FloatArray, u: FloatArray) -> FloatArray:
    """Per-channel states (K, n) at rest under constant inputs u (K,): x = (I − A)⁻¹ B u."""
    n = a.shape[1]
    unit = np.linalg.solve(np.eye(n) - a, b[..., np.newaxis])[..., 0]
    return np.ascontiguousarray(unit * u[:, np.newaxis])


def _outputs(n_samples: int, channels: int) -> LoopOutputs:
    """Room for the loop's signals (M, K)."""
    return LoopOutputs(
        angles=np.empty((n_samples, channels)),
        measured=np.empty((n_samples, channels)),
        duty=np.empty((n_samples, channels)),
        saturated=np.empty((n_samples, channels), dtype=np.bool_),
    )


def _unflattened(cols: npt.NDArray[_S], batch: int, single: bool) -> npt.NDArray[_S]:
    """(M, B·6) columns back to (B, M, 6), or (M, 6) for a single motion."""
    if single:
        return cols
    n_samples = cols.shape[0]
    return np.ascontiguousarray(cols.reshape(n_samples, batch, N_WHEELS).transpose(1, 0, 2))
