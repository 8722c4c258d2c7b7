"""The review's curves as uPlot charts: wheel angles with their limits, duty with its ±50 % band,
the predicted tracking error, each with the playhead; the robot's measured angles when one
plays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import viser
import viser.uplot as uplot

from engine.control import DUTY_LIMIT_PCT
from engine.geometry import N_WHEELS
from engine.review import POSITION_WARNING_MM, ROTATION_WARNING_DEG, Review

FloatArray = npt.NDArray[np.float64]

BINS = 400
"""A chart of a long motion shows each bin's minimum and maximum (800 points): a 300-pixel wide
chart cannot show more, and the peaks that matter (a saturating duty spike) survive."""
WHEEL_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf")
"""One colour per wheel, none of them red: red is for limits."""
LIMIT_COLOR = "#d62728"
PLAYHEAD_COLOR = "#222222"
PLOT_HEIGHT_PX = 170
ERROR_RANGE = 2.0
"""The error chart's height, mm and degrees: above the warning thresholds (1 mm, 1.4°), which
it draws; an error beyond it is a warning the review lists anyway."""


def envelope(
    t_s: FloatArray, values: FloatArray, bins: int = BINS
) -> tuple[FloatArray, FloatArray]:
    """Times (P,) and values (P, S) of ``values`` (M, S) at ``t_s`` (M,) reduced to each bin's
    minimum and maximum (NaN-aware), two points a bin; unchanged when M ≤ 2·bins."""
    m = len(t_s)
    if m <= 2 * bins:
        return t_s.astype(np.float64), values.astype(np.float64)
    edges = np.linspace(0, m, bins + 1).astype(int)
    starts, stops = edges[:-1], edges[1:]
    x = np.empty(2 * bins)
    x[0::2] = t_s[starts]
    x[1::2] = 0.5 * (t_s[starts] + t_s[stops - 1])
    y = np.empty((2 * bins, values.shape[1]))
    with np.errstate(invalid="ignore"):
        y[0::2] = np.fmin.reduceat(values, starts, axis=0)
        y[1::2] = np.fmax.reduceat(values, starts, axis=0)
    return x, y


def with_playhead(
    x: FloatArray, ys: FloatArray, t_s: float, low: float, high: float
) -> tuple[FloatArray, ...]:
    """The chart's data with the playhead: two points at ``t_s`` inserted in every series (the
    curves' values there, so they do not break) and one more series that is NaN except at
    those two points, ``low`` and ``high``: a vertical line, which uPlot has no other way to
    draw from data alone."""
    j = int(np.searchsorted(x, t_s))
    at = np.array([np.interp(t_s, x, ys[:, s]) for s in range(ys.shape[1])])
    columns = [np.insert(x, j, [t_s, t_s])]
    for s in range(ys.shape[1]):
        columns.append(np.insert(ys[:, s], j, [at[s], at[s]]))
    line = np.full(len(x) + 2, np.nan)
    line[j], line[j + 1] = low, high
    columns.append(line)
    return tuple(columns)


def _with_levels(ys: FloatArray, *levels: float) -> FloatArray:
    """``ys`` (P, S) with one constant column per level (a limit's line), added after the
    envelope: the minimum and maximum of a constant need no computing."""
    return np.column_stack([ys, np.tile(np.array(levels), (len(ys), 1))])


@dataclass
class _Chart:
    handle: viser.GuiUplotHandle
    x: FloatArray
    ys: FloatArray
    low: float
    high: float


def _series(
    label: str, color: str, width: float = 1.5, dash: tuple[float, ...] = ()
) -> uplot.Series:
    series: uplot.Series = {"label": label, "stroke": color, "width": width, "spanGaps": False}
    if dash:
        series["dash"] = dash
    return series


class Plots:
    """The three charts of one tab. `show_review` on a new review, `show_playhead` as it moves."""

    def __init__(self, gui: viser.GuiApi, measured: bool) -> None:
        self._measured = measured
        self._playhead_s = 0.0
        time_series: uplot.Series = {"label": "t (s)"}
        x_scale: dict[str, uplot.Scale] = {"x": {"time": False}}
        wheels = [_series(f"θ{i}", c) for i, c in enumerate(WHEEL_COLORS)]
        limits = [
            _series("+90°", LIMIT_COLOR, 1.0, (6, 4)),
            _series("−90°", LIMIT_COLOR, 1.0, (6, 4)),
        ]
        extra = [_series(f"θ{i} measured", c, 1.0, (2, 3)) for i, c in enumerate(WHEEL_COLORS)]
        playhead = _series("playhead", PLAYHEAD_COLOR, 1.0)
        empty = np.zeros(2)
        self.angles = self._chart(
            gui,
            "Wheel angles (°)",
            (time_series, *wheels, *limits, *(extra if measured else []), playhead),
            {**x_scale, "y": {"range": (-100.0, 100.0)}},
            -100.0,
            100.0,
            empty,
        )
        duty = [_series(f"duty {i}", c) for i, c in enumerate(WHEEL_COLORS)]
        band = [
            _series("+50 %", LIMIT_COLOR, 1.0, (6, 4)),
            _series("−50 %", LIMIT_COLOR, 1.0, (6, 4)),
        ]
        self.duty = self._chart(
            gui,
            "Duty (%)",
            (time_series, *duty, *band, playhead),
            {**x_scale, "y": {"range": (-60.0, 60.0)}},
            -60.0,
            60.0,
            empty,
        )
        error = [
            _series("position (mm)", "#1f77b4"),
            _series("rotation (°)", "#ff7f0e"),
            _series("1 mm", "#1f77b4", 1.0, (6, 4)),
            _series("1.4°", "#ff7f0e", 1.0, (6, 4)),
        ]
        self.error = self._chart(
            gui,
            "Predicted tracking error (mm, °)",
            (time_series, *error, playhead),
            {**x_scale, "y": {"range": (0.0, ERROR_RANGE)}},
            0.0,
            ERROR_RANGE,
            empty,
        )
        self._measured_values: FloatArray | None = None

    def _chart(
        self,
        gui: viser.GuiApi,
        title: str,
        series: tuple[uplot.Series, ...],
        scales: dict[str, uplot.Scale],
        low: float,
        high: float,
        empty: FloatArray,
    ) -> _Chart:
        data = tuple(empty for _ in series)
        handle = gui.add_uplot(
            data,
            series,
            title=title,
            scales=scales,
            legend={"show": False},
            height=PLOT_HEIGHT_PX,
            cursor={"drag": {"x": True, "y": False}},
        )
        ys = np.zeros((2, len(series) - 2))
        return _Chart(handle, empty.copy(), ys, low, high)

    def show_review(self, review: Review) -> None:
        """New curves; call inside the client's ``atomic()`` block."""
        t = review.t_s
        x, ys = envelope(t, np.degrees(review.references))
        ys = _with_levels(ys, 90.0, -90.0)
        if self._measured:
            self._measured_values = np.full((len(x), N_WHEELS), np.nan)
            ys = np.column_stack([ys, self._measured_values])
        self.angles.x, self.angles.ys = x, ys
        x, ys = envelope(t, review.simulation.duty)
        self.duty.x, self.duty.ys = x, _with_levels(ys, DUTY_LIMIT_PCT, -DUTY_LIMIT_PCT)
        errors = np.column_stack([review.position_error_mm, review.rotation_error_deg])
        x, ys = envelope(t, errors)
        self.error.x, self.error.ys = x, _with_levels(ys, POSITION_WARNING_MM, ROTATION_WARNING_DEG)
        self.show_playhead(self._playhead_s)

    def show_measured(self, t_s: float, angles_rad: FloatArray) -> None:
        """One telemetry sample: the measured angles at motion time ``t_s`` go into their bin."""
        if self._measured_values is None:
            return
        j = int(np.clip(np.searchsorted(self.angles.x, t_s), 0, len(self.angles.x) - 1))
        self._measured_values[j] = np.degrees(angles_rad)
        self.angles.ys[:, -N_WHEELS:] = self._measured_values

    def clear_measured(self) -> None:
        if self._measured_values is not None:
            self._measured_values[:] = np.nan
            self.angles.ys[:, -N_WHEELS:] = np.nan

    def show_playhead(self, t_s: float) -> None:
        """Move the playhead line on every chart; call inside ``atomic()``."""
        self._playhead_s = t_s
        for chart in (self.angles, self.duty, self.error):
            if len(chart.x) < 2:
                continue
            chart.handle.data = with_playhead(chart.x, chart.ys, t_s, chart.low, chart.high)
