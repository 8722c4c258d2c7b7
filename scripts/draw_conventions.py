"""Draw IXI-Play's reference geometry and wheel-angle convention for docs/conventions.md.

Left: top view of the base frame at home. Right: wheel 4 seen in its own plane.
Run from the repository root: ``.venv/bin/python scripts/draw_conventions.py``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Wedge

from engine.geometry import Geometry

FloatArray = npt.NDArray[np.float64]

EVEN, ODD = "tab:blue", "tab:orange"
WHEEL_THICKNESS_MM = 3.0  # The half-wheel's thickness along its axis (ixi_play.toml).
SIDE_WHEEL = 4
SIDE_ANGLE_DEG = 40.0


def _arrow(ax: Axes, start: FloatArray, vec: FloatArray, color: str, width: float = 1.5) -> None:
    ax.annotate(
        "",
        xy=(start[0] + vec[0], start[1] + vec[1]),
        xytext=(start[0], start[1]),
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": width, "shrinkA": 0, "shrinkB": 0},
    )


def draw_top(ax: Axes, geo: Geometry) -> None:
    """Panel (a): the base frame seen from above, robot at home (ring frame = base frame)."""
    r = geo.wheel_radius
    centres, dirs, joints = geo.wheel_centers[:, :2], geo.crank_dirs[:, :2], geo.ring_joints[:, :2]
    cranks = centres + r * dirs
    ring_radius = float(np.linalg.norm(joints[1]))
    ax.add_patch(Circle((0, 0), ring_radius, fc="0.95", ec="0.6", lw=1.0, zorder=0))
    for azimuth_deg in (30.0, 150.0, 270.0):
        phi = math.radians(azimuth_deg)
        ends = np.array([[-6.0], [44.0]]) * np.array([[math.cos(phi), math.sin(phi)]])
        ax.plot(ends[:, 0], ends[:, 1], ls="--", lw=0.8, color="0.45", zorder=1)
        # The 270° label sits beside its line's end, clear of the legend.
        back = azimuth_deg == 270.0
        x, y = 45.5 * math.cos(phi) + (1.5 if back else 0.0), 45.5 * math.sin(phi)
        ha = "left" if back else "center"
        ax.text(x, y, f"{azimuth_deg:.0f}°", ha=ha, va="center", fontsize=8, color="0.3")
    for i in range(len(centres)):
        color = EVEN if i % 2 == 0 else ODD
        radial = centres[i] / np.linalg.norm(centres[i])
        half = 0.5 * WHEEL_THICKNESS_MM * radial
        # The wheel's disc seen edge-on from above: a 2r × 3 mm strip along the crank direction.
        far = centres[i] - r * dirs[i]
        strip = np.array([far - half, far + half, cranks[i] + half, cranks[i] - half])
        ax.add_patch(Polygon(strip, closed=True, fc=color, ec=color, alpha=0.3, lw=0, zorder=2))
        ax.plot([cranks[i, 0], joints[i, 0]], [cranks[i, 1], joints[i, 1]], color=color, lw=1.2)
        _arrow(ax, centres[i], r * dirs[i], color, width=2.0)
        ax.plot(*centres[i], "o", ms=3.5, color="k", zorder=4)
        ax.plot(*joints[i], "o", ms=5, color=color, mec="k", mew=0.6, zorder=4)
        label = centres[i] - (r + 2.5) * dirs[i]
        ax.text(label[0], label[1], str(i), ha="center", va="center", color=color, weight="bold")
        offset = joints[i] + 3.4 * joints[i] / np.linalg.norm(joints[i])
        ax.text(offset[0], offset[1], f"T{i}", ha="center", va="center", fontsize=8)
    origin = np.zeros(2)
    _arrow(ax, origin, np.array([9.0, 0.0]), "k")
    _arrow(ax, origin, np.array([0.0, 12.0]), "k")
    ax.text(8.0, -3.8, "x", fontsize=11, style="italic")
    ax.text(-2.8, 11.0, "y", fontsize=11, style="italic")
    ax.text(-2.5, -2.6, "z ⊙", fontsize=9, ha="right")
    ax.annotate(
        "looks this way (+y)",
        xy=(0, 48),
        xytext=(0, 38),
        ha="center",
        fontsize=9,
        arrowprops={"arrowstyle": "-|>", "color": "0.3"},
    )
    heights = (
        f"z: wheel centres {geo.wheel_centers[0, 2]:g} mm\nring joints {geo.ring_joints[0, 2]:g} mm"
    )
    ax.text(48, 48, heights, ha="right", va="top", fontsize=8, color="0.3")
    ax.plot([], [], color=EVEN, lw=2, label="even: inner, crank clockwise")
    ax.plot([], [], color=ODD, lw=2, label="odd: outer, crank counter-clockwise")
    ax.plot([], [], "o", color="0.7", mec="k", label="ring joint T_i, ring at home")
    ax.plot([], [], "s", color="0.6", alpha=0.5, ms=7, label="wheel disc seen edge-on")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    ax.set_xlim(-50, 50)
    ax.set_ylim(-50, 50)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("(a) top view at home: wheels 0–5, cranks at θ = 0, rods")


def draw_side(ax: Axes, geo: Geometry) -> None:
    """Panel (b): one wheel in its own plane, c to the right, u up (θ counter-clockwise)."""
    r = geo.wheel_radius
    low, high = geo.wheel_limits
    c, u = geo.crank_dirs[SIDE_WHEEL], geo.crank_ups[SIDE_WHEEL]
    a = geo.wheel_axes[SIDE_WHEEL]
    ax.add_patch(
        Wedge((0, 0), r, math.degrees(low), math.degrees(high), fc="tab:green", alpha=0.15)
    )
    ax.add_patch(Circle((0, 0), r, fill=False, ec="0.4", lw=1.2))
    for vec, name in ((np.array([1.0, 0.0]), "c"), (np.array([0.0, 1.0]), "u")):
        _arrow(ax, np.zeros(2), 1.45 * r * vec, "0.35", width=1.0)
        pos = 1.58 * r * vec + np.array([0.0, -0.3])
        ax.text(pos[0], pos[1], name, fontsize=12, weight="bold")
    theta = math.radians(SIDE_ANGLE_DEG)
    for angle, color, text in (
        (0.0, "tab:blue", "θ = 0"),
        (theta, "tab:red", f"θ = {SIDE_ANGLE_DEG:g}°"),
    ):
        tip = r * np.array([math.cos(angle), math.sin(angle)])
        ax.plot([0, tip[0]], [0, tip[1]], color=color, lw=3)
        ax.plot(*tip, "o", color=color, ms=7)
        ax.text(tip[0] + 0.6, tip[1] + 0.5, f"P({text})", color=color, fontsize=10)
    ax.add_patch(Wedge((0, 0), 0.35 * r, 0, SIDE_ANGLE_DEG, fill=False, ec="tab:red", lw=1))
    ax.text(0.42 * r, 0.13 * r, "θ", color="tab:red", fontsize=11)
    ax.plot(0, 0, "ko", ms=4)
    ax.text(-0.8, -1.3, "B", fontsize=11, ha="right")
    ax.text(0.55 * r, -0.75 * r, "feasible\n[−π/2, π/2]", color="tab:green", fontsize=9)
    formula = (
        "P(θ) = B + r (cos θ · c + sin θ · u)\n"
        f"wheel {SIDE_WHEEL}: B = {(np.round(geo.wheel_centers[SIDE_WHEEL], 1) + 0.0).tolist()} mm,"
        f" r = {r:g} mm\n"
        f"c = {(np.round(c, 3) + 0.0).tolist()},  u = {(np.round(u, 3) + 0.0).tolist()}\n"
        f"axis a = c × u = {(np.round(a, 3) + 0.0).tolist()} points out of\n"
        "the page (the view from a's tip):\n"
        "positive θ turns right-handedly about a"
    )
    ax.text(-1.75 * r, -1.85 * r, formula, fontsize=8.5, va="bottom", family="monospace")
    ax.set_xlim(-1.8 * r, 1.9 * r)
    ax.set_ylim(-1.9 * r, 1.8 * r)
    ax.set_xlabel("(P − B) · c (mm)")
    ax.set_ylabel("(P − B) · u (mm)")
    ax.set_title(f"(b) wheel {SIDE_WHEEL} in its plane: positive θ lifts the crank")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/conventions.png"))
    args = parser.parse_args()
    geo = Geometry.default()
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 6))
    draw_top(top, geo)
    draw_side(side, geo)
    for ax in (top, side):
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    out: Path = args.out
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
