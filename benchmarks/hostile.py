"""The hostile mix of bench_api.py: telemetry streams, large invalid bodies and robot plays beside
the normal clients.

Each part is an asyncio task over its own httpx pool, so that a slow part does not starve the
others of connections: 100 streams held on ``/api/robot/telemetry?rate_hz=50`` and read to the
last byte; two senders of a 2 MB body of a million numbers as ``keyframes`` (refused with 422);
a health probe every 50 ms; and the plays, one after another, of a library motion on the
embedded twin, each followed to its outcome.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field
from typing import Any

import httpx

INVALID_BODY = json.dumps(
    {"format": "ixi-motion/1", "name": "bench-big", "keyframes": [0] * 1_000_000}
).encode()
"""2 MB that a motion's save must refuse: a million numbers where keyframes belong."""


@dataclass
class Hostile:
    """What the hostile parts measured."""

    stream_events: list[int] = field(default_factory=list)
    stream_refused: int = 0
    invalid_ms: list[float] = field(default_factory=list)
    invalid_status: list[int] = field(default_factory=list)
    invalid_answer_bytes: int = 0
    health_ms: list[float] = field(default_factory=list)
    plays: list[dict[str, Any]] = field(default_factory=list)


async def stream(http: httpx.AsyncClient, stop: asyncio.Event, out: Hostile) -> None:
    """Hold one telemetry stream until ``stop``, counting its events."""
    events = 0
    try:
        async with http.stream("GET", "/api/robot/telemetry?rate_hz=50") as response:
            if response.status_code != 200:
                out.stream_refused += 1
                return
            async for line in response.aiter_lines():
                events += line.startswith("event: robot")
                if stop.is_set():
                    break
    except httpx.HTTPError:
        out.stream_refused += 1
        return
    out.stream_events.append(events)


async def invalid_bodies(url: str, stop: asyncio.Event, out: Hostile) -> None:
    """Send the 2 MB invalid body again and again until ``stop``."""
    headers = {"content-type": "application/json"}
    async with httpx.AsyncClient(base_url=url, timeout=60) as http:
        while not stop.is_set():
            start = time.perf_counter()
            response = await http.put("/api/motions/bench-big", content=INVALID_BODY,
                                      headers=headers)  # fmt: skip
            out.invalid_ms.append(1e3 * (time.perf_counter() - start))
            out.invalid_status.append(response.status_code)
            out.invalid_answer_bytes = max(out.invalid_answer_bytes, len(response.content))


async def health(url: str, stop: asyncio.Event, out: Hostile) -> None:
    """Ask ``/api/health`` every 50 ms until ``stop``: how long a trivial request waits."""
    async with httpx.AsyncClient(base_url=url, timeout=60) as http:
        while not stop.is_set():
            start = time.perf_counter()
            await http.get("/api/health")
            out.health_ms.append(1e3 * (time.perf_counter() - start))
            await asyncio.sleep(0.05)


async def plays(url: str, motion: str, count: int, out: Hostile) -> None:
    """Play ``motion`` ``count`` times, one after the other, each to its outcome."""
    async with httpx.AsyncClient(base_url=url, timeout=60) as http:
        sha = (await http.get(f"/api/motions/{motion}")).headers["etag"].strip('"')
        for _ in range(count):
            started = await http.post("/api/robot/play", json={"name": motion, "sha256": sha})
            if started.status_code != 200:
                out.plays.append({"outcome": f"HTTP {started.status_code}",
                                  "error": started.json().get("detail")})  # fmt: skip
                await asyncio.sleep(0.5)
                continue
            while True:
                await asyncio.sleep(0.1)
                run = (await http.get("/api/robot")).json().get("run") or {}
                if run.get("outcome") is not None:
                    out.plays.append({key: run.get(key) for key in
                                      ("outcome", "error", "executed", "total", "underruns",
                                       "retransmits")})  # fmt: skip
                    break
