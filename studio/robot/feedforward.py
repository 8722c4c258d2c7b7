"""FEEDFORWARD: a wheel's own feedforward on the wire, the robot's checks of it, the host's wait.

The host sends a calibrated wheel's F(s) (`engine.control.FeedforwardModel`) rounded to float32,
with the C core's fixed-point F(z) computed from those same float32 values by
`studio.robot.fixed_point` (what gen_coefficients writes for the nominal one). The Python
reference runs the float32 F(s) through `engine.control` (the review's loop), the C core the
integers: the two differ as their nominal loops do, by the C loop's single precision.
docs/protocol.md, "FEEDFORWARD".
"""

from __future__ import annotations

import dataclasses
import threading

import numpy as np

from engine.control import ControlError, FeedforwardModel, RobotModel, plant
from engine.geometry import N_WHEELS
from studio.robot.errors import RobotError
from studio.robot.fixed_point import MANTISSA_LIMIT, FixedPointError, fixed_feedforward
from studio.robot.messages import FEEDFORWARD_NOMINAL, ErrorCode, Feedforward, Nak

COEFFICIENTS = 4
"""F(s) travels third order: four coefficients of num and of den, descending powers of s."""


class FeedforwardError(RobotError):
    """A feedforward that cannot be sent (not third order, out of float32 or the fixed point's
    range, the wrong kind for the robot's plant), or that the robot refused (`code`)."""

    def __init__(self, message: str, code: ErrorCode | None = None) -> None:
        super().__init__(message)
        self.code = code


def nominal_message(wheel: int) -> Feedforward:
    """FEEDFORWARD restoring wheel `wheel`'s nominal feedforward (the rest of the body 0)."""
    zeros3, zeros4 = (0, 0, 0), (0.0, 0.0, 0.0, 0.0)
    return Feedforward(wheel, FEEDFORWARD_NOMINAL, 0, 0, zeros4, zeros4, (0,) * 9, zeros3,
                       zeros3, 0, zeros3)  # fmt: skip


def float32_model(model: FeedforwardModel) -> FeedforwardModel:
    """`model` as it travels: num and den of four float32 coefficients each."""
    num, den = list(model.num), list(model.den)
    if len(den) != COEFFICIENTS:
        raise FeedforwardError(f"feedforward den = {model.den}: the robot runs third order only")
    num = [0.0] * (COEFFICIENTS - len(num)) + num
    with np.errstate(over="ignore"):
        single = np.array(num + den, dtype=np.float32)
    if not np.all(np.isfinite(single)):
        raise FeedforwardError(f"feedforward {model.num}/{model.den}: beyond float32's range")
    try:
        return FeedforwardModel(tuple(map(float, single[:4])), tuple(map(float, single[4:])))
    except ControlError as error:
        raise FeedforwardError(f"feedforward rounded to float32: {error}") from None


def feedforward_message(
    wheel: int, model: FeedforwardModel | None, plant_name: str | None = None
) -> Feedforward:
    """FEEDFORWARD installing `model` on `wheel` (None: the nominal feedforward again), checked
    against `plant_name`'s loop where given; `FeedforwardError` for what cannot go."""
    if not (isinstance(wheel, int) and 0 <= wheel < N_WHEELS):
        raise FeedforwardError(f"wheel = {wheel!r}: must be 0 to {N_WHEELS - 1}")
    if model is None:
        return nominal_message(wheel)
    single = float32_model(model)
    differenced = single.num[-1] == 0.0
    if plant_name is not None and differenced != nominal_differenced(plant_name):
        kind = "a zero at s = 0 (num[-1] == 0)" if not differenced else "none"
        raise FeedforwardError(
            f"feedforward num = {model.num}: the {plant_name} plant's feedforward has {kind}"
        )
    try:
        # The discrete form depends on the model alone (which kind: its zero at s = 0).
        fixed = fixed_feedforward("integrating" if differenced else "identified", single)
    except FixedPointError as error:
        raise FeedforwardError(f"feedforward {single.num}/{single.den}: {error}") from None
    f = fixed.filter
    return Feedforward(
        wheel, 0, fixed.steady_shift, 0, single.num, single.den,
        tuple(v for row in f.a for v in row), f.b, f.c, f.d, fixed.steady,
    )  # fmt: skip


