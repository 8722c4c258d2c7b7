"""The workspace report: a table's counts and the exact travel from home, beside thesis 5.2."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from engine.geometry import Geometry
from engine.workspace import Test, check
from engine.workspace_table import FINE_GRID, THESIS_GRID, Grid, WorkspaceError, WorkspaceTable

FloatArray = npt.NDArray[np.float64]

THESIS_TRAVEL_MM = {"x": 16.0, "y": 16.0, "z": 24.0}
"""Thesis 5.2: the ring's travel at zero rotation along each axis, mm."""
THESIS_ROTATION_BELOW_DEG = 45.0
"""Thesis 5.2: no rotation about a single axis reaches π/4."""
THESIS_FEASIBLE = 185_000
"""Thesis 5.2: about this many feasible poses on its grid (`THESIS_GRID`)."""
THESIS_POSES = 11_390_625
"""Thesis 4.4: the poses of its grid, 15 points on each of six axes."""
DESIGN_Z_TRAVEL_MAX_MM = 20.0
"""Our z travel is at most this, by design: a 10 mm crank cannot lift the ring the thesis's
24 mm, so the stops sit inside the mechanism's reach (docs/workspace.md)."""

POSITION_AXES = ("x", "y", "z")
ROTATION_AXES = ("roll", "pitch", "yaw")

SEARCH_MM = 50.0
"""How far from home the travel search looks along a position axis, mm."""
SEARCH_RAD = math.pi
"""How far from home it looks about a rotation axis, rad."""
SCAN_SAMPLES = 20_001
"""Samples of the outward scan in each direction, before the bisection: a step of 2.5 µm
(0.009°); a feasible gap narrower than that beyond the first failure would go unseen."""
TOLERANCE = 1e-9
"""Width of the bisection's final bracket, in mm along x, y, z and rad about roll, pitch, yaw."""


@dataclass(frozen=True)
class AxisRange:
    """How far the ring moves from home along one pose axis with the other five at zero, found
    with `engine.workspace.check` (not the grid): the last feasible value in each direction."""

    axis: str
    """"x", "y", "z" (values in mm) or "roll", "pitch", "yaw" (values in degrees)."""
    unit: str
    """"mm" or "deg"."""
    low: float
    """The farthest feasible value below home, ≤ 0."""
    high: float
    """The farthest feasible value above home, ≥ 0."""
    low_stop: Test | None
    """The tests failing just beyond ``low``; None when none fails within the search."""
    high_stop: Test | None
    """The tests failing just beyond ``high``; None when none fails within the search."""

    @property
    def total(self) -> float:
        """The travel from end to end, ``high − low``."""
        return self.high - self.low

    @property
    def largest(self) -> float:
        """The larger distance of the two ends from home."""
        return max(-self.low, self.high)

    def to_json(self) -> dict[str, Any]:
        """A dict of JSON values; the stops by `Test` name ("SUPPORT|TUBES" for both), or null."""
        return {
            "unit": self.unit,
            "low": self.low,
            "high": self.high,
            "total": self.total,
            "largest": self.largest,
            "low_stopped_by": stop_name(self.low_stop),
            "high_stopped_by": stop_name(self.high_stop),
        }


