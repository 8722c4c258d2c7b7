"""Benchmark the editor on a 30 s motion: opening it, and a keyframe's drag, reviewed in full.

Run from the repository root: ``python benchmarks/bench_editor.py [--json PATH] [--no-browser]``.
The motion is bench_review's (a 30 s cubic spline through 31 seeded random keyframes, 15,001
samples), copied into a temporary library. Keyframe 15 is dragged up and down in small steps,
each one waiting for its path before the next, so that none is coalesced away. Every update is
reviewed in full (IK, the six tests, the control loop, FK of the simulated wheels, warnings):

- server side: from the gizmo update's arrival on viser's event loop to the recoloured paths,
  ghost, charts and review handed to viser (`Editor.latencies`). The issue's budget: 30 ms.
- the wire: from a headless client sending the update to it decoding the frame with the new
  path (`tests.support.headless`), and the bytes it is sent per update: with the paths drawn
  as now (`studio.editor.path.MAX_SEGMENTS`) and, side by side, through every sample.
- the browser (Debian's headless chromium, software WebGL), from the page's own frame timing
  (requestAnimationFrame): from navigating to the editor's URL to the first frame drawn after
  the coloured path arrived; and from the pointer moving the gizmo to the first frame drawn
  after the new path arrived (this adds viser's 50 ms throttle of gizmo updates).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from bench_review import DURATION_S, motion_30s
from common import figures, machine, write_json

from engine.motion import Motion
from studio.editor import Editor, path
from studio.service import Studio
from studio.store import MotionStore
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS
from tests.support.headless import HeadlessClient, State

TARGET_MS = 30.0
"""The issue's budget for the server side, median."""
KEYFRAME = 15
"""The keyframe dragged: the middle one, whose cubic run spans the whole motion."""
UP = np.array([0.0, 0.0, 1.0])


def dragged_level(motion: Motion) -> Motion:
    """The motion with the dragged keyframe's orientation at zero: its gizmo's arrows are then
    the world's axes, so that a pointer on the z arrow grabs it and no rotation ring (the
    figures do not depend on it: every sample is still computed)."""
    poses = motion.poses.copy()
    poses[KEYFRAME, 3:] = 0.0
    return dataclasses.replace(motion, poses=poses)


def ms(values_s: list[float]) -> list[float]:
    return [1e3 * v for v in values_s]


def path_after(seen_s: float) -> Callable[[State], bool]:
    """Whether the client has a path newer than ``seen_s``."""
    return lambda state: state.nodes["/path"].updated_s > seen_s


def headless_drag(editor: Editor, steps: int) -> tuple[list[float], list[float], float]:
    """Server-side and wire latencies (s) of ``steps`` gizmo updates, one at a time, and the
    bytes the client was sent per update."""
    with HeadlessClient(editor.url) as client:
        client.wait(lambda s: "/path" in s.nodes and s.nodes["/path"].props["points"].size > 6, 60)
        options = client.element("Keyframe", "GuiDropdownMessage").props["options"]
        client.set("Keyframe", options[KEYFRAME], "GuiDropdownMessage")
        (tab,) = editor.tabs()
        tab.inbox.drain()
        client.wait(lambda s: s.nodes["/gizmo"].visible and s.frames > 0)
        # The first review done: it would hold the worker during the first updates.
        client.wait(lambda _: tab.session.snapshot().review_current, 60)
        position = np.asarray(tab.gizmo.position, dtype=np.float64)
        wxyz = np.asarray(tab.gizmo.wxyz, dtype=np.float64)
        client.drag("/gizmo", "start", position, wxyz)
        before = len(editor.latencies)
        wire = []
        sent_bytes = client.state.bytes
        for i in range(steps):
            dz = 0.5 * np.sin(i + 1)  # a new pose each time (none the start), inside the workspace
            seen = client.node("/path").updated_s
            sent = time.perf_counter()
            client.drag("/gizmo", "update", position + dz * UP, wxyz)
            state = client.wait(path_after(seen), 10)
            wire.append(state.nodes["/path"].updated_s - sent)
        time.sleep(0.5)  # the last update's charts and review text come after its path
        per_update = (client.state.bytes - sent_bytes) / steps
        client.drag("/gizmo", "end", position, wxyz)
        server = [lat.seconds for lat in editor.latencies[before:] if lat.preview]
        tab.inbox.drain()
    return server, wire, per_update


