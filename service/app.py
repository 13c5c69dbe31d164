"""The FastAPI application: ``create_app(settings=None)``.

Nothing happens at import time. The lifespan opens the Redis clients (asyncio for the request
path, blocking for RQ calls, which run in the thread pool), pre-imports the numerics in a
thread, and runs the dead-worker reaper (:func:`service.queue.reap`) in a background thread.
CPU work (scenario validation, RQ calls) never runs in the event loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any

from fastapi import FastAPI
from starlette.concurrency import run_in_threadpool

from service import errors, logs
from service.settings import Settings, get_settings

log = logging.getLogger("pathchase.api")


@dataclass
class Services:
    """Per-app resources, opened by the lifespan (``app.state.services``)."""

    settings: Settings
    aredis: Any = None  # redis.asyncio.Redis
    redis: Any = None  # redis.Redis (RQ, thread pool)
    queue: Any = None  # rq.Queue
    stop: threading.Event = field(default_factory=threading.Event)
    reaper: threading.Thread | None = None


def _reaper_loop(svc: Services) -> None:
    from service import queue as q

    while not svc.stop.wait(svc.settings.reaper_interval_s):
        try:
            q.reap(svc.redis, svc.queue, svc.settings)
        except Exception:  # Redis away for a moment: try again next round
            log.warning("reaper round failed", exc_info=True)


@contextlib.asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    import redis.asyncio as aioredis

    from service import queue as q

    svc: Services = app.state.services
    settings = svc.settings
    svc.aredis = aioredis.Redis.from_url(settings.queue_url, health_check_interval=30)
    svc.redis = q.connect(settings.queue_url)
    svc.queue = q.make_queue(svc.redis, settings)
    # the numerics (shapely, numpy) that validation needs: imported once, off the loop
    await run_in_threadpool(__import__, "planner_core.schema")
    gc.freeze()  # start-up objects out of the collector's way: shorter GC pauses on the request path
    svc.reaper = threading.Thread(target=_reaper_loop, args=(svc,), name="pathchase-reaper", daemon=True)
    svc.reaper.start()
    log.info("service up on queue %s", _safe_url(settings.queue_url))
    try:
        yield
    finally:
        svc.stop.set()
        with contextlib.suppress(Exception):
            await svc.aredis.aclose()
        with contextlib.suppress(Exception):
            svc.redis.close()


def _safe_url(url: str) -> str:
    from urllib.parse import urlsplit, urlunsplit

    parts = urlsplit(url)
    if parts.password:
        netloc = parts.netloc.replace(f":{parts.password}@", ":***@")
        return urlunsplit(parts._replace(netloc=netloc))
    return url


def create_app(settings: Settings | None = None) -> FastAPI:
    """The service's ASGI app. ``settings`` default to ``PATHCHASE_*`` from the environment."""
    from fastapi import Depends

    from service.middleware import BodySizeLimit, FastJobGet
    from service.openapi import install_openapi
    from service.routers import health, jobs, scenarios, sweeps, viewer
    from service.security import require_token

    settings = settings or get_settings()
    logs.setup(settings.log_level)
    app = FastAPI(
        title="pathchase",
        version="1",
        summary="Moving-target path planning: the paper's PSO-BA + LS + ODA chase as a service.",
        lifespan=lifespan,
    )
    app.state.services = Services(settings=settings)

    async def _settings() -> Settings:  # async: no thread-pool hop per request
        return settings

    app.dependency_overrides[get_settings] = _settings
    errors.install(app)
    guard = [Depends(require_token)]
    app.include_router(jobs.router, prefix="/v1", dependencies=guard)
    app.include_router(scenarios.router, prefix="/v1", dependencies=guard)
    app.include_router(sweeps.router, prefix="/v1", dependencies=guard)
    app.include_router(health.router)
    app.include_router(viewer.router)  # GET / and /viewer/*: the page (no token: it asks for one)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    token = settings.api_token.get_secret_value() if settings.api_token else None
    app.add_middleware(FastJobGet, token=token)
    if settings.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID"],
        )
    install_openapi(app)
    return app


def services(app: FastAPI) -> Services:
    return app.state.services


async def sleep(seconds: float) -> None:
    await asyncio.sleep(seconds)