@dataclass(frozen=True)
class WorkspaceReport:
    """The counts of a workspace table and the travel from home, for the CLI and the API."""

    grid: Grid
    """The table's grid."""
    fingerprint: str
    """`Geometry.fingerprint()` of the robot."""
    feasible: int
    """Feasible grid poses."""
    failing: dict[str, int]
    """Grid poses failing each test, by `Test` name (a pose may fail several)."""
    failing_only: dict[str, int]
    """Grid poses failing that test and no other, by `Test` name."""
    infeasible_without_support_failure: int
    """Infeasible grid poses that no test of `SUPPORT_TESTS` rejects."""
    travel: tuple[AxisRange, AxisRange, AxisRange]
    """Along x, y, z at zero rotation, mm."""
    rotation: tuple[AxisRange, AxisRange, AxisRange]
    """About roll, pitch, yaw at the home position, degrees."""

    @property
    def poses(self) -> int:
        """The grid's poses."""
        return self.grid.size

    @property
    def infeasible(self) -> int:
        """Infeasible grid poses."""
        return self.poses - self.feasible

    @property
    def feasible_share(self) -> float:
        """Feasible poses as a fraction of the grid."""
        return self.feasible / self.poses

    @property
    def without_support_share(self) -> float:
        """`infeasible_without_support_failure` as a fraction of the infeasible poses."""
        return self.infeasible_without_support_failure / max(self.infeasible, 1)

    def to_json(self) -> dict[str, Any]:
        """The report as a dict of JSON values, the thesis's figures under "thesis"."""
        return {
            "fingerprint": self.fingerprint,
            "grid": {
                "name": grid_name(self.grid),
                "counts": list(self.grid.counts),
                "lows": list(self.grid.lows),
                "highs": list(self.grid.highs),
            },
            "poses": self.poses,
            "feasible": self.feasible,
            "feasible_share": self.feasible_share,
            "infeasible": self.infeasible,
            "failing": dict(self.failing),
            "failing_only": dict(self.failing_only),
            "infeasible_without_support_failure": self.infeasible_without_support_failure,
            "infeasible_without_support_failure_share": self.without_support_share,
            "travel_mm": {r.axis: r.to_json() for r in self.travel},
            "rotation_deg": {r.axis: r.to_json() for r in self.rotation},
            "thesis": {
                "travel_mm": dict(THESIS_TRAVEL_MM),
                "rotation_below_deg": THESIS_ROTATION_BELOW_DEG,
                "feasible": THESIS_FEASIBLE,
                "poses": THESIS_POSES,
                "design_z_travel_max_mm": DESIGN_Z_TRAVEL_MAX_MM,
            },
        }

    def text_lines(self) -> list[str]:
        """The report as lines of text, the thesis's figures beside ours."""
        thesis_share = 100 * THESIS_FEASIBLE / THESIS_POSES
        lines = [
            f"{'feasible':<28}{self.feasible:>12,}  {100 * self.feasible_share:7.3f} % of the "
            f"grid   thesis 5.2: about {THESIS_FEASIBLE:,} of {THESIS_POSES:,} "
            f"({thesis_share:.3f} %)",
            f"{'infeasible':<28}{self.infeasible:>12,}",
        ]
        for name, count in self.failing.items():
            share = 100 * count / max(self.infeasible, 1)
            lines.append(
                f"{'  failing ' + name:<28}{count:>12,}  {share:7.3f} % of the infeasible   "
                f"failing only it: {self.failing_only[name]:,}"
            )
        lines.append(
            f"{'  no support test fails':<28}{self.infeasible_without_support_failure:>12,}  "
            f"{100 * self.without_support_share:7.3f} % of the infeasible   thesis 5.2: the "
            "supports reject almost all"
        )
        lines += ["", "travel from home at zero rotation (exact check, bisected to 1e-9 mm)"]
        lines.append(_range_header("mm"))
        for a in self.travel:
            note = f"thesis 5.2: {THESIS_TRAVEL_MM[a.axis]:g} mm"
            if a.axis == "z":
                note += f" (ours ≤ {DESIGN_Z_TRAVEL_MAX_MM:g} mm by design)"
            lines.append(_range_line(a, note))
        lines += ["", "single-axis rotations from home (exact check, bisected to 1e-9 rad)"]
        lines.append(_range_header("°"))
        for a in self.rotation:
            lines.append(_range_line(a, f"thesis 5.2: none reaches {THESIS_ROTATION_BELOW_DEG:g}°"))
        return lines


def _range_header(unit: str) -> str:
    low, high, total = (f"{name} [{unit}]" for name in ("low", "high", "total"))
    return f"{'axis':<6}{low:>12}{high:>12}{total:>12}  stopped by (low, high)"


def _range_line(a: AxisRange, note: str) -> str:
    stops = ", ".join(stop_name(s) or "none" for s in (a.low_stop, a.high_stop))
    return f"{a.axis:<6}{a.low:>+12.6f}{a.high:>+12.6f}{a.total:>12.6f}  {stops:<24}{note}"


def grid_name(grid: Grid) -> str:
    """ "thesis", "fine", or the counts as `Grid.parse` takes them."""
    if grid == THESIS_GRID:
        return "thesis"
    if grid == FINE_GRID:
        return "fine"
    return "x".join(map(str, grid.counts))