FRAME_AFTER_JS = """
// Calls back with the time of the first animation frame that starts after ``changed()`` became
// true in a frame: that frame drew the change, so the next one starts once it is on screen.
window.__frameAfter = (changed, done) => {
  const look = () => requestAnimationFrame((t) => {
    if (changed()) requestAnimationFrame((t2) => done(t2)); else look();
  });
  look();
};
"""
COLOURED_PATH_JS = """() => {
  const n = window.__viserSceneTree && window.__viserSceneTree.getState()['/path'];
  return !!n && n.message.props.colors.length > 6;
}"""


def browser_open(editor: Editor, opens: int) -> list[float]:
    """From navigating to the editor's URL to the first frame after its coloured path, s."""
    from playwright.sync_api import sync_playwright

    times = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        for _ in range(opens):
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.set_default_timeout(60_000)
            page.add_init_script(
                FRAME_AFTER_JS
                + f"window.__frameAfter({COLOURED_PATH_JS}, (t) => {{ window.__firstPath = t; }});"
            )
            page.goto(editor.url + "/?fixedDpr=0.5")
            # performance.now() counts from the navigation's start.
            times.append(page.wait_for_function("() => window.__firstPath").json_value() / 1e3)
            page.close()
        browser.close()
    return times


def browser_drag(editor: Editor, steps: int) -> list[float]:
    """From a pointer move on the gizmo to the first frame after the new path, s."""
    import viser.transforms as tf
    from playwright.sync_api import sync_playwright

    from studio.editor.tab import GIZMO_SCALE_MM

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        page = browser.new_page(viewport={"width": 1280, "height": 720})
        page.set_default_timeout(60_000)
        page.goto(editor.url + "/?fixedDpr=0.5")
        page.get_by_role("button", name="Play", exact=True).wait_for()
        (tab,) = editor.tabs()
        tab.inbox.post(lambda: tab.pick(KEYFRAME))
        tab.inbox.drain()
        position = np.asarray(tab.gizmo.position, dtype=np.float64)
        page.wait_for_function(
            "(z) => Math.abs(window.__viserMutable.nodePoseData['/gizmo'].position[2] - z) < 1e-6",
            arg=float(position[2]),
        )
        time.sleep(1.0)
        # Time stamps in the page: every pointer move, and the first frame after each new path
        # the scene holds (its updates replace the path's props: a new array each time).
        page.evaluate(FRAME_AFTER_JS)
        page.evaluate(
            """() => {
            window.__moves = []; window.__paths = [];
            window.addEventListener('pointermove', () => window.__moves.push(performance.now()),
                                    true);
            const path = () => window.__viserSceneTree.getState()['/path'].message.props.points;
            let last = path();
            const next = () => window.__frameAfter(
                () => { const p = path(); const changed = p !== last; last = p; return changed; },
                (t) => { window.__paths.push(t); next(); });
            next();
        }"""
        )
        camera = tab.client.camera
        box = page.locator("canvas").first.bounding_box()
        assert box is not None
        R = tf.SO3(np.asarray(camera.wxyz)).as_matrix()
        focal = (box["height"] / 2) / np.tan(camera.fov / 2)

        def pixel(point: np.ndarray) -> tuple[float, float]:
            q = R.T @ (point - np.asarray(camera.position))
            return (
                box["x"] + box["width"] / 2 + focal * q[0] / q[2],
                box["y"] + box["height"] / 2 + focal * q[1] / q[2],
            )

        # The gizmo's own z arrow: it is turned with the keyframe's orientation.
        axis = tf.SO3(np.asarray(tab.gizmo.wxyz)).apply(UP)
        grab = position + 0.8 * GIZMO_SCALE_MM * axis
        u, v = pixel(grab)
        page.mouse.move(u, v)
        page.mouse.down()
        latencies = []
        for i in range(steps):
            count = page.evaluate("() => window.__paths.length")
            target = pixel(grab + 2.5 * np.sin(i + 1) * axis)  # a few pixels each
            page.mouse.move(*target)
            page.wait_for_function("(n) => window.__paths.length > n", arg=count)
            moved, arrived = page.evaluate(
                "() => [window.__moves[window.__moves.length - 1], "
                "window.__paths[window.__paths.length - 1]]"
            )
            latencies.append((arrived - moved) / 1e3)
            page.wait_for_timeout(120)  # past the client's 50 ms throttle: one move, one path
        page.mouse.up()
        browser.close()
    return latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=60, help="gizmo updates to time")
    parser.add_argument("--browser-steps", type=int, default=20)
    parser.add_argument("--opens", type=int, default=5, help="times the page is opened")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-browser", action="store_true", help="skip the chromium part")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        MotionStore(Path(folder)).put("bench-30s", dragged_level(motion_30s(args.seed)))
        editor = Editor(Studio(Path(folder)), port=0, motion="bench-30s")
        editor.start()
        try:
            load_before = os.getloadavg()
            server, wire, per_update = headless_drag(editor, args.steps)
            drawn = path.MAX_SEGMENTS
            path.MAX_SEGMENTS = 10**9  # every sample, as before the limit: the bytes it cost
            try:
                _, _, per_update_every = headless_drag(editor, max(10, args.steps // 4))
            finally:
                path.MAX_SEGMENTS = drawn
            opened: list[float] = []
            browser: list[float] = []
            if not args.no_browser and CHROMIUM.exists():
                opened = browser_open(editor, args.opens)
                browser = browser_drag(editor, args.browser_steps)
            load_after = os.getloadavg()
        finally:
            editor.stop()
    report: dict[str, Any] = {
        "machine": machine() | {"load_average_1_5_15_min": [load_before, load_after]},
        "args": vars(args),
        "samples": int(DURATION_S * 500) + 1,
        "server": figures(ms(server))
        | {"target_ms": TARGET_MS, "pass": statistics.median(server) * 1e3 <= TARGET_MS},
        "wire": figures(ms(wire)),
        "bytes_per_update": {
            "drawn": per_update,
            "every_sample": per_update_every,
            "max_segments": drawn,
        },
        "browser_open": figures(ms(opened)) if opened else None,
        "browser": figures(ms(browser)) if browser else None,
    }
    print("IXI Motion Studio editor benchmark: a 30 s motion, every update reviewed in full")
    print(
        f"  {report['samples']:,} samples; load average before {load_before[0]:.2f}, "
        f"after {load_after[0]:.2f}"
    )
    print(f"{'from':<58}{'median ms':>10}{'p90 ms':>9}{'max ms':>9}")
    rows = [
        ("a gizmo update to the reviewed path handed to viser", report["server"]),
        ("a gizmo update to a headless client decoding the path", report["wire"]),
    ]
    if report["browser_open"] is not None:
        rows.append(("opening the URL to chromium's first coloured frame", report["browser_open"]))
    if report["browser"] is not None:
        rows.append(("a pointer move to chromium's frame with the new path", report["browser"]))
    for name, f in rows:
        print(f"{name:<58}{f['median_ms']:>10.1f}{f['p90_ms']:>9.1f}{f['max_ms']:>9.1f}")
    verdict = "PASS" if report["server"]["pass"] else "FAIL"
    print(f"  server side ≤ {TARGET_MS:.0f} ms median: {verdict}")
    print(
        f"  sent per update: {per_update / 1e3:,.0f} kB with paths of at most {drawn:,} "
        f"segments, {per_update_every / 1e3:,.0f} kB through every sample "
        f"({per_update_every / per_update:.1f}x)"
    )
    if report["browser"] is not None:
        share = report["server"]["median_ms"] / report["browser"]["median_ms"]
        print(f"  the server's share of the browser's drag latency: {100 * share:.0f} %")
    else:
        print("  (browser part skipped: --no-browser, or no /usr/bin/chromium)")
    write_json(report, args.json)


if __name__ == "__main__":
    main()
