"""Benchmark the REST API under load: 20 concurrent clients on list and review for 30 s.

Run from the repository root: ``python benchmarks/bench_api.py [--clients 20] [--seconds 30]``.
The server is a real uvicorn process (`ixi-studio serve`'s app over a copy of the library,
without a robot), started fresh; the clients are asyncio tasks with one httpx connection pool,
each looping: list the library, then review one motion (round-robin). Reviews come from the
service's cache after the first of each motion, as they do for a browser refreshing the page.
Latency is per request, from sending to the whole body read; p50/p99/max over all requests.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
from common import machine, write_json

ROOT = Path(__file__).resolve().parents[1]
SERVER = """
import sys
import uvicorn
from studio.api import create_app
from studio.service import Studio
uvicorn.run(create_app(Studio(sys.argv[1])), host="127.0.0.1", port=int(sys.argv[2]),
            log_level="warning")
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


async def client(
    http: httpx.AsyncClient, names: list[str], until: float, offset: int
) -> tuple[list[float], list[float], list[str]]:
    listing: list[float] = []
    reviews: list[float] = []
    errors: list[str] = []
    i = offset
    while time.perf_counter() < until:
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
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=30) as http:
        names = [m["name"] for m in (await http.get("/api/motions")).json()]
        for name in names:  # the first review of each motion is computed, the rest cached
            await http.post(f"/api/motions/{name}/review")
        until = time.perf_counter() + seconds
        results = await asyncio.gather(*(client(http, names, until, k) for k in range(clients)))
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
        finally:
            server.terminate()
            server.wait(10)
    report = {"machine": machine() | {"load_average": [load_before, load_after]},
              "args": vars(args), **figures}  # fmt: skip
    print(f"IXI Motion Studio API under load: {args.clients} clients for {args.seconds:.0f} s, "
          f"list + review, one uvicorn process")  # fmt: skip
    print(f"  load average before {load_before[0]:.2f}, after {load_after[0]:.2f}")
    print(f"  {figures['requests']:,} requests, {figures['requests_per_s']:.0f}/s, "
          f"errors {figures['errors']} {figures['error_kinds'] or ''}")  # fmt: skip
    for kind in ("all", "list", "review"):
        p = figures[kind]
        print(f"  {kind:<7} p50 {p['p50_ms']:7.1f} ms   p99 {p['p99_ms']:7.1f} ms   "
              f"max {p['max_ms']:7.1f} ms")  # fmt: skip
    write_json(report, args.json)


if __name__ == "__main__":
    main()