def report(geometry: Geometry, table: WorkspaceTable) -> WorkspaceReport:
    """The report of ``table``, built for ``geometry``."""
    if table.fingerprint != geometry.fingerprint():
        raise WorkspaceError(
            f"the table was built for robot {table.fingerprint[:12]}, not this one "
            f"({geometry.fingerprint()[:12]}): rebuild it"
        )
    histogram = np.bincount(table.failed, minlength=256)
    ranges = axis_ranges(geometry)
    return WorkspaceReport(
        grid=table.grid,
        fingerprint=table.fingerprint,
        feasible=table.feasible_count,
        failing=table.counts_per_test(),
        failing_only={str(t.name): int(histogram[int(t)]) for t in Test},
        infeasible_without_support_failure=table.infeasible_without_support_failure(),
        travel=(ranges[0], ranges[1], ranges[2]),
        rotation=(ranges[3], ranges[4], ranges[5]),
    )


def axis_ranges(geometry: Geometry) -> tuple[AxisRange, ...]:
    """The six `AxisRange` from home, x, y, z (mm) then roll, pitch, yaw (degrees).

    Each direction is scanned outwards from home to the first infeasible sample, then the last
    feasible sample and that one are bisected to `TOLERANCE`: the result is the boundary that
    `check` draws, to 1e-9 mm (or rad), whatever the table's grid.
    """
    home = check(geometry, np.zeros((1, 6)))
    if not home.feasible[0]:
        raise WorkspaceError(
            f"the home pose fails {stop_name(Test(int(home.failed[0])))}: "
            "the robot profile's supports or limits exclude it"
        )
    reach = np.array(3 * [SEARCH_MM] + 3 * [SEARCH_RAD])
    # Twelve directions: +axis then −axis for each of the six axes.
    directions = np.zeros((12, 6))
    directions[np.arange(12), np.repeat(np.arange(6), 2)] = np.tile([1.0, -1.0], 6)
    # The scan: (12, SCAN_SAMPLES) distances along each direction, checked in one call.
    fractions = np.linspace(0.0, 1.0, SCAN_SAMPLES)
    distance = fractions[None, :] * np.repeat(reach, 2)[:, None]
    poses = (distance[:, :, None] * directions[:, None, :]).reshape(-1, 6)
    feasible = check(geometry, poses).feasible.reshape(12, SCAN_SAMPLES)
    # Index of the first infeasible sample; SCAN_SAMPLES where all are feasible.
    first = np.where(feasible.all(axis=1), SCAN_SAMPLES, np.argmin(feasible, axis=1))
    found = first < SCAN_SAMPLES
    rows = np.arange(12)
    inside = distance[rows, first - 1]
    outside = np.where(found, distance[rows, np.minimum(first, SCAN_SAMPLES - 1)], np.inf)
    # Bisection between the last feasible and the first infeasible distance.
    active = found.copy()
    while (active & (outside - inside > TOLERANCE)).any():
        middle = np.where(active, 0.5 * (inside + outside), 0.0)
        ok = check(geometry, middle[:, None] * directions).feasible
        inside = np.where(active & ok, middle, inside)
        outside = np.where(active & ~ok, middle, outside)
        active &= outside - inside > TOLERANCE
    stops = check(geometry, np.where(found, outside, 0.0)[:, None] * directions).failed

    out = []
    for axis, name in enumerate(POSITION_AXES + ROTATION_AXES):
        up, down = 2 * axis, 2 * axis + 1
        scale = 1.0 if axis < 3 else math.degrees(1.0)
        out.append(
            AxisRange(
                axis=name,
                unit="mm" if axis < 3 else "deg",
                low=-float(inside[down]) * scale,
                high=float(inside[up]) * scale,
                low_stop=Test(int(stops[down])) if found[down] else None,
                high_stop=Test(int(stops[up])) if found[up] else None,
            )
        )
    return tuple(out)


def stop_name(test: Test | None) -> str | None:
    """The names of a `Test` flag's tests, "A|B" for several; None for None."""
    if test is None:
        return None
    return "|".join(t.name for t in Test if t in test and t.name is not None)


# --- figures -----------------------------------------------------------------------------------

PLOT_FILES = ("positions.png", "orientations.png", "tests.png")
"""The files `write_plots` writes."""


