"""Benchmark the curves page (/curves) on a 30 s motion in headless chromium: opening, a key's drag.

Run from the repository root: ``python benchmarks/bench_curves.py [--json PATH]``. The motion is
bench_review's (a 30 s cubic spline through 31 seeded random keyframes, 15,001 samples at
500 Hz), kept cubic, copied into a temporary library and served by the real app under uvicorn
(in this process, on a free port) to Debian's headless chromium at 1280x720 (software
rendering). Every browser figure is the page's own frame timing (requestAnimationFrame): the
first frame that starts after the one that drew the change, i.e. once that one is presented.

- open: from the navigation's start to the first frame after the coloured curves were drawn
  (the service's sample cache emptied before each open, as in a fresh service);
- redraw: from a call that redraws the whole page, curves included (``__curves.redraw()``;
  ``select`` on an older page without it) to the frame after;
- move: from each pointer move of a key's drag to the frame after the page redrew for it;
- drag: from the pointer's release to the first frame after the curves of the saved version,
  recoloured from its re-fetched samples, were drawn.

Beside them, the server's share: how long the service spent on each request (from the app
being called to the last byte of its answer handed to uvicorn) and the bytes of each samples
answer, as the app saw them; and, from the page's Resource Timing, when the last samples
answer finished arriving. ``--script FILE`` serves FILE as /curves.js instead of
static/curves.js, to time another version of the page side by side (``git show
REV:static/curves.js > /tmp/before.js``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench_review import DURATION_S, motion_30s
from common import figures, machine, write_json
from playwright.sync_api import Browser, Page, ViewportSize, sync_playwright
from starlette.responses import FileResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from studio.api import create_app, curves_page
from studio.service import Studio
from studio.store import MotionStore
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS
from tests.support.servers import serve

NAME = "bench-30s"
KEY, CHANNEL = 15, "z_mm"
"""The key dragged (the middle one: the cubic spline through it spans the whole motion)."""
VIEWPORT: ViewportSize = {"width": 1280, "height": 720}
STEPS = 10
"""Pointer moves a drag, as a hand would make them: the page saves while dragging."""
DRAG_PX = 12.0
"""How far a drag moves the key, up and down in turn (about 0.7 mm at this lane's scale)."""
TIMEOUT_MS = 60_000

FRAMES_JS = """
// Marks for the benchmark, set before the page's own script runs.
window.__bench = { moves: [], ups: [], opened: null };
performance.setResourceTimingBufferSize(100000); // the default 250 fills in a few drags
// Calls back with the time of the first animation frame that starts after the one in which
// changed() was first true: that one drew the change, so the next one starts once it is shown.
// The time is performance.now() in its callback: a frame's own time stamp can lie before the
// end of a long task that delayed it.
window.__frameAfter = (changed, done) => {
  const look = () => requestAnimationFrame(() => {
    if (changed()) requestAnimationFrame(() => done(performance.now())); else look();
  });
  look();
};
const drawn = () => window.__curves && window.__curves.state().samplesSha;
window.__frameAfter(drawn, (t) => { window.__bench.opened = t; });
// Capture listeners on window run before the page's own (bubbling) ones.
window.addEventListener("mousemove", () => {
  const at = performance.now(), b = window.__bench;
  if (!b.timing || !window.__curves.state().dragging) return;
  // The page redraws inside its own listener: the next frame shows it, the one after follows.
  requestAnimationFrame(() => requestAnimationFrame(() => b.moves.push(performance.now() - at)));
}, true);
window.addEventListener("mouseup", () => {
  const at = performance.now(), b = window.__bench;
  if (!b.timing) return;
  const from = b.shaAtDown;
  const saved = () => { const s = window.__curves.state(); return s.settled && s.sha !== from; };
  window.__frameAfter(saved, (t) => b.ups.push({ up: at, frame: t }));
}, true);
"""
REDRAW_JS = """() => new Promise((done) => {
  const c = window.__curves, at = performance.now();
  if (c.redraw) c.redraw(); else c.select(c.state().selection); // older pages redrew it all
  const js = performance.now() - at;
  requestAnimationFrame(() => requestAnimationFrame(() => done([performance.now() - at, js])));
})"""
RESOURCES_JS = """(since) => performance.getEntriesByType("resource")
  .filter((e) => e.startTime >= since && e.name.includes("/api/motions/"))
  .map((e) => ({ name: e.name, start: e.startTime, requestStart: e.requestStart,
                 responseStart: e.responseStart, responseEnd: e.responseEnd,
                 bytes: e.encodedBodySize }))"""


@dataclass(frozen=True)
class Served:
    """One request as the app saw it."""

    method: str
    path: str
    start_s: float
    """`time.perf_counter()` when the app was called."""
    seconds: float
    """From then to the last byte of the answer handed to uvicorn."""
    bytes: int
    """The answer's body."""


class Timed:
    """ASGI middleware over the whole app: records every HTTP request (`Served`); serves
    ``script`` as /curves.js when given."""

    def __init__(self, app: ASGIApp, script: Path | None) -> None:
        self.app, self.script = app, script
        self.log: list[Served] = []

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.script is not None and scope["path"] == "/curves.js":
            response = FileResponse(self.script, media_type="text/javascript")
            await response(scope, receive, send)
            return
        start = time.perf_counter()
        size = 0

        async def sending(message: Message) -> None:
            nonlocal size
            if message["type"] == "http.response.body":
                size += len(message.get("body", b""))
            await send(message)

        await self.app(scope, receive, sending)
        seconds = time.perf_counter() - start
        self.log.append(Served(scope["method"], scope["path"], start, seconds, size))


def is_samples(served: Served) -> bool:
    return served.method == "GET" and served.path.endswith("/samples")


def is_save(served: Served) -> bool:
    return served.method == "PUT" and served.path.startswith("/api/motions/")


def open_page(browser: Browser, url: str) -> Page:
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(TIMEOUT_MS)
    page.add_init_script(FRAMES_JS)
    page.goto(f"{url}/curves?motion={NAME}")
    page.wait_for_function("() => window.__bench.opened !== null")
    return page


def opens(browser: Browser, url: str, timed: Timed, count: int) -> dict[str, list[float]]:
    """Each open's time to the first coloured frame, and the service's time on its samples."""
    out: dict[str, list[float]] = {"open": [], "arrived": [], "samples_server": []}
    for _ in range(count):
        curves_page._cache.clear()  # as a fresh service: the samples are computed
        before = len(timed.log)
        page = open_page(browser, url)
        out["open"].append(page.evaluate("() => window.__bench.opened"))
        loaded = [e for e in page.evaluate(RESOURCES_JS, 0) if "/samples" in e["name"]]
        out["arrived"].append(max(e["responseEnd"] for e in loaded))
        page.close()
        for served in filter(is_samples, timed.log[before:]):
            out["samples_server"].append(1e3 * served.seconds)
    return out


def redraws(page: Page, count: int) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {"frame": [], "js": []}
    for _ in range(count):
        frame, js = page.evaluate(REDRAW_JS)
        out["frame"].append(frame)
        out["js"].append(js)
    return out


def drags(page: Page, timed: Timed, count: int) -> dict[str, Any]:
    """``count`` drags of key `KEY` on `CHANNEL`, up and down in turn, each in `STEPS` moves
    and waited for until the page shows the saved version's samples."""
    rows: list[dict[str, float]] = []
    moves: list[float] = []
    page.evaluate("() => { window.__bench.timing = true; }")
    for i in range(count):
        page.wait_for_function("() => window.__curves.state().settled")
        start = page.evaluate(f"() => window.__curves.keyScreenPosition({KEY}, '{CHANNEL}')")
        page.evaluate("() => { window.__bench.shaAtDown = window.__curves.state().sha; }")
        moved = len(page.evaluate("() => window.__bench.moves"))
        before = len(timed.log)
        page.mouse.move(start["x"], start["y"])
        page.mouse.down()
        dy = DRAG_PX if i % 2 else -DRAG_PX
        for step in range(1, STEPS + 1):
            page.mouse.move(start["x"], start["y"] + dy * step / STEPS)
        page.wait_for_function(f"() => window.__bench.moves.length >= {moved + STEPS}")
        released = time.perf_counter()
        page.mouse.up()
        page.wait_for_function(f"() => window.__bench.ups.length > {i}")
        page.wait_for_function("() => window.__curves.state().settled")
        mark = page.evaluate(f"() => window.__bench.ups[{i}]")
        after = [s for s in timed.log[before:] if s.start_s >= released]
        during = timed.log[before:]
        loaded = [
            e
            for e in page.evaluate(RESOURCES_JS, mark["up"])
            if "/samples" in e["name"] and e["responseEnd"] <= mark["frame"]
        ]
        last = max(loaded, key=lambda e: e["responseEnd"]) if loaded else None  # the one drawn
        rows.append(
            {
                "drag_ms": mark["frame"] - mark["up"],
                "server_after_up_ms": 1e3 * sum(s.seconds for s in after),
                "save_server_ms": 1e3 * sum(s.seconds for s in after if is_save(s)),
                "samples_server_ms": 1e3 * sum(s.seconds for s in after if is_samples(s)),
                "samples_arrived_ms": last["responseEnd"] - mark["up"] if last else float("nan"),
                "drawn_after_arrival_ms": mark["frame"] - last["responseEnd"]
                if last
                else float("nan"),
                "samples_answers": sum(map(is_samples, during)),
                "saves": sum(map(is_save, during)),
                "samples_bytes": statistics.mean(s.bytes for s in during if is_samples(s)),
            }
        )
        moves += page.evaluate("() => window.__bench.moves")[moved:]
    page.evaluate("() => { window.__bench.timing = false; }")
    return {"rows": rows, "moves": moves}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--opens", type=int, default=5, help="times the page is opened")
    parser.add_argument("--drags", type=int, default=10, help="key drags timed")
    parser.add_argument("--redraws", type=int, default=10, help="full redraws timed")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--script", type=Path, help="serve this file as /curves.js instead")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    if not CHROMIUM.exists():
        raise SystemExit(f"needs Debian's chromium at {CHROMIUM} (never `playwright install`)")
    with tempfile.TemporaryDirectory() as folder:
        MotionStore(Path(folder)).put(NAME, motion_30s(args.seed))
        timed = Timed(create_app(Studio(Path(folder))), args.script)
        with serve(timed, lifespan="auto") as url, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
            page = open_page(browser, url)  # a warm-up: numba's kernels, chromium's caches
            page.close()
            load_before = os.getloadavg()
            opened = opens(browser, url, timed, args.opens)
            page = open_page(browser, url)
            redrawn = redraws(page, args.redraws)
            drawn = page.evaluate(
                "() => { const s = window.__curves.state(); return [s.points, s.vertices]; }"
            )
            dragged = drags(page, timed, args.drags)
            page.close()
            browser.close()
            load_after = os.getloadavg()
    rows = dragged["rows"]

    def column(key: str) -> list[float]:
        return [float(r[key]) for r in rows]

    report: dict[str, Any] = {
        "machine": machine() | {"load_average_1_5_15_min": [load_before, load_after]},
        "args": vars(args) | {"script": str(args.script) if args.script else None},
        "samples": int(DURATION_S * 500) + 1,
        "viewport": VIEWPORT,
        "open": figures(opened["open"]),
        "open_samples_arrived": figures(opened["arrived"]),
        "open_samples_server": figures(opened["samples_server"]),
        "redraw": figures(redrawn["frame"]),
        "redraw_js": figures(redrawn["js"]),
        "move": figures(dragged["moves"]),
        "drag": figures(column("drag_ms")),
        "drag_server": figures(column("server_after_up_ms")),
        "drag_save_server": figures(column("save_server_ms")),
        "drag_samples_server": figures(column("samples_server_ms")),
        "drag_samples_arrived": figures(column("samples_arrived_ms")),
        "drag_drawn_after_arrival": figures(column("drawn_after_arrival_ms")),
        "points_drawn": drawn[0],
        "curve_vertices": drawn[1],
        "samples_bytes": statistics.median(column("samples_bytes")),
        "samples_answers_per_drag": statistics.median(column("samples_answers")),
        "saves_per_drag": statistics.median(column("saves")),
        "drags": rows,
    }
    script = args.script or "static/curves.js"
    print(f"IXI Motion Studio curves page benchmark: {script}, headless chromium")
    print(
        f"  a {DURATION_S:.0f} s cubic motion, {report['samples']:,} samples; viewport "
        f"{VIEWPORT['width']}x{VIEWPORT['height']}; {machine()['cpu_count']} cores; "
        f"load average before {load_before[0]:.2f}, after {load_after[0]:.2f}"
    )
    print(f"{'from':<62}{'median ms':>10}{'p90 ms':>9}{'max ms':>9}")
    table = [
        ("navigation start to the first frame with coloured curves", "open"),
        ("  navigation start to the samples answer arrived (page)", "open_samples_arrived"),
        ("  the service on that samples request (computed)", "open_samples_server"),
        ("a full redraw to the frame after it", "redraw"),
        ("  of which the call itself (its drawing included)", "redraw_js"),
        ("a drag's pointer move to the frame after its redraw", "move"),
        ("a drag's release to the frame with the recoloured curves", "drag"),
        ("  the service on the requests after the release", "drag_server"),
        ("    the save (PUT)", "drag_save_server"),
        ("    the samples (GET)", "drag_samples_server"),
        ("  release to the last samples answer arrived (page)", "drag_samples_arrived"),
        ("  that answer arrived to the frame after it was drawn", "drag_drawn_after_arrival"),
    ]
    for label, key in table:
        f = report[key]
        print(f"{label:<62}{f['median_ms']:>10.1f}{f['p90_ms']:>9.1f}{f['max_ms']:>9.1f}")
    share = report["drag_server"]["median_ms"] / report["drag"]["median_ms"]
    print(
        f"  the service's share of a drag's release-to-frame: {100 * share:.0f} %; "
        f"each samples answer {report['samples_bytes'] / 1e3:,.0f} kB, "
        f"{report['samples_answers_per_drag']:.0f} answers and {report['saves_per_drag']:.0f} "
        f"saves a drag of {STEPS} moves"
    )
    if drawn[0] is not None:
        print(
            f"  {drawn[0]:,} points a channel asked for, {drawn[1]:,} curve vertices drawn "
            f"(six channels)"
        )
    write_json(report, args.json)


if __name__ == "__main__":
    main()
