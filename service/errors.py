"""One JSON error shape for every error answer: ``{"detail": [{"field": ..., "message": ...}]}``.

``field`` is the dotted path of the offending input (``target.start``,
``static_obstacles[2].radius``, ``limit``) for a 422, and ``null`` otherwise. The shape keeps
FastAPI's ``detail`` key, so generic FastAPI clients still find the message.

A Redis error anywhere (Redis down or restarting, the request pool exhausted for longer than
``redis_pool_timeout_s``) is 503 with ``Retry-After``: the request was not served and may be
sent again. It is never a 500, which would say the service is broken.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from redis.exceptions import ConnectionError as RedisConnectionError
from redis.exceptions import RedisError
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.models import error_body

log = logging.getLogger("pathchase.api")

#: At most this many items in one error answer.
MAX_ITEMS = 50


class ApiError(Exception):
    """Raised by handlers: becomes ``status`` with the error shape (and ``headers``)."""

    def __init__(self, status: int, message: str, field: str | None = None, headers: dict[str, str] | None = None,
                 items: list[dict[str, Any]] | None = None) -> None:
        super().__init__(message)
        self.status, self.message, self.field, self.headers = status, message, field, headers or {}
        self.items = items


def error_response(status: int, message: str, field: str | None = None, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(error_body(message, field), status_code=status, headers=headers)


def _loc(loc: tuple[Any, ...]) -> str:
    parts = [p for p in loc if p not in ("body", "query", "path", "header", "cookie")]
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "request"


def unavailable_message(exc: BaseException) -> str:
    """The message of a 503 for this Redis error."""
    if isinstance(exc, RedisConnectionError) and "No connection available" in str(exc):
        return "the service is busy (no Redis connection free in time); retry later"
    return f"the queue (Redis) is unavailable ({type(exc).__name__}); retry later"


def install(app: FastAPI, retry_after_s: int = 5) -> None:
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError) -> JSONResponse:
        if exc.items is not None:  # each item bounded like any message; a few are enough to act on
            body = {"detail": [error_body(str(i.get("message")), i.get("field"))["detail"][0] for i in exc.items[:MAX_ITEMS]]}
        else:
            body = error_body(exc.message, exc.field)
        return JSONResponse(body, status_code=exc.status, headers=exc.headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        message = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        return JSONResponse(error_body(message), status_code=exc.status_code, headers=getattr(exc, "headers", None))

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        items = [error_body(str(e.get("msg", "invalid")), _loc(tuple(e.get("loc", ()))))["detail"][0]
                 for e in exc.errors()[:MAX_ITEMS]]
        return JSONResponse({"detail": items or error_body("invalid request")["detail"]}, status_code=422)

    @app.exception_handler(RedisError)
    async def _redis_error(request: Request, exc: RedisError) -> JSONResponse:
        log.warning("503 on %s %s: %s: %s", request.method, request.url.path, type(exc).__name__, exc)
        return error_response(503, unavailable_message(exc), headers={"Retry-After": str(retry_after_s)})

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error on %s %s", request.method, request.url.path)
        return error_response(500, f"internal error: {type(exc).__name__}")