def write_plots(table: WorkspaceTable, summary: WorkspaceReport, directory: Path) -> list[Path]:
    """Write the figures of thesis 5.5 and the counts per test as PNGs into ``directory``.

    matplotlib (the ``docs`` extra) is imported here, not with the module, so that the report's
    computation never needs it; its Agg canvas renders without a display.
    """
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / name for name in PLOT_FILES]
    plot_positions(table, paths[0])
    plot_orientations(table, paths[1])
    plot_tests(summary, paths[2])
    return paths


def plot_positions(table: WorkspaceTable, path: Path) -> None:
    """The feasible grid positions at zero rotation, coloured by z (thesis figure 5.5a)."""
    from matplotlib.figure import Figure

    xyz = table.slice_positions(np.zeros(3))
    figure = Figure(figsize=(7, 6), dpi=110)
    ax = figure.add_subplot(projection="3d")
    points = ax.scatter(xyz[:, 0], xyz[:, 1], xyz[:, 2], c=xyz[:, 2], cmap="viridis", s=8)
    g = table.grid
    ax.set(xlim=(g.lows[0], g.highs[0]), ylim=(g.lows[1], g.highs[1]))
    ax.set(zlim=(g.lows[2], g.highs[2]), xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]")
    positions = g.counts[0] * g.counts[1] * g.counts[2]
    ax.set_title(f"Feasible positions at zero rotation: {len(xyz):,} of {positions:,}")
    figure.colorbar(points, ax=ax, shrink=0.6, pad=0.12, label="z [mm]")
    figure.savefig(path)


def plot_orientations(table: WorkspaceTable, path: Path) -> None:
    """The feasible orientations at the home position as ring normals on the unit sphere,
    coloured by yaw (thesis figure 5.5b)."""
    from matplotlib.figure import Figure

    orientations = table.slice_rotations(np.zeros(3))
    n = orientations.normals
    figure = Figure(figsize=(7, 6), dpi=110)
    ax = figure.add_subplot(projection="3d")
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi / 2, 10))
    sphere = (np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v))
    ax.plot_wireframe(*sphere, color="0.85", linewidth=0.5)
    ax.quiver(0, 0, 0, 0, 0, 1, color="0.4", linewidth=1, arrow_length_ratio=0.08)
    yaw_deg = np.degrees(orientations.rpy[:, 2])
    points = ax.scatter(n[:, 0], n[:, 1], n[:, 2], c=yaw_deg, cmap="twilight", s=10)
    ax.set(xlim=(-1, 1), ylim=(-1, 1), zlim=(0, 1), xlabel="x", ylabel="y", zlabel="z")
    ax.set_box_aspect((2, 2, 1))
    rotations = table.grid.counts[3] * table.grid.counts[4] * table.grid.counts[5]
    ax.set_title(f"Feasible ring normals at home: {len(n):,} of {rotations:,} rotations")
    figure.colorbar(points, ax=ax, shrink=0.6, pad=0.12, label="yaw [°]")
    figure.savefig(path)


def plot_tests(summary: WorkspaceReport, path: Path) -> None:
    """Bars of the grid poses failing each test, and failing only that test."""
    from matplotlib.figure import Figure

    names = list(summary.failing)
    x = np.arange(len(names))
    figure = Figure(figsize=(8, 4.5), dpi=110, layout="constrained")
    ax = figure.add_subplot()
    for offset, label, counts in (
        (-0.2, "failing the test", summary.failing),
        (0.2, "failing only the test", summary.failing_only),
    ):
        values = [counts[name] for name in names]
        bars = ax.bar(x + offset, values, width=0.4, label=label)
        ax.bar_label(bars, labels=[f"{v:,}" for v in values], fontsize=7, padding=2)
    ax.set_xticks(x, names)
    # Logarithmic above 1 pose: the counts span from a handful to millions.
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("grid poses")
    # Room above the tallest bar for its label and the legend.
    ax.set_ylim(0, 100 * max(max(summary.failing.values()), 1))
    ax.set_title(
        f"Infeasible poses by test: {summary.infeasible:,} of {summary.poses:,} "
        f"({grid_name(summary.grid)} grid)"
    )
    ax.legend(loc="upper center", ncols=2)
    figure.savefig(path)
