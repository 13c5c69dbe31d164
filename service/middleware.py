"""Request body size limit (413) as plain ASGI middleware: checks ``Content-Length`` and also
counts the bytes of a chunked body as they arrive."""

from __future__ import annotations

from typing import Any

from service.models import error_body


class _TooLarge(Exception):
    pass


class BodySizeLimit:
    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app, self.max_bytes = app, int(max_bytes)

    async def _reject(self, send: Any) -> None:
        import json

        body = json.dumps(error_body(f"request body larger than {self.max_bytes} bytes")).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})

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

    def __init__(self, app: Any, token: str | None) -> None:
        import re

        self.app = app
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
        from service import store

        raw = await services.aredis.get(store.k_job(m.group(1)))
        if raw is None:
            await self.app(scope, receive, send)  # 404 in the one error shape
            return
        await send({"type": "http.response.start", "status": 200,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(raw)).encode())]})
        await send({"type": "http.response.body", "body": raw})
