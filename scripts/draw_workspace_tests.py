"""Draw the five feasibility tests of thesis 5.1 (engine.workspace) for docs/workspace.md.

Each panel shows one test at a pose of a scanned line of poses (see `scan`), recomputes the test's
margin from the parts it draws and asserts that it matches `check`. Run from the repository root:
``.venv/bin/python scripts/draw_workspace_tests.py [--out PATH]``."""

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Rectangle, Wedge

from engine.geometry import Geometry
from engine.kinematics import inverse
from engine.rotations import rotation_matrices
from engine.workspace import MARGIN_COLUMNS, Test, check, joint_frames

FloatArray = npt.NDArray[np.float64]
D, deg = math.radians, math.degrees
PHI = np.linspace(0.0, 2.0 * math.pi, 1441)
ARROW = {"arrowstyle": "<->", "lw": 0.8, "shrinkA": 0, "shrinkB": 0}


def scan(g: Geometry, test: Test) -> tuple[FloatArray, FloatArray, Test]:
    """Of the test's line of poses before its first infeasible one, the pose whose margin for
    the test is nearest the target; its five margins; the tests that the next pose fails."""
    _, first, last, steps, target = SCANS[test]
    poses = np.linspace(np.array(first, dtype=float), np.array(last, dtype=float), steps + 1)
    c = check(g, poses)
    bad = int(np.argmin(c.feasible))
    assert c.feasible[0] and not c.feasible[bad], f"{test.name}: the line must leave the set"
    i = int(np.argmin(np.abs(c.margins[:bad, int(test).bit_length() - 1] - target)))
    return poses[i], c.margins[i], Test(int(c.failed[bad]))


def zoom(ax: Axes, draw: Callable[[Axes], None], at: FloatArray, half: float, *box: float) -> None:
    """An inset at ``box`` (x, y, width, height, axes fraction) drawing the panel around ``at``."""
    inset = ax.inset_axes((box[0], box[1], box[2], box[3]))
    draw(inset)
    inset.set(xlim=(at[0] - half, at[0] + half), ylim=(at[1] - half, at[1] + half), xticks=[],
              yticks=[], aspect="equal")  # fmt: skip
    inset.set_title(f"zoom: {2 * half:g} mm wide", fontsize=7, pad=2)
    ax.indicate_inset_zoom(inset, edgecolor="0.3")


def hole_edges(g: Geometry, R: FloatArray, p: FloatArray) -> list[tuple[int, float, FloatArray]]:
    """Each hole's bottom and top edge circle in the base frame: (hole, edge z, (n, 3))."""
    s = g.supports
    ring = np.stack([np.cos(PHI), np.sin(PHI), 0 * PHI], axis=1) * s.hole_radius
    return [(k, e, (h + ring + [0.0, 0.0, e]) @ R.T + p[:3]) for k, h in enumerate(s.hole_centers)
            for e in (-0.5 * s.ring_thickness, 0.5 * s.ring_thickness)]  # fmt: skip


def draw_support(ax: Axes, g: Geometry, p: FloatArray, R: FloatArray, m: float) -> str:
    s, edges = g.supports, hole_edges(g, R, p)
    worst = min((c for _, e, c in edges if e < 0), key=lambda c: float(c[:, 2].min()))
    low, high = float(worst[:, 2].min()), max(float(c[:, 2].max()) for _, _, c in edges)
    assert abs(low - s.bottom_z - m) < 1e-4 and s.top_z - high > m, "the bottom must bind"
    at = np.array([worst[np.argmin(worst[:, 2]), 1], s.bottom_z])

    def paint(a: Axes) -> None:
        for y in s.tube_centers[:, 1]:
            a.add_patch(Rectangle((y - s.tube_radius, s.bottom_z), 2 * s.tube_radius,
                                  s.top_z - s.bottom_z, fc="0.85", ec="0.6", lw=0.5))  # fmt: skip
        for z0 in (s.bottom_z - 3, s.top_z):
            a.add_patch(Rectangle((-24, z0), 48, 3, fc="0.75", ec="k", hatch="//", lw=0.8))
        for k, e, c in edges:  # bottom edges solid, top edges dashed, a colour per hole
            a.plot(c[:, 1], c[:, 2], f"C{k}-" if e < 0 else f"C{k}--", lw=1.6 if e < 0 else 1)
        a.annotate("", xy=(at[0], s.bottom_z), xytext=(at[0], low), arrowprops=ARROW)

    paint(ax)
    zoom(ax, paint, at, 0.8, 0.62, 0.38, 0.3, 0.36)
    ax.text(-23, -8.5, f"hole bottom edges solid, top dashed; grey: tubes\nhatched: top stop (z = "
            f"{s.top_z:g} mm) and\nbottom support face (z = {s.bottom_z:g} mm)")  # fmt: skip
    ax.set(xlim=(-24, 24), ylim=(-13, 13.5), xlabel="y (mm)", ylabel="z (mm), seen from +x")
    return f"{m:.3f} mm"


