"""``HEAD`` answered as ``GET`` without the body (service.middleware.HeadAsGet), at the ASGI
level: every answer is complete, a stream that ends before its first chunk included (uvicorn
logged "ASGI callable returned without completing response" for such a HEAD on a running
job's event stream)."""

from __future__ import annotations

import asyncio
from typing import Any

from service.middleware import HeadAsGet


def _head(app: Any) -> list[dict[str, Any]]:
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    scope = {"type": "http", "method": "HEAD", "path": "/x", "headers": []}
    asyncio.run(HeadAsGet(app)(scope, receive, send))
    return sent


def test_a_stream_that_ends_before_its_first_chunk_is_completed() -> None:
    async def stream(scope: Any, receive: Any, send: Any) -> None:
        assert scope["method"] == "GET"
        await send({"type": "http.response.start", "status": 200, "headers": [(b"content-type", b"text/event-stream")]})
        assert (await receive())["type"] == "http.disconnect"  # the HEAD's client is gone once the headers are out

    sent = _head(stream)
    assert [m["type"] for m in sent] == ["http.response.start", "http.response.body"]
    assert sent[-1] == {"type": "http.response.body", "body": b"", "more_body": False}


def test_a_plain_answer_keeps_its_headers_and_loses_its_body() -> None:
    async def plain(scope: Any, receive: Any, send: Any) -> None:
        await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"5")]})
        await send({"type": "http.response.body", "body": b"hello", "more_body": False})

    sent = _head(plain)
    assert sent[0]["headers"] == [(b"content-length", b"5")]
    assert sent[1:] == [{"type": "http.response.body", "body": b"", "more_body": False}]
