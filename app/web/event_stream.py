"""Server-sent events as the console sends them: a plain streaming response of ``event:``/``data:``
frames, with a comment now and then so proxies keep the connection.

Not FastAPI's EventSourceResponse: when a client closes its stream, its keep-alive task writes to
a stream already closed and the server logs the resulting anyio.BrokenResourceError with a
traceback. Starlette's StreamingResponse stops the iterator when the client leaves, quietly.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator

from starlette.responses import StreamingResponse

KEEPALIVE_S = 15.0


def frame(event: str, data: str) -> bytes:
    """One event; each line of ``data`` its own ``data:`` field (the browser joins them with newlines)."""
    lines = "".join(f"data: {line}\n" for line in data.splitlines() or [""])
    return f"event: {event}\n{lines}\n".encode()


async def _with_keepalive(events: AsyncIterator[tuple[str, str] | None]) -> AsyncIterator[bytes]:
    last = time.monotonic()
    async for event in events:
        if event is not None:
            last = time.monotonic()
            yield frame(*event)
            # let the loop hear of a connection reset before the next write: writes to a lost
            # connection pile up and asyncio warns of them
            await asyncio.sleep(0)
        elif time.monotonic() - last > KEEPALIVE_S:
            last = time.monotonic()
            yield b": keep-alive\n\n"


def event_stream(events: AsyncIterator[tuple[str, str] | None]) -> StreamingResponse:
    """The response of ``events``: (event, data) pairs, or None where nothing happened (a chance for
    a keep-alive comment)."""
    return StreamingResponse(
        _with_keepalive(events),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
