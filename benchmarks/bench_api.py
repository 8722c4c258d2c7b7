"""Benchmark the REST API under load: 20 clients on list and review, then the hostile mix.

Run from the repository root:
``python benchmarks/bench_api.py [--clients 20] [--seconds 30] [--plays 20] [--streams 100]``.
The server is a real uvicorn process (`ixi-studio serve`'s app over a copy of the library, with
the embedded twin), started fresh; the clients are asyncio tasks with one httpx connection
pool, each looping: list the library, then review one motion (round-robin). Reviews come from
the service's cache after the first of each motion, as they do for a browser refreshing the
page. Latency is per request, from sending to the whole body read; p50/p99/max over all
requests. The first phase is the clients alone for ``--seconds``; the second runs the same
clients beside the hostile mix (`hostile.py`: telemetry streams, 2 MB invalid bodies, a health
probe) until ``--plays`` plays of ``dance`` have ended, and counts how many completed.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import hostile
import httpx
from common import machine, write_json

from tests.support.servers import free_port

ROOT = Path(__file__).resolve().parents[1]
SERVER = """
import sys
import uvicorn
from studio.api import create_app
from studio.robot.control import RobotControl
from studio.service import Studio
studio = Studio(sys.argv[1])
app = create_app(studio, robot=RobotControl(studio, "twin"))
uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[2]), log_level="warning")
"""


async def client(
    http: httpx.AsyncClient,
    names: list[str],
    until: float,
    offset: int,
    stop: asyncio.Event | None = None,
) -> tuple[list[float], list[float], list[str]]:
    listing: list[float] = []
    reviews: list[float] = []
    errors: list[str] = []
    i = offset
    while time.perf_counter() < until and not (stop is not None and stop.is_set()):
        for kind, call in (
            ("list", http.get("/api/motions")),
            ("review", http.post(f"/api/motions/{names[i % len(names)]}/review")),
        ):
            start = time.perf_counter()
            try:
                response = await call
                ok = response.status_code == 200
                detail = f"{kind}: HTTP {response.status_code}"
            except httpx.HTTPError as exc:
                ok, detail = False, f"{kind}: {type(exc).__name__}"
            elapsed = 1e3 * (time.perf_counter() - start)
            (listing if kind == "list" else reviews).append(elapsed)
            if not ok:
                errors.append(detail)
        i += 1
    return listing, reviews, errors


async def load(url: str, clients: int, seconds: float) -> dict[str, Any]:
    """The clients alone for ``seconds``."""
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=30) as http:
        names = [m["name"] for m in (await http.get("/api/motions")).json()]
        for name in names:  # the first review of each motion is computed, the rest cached
            await http.post(f"/api/motions/{name}/review")
        until = time.perf_counter() + seconds
        results = await asyncio.gather(*(client(http, names, until, k) for k in range(clients)))
    return _figures(results, seconds)


async def hostile_load(url: str, clients: int, streams: int, plays: int) -> dict[str, Any]:
    """The clients beside the hostile mix, until ``plays`` plays of dance have ended."""
    out = hostile.Hostile()
    stop = asyncio.Event()
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    many = httpx.Limits(max_connections=streams + 1, max_keepalive_connections=streams + 1)
    async with (
        httpx.AsyncClient(base_url=url, limits=limits, timeout=30) as http,
        httpx.AsyncClient(base_url=url, limits=many, timeout=None) as held,
    ):
        names = [m["name"] for m in (await http.get("/api/motions")).json()]
        background = [asyncio.create_task(hostile.stream(held, stop, out)) for _ in range(streams)]
        background += [
            asyncio.create_task(hostile.invalid_bodies(url, stop, out)) for _ in range(2)
        ]
        background.append(asyncio.create_task(hostile.health(url, stop, out)))
        start = time.perf_counter()
        normal = [asyncio.create_task(client(http, names, float("inf"), k, stop))
                  for k in range(clients)]  # fmt: skip
        await hostile.plays(url, "dance", plays, out)
        seconds = time.perf_counter() - start
        stop.set()
        results = await asyncio.gather(*normal)
        await asyncio.gather(*background)
    figures = _figures(results, seconds)
    completed = sum(p["outcome"] == "completed" for p in out.plays)
    return figures | {
        "seconds": seconds,
        "plays": len(out.plays),
        "plays_completed": completed,
        "aborted": [p for p in out.plays if p["outcome"] != "completed"],
        "play_runs": out.plays,
        "streams_held": len(out.stream_events) - out.stream_refused,
        "streams_refused": out.stream_refused,
        "stream_events_per_s": statistics.median(out.stream_events) / seconds
        if out.stream_events
        else 0.0,
        "invalid_bodies": len(out.invalid_ms),
        "invalid_statuses": sorted(set(out.invalid_status)),
        "invalid_answer_max_bytes": out.invalid_answer_bytes,
        "invalid": _percentiles(out.invalid_ms),
        "health": _percentiles(out.health_ms),
    }


def _figures(
    results: list[tuple[list[float], list[float], list[str]]], seconds: float
) -> dict[str, Any]:
    listing = [x for r in results for x in r[0]]
    reviews = [x for r in results for x in r[1]]
    errors = [e for r in results for e in r[2]]
    every = listing + reviews
    return {
        "requests": len(every),
        "requests_per_s": len(every) / seconds,
        "errors": len(errors),
        "error_kinds": sorted(set(errors)),
        "all": _percentiles(every),
        "list": _percentiles(listing),
        "review": _percentiles(reviews),
    }


def _percentiles(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)
    p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))]
    return {"p50_ms": statistics.median(ordered), "p99_ms": p99, "max_ms": ordered[-1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--plays", type=int, default=20, help="plays of dance in the hostile mix")
    parser.add_argument("--streams", type=int, default=100, help="telemetry streams held")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args()
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="bench-api-") as folder:
        for motion in (ROOT / "trajectories").glob("*.json"):
            shutil.copy(motion, folder)
        env = os.environ | {"PYTHONPATH": str(ROOT)}
        server = subprocess.Popen([sys.executable, "-c", SERVER, folder, str(port)], env=env)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if time.monotonic() > deadline or server.poll() is not None:
                    raise SystemExit("the server did not start")
                time.sleep(0.1)
            load_before = os.getloadavg()
            figures = asyncio.run(load(url, args.clients, args.seconds))
            load_after = os.getloadavg()
            mix = asyncio.run(hostile_load(url, args.clients, args.streams, args.plays))
        finally:
            server.terminate()
            server.wait(10)
    report = {"machine": machine() | {"load_average": [load_before, load_after]},
              "args": vars(args), **figures, "hostile": mix}  # fmt: skip
    print(f"IXI Motion Studio API under load: {args.clients} clients for {args.seconds:.0f} s, "
          f"list + review, one uvicorn process")  # fmt: skip
    print(f"  load average before {load_before[0]:.2f}, after {load_after[0]:.2f}")
    _print_requests(figures, "requests")
    _print_hostile(mix, args)
    write_json(report, args.json)


def _print_requests(figures: dict[str, Any], what: str) -> None:
    """The clients' request count, rate, errors and latencies, one line a kind."""
    print(f"  {figures['requests']:,} {what}, {figures['requests_per_s']:.0f}/s, "
          f"errors {figures['errors']} {figures['error_kinds'] or ''}")  # fmt: skip
    for kind in ("all", "list", "review"):
        p = figures[kind]
        print(f"  {kind:<7} p50 {p['p50_ms']:7.1f} ms   p99 {p['p99_ms']:7.1f} ms   "
              f"max {p['max_ms']:7.1f} ms")  # fmt: skip