def draw_tubes(ax: Axes, g: Geometry, p: FloatArray, R: FloatArray, m: float) -> str:
    s, edges, n, clear = g.supports, hole_edges(g, R, p), R[:, 2], []
    # Each tube's section in its hole's edge planes, in the ring frame: the farthest point from
    # the hole's centre gives the clearance.
    for k, e in ((k, e) for k in range(3) for e in (-0.5, 0.5)):
        ring = s.tube_centers[k] + s.tube_radius * np.stack([np.cos(PHI), np.sin(PHI)], axis=1)
        c = R @ (s.hole_centers[k] + [0.0, 0.0, e * s.ring_thickness]) + p[:3]
        z = c[2] - (n[0] * (ring[:, 0] - c[0]) + n[1] * (ring[:, 1] - c[1])) / n[2]
        local = (np.column_stack([ring, z]) - p[:3]) @ R - s.hole_centers[k]
        reach = np.hypot(local[:, 0], local[:, 1])
        clear.append((s.hole_radius - float(reach.max()), k, ring[np.argmax(reach)]))
    gap, near, at = min(clear, key=lambda t: t[0])
    assert abs(gap - m) < 1e-4

    def paint(a: Axes) -> None:
        for k, e, c in edges:
            a.plot(c[:, 0], c[:, 1], f"C{k}-" if e < 0 else f"C{k}--", lw=1.6 if e < 0 else 1)
        for t in s.tube_centers:
            a.add_patch(Circle((t[0], t[1]), s.tube_radius, fc="0.6", ec="k", lw=0.6))

    paint(ax)
    ax.plot(p[0], p[1], "k+", ms=8)
    zoom(ax, paint, at, 0.6, 0.02, 0.6, 0.36, 0.36)
    ax.text(-21.5, -23.5, f"hole edges seen from above:\nbottom solid, top dashed\ngrey: tubes, +"
            f": ring centre\ntube {near} clears its hole by {gap:.3f} mm", va="bottom")  # fmt: skip
    ax.set(xlim=(-22, 27), ylim=(-24, 23), xlabel="x (mm)", ylabel="y (mm), seen from above")
    return f"{m:.3f} mm (tube {near})"


def wheel_view(g: Geometry, i: int, pts: FloatArray) -> FloatArray:
    """Points (n, 3) seen along wheel i's axis: along its crank direction c and up u, from B."""
    d = pts - g.wheel_centers[i]
    return np.column_stack([d @ g.crank_dirs[i], d @ g.crank_ups[i]])


