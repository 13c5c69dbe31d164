"""Plain ASGI middleware (cheaper than Starlette's ``BaseHTTPMiddleware``, and it sees a request
before FastAPI parses anything):

* :class:`HeaderSizeLimit`: 431 when the request's headers add up to more than
  ``max_header_bytes`` (httptools, uvicorn's parser here, has no limit of its own);
* :class:`JsonBodiesOnly`: a ``POST``/``PUT``/``PATCH`` under ``/v1`` with a body must say
  ``Content-Type: application/json`` (415 otherwise), and one from a foreign ``Origin`` is 403.
  Both close the cross-site "simple request" (a ``text/plain`` POST, or a body-less one, that a
  web page on any site can send to a local instance without a CORS preflight);
* :class:`BodySizeLimit`: 413, on ``Content-Length`` and on the bytes of a chunked body as they
  arrive;
* :class:`FastJobGet`: ``GET /v1/jobs/{id}`` without FastAPI's routing;
* :class:`HeadAsGet`: ``HEAD`` wherever ``GET`` is: the GET's status and headers, no body (a
  stream ends after its headers);
* :class:`RelativeRedirects`: a redirect (the trailing-slash one of the router) names its
  target by path, never by the ``Host`` header the client sent.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

from service.models import error_body

Scope = dict[str, Any]


async def send_error(send: Any, status: int, message: str, headers: dict[str, str] | None = None) -> None:
    """Answer ``status`` in the one error shape, from plain ASGI."""
    body = json.dumps(error_body(message)).encode()
    extra = [(k.lower().encode(), v.encode()) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                            *extra]})
    await send({"type": "http.response.body", "body": body})


class HeaderSizeLimit:
    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app, self.max_bytes = app, int(max_bytes)

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            size = sum(len(name) + len(value) + 4 for name, value in scope.get("headers", ()))
            if size > self.max_bytes:
                await send_error(send, 431, f"request headers larger than {self.max_bytes} bytes")
                return
        await self.app(scope, receive, send)


_JSON_TYPES = (b"application/json",)
_WITH_BODY = ("POST", "PUT", "PATCH")


def _is_json(content_type: bytes) -> bool:
    media = content_type.split(b";", 1)[0].strip().lower()
    return media in _JSON_TYPES or (media.startswith(b"application/") and media.endswith(b"+json"))


class JsonBodiesOnly:
    def __init__(self, app: Any, allowed_origins: list[str] | None = None) -> None:
        self.app = app
        self.allowed = {o.rstrip("/").lower().encode() for o in (allowed_origins or [])}

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] not in _WITH_BODY or not scope["path"].startswith("/v1/"):
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers", ()))
        # The browser's own word on where the request comes from (Fetch Metadata): unlike a
        # comparison of Origin with Host, it stays right behind a proxy that rewrites Host.
        site = headers.get(b"sec-fetch-site", b"").lower()
        origin = headers.get(b"origin", b"").rstrip(b"/").lower()
        if site in (b"cross-site", b"same-site") and origin not in self.allowed and b"*" not in self.allowed:
            await send_error(send, 403, "cross-origin request refused: the origin is not in PATHCHASE_CORS_ORIGINS")
            return
        content_type = headers.get(b"content-type")
        has_body = headers.get(b"content-length", b"0").strip() not in (b"0", b"") or b"transfer-encoding" in headers
        if (content_type is not None and not _is_json(content_type)) or (content_type is None and has_body):
            await send_error(send, 415, "request body must be JSON: send Content-Type: application/json")
            return
        await self.app(scope, receive, send)


class _TooLarge(Exception):
    pass


class BodySizeLimit:
    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app, self.max_bytes = app, int(max_bytes)

    async def _reject(self, send: Any) -> None:
        await send_error(send, 413, f"request body larger than {self.max_bytes} bytes")

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    too_big = int(value) > self.max_bytes
                except ValueError:
                    too_big = False
                if too_big:
                    await self._reject(send)
                    return
        seen = 0
        started = False

        async def limited_receive() -> Any:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise _TooLarge
            return message

        async def tracking_send(message: Any) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _TooLarge:
            if not started:
                await self._reject(send)


class FastJobGet:
    """``GET /v1/jobs/{id}`` answered before FastAPI's routing and dependency machinery: the
    endpoint that pollers hit most. Same answer, same auth and error shape as the routed
    endpoint (which still defines it in the OpenAPI document and serves anything else)."""

    def __init__(self, app: Any, token: str | None, retry_after_s: int = 5) -> None:
        import re

        self.app = app
        self.retry_after = str(retry_after_s)
        self.token = token.encode() if token else None
        self.pattern = re.compile(r"^/v1/jobs/([0-9a-f]{32})$")

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] != "GET":
            await self.app(scope, receive, send)
            return
        m = self.pattern.match(scope["path"])
        if m is None:
            await self.app(scope, receive, send)
            return
        if self.token is not None:
            import hmac

            given = b""
            for name, value in scope.get("headers", ()):
                if name == b"authorization":
                    scheme, _, cred = value.partition(b" ")
                    if scheme.lower() == b"bearer":
                        given = cred.strip()
            if not hmac.compare_digest(given, self.token):
                await self.app(scope, receive, send)  # the routed endpoint answers 401
                return
        services = getattr(getattr(scope.get("app"), "state", None), "services", None)
        if services is None or services.aredis is None:
            await self.app(scope, receive, send)
            return
        from redis.exceptions import RedisError

        from service import store
        from service.errors import unavailable_message

        try:
            raw = await store.get_raw_async(services.aredis, m.group(1))
        except RedisError as exc:  # the routed endpoint's rule: 503, never 500
            await send_error(send, 503, unavailable_message(exc), {"Retry-After": self.retry_after})
            return
        if raw is None:
            await self.app(scope, receive, send)  # 404 in the one error shape
            return
        await send({"type": "http.response.start", "status": 200,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(raw)).encode())]})
        await send({"type": "http.response.body", "body": raw})


class HeadAsGet:
    """``HEAD`` answered as the ``GET`` of the same URL, without its body (RFC 9110 §9.3.2).
    A streamed answer (SSE) ends once its headers are out: the app sees the client leave."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        started = asyncio.Event()
        finished = False

        async def head_send(message: Any) -> None:
            nonlocal finished
            if message["type"] == "http.response.start":
                started.set()
                await send(message)
            elif message["type"] == "http.response.body" and not finished:
                finished = True
                await send({"type": "http.response.body", "body": b"", "more_body": False})

        async def head_receive() -> Any:
            # no body comes with a HEAD; once the headers are out, the client is gone for the app
            await started.wait()
            return {"type": "http.disconnect"}

        await self.app(dict(scope, method="GET"), head_receive, head_send)
        if started.is_set() and not finished:
            # a stream that ended (the client gone) before its first chunk: the answer is complete
            await send({"type": "http.response.body", "body": b"", "more_body": False})


class RelativeRedirects:
    """A redirect's ``Location`` as a path (and query): the router's trailing-slash redirect
    builds an absolute URL from the request's ``Host`` header, which the client chose."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def relative_send(message: Any) -> None:
            if message["type"] == "http.response.start" and 300 <= message["status"] < 400:
                headers = []
                for name, value in message.get("headers", ()):
                    if name.lower() == b"location" and (value.startswith(b"http://") or value.startswith(b"https://")):
                        rest = value.split(b"://", 1)[1]
                        value = b"/" + rest.split(b"/", 1)[1] if b"/" in rest else b"/"
                    headers.append((name, value))
                message = dict(message, headers=headers)
            await send(message)

        await self.app(scope, receive, relative_send)
