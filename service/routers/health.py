"""``/healthz`` (liveness), ``/readyz`` (Redis reachable) and ``/metrics`` (Prometheus)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response

from service.deps import ServicesDep
from service.models import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health, summary="200 while the service is up")
async def healthz() -> Any:
    return {"status": "ok"}


@router.get("/readyz", response_model=Health, responses={503: {"model": Health}},
            summary="200 when the queue (Redis) is reachable, else 503")
async def readyz(svc: ServicesDep) -> Any:
    # The probe's own connection: a request pool busy under load is no reason to be taken out
    # of a load balancer; an unreachable Redis is.
    assert svc.probe is not None  # opened by the lifespan
    ok, why = await svc.probe.check()
    if not ok:
        return Response(Health(status="unavailable", redis=False, detail=why).model_dump_json(),
                        status_code=503, media_type="application/json",
                        headers={"Retry-After": str(svc.settings.retry_after_s)})
    return {"status": "ok", "redis": True}


@router.get("/metrics", response_class=Response, summary="Prometheus text format",
            responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}, 503: {}})
async def metrics(svc: ServicesDep) -> Response:
    from service.metrics import CONTENT_TYPE, gather, render

    data = await gather(svc.aredis, svc.rq_queue.key)
    return Response(render(data), media_type=CONTENT_TYPE)
