"""The discretised loop that the kernel runs: C(z), F(z) and the ZOH plant, per plant and rate."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy import signal

from engine.control.checks import ControlError
from engine.control.design import FeedforwardModel, controller, plant
from engine.control.loop_kernel import STATES, LoopSystem

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class StateSpace:
    """A discrete SISO system x⁺ = A x + B u, y = C x + D u, zero-padded to `STATES`."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: float

    def steady(self, u: FloatArray) -> FloatArray:
        """States (K, n) at rest under the constant inputs u (K,): x = (I − A)⁻¹ B u."""
        n = self.A.shape[0]
        x_unit = np.linalg.solve(np.eye(n) - self.A, self.B)
        return np.ascontiguousarray(np.outer(u, x_unit))


@dataclass(frozen=True)
class Design:
    """Everything the kernel needs for one plant at one rate, and the states at rest."""

    controller: StateSpace
    feedforward: StateSpace
    """F(z), or F(z)·z/(z − 1) where `system.ff_differenced`."""
    plant_hold: FloatArray
    """Velocity-model state at rest under a unit plant input."""
    hold_pct_per_rad: float
    """The plant's `Plant.hold_pct_per_rad`."""
    system: LoopSystem
    """The same systems as the kernel takes them, for one channel: `channel_system` stacks
    them (its (K,) fields here 0-d)."""


def _padded(matrix: FloatArray) -> FloatArray:
    """A state matrix or vector zero-padded to the kernel's `STATES` (extra states stay 0)."""
    n = STATES
    if max(matrix.shape) > n:
        raise ControlError(f"a system of order {max(matrix.shape)} exceeds the kernel's {n} states")
    out = np.zeros((n, n) if matrix.ndim == 2 else (n,))
    out[tuple(slice(0, k) for k in matrix.shape)] = matrix
    return out


def _discrete_ss(tf: signal.TransferFunction) -> StateSpace:
    A, B, C, D = signal.tf2ss(np.ravel(tf.num), np.ravel(tf.den))
    return StateSpace(
        A=_padded(np.asarray(A, dtype=np.float64)),
        B=_padded(np.asarray(B[:, 0], dtype=np.float64)),
        C=_padded(np.asarray(C[0], dtype=np.float64)),
        D=float(D[0, 0]),
    )


@lru_cache(maxsize=64)
def design(
    name: str,
    rate_hz: float,
    pole_scale: float = 1.0,
    feedforward: FeedforwardModel | None = None,
) -> Design:
    """The discretised loop of the plant model `name` (checked) at `rate_hz` (checked): with
    its resonance moved by `pole_scale` (`engine.control.plant`), and with `feedforward` in
    place of the nominal plant's inverse where one is given (a calibrated wheel's)."""
    model = plant(name, pole_scale=pole_scale)
    nominal = plant(name)
    dt_s = 1.0 / rate_hz
    plant_a, plant_b, plant_e, plant_f = held_increments(model.transfer, dt_s)
    n = plant_a.shape[0]
    # The controller and the feedforward are designed on the nominal plant, whatever the wheel,
    # unless a wheel brings its own feedforward.
    inverse = nominal.inverse if feedforward is None else feedforward.transfer
    ff = inverse.to_discrete(dt_s, method="bilinear")
    ff_num, ff_den = np.ravel(ff.num), np.ravel(ff.den)
    differenced = (
        nominal.hold_pct_per_rad == 0.0 if feedforward is None else feedforward.num[-1] == 0.0
    )
    if differenced:
        # F(z) has a zero at z = 1 (Tustin keeps s = 0 there), but its expanded coefficients
        # only sum to ~1e-12: a held pose would creep. Deflate it and difference the input.
        quotient, _ = np.polydiv(ff_num, [1.0, -1.0])
        ff_num = np.polymul(quotient, [1.0, 0.0])
    ctrl = _discrete_ss(controller(rate_hz))
    ffw = _discrete_ss(signal.TransferFunction(ff_num, ff_den, dt=dt_s))
    system = LoopSystem(
        ctrl_a=ctrl.A, ctrl_b=ctrl.B, ctrl_c=ctrl.C, ctrl_d=ctrl.D,
        ff_a=ffw.A, ff_b=ffw.B, ff_c=ffw.C, ff_d=np.array(ffw.D), ff_differenced=bool(differenced),
        plant_a=_padded(plant_a), plant_b=_padded(plant_b),
        plant_e=_padded(plant_e), plant_f=np.array(plant_f),
    )  # fmt: skip
    return Design(
        controller=ctrl,
        feedforward=ffw,
        plant_hold=_padded(np.asarray(np.linalg.solve(np.eye(n) - plant_a, plant_b), np.float64)),
        hold_pct_per_rad=model.hold_pct_per_rad,
        system=system,
    )


