"""``/v1/jobs``: submit, inspect, stream, cancel, delete (spec §5)."""

from __future__ import annotations

import asyncio
import json
import logging
import re
import time
from collections.abc import AsyncIterator
from typing import Any

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from service import queue as q
from service import store
from service.app import Services
from service.errors import ApiError
from service.models import ErrorBody, JobList, JobRecord

router = APIRouter(tags=["jobs"])
log = logging.getLogger("pathchase.api")

_ID = re.compile(r"^[0-9a-f]{32}$")
JSON = "application/json"
CANCEL_GRACE_S = 1.5  # then the work-horse is stopped by force
_ERR = {"model": ErrorBody}


def _svc(request: Request) -> Services:
    return request.app.state.services


def _check_id(job_id: str) -> str:
    if not _ID.match(job_id):
        raise ApiError(404, f"no job {job_id!r}")
    return job_id


async def _record(svc: Services, job_id: str) -> JobRecord:
    rec = await store.get_async(svc.aredis, _check_id(job_id))
    if rec is None:
        raise ApiError(404, f"no job {job_id!r}")
    return rec


def _validate(body: bytes) -> tuple[str, str, int, int]:
    """CPU work (geometry checks): runs in the thread pool."""
    from planner_core.errors import ScenarioError
    from planner_core.schema import load_document, parse_scenario

    try:
        doc = load_document(body)
        sc = parse_scenario(doc)
    except ScenarioError as exc:
        raise ApiError(422, str(exc), items=[{"field": e["field"], "message": e["message"]} for e in exc.errors]) from None
    except (ValueError, RecursionError) as exc:  # e.g. an integer literal with too many digits
        raise ApiError(422, f"invalid JSON: {exc}", field="document") from None
    return json.dumps(sc.model_dump(mode="json"), allow_nan=False), sc.name, int(sc.seed), int(sc.max_iterations)


SCENARIO_BODY = {
    "requestBody": {
        "required": True,
        "content": {JSON: {"schema": {"$ref": "#/components/schemas/Scenario"}}},
        "description": "A scenario document (pathchase.scenario/1).",
    }
}


@router.post(
    "/jobs", status_code=202, response_model=JobRecord, openapi_extra=SCENARIO_BODY,
    responses={413: _ERR, 422: _ERR, 429: _ERR, 401: _ERR},
    summary="Submit a scenario; the job is queued",
)
async def submit_job(request: Request, response: Response) -> Any:
    svc = _svc(request)
    depth = int(await svc.aredis.llen(svc.queue.key))
    if depth >= svc.settings.max_queued:
        raise ApiError(429, f"queue full ({depth} jobs waiting, limit {svc.settings.max_queued}); retry later",
                       headers={"Retry-After": str(svc.settings.retry_after_s)})
    body = await request.body()
    scenario_json, name, seed, max_iterations = await run_in_threadpool(_validate, body)
    rec = await run_in_threadpool(q.submit, svc.redis, svc.queue, svc.settings, scenario_json, name, seed, max_iterations)
    log.info("accepted %r (seed %d, max_iterations %d)", name, seed, max_iterations, extra={"job_id": rec.id})
    return Response(rec.dumps(), status_code=202, media_type=JSON, headers={"Location": f"/v1/jobs/{rec.id}"})


@router.get("/jobs", response_model=JobList, summary="The jobs, newest first")
async def list_jobs(
    request: Request,
    limit: int = Query(50, ge=1, le=500, description="Page size."),
    offset: int = Query(0, ge=0, le=10**9, description="Jobs to skip."),
) -> Any:
    svc = _svc(request)
    total = int(await svc.aredis.zcard(store.K_JOBS))
    ids = [i.decode() for i in await svc.aredis.zrevrange(store.K_JOBS, offset, offset + limit - 1)]
    raws = await svc.aredis.mget([store.k_job(i) for i in ids]) if ids else []
    jobs = [r.decode() for r in raws if r is not None]
    nxt = offset + limit if offset + limit < total else None
    text = '{"jobs":[' + ",".join(jobs) + f'],"total":{total},"offset":{offset},"limit":{limit},"next_offset":{json.dumps(nxt)}}}'
    return Response(text, media_type=JSON)


@router.get("/jobs/{job_id}", response_model=JobRecord, responses={404: _ERR}, summary="A job's state")
async def get_job(request: Request, job_id: str) -> Any:
    raw = await _svc(request).aredis.get(store.k_job(_check_id(job_id)))
    if raw is None:
        raise ApiError(404, f"no job {job_id!r}")
    return Response(raw, media_type=JSON)


