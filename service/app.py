"""The FastAPI application: ``create_app(settings=None)``.

Nothing happens at import time. The lifespan opens the Redis clients (asyncio for the request
path, blocking for RQ calls, which run in the thread pool; both bounded, blocking pools of
``redis_pool_size``), the readiness probe's own connection and the SSE poller, pre-imports the
numerics in a thread, and runs background threads: the dead-worker reaper
(:func:`service.queue.reap`), the sweeps' admission round
(:func:`service.sweeps.store.release_pending`) and the retention sweep of jobs and sweeps
(:func:`service.queue.sweep_expired`, :func:`service.sweeps.store.expire`).
CPU work (scenario validation, RQ calls) never runs in the event loop.

The routers get these resources through :mod:`service.deps`; they never import this module.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import threading
from collections.abc import AsyncIterator, Callable

from fastapi import Depends, FastAPI
from starlette.concurrency import run_in_threadpool

from service import errors, logs
from service.deps import Services
from service.settings import Settings, get_settings

log = logging.getLogger("pathchase.api")

# The retention sweep looks this often (one ZRANGEBYSCORE when there is nothing to remove), so
# a job is gone within about a second of its retention.
SWEEP_S = 1.0
# The admission round: a sweep whose next batches found the queue full is looked at this often
# (one SMEMBERS when none waits).
ADMIT_S = 1.0


def _loop(svc: Services, name: str, every: float, work: Callable[[], object]) -> None:
    failures = 0
    while not svc.stop.wait(every):
        try:
            work()
            failures = 0
        except Exception:  # Redis away for a moment: try again next round (logged once a minute)
            failures += 1
            if failures == 1 or failures % max(1, int(60 / every)) == 0:
                log.warning("%s round failed", name, exc_info=True)


def _start_thread(svc: Services, name: str, every: float, work: Callable[[], object]) -> None:
    thread = threading.Thread(target=_loop, args=(svc, name, every, work), name=f"pathchase-{name}", daemon=True)
    thread.start()
    svc.threads.append(thread)


@contextlib.asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    from service import queue as q
    from service.events import EventHub
    from service.probe import Probe
    from service.sweeps import store as sweeps_store

    svc: Services = app.state.services
    settings = svc.settings
    svc.aredis = q.connect_api_async(settings.queue_url, settings)
    svc.redis = q.connect_api(settings.queue_url, settings)
    svc.queue = q.make_queue(svc.redis, settings)
    svc.probe = Probe(q.connect_api_async(settings.queue_url, settings, max_connections=1))
    svc.hub = EventHub(svc.aredis, settings.sse_poll_s)
    svc.hub.start()
    # the numerics (shapely, numpy) that validation needs: imported once, off the loop
    await run_in_threadpool(__import__, "planner_core.documents")
    gc.freeze()  # start-up objects out of the collector's way: shorter GC pauses on the request path
    conn, queue = svc.redis, svc.queue
    _start_thread(svc, "reaper", settings.reaper_interval_s, lambda: q.reap(conn, queue, settings))
    _start_thread(svc, "sweep-admission", ADMIT_S, lambda: sweeps_store.release_pending(conn, queue, settings))
    if settings.retention_s > 0:
        def retention() -> None:
            q.index_for_retention(conn, index_sweeps=sweeps_store.index_for_retention)
            q.sweep_expired(conn, settings)
            sweeps_store.expire(conn, queue, settings)

        _start_thread(svc, "retention", min(SWEEP_S, settings.reaper_interval_s), retention)
    log.info("service up on queue %s", _safe_url(settings.queue_url))
    try:
        yield
    finally:
        svc.stop.set()
        await svc.hub.close()
        for client in (svc.aredis, svc.probe.conn):
            with contextlib.suppress(Exception):
                await client.aclose()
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
    from service.middleware import BodySizeLimit, FastJobGet, HeadAsGet, HeaderSizeLimit, JsonBodiesOnly, RelativeRedirects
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
    errors.install(app, retry_after_s=settings.retry_after_s)
    guard = [Depends(require_token)]
    app.include_router(jobs.router, prefix="/v1", dependencies=guard)
    app.include_router(scenarios.router, prefix="/v1", dependencies=guard)
    app.include_router(sweeps.router, prefix="/v1", dependencies=guard)
    app.include_router(health.router)
    app.include_router(viewer.router)  # GET / and /viewer/*: the page (no token: it asks for one)
    # Starlette runs the middleware added last first: HEAD as GET, relative redirects, header
    # size, then the JSON-only rule for /v1 bodies, the fast GET path, the body size.
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    token = settings.api_token.get_secret_value() if settings.api_token else None
    app.add_middleware(FastJobGet, token=token, retry_after_s=settings.retry_after_s)
    app.add_middleware(JsonBodiesOnly, allowed_origins=settings.cors_origins)
    if settings.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Last-Event-ID"],
        )
    app.add_middleware(HeaderSizeLimit, max_bytes=settings.max_header_bytes)
    app.add_middleware(RelativeRedirects)
    app.add_middleware(HeadAsGet)
    install_openapi(app)
    return app