def installable(robot: RobotModel) -> tuple[RobotModel, tuple[str, ...]]:
    """`robot` with the feedforwards a robot can take (the nominal one on the other wheels),
    and why each other wheel keeps the nominal one, in words."""
    wheels, refused = [], []
    for index, wheel in enumerate(robot.wheels):
        if wheel.feedforward is not None:
            try:
                feedforward_message(index, wheel.feedforward, robot.plant)
            except FeedforwardError as error:
                why = str(error).rsplit(": ", 1)[-1]  # the limit, without the coefficients
                refused.append(f"wheel {index} keeps the nominal feedforward: its refit is "
                               f"outside the firmware's fixed point ({why})")  # fmt: skip
                wheel = dataclasses.replace(wheel, feedforward=None)
        wheels.append(wheel)
    return dataclasses.replace(robot, wheels=tuple(wheels)), tuple(refused)


def nominal_differenced(plant_name: str) -> bool:
    """Whether `plant_name`'s loop runs its feedforward on differenced references (an
    integrating plant: F has a zero at s = 0)."""
    return plant(plant_name).hold_pct_per_rad == 0.0


def _hurwitz(den: tuple[float, ...]) -> bool:
    """a0 s³ + a1 s² + a2 s + a3 stable: every coefficient of a0's sign, a1·a2 > a0·a3, the
    products in float32 (firmware/core/feedforward.c does the same)."""
    a = np.array(den, dtype=np.float32)
    same = a[1:] > 0 if a[0] > 0 else a[1:] < 0
    with np.errstate(over="ignore", under="ignore"):
        return bool(np.all(same) and a[1] * a[2] > a[0] * a[3])


def feedforward_valid(message: Feedforward, differenced: bool) -> bool:
    """What the robot takes (else NAK PARAMETER), alike in both firmwares: wheel 0–5, flags
    the nominal bit at most, reserved 0; unless nominal, F(s) finite, third order, stable, with
    num[3] == 0 exactly where the loop is `differenced` and only there, every integer of the
    fixed point within ±2³⁰ and the steady shift 1 … 62."""
    if message.wheel >= N_WHEELS or message.flags & ~FEEDFORWARD_NOMINAL or message.reserved:
        return False
    if message.flags & FEEDFORWARD_NOMINAL:
        return True
    floats = message.num + message.den
    if not all(np.isfinite(floats)) or message.den[0] == 0.0 or not _hurwitz(message.den):
        return False
    if (message.num[3] == 0.0) != differenced or not 1 <= message.steady_shift <= 62:
        return False
    ints = (*message.a, *message.b, *message.c, message.d, *message.steady)
    return all(abs(v) < MANTISSA_LIMIT for v in ints)


def installed_model(message: Feedforward) -> FeedforwardModel | None:
    """The model a valid FEEDFORWARD installs (None: the nominal one)."""
    if message.flags & FEEDFORWARD_NOMINAL:
        return None
    return FeedforwardModel(message.num, message.den)


class FeedforwardRequest:
    """The host's wait for the robot's answer to one FEEDFORWARD (set by the link's IO thread)."""

    def __init__(self, message: Feedforward) -> None:
        self.message = message
        self._done = threading.Event()
        self._error: RobotError | None = None

    def acknowledged(self) -> None:
        self._done.set()

    def on_nak(self, nak: Nak) -> None:
        code = ErrorCode(nak.error) if nak.error in ErrorCode._value2member_map_ else None
        name = code.name if code is not None else str(nak.error)
        reasons = {ErrorCode.BAD_STATE: ": it takes one only when idle, holding or e-stopped",
                   ErrorCode.PARAMETER: ": a model it cannot run"}  # fmt: skip
        why = reasons.get(code or ErrorCode.NONE, "")
        self.fail(FeedforwardError(
            f"the robot refused wheel {self.message.wheel}'s feedforward ({name}){why}", code
        ))  # fmt: skip

    def fail(self, error: RobotError) -> None:
        if not self._done.is_set():
            self._error = error
            self._done.set()

    def wait(self, timeout_s: float) -> None:
        """Until acknowledged; raises what failed it, or `FeedforwardError` after `timeout_s`."""
        if not self._done.wait(timeout_s):
            raise FeedforwardError(f"no answer to wheel {self.message.wheel}'s FEEDFORWARD")
        if self._error is not None:
            raise self._error