@router.get(
    "/jobs/{job_id}/result",
    responses={200: {"description": "The result document (pathchase.result/1)", "content": {JSON: {"schema": {"$ref": "#/components/schemas/Result"}}}},
               404: _ERR, 409: _ERR},
    summary="The result document of a succeeded job",
)
async def get_result(request: Request, job_id: str) -> Response:
    svc = _svc(request)
    rec = await _record(svc, job_id)
    if rec.status != "succeeded":
        raise ApiError(409, f"job {job_id} is {rec.status}, the result exists once it has succeeded")
    raw = await svc.aredis.get(store.k_result(job_id))
    if raw is None:  # pragma: no cover - written in the same transaction as the status
        raise ApiError(404, f"no result for job {job_id}")
    return Response(raw, media_type=JSON)


@router.post("/jobs/{job_id}/cancel", response_model=JobRecord, responses={404: _ERR, 409: _ERR},
             summary="Cancel a queued or running job")
async def cancel_job(request: Request, job_id: str) -> Any:
    svc = _svc(request)
    rec = await _record(svc, job_id)
    if rec.status == "cancelled":
        return Response(rec.dumps(), media_type=JSON)
    if rec.terminal:
        raise ApiError(409, f"job {job_id} already {rec.status}")
    log.info("cancellation requested while %s", rec.status, extra={"job_id": job_id})
    rec = await run_in_threadpool(q.cancel_queued, svc.redis, svc.queue, job_id)
    deadline = time.monotonic() + CANCEL_GRACE_S
    while rec is not None and not rec.terminal and time.monotonic() < deadline:
        await asyncio.sleep(0.02)
        rec = await store.get_async(svc.aredis, job_id)
    if rec is not None and not rec.terminal:
        rec = await run_in_threadpool(q.force_stop, svc.redis, job_id)
    if rec is None:
        raise ApiError(404, f"no job {job_id!r}")
    if rec.status != "cancelled":
        raise ApiError(409, f"job {job_id} already {rec.status}")
    return Response(rec.dumps(), media_type=JSON)


@router.delete("/jobs/{job_id}", status_code=204, responses={404: _ERR, 409: _ERR},
               summary="Remove a finished job and its result")
async def delete_job(request: Request, job_id: str) -> Response:
    svc = _svc(request)
    rec = await _record(svc, job_id)
    if not rec.terminal:
        raise ApiError(409, f"job {job_id} is {rec.status}: cancel it first")
    await run_in_threadpool(q.delete, svc.redis, job_id)
    log.info("deleted", extra={"job_id": job_id})
    return Response(status_code=204)


@router.get(
    "/jobs/{job_id}/events",
    responses={200: {"description": "text/event-stream: `progress` events (id = iteration), then one `end` event",
                     "content": {"text/event-stream": {"schema": {"type": "string"}}}}, 404: _ERR},
    summary="Server-Sent Events: one progress event per iteration, then end",
)
async def job_events(
    request: Request,
    job_id: str,
    last_event_id: str | None = Header(None, alias="Last-Event-ID", description="Resume after this iteration."),
) -> StreamingResponse:
    svc = _svc(request)
    await _record(svc, job_id)
    try:
        start = max(0, int(last_event_id)) if last_event_id else 0
    except ValueError:
        start = 0
    return StreamingResponse(
        _stream(request, svc, job_id, start), media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )


async def _stream(request: Request, svc: Services, job_id: str, start: int) -> AsyncIterator[bytes]:
    key = store.k_events(job_id)
    i = start
    last_sent = time.monotonic()
    while True:
        batch = await svc.aredis.lrange(key, i, i + 999)
        if batch:
            chunk = []
            for raw in batch:
                i += 1
                chunk.append(b"id: %d\nevent: progress\ndata: %s\n\n" % (i, raw))
            yield b"".join(chunk)
            last_sent = time.monotonic()
            continue
        rec = await store.get_async(svc.aredis, job_id)
        if rec is None or rec.terminal:
            # the last events are written in the same transaction as the terminal state
            if rec is not None and await svc.aredis.llen(key) > i:
                continue
            end = {"status": rec.status if rec else "deleted", "iterations": i,
                   "outcome": rec.outcome if rec else None, "error": rec.error if rec else None}
            yield b"event: end\ndata: %s\n\n" % json.dumps(end).encode()
            return
        if await request.is_disconnected():
            return
        if time.monotonic() - last_sent > 15:
            yield b": keep-alive\n\n"
            last_sent = time.monotonic()
        await asyncio.sleep(svc.settings.sse_poll_s)
