"""`ControlError` and the checks of array inputs, each naming the field, the value and the limit."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from engine.errors import IxiError
from engine.geometry import N_WHEELS

FloatArray = npt.NDArray[np.float64]

MAX_TIMESTAMP_EVENTS = 64
"""Most encoder events the time-stamping fit may use: far more than a smooth fit needs."""


class ControlError(IxiError):
    """A control design or simulation got a malformed input or a value past its limit."""


def check_finite(name: str, array: FloatArray) -> None:
    bad = ~np.isfinite(array)
    if bad.any():
        index = [int(i) for i in np.argwhere(bad)[0]]
        raise ControlError(f"{name}{index} = {array[tuple(index)]}: every value must be finite")


def numeric(name: str, values: object) -> FloatArray:
    """`values` as a fresh float64 array, or a `ControlError` naming `name`."""
    try:
        return np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"{name} must be a numeric array: {error}") from None


def checked_wheel_vector(name: str, values: object) -> FloatArray:
    """Six finite wheel values (6,) as a fresh float64 array."""
    array = numeric(name, values)
    if array.shape != (N_WHEELS,):
        raise ControlError(f"{name} must have shape (6,), got {array.shape}")
    check_finite(name, array)
    return array


def checked_per_wheel(name: str, values: object, positive: bool = False) -> FloatArray:
    """Finite per-wheel values, (6,) for every motion or (B, 6) for each, as a fresh array."""
    array = numeric(name, values)
    if not (array.shape == (N_WHEELS,) or (array.ndim == 2 and array.shape[1] == N_WHEELS)):
        raise ControlError(f"{name} must have shape (6,) or (B, 6), got {array.shape}")
    check_finite(name, array)
    if positive and (array <= 0).any():
        index = [int(i) for i in np.argwhere(array <= 0)[0]]
        raise ControlError(f"{name}{index} = {array[tuple(index)]}: every value must be > 0")
    return array


def per_motion(name: str, array: FloatArray, batch: int) -> FloatArray:
    """Checked per-wheel values (6,) or (B, 6) as a fresh (`batch`, 6) array."""
    if array.shape not in ((N_WHEELS,), (batch, N_WHEELS)):
        raise ControlError(f"{name} must have shape (6,) or ({batch}, 6), got {array.shape}")
    return np.array(np.broadcast_to(array, (batch, N_WHEELS)), dtype=np.float64)


def checked_per_motion(name: str, values: object, batch: int) -> FloatArray:
    """Finite per-wheel values (6,) or (`batch`, 6) as a fresh (`batch`, 6) array."""
    return per_motion(name, checked_per_wheel(name, values), batch)


def checked_dead_band(values: object, duty_limit_pct: float) -> FloatArray:
    """A dead band in duty %: a scalar, (6,) or (B, 6), each in [0, `duty_limit_pct`)."""
    array = numeric("dead_band_pct", values)
    scalar = array.ndim == 0
    checked = checked_per_wheel(
        "dead_band_pct", np.full(N_WHEELS, float(array)) if scalar else array
    )
    bad = (array < 0) | (array >= duty_limit_pct)
    if bad.any():
        index = [int(i) for i in np.argwhere(bad)[0]]
        where = "" if scalar else f"{index}"
        raise ControlError(
            f"dead_band_pct{where} = {array[tuple(index)]}: must be in [0, {duty_limit_pct:g})"
        )
    return checked


def check_estimator(
    events: int,
    order: int,
    names: tuple[str, str] = ("timestamp_events", "timestamp_order"),
) -> None:
    # Orders 1 and 2 only: the fit's next event (its horizon) is solved in closed form.
    n_name, m_name = names
    if not (isinstance(order, int) and not isinstance(order, bool) and order in (1, 2)):
        raise ControlError(f"{m_name} = {order!r}: must be 1 or 2")
    if not (isinstance(events, int) and order < events <= MAX_TIMESTAMP_EVENTS):
        raise ControlError(
            f"{n_name} = {events!r}: must be an integer in "
            f"[{m_name} + 1 = {order + 1}, {MAX_TIMESTAMP_EVENTS}]"
        )


def checked_switch(name: str, value: object) -> bool:
    """A boolean option as a Python bool (numpy's too): the kernels compile one variant."""
    if not isinstance(value, bool | np.bool_):
        raise ControlError(f"{name} = {value!r}: must be True or False")
    return bool(value)


def checked_ticks(value: object) -> int:
    """A capture timer's ticks a sample as an int in [0, 2³¹) (0: events timed exactly)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ControlError(f"capture_ticks_per_sample = {value!r}: must be an integer")
    if not 0 <= int(value) < 2**31:
        raise ControlError(f"capture_ticks_per_sample = {value}: must be in [0, 2**31)")
    return int(value)


def checked_references(references: object) -> FloatArray:
    """References as (B, M, 6) float64."""
    try:
        array = np.asarray(references, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ControlError(f"references must be a numeric array: {error}") from None
    if array.ndim == 2:
        array = array[np.newaxis]
    if array.ndim != 3 or array.shape[2] != N_WHEELS or array.shape[1] < 1:
        raise ControlError(
            "references must have shape (M, 6) or (B, M, 6) with M ≥ 1, "
            f"got {np.asarray(references).shape}"
        )
    check_finite("references", array)
    return array