def held_increments(
    transfer: signal.TransferFunction, dt_s: float
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """(A, B, E, F) of a wheel's plant `transfer` (strictly proper, duty in, angle out) sampled
    with its input held: the velocity model V = s·P (proper) in controllable form steps
    z⁺ = A z + B v, and the angle's increment over the sample is E·z + F·v, the exact (ZOH)
    integral of the velocity, so that the kernel can clip the increment (the top speed)."""
    num = np.asarray(transfer.num, dtype=np.float64)
    den = np.asarray(transfer.den, dtype=np.float64)
    if den[-1] == 0.0:
        v_num, v_den = num, den[:-1]
    else:
        v_num, v_den = np.asarray(np.polymul(num, [1.0, 0.0]), np.float64), den
    Av, Bv, Cv, Dv = signal.tf2ss(v_num, v_den)
    n = Av.shape[0]
    A_aug = np.zeros((n + 1, n + 1))
    A_aug[:n, :n] = Av
    A_aug[n, :n] = Cv[0]
    B_aug = np.zeros((n + 1, 1))
    B_aug[:n] = Bv
    B_aug[n, 0] = Dv[0, 0]
    C_aug = np.zeros((1, n + 1))
    C_aug[0, n] = 1.0
    Ad, Bd, _, _, _ = signal.cont2discrete((A_aug, B_aug, C_aug, np.zeros((1, 1))), dt_s, "zoh")
    return Ad[:n, :n], Bd[:n, 0], Ad[n, :n], float(Bd[n, 0])


def channel_system(designs: list[Design]) -> tuple[LoopSystem, FloatArray, FloatArray]:
    """The kernel's system for channels with these designs, one a channel (all of one plant
    model and rate), with each channel's plant-at-rest state (K, `STATES`) and hold (K,).

    The controller is every channel's; the feedforward and the plant are stacked per channel.
    """
    first = designs[0].system
    if any(d.system.ff_differenced != first.ff_differenced for d in designs):
        raise ControlError("every wheel's feedforward must have a zero at s = 0, or none")

    def stacked(field: str) -> FloatArray:
        return np.ascontiguousarray(np.stack([getattr(d.system, field) for d in designs]))

    system = LoopSystem(
        ctrl_a=first.ctrl_a, ctrl_b=first.ctrl_b, ctrl_c=first.ctrl_c, ctrl_d=first.ctrl_d,
        ff_a=stacked("ff_a"), ff_b=stacked("ff_b"), ff_c=stacked("ff_c"),
        ff_d=np.array([d.system.ff_d for d in designs]),
        ff_differenced=first.ff_differenced,
        plant_a=stacked("plant_a"), plant_b=stacked("plant_b"), plant_e=stacked("plant_e"),
        plant_f=np.array([d.system.plant_f for d in designs]),
    )  # fmt: skip
    rest = np.ascontiguousarray(np.stack([d.plant_hold for d in designs]))
    hold = np.array([d.hold_pct_per_rad for d in designs])
    return system, rest, hold
