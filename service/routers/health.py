"""``/healthz`` (liveness), ``/readyz`` (Redis answers) and ``/metrics`` (Prometheus)."""

from __future__ import annotations

import asyncio
from typing import Any

from fastapi import APIRouter, Request, Response

from service.models import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="200 while the service is up")
async def healthz() -> Any:
    return {"status": "ok"}


@router.get("/readyz", response_model=Health, responses={503: {"model": Health}},
            summary="200 when the queue (Redis) answers, else 503")
async def readyz(request: Request) -> Any:
    svc = request.app.state.services
    try:
        ok = bool(await asyncio.wait_for(svc.aredis.ping(), timeout=2.0))
    except Exception as exc:  # any failure to reach Redis means not ready
        return Response(Health(status="unavailable", redis=False, detail=type(exc).__name__).model_dump_json(),
                        status_code=503, media_type="application/json")
    return {"status": "ok" if ok else "unavailable", "redis": ok}


@router.get("/metrics", response_class=Response, summary="Prometheus text format",
            responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}})
async def metrics(request: Request) -> Response:
    from service.metrics import CONTENT_TYPE, gather, render

    svc = request.app.state.services
    data = await gather(svc.aredis, svc.queue.key)
    return Response(render(data), media_type=CONTENT_TYPE)