def draw_covering(ax: Axes, g: Geometry, p: FloatArray, R: FloatArray, m: float) -> str:
    s, u = g.supports, np.linspace(0.0, 1.0, 2001)[:, None]
    P, T = g.crank_points(inverse(g, p[None]).angles)[0], g.ring_points(p[None])[0]
    gaps = []
    for i in range(6):
        q0, q1 = s.covering_segments[i // 2]
        rod, cov = P[i] + u * (T[i] - P[i]), q0 + u[::4] * (q1 - q0)
        d = np.linalg.norm(rod[:, None] - cov[None], axis=2)
        a, b = np.unravel_index(np.argmin(d), d.shape)
        gaps.append((float(d[a, b]), i, rod[a], cov[b], 0 < b < len(cov) - 1))
    gap, i, on_rod, on_cov, inside = min(gaps, key=lambda t: t[0])
    # Seen along the axis, the gap is true length where the nearest covering point is inside.
    assert inside and abs(gap - s.rod_radius - s.covering_radius - m) < 2e-3
    v = wheel_view(g, i, np.stack([P[i], T[i], on_rod, on_cov]))
    w, toward = v[1] - v[0], (v[2] - v[3]) / np.linalg.norm(v[2] - v[3])
    side = s.rod_radius * np.array([-w[1], w[0]]) / np.linalg.norm(w)

    def paint(a: Axes) -> None:
        a.add_patch(Circle((0, 0), g.wheel_radius, fill=False, ec="0.5", ls=":"))
        a.add_patch(Circle((0, 0), s.covering_radius, fc="tab:brown", alpha=0.6))
        a.plot([0, v[0, 0]], [0, v[0, 1]], color="0.3", lw=2.5)
        a.add_patch(Polygon(np.array([v[0] + side, v[1] + side, v[1] - side, v[0] - side]),
                            fc="tab:blue", alpha=0.5))  # fmt: skip
        a.annotate("", xy=tuple(v[2] - s.rod_radius * toward),
                   xytext=tuple(v[3] + s.covering_radius * toward), arrowprops=ARROW)  # fmt: skip

    paint(ax)
    zoom(ax, paint, v[3] + (s.covering_radius + 0.5 * m) * toward, 0.6, 0.03, 0.05, 0.4, 0.4)
    ax.text(-11.5, 17.5, f"wheel {i} seen along its axis:\ncrank (grey), rod P{i}–T{i}\n(blue; "
            f"T{i} above), covering\n(brown). Axes {gap:.3f} mm apart\n− rod {s.rod_radius:g} − "
            f"covering {s.covering_radius:g} mm", va="top")  # fmt: skip
    ax.set(xlim=(-12, 12), ylim=(-12, 18), xlabel=f"along c{i} (mm)", ylabel=f"along u{i} (mm)")
    return f"{m:.3f} mm (rod {i})"


def draw_link(ax: Axes, g: Geometry, p: FloatArray, R: FloatArray, m: float) -> str:
    s, (w0, C, A) = g.supports, joint_frames(g)
    P, T = g.crank_points(inverse(g, p[None]).angles)[0], g.ring_points(p[None])[0]
    w = (P - T) @ R / np.linalg.norm(P - T, axis=1, keepdims=True)  # ring frame
    beta = np.arcsin(np.sum(w * A, axis=1))
    alpha = np.arctan2(np.sum(w * C, axis=1), np.sum(w * w0, axis=1))
    (flo, fhi), (rlo, rhi) = s.flex_limits, s.ring_angle_limits
    each = np.minimum(np.minimum(beta - flo, fhi - beta), np.minimum(alpha - rlo, rhi - alpha))
    assert abs(float(each.min()) - m) < 1e-9
    i = int(np.argmin(each))
    L, a, b = float(g.link_lengths[i]), float(alpha[i]), float(beta[i])
    # Upper half: seen along A (C right, W0 up; C × W0 = A points at the viewer), the ring-angle.
    ax.add_patch(Wedge((0, 0), L, deg(rlo) + 90, deg(rhi) + 90, fc="tab:green", alpha=0.1))
    for (x, y), name in (((1, 0), "C"), ((0, 1), "W0")):
        ax.annotate("", xy=(14 * x, 14 * y), xytext=(0, 0), arrowprops={"arrowstyle": "-|>"})
        ax.text(15 * x + 0.5, 15 * y, name, fontsize=9, weight="bold")
    ax.text(-1.5, 2, "A ⊙", fontsize=9, ha="right", weight="bold")
    ax.plot([0, L * math.cos(b) * math.sin(a)], [0, L * math.cos(b) * math.cos(a)], lw=2.5)
    ax.add_patch(Wedge((0, 0), 20, 90 - max(deg(a), 0), 90 - min(deg(a), 0), fc="tab:red"))
    ax.text(2, 22, f"ring-angle α = {deg(a):.1f}°\n(limits ±{deg(rhi):g}°: green)", c="tab:red")
    # Lower half: in the plane of the rod's swing direction and A, the flex-angle.
    inset = ax.inset_axes((0.03, 0.02, 0.94, 0.46))
    inset.add_patch(Wedge((0, 0), L, deg(flo), deg(fhi), fc="tab:green", alpha=0.1))
    inset.plot([0, L * math.cos(b)], [0, L * math.sin(b)], lw=2.5)
    inset.add_patch(Wedge((0, 0), 15, min(0, deg(b)), max(0, deg(b)), fc="tab:purple"))
    inset.set(xlim=(-3, L + 3), ylim=(-0.75 * L, 0.75 * L), xticks=[], yticks=[])
    inset.set_aspect("equal", anchor="W")
    ax.text(8, -12, f"flex-angle β = {deg(b):.1f}°\n(limits ±{deg(fhi):g}°: green)", c="tab:purple")
    ax.text(8, -20, f"rod {i} (blue) in the plane of\nu = cos α W0 + sin α C (→)\nand A (↑)",
            va="top")  # fmt: skip
    ax.set(xlim=(-45, 45), ylim=(-55, 45), xlabel="along C (mm)", ylabel="along W0 (mm)")
    return f"{m:.4f} rad ({deg(m):.2f}°, rod {i})"


def draw_wheel(ax: Axes, g: Geometry, p: FloatArray, R: FloatArray, m: float) -> str:
    theta, (low, high), r = inverse(g, p[None]).angles[0], g.wheel_limits, g.wheel_radius
    each = np.minimum(theta - low, high - theta)
    assert abs(float(each.min()) - m) < 1e-9, "the angle limit, not the reach, must bind"
    P, T = g.crank_points(theta[None])[0, i := int(np.argmin(each))], g.ring_points(p[None])[0, i]
    v = wheel_view(g, i, np.stack([P, T]))
    ax.add_patch(Wedge((0, 0), r, deg(low), deg(high), fc="tab:green", alpha=0.15,
                       label=f"θ in [{deg(low):g}°, {deg(high):g}°]"))  # fmt: skip
    ax.add_patch(Circle((0, 0), r, fill=False, ec="0.4"))
    ax.plot([0, v[0, 0]], [0, v[0, 1]], color="tab:red", lw=3, label=f"crank of wheel {i}")
    ax.plot(v[:, 0], v[:, 1], color="tab:blue", lw=1.5, label=f"rod, towards T{i}")
    ax.add_patch(Wedge((0, 0), 3.5, 0, deg(theta[i]), fill=False, ec="tab:red"))
    ax.text(3.8, 1.2, f"θ{i} = {deg(theta[i]):.2f}°", color="tab:red", fontsize=8)
    ax.legend(loc="lower left")
    ax.set(xlim=(-14, 14), ylim=(-13, 16), xlabel=f"along c{i} (mm)", ylabel=f"along u{i} (mm)")
    return f"{m:.4f} rad ({deg(m):.2f}°, wheel {i})"


Draw = Callable[[Axes, Geometry, FloatArray, FloatArray, float], str]
HOME = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
SCANS: dict[Test, tuple[Draw, tuple[float, ...], tuple[float, ...], int, float]] = {
    # test: (drawing, start, stop, steps, target margin) of a line of poses [x, y, z mm, rpy rad]
    Test.SUPPORT: (draw_support, HOME, (0, 0, 0, D(-30), 0, 0), 300, 0.2),  # roll, 0.1° steps
    Test.TUBES: (draw_tubes, (0, 0, 0, 0, D(10), 0), (8, 0, 0, 0, D(10), 0), 800, 0.2),  # x
    Test.COVERING: (draw_covering, HOME, (0, 0, 0, D(30), 0, 0), 300, 0.2),  # roll, 0.1° steps
    Test.LINK_ANGLES: (draw_link, HOME, (0, 6, 0, D(27), D(-13.5), 0), 600, 0.0),
    Test.WHEEL: (draw_wheel, HOME, (0, 0, 1.2, D(18), D(30), D(-33)), 1000, 0.0),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/workspace_tests.png"))
    args = parser.parse_args()
    plt.rcParams.update({"font.size": 7, "axes.titlesize": 9, "axes.labelsize": 10,
                         "xtick.labelsize": 9, "ytick.labelsize": 9})  # fmt: skip
    g = Geometry.default()
    fig, axes = plt.subplots(2, 3, figsize=(15, 10.5))
    flat = list(axes.flat)
    for n, (test, ax) in enumerate(zip(SCANS, flat, strict=False), start=1):
        pose, margins, beyond = scan(g, test)
        R, m = rotation_matrices(pose[None, 3:])[0], float(margins[n - 1])
        text = SCANS[test][0](ax, g, pose, R, m)
        xyz, rpy = (", ".join(f"{v:.2f}" for v in u) for u in (pose[:3], np.degrees(pose[3:])))
        head = f"({n}) {test.name}: margin {text}\nx, y, z = {xyz} mm; roll, pitch, yaw = {rpy}°"
        ax.set(title=f"{head}\nthe line's next pose fails {beyond.name}", aspect="equal")
        ax.grid(True, lw=0.3, alpha=0.5)
        print(head.replace("\n", "; ") + f"; the line's next pose fails {beyond.name}")
        print("    all margins:", dict(zip(MARGIN_COLUMNS, margins.round(4).tolist(), strict=True)))
    flat[5].remove()
    fig.tight_layout(h_pad=2.5)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
