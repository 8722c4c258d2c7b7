"""`LoopOptions`: how `simulate` and `WheelLoop` run the wheel loops, checked once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from engine.control.checks import (
    ControlError,
    check_estimator,
    checked_dead_band,
    checked_per_wheel,
    checked_switch,
    checked_ticks,
    per_motion,
)
from engine.control.design import (
    DEFAULT_GAIN_SPREAD,
    DEFAULT_PLANT,
    DUTY_LIMIT_PCT,
    RATE_HZ,
    TIMESTAMP_EVENTS,
    TIMESTAMP_ORDER,
    FeedforwardModel,
    checked_plant_name,
    checked_rate,
)

FloatArray = npt.NDArray[np.float64]


# eq=False: the per-wheel fields may be arrays, which have no single truth value to compare.
@dataclass(frozen=True, eq=False)
class LoopOptions:
    """The options of the six wheel loops per motion, shared by `simulate` and `WheelLoop`.

    The defaults are the review's loop. Every field is checked when the options are made: a
    bad one raises a `ControlError` that names the field, its value and the limit. The
    controller and the feedforward stay designed on the nominal plant whatever the gain spread.
    """

    plant: str = DEFAULT_PLANT
    """The plant model, one of `PLANTS`."""
    feedforward: bool = True
    """Add the feedforward F(z) of the reference to the controller's duty."""
    timestamping: bool = False
    """Feed back the chapter-8 time-stamped estimate instead of the raw count."""
    gain_spread: npt.ArrayLike | None = None
    """Each wheel's plant gain factor, (6,) for every motion or (B, 6) for each of B motions,
    each > 0 (None: `DEFAULT_GAIN_SPREAD`; ones: the nominal plant). Once made, the checked
    values: a read-only float64 array."""
    rate_hz: float = RATE_HZ
    """Control rate: the references' samples are 1/`rate_hz` apart."""
    timestamp_events: int = TIMESTAMP_EVENTS
    """Encoder events the time-stamping fit uses, in [`timestamp_order` + 1, 64]."""
    timestamp_order: int = TIMESTAMP_ORDER
    """Polynomial order of the time-stamping fit, 1 or 2."""
    capture_ticks_per_sample: int = 0
    """How encoder events are timed: 0, exactly (the review's); N > 0, as a robot's capture
    timer of N ticks a sample does (the IXI-Play's: `CAPTURE_TICKS_PER_SAMPLE`): a sample's
    first and last edge rounded to the tick, those between evenly spaced in whole ticks, as the
    firmware times them. In [0, 2³¹)."""
    dead_band_pct: npt.ArrayLike = 0.0
    """Duty below which each wheel's drive does not move it, in [0, `DUTY_LIMIT_PCT`): a
    scalar, (6,) or (B, 6) (0: none; `THESIS_DEAD_BAND_PCT` reproduces the thesis's static
    error). Once made, the checked values: a read-only float64 array, (6,) for a scalar."""

    pole_scale: npt.ArrayLike | None = None
    """Each wheel's drive resonance relative to the nominal plant's (`engine.control.plant`),
    (6,) or (B, 6), each > 0 (None: ones, the nominal plant). Once made, a read-only array."""
    feedforward_models: tuple[FeedforwardModel | None, ...] | None = None
    """Each wheel's own feedforward F(s) (a calibration's refit), six of them, None where a
    wheel keeps the nominal one (None: all nominal)."""

    def __post_init__(self) -> None:
        def normalise(name: str, value: object) -> None:
            object.__setattr__(self, name, value)  # frozen: set once, here

        normalise("plant", checked_plant_name(self.plant))
        normalise("feedforward", checked_switch("feedforward", self.feedforward))
        normalise("timestamping", checked_switch("timestamping", self.timestamping))
        spread = DEFAULT_GAIN_SPREAD if self.gain_spread is None else self.gain_spread
        gains = checked_per_wheel("gain_spread", spread, positive=True)
        normalise("rate_hz", checked_rate(self.rate_hz))
        check_estimator(self.timestamp_events, self.timestamp_order)
        normalise("capture_ticks_per_sample", checked_ticks(self.capture_ticks_per_sample))
        dead_band = checked_dead_band(self.dead_band_pct, DUTY_LIMIT_PCT)
        scales = checked_per_wheel(
            "pole_scale", np.ones(6) if self.pole_scale is None else self.pole_scale, positive=True
        )
        scales.setflags(write=False)
        normalise("pole_scale", scales)
        models = self.feedforward_models
        if models is not None:
            models = tuple(models)
            if len(models) != 6 or not all(
                m is None or isinstance(m, FeedforwardModel) for m in models
            ):
                raise ControlError(
                    "feedforward_models must be six FeedforwardModel or None, "
                    f"got {self.feedforward_models!r}"
                )
            normalise("feedforward_models", models)
        # Copies the caller cannot change, nor anyone else: the options are a value.
        gains.setflags(write=False)
        dead_band.setflags(write=False)
        normalise("gain_spread", gains)
        normalise("dead_band_pct", dead_band)

    def gains(self, batch: int) -> FloatArray:
        """The plant gain factors of `batch` motions, a fresh (`batch`, 6) array."""
        return per_motion("gain_spread", np.asarray(self.gain_spread), batch)

    def pole_scales(self, batch: int) -> FloatArray:
        """The resonance factors of `batch` motions, a fresh (`batch`, 6) array."""
        return per_motion("pole_scale", np.asarray(self.pole_scale), batch)

    def dead_band(self, batch: int) -> FloatArray:
        """The dead bands of `batch` motions in duty %, a fresh (`batch`, 6) array."""
        return per_motion("dead_band_pct", np.asarray(self.dead_band_pct), batch)
