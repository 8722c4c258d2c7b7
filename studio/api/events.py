"""Server-Sent Events: the library's changes as they happen, for the landing page and scripts."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

from studio.api.deps import StudioDep
from studio.api.json_route import JSONRoute
from studio.service import Change

router = APIRouter(prefix="/api", tags=["events"], route_class=JSONRoute)

KEEPALIVE_S = 15.0
"""A comment line this often keeps proxies from closing an idle stream."""


@router.get("/events", response_class=StreamingResponse)
async def library_events(studio: StudioDep, request: Request) -> StreamingResponse:
    """``event: motion`` with ``{"name", "sha256"}`` (sha256 null: deleted) after every save and
    delete, whoever made it."""
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue[Change] = asyncio.Queue(maxsize=256)

    def hear(change: Change) -> None:  # runs in the saving thread
        loop.call_soon_threadsafe(_offer, queue, change)

    leave = studio.subscribe(hear)

    async def stream() -> AsyncIterator[bytes]:
        try:
            yield b": connected\n\n"
            while not await request.is_disconnected():
                try:
                    change = await asyncio.wait_for(queue.get(), KEEPALIVE_S)
                except TimeoutError:
                    yield b": keepalive\n\n"
                    continue
                data = json.dumps({"name": change.name, "sha256": change.sha256})
                yield f"event: motion\ndata: {data}\n\n".encode()
        finally:
            leave()

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-store"})  # fmt: skip


def _offer(queue: asyncio.Queue[Change], change: Change) -> None:
    if not queue.full():  # a client too slow to read loses events, never the server memory
        queue.put_nowait(change)