def _print_hostile(mix: dict[str, Any], args: argparse.Namespace) -> None:
    print(f"The same {args.clients} clients beside {args.streams} telemetry streams (50 Hz), "
          "two senders of a 2 MB invalid body and a health probe, "
          f"{mix['seconds']:.0f} s:")  # fmt: skip
    print(f"  plays of dance completed {mix['plays_completed']} of {mix['plays']}"
          + "".join(f"\n    {p['outcome']}: {p['error']}" for p in mix["aborted"]))  # fmt: skip
    _print_requests(mix, "normal requests")
    print(f"  streams held {mix['streams_held']}, refused {mix['streams_refused']}, "
          f"{mix['stream_events_per_s']:.1f} events/s each (median)")  # fmt: skip
    p = mix["invalid"]
    print(f"  invalid 2 MB bodies {mix['invalid_bodies']}, answered {mix['invalid_statuses']} "
          f"in p50 {p['p50_ms']:.0f} ms, p99 {p['p99_ms']:.0f} ms; largest answer "
          f"{mix['invalid_answer_max_bytes']} bytes")  # fmt: skip
    p = mix["health"]
    print(f"  /api/health p50 {p['p50_ms']:.1f} ms, p99 {p['p99_ms']:.1f} ms, "
          f"max {p['max_ms']:.1f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
