"""``/v1/jobs``: submit, inspect, stream, cancel, delete (docs/rest-api.md).

The routes reach Redis only through :mod:`service.store` (reads) and :mod:`service.queue`
(changes); their resources come from :mod:`service.deps`. A Redis error in any of them is a
503 with ``Retry-After`` (:mod:`service.errors`).
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import time
from typing import Any

from fastapi import APIRouter, Header, Query, Request, Response
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from service import queue as q
from service import store
from service.deps import Services, ServicesDep, SettingsDep
from service.errors import ApiError
from service.models import ErrorBody, JobList, JobRecord, shown

router = APIRouter(tags=["jobs"])
log = logging.getLogger("pathchase.api")

_ID = re.compile(r"^[0-9a-f]{32}$")
JSON = "application/json"
CANCEL_GRACE_S = 1.5  # then the work-horse is stopped by force
_ERR = {"model": ErrorBody}


def _check_id(job_id: str) -> str:
    if not _ID.match(job_id):
        raise ApiError(404, f"no job {shown(job_id)}")
    return job_id


async def _record(svc: Services, job_id: str) -> JobRecord:
    rec = await store.get_async(svc.aredis, _check_id(job_id))
    if rec is None:
        raise ApiError(404, f"no job {shown(job_id)}")
    return rec


def _validate(body: bytes) -> tuple[str, str, int, int]:
    """CPU work (geometry checks): runs in the thread pool."""
    from planner_core import parse_scenario
    from planner_core.documents.loading import expect_object
    from planner_core.errors import ScenarioError
    from service.bodies import load_json

    doc = load_json(body)
    try:
        sc = parse_scenario(expect_object(doc, "scenario"))  # a string would be read as JSON text once more
    except ScenarioError as exc:
        raise ApiError(422, str(exc), items=[{"field": e["field"], "message": e["message"]} for e in exc.errors]) from None
    except RecursionError:
        raise ApiError(422, "invalid JSON: nested too deeply", field="document") from None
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
async def submit_job(request: Request, svc: ServicesDep, settings: SettingsDep) -> Any:
    body = await request.body()
    scenario_json, name, seed, max_iterations = await run_in_threadpool(_validate, body)
    try:  # the limit is checked in the same atomic step that stores the job
        rec = await run_in_threadpool(q.submit, svc.rq_conn, svc.rq_queue, settings, scenario_json, name, seed,
                                      max_iterations)
    except q.QueueFull as exc:
        raise ApiError(429, str(exc), headers={"Retry-After": str(settings.retry_after_s)}) from None
    log.info("accepted %r (seed %d, max_iterations %d)", name, seed, max_iterations, extra={"job_id": rec.id})
    return Response(rec.dumps(), status_code=202, media_type=JSON, headers={"Location": f"/v1/jobs/{rec.id}"})


@router.get("/jobs", response_model=JobList, summary="The jobs, newest first")
async def list_jobs(
    svc: ServicesDep,
    limit: int = Query(50, ge=1, le=500, description="Page size."),
    offset: int = Query(0, ge=0, le=10**9, description="Jobs to skip."),
) -> Any:
    total, raws = await store.list_page_async(svc.aredis, offset, limit)
    jobs = [r.decode() for r in raws]
    nxt = offset + limit if offset + limit < total else None
    text = '{"jobs":[' + ",".join(jobs) + f'],"total":{total},"offset":{offset},"limit":{limit},"next_offset":{json.dumps(nxt)}}}'
    return Response(text, media_type=JSON)


@router.get("/jobs/{job_id}", response_model=JobRecord, responses={404: _ERR}, summary="A job's state")
async def get_job(svc: ServicesDep, job_id: str) -> Any:
    raw = await store.get_raw_async(svc.aredis, _check_id(job_id))
    if raw is None:
        raise ApiError(404, f"no job {shown(job_id)}")
    return Response(raw, media_type=JSON)


@router.get(
    "/jobs/{job_id}/result",
    responses={200: {"description": "The result document (pathchase.result/1)", "content": {JSON: {"schema": {"$ref": "#/components/schemas/Result"}}}},
               404: _ERR, 409: _ERR},
    summary="The result document of a succeeded job",
)
async def get_result(svc: ServicesDep, job_id: str) -> Response:
    rec = await _record(svc, job_id)
    if rec.status != "succeeded":
        raise ApiError(409, f"job {job_id} is {rec.status}, the result exists once it has succeeded")
    raw = await store.get_result_async(svc.aredis, job_id)
    if raw is None:  # pragma: no cover - written in the same transaction as the status
        raise ApiError(404, f"no result for job {job_id}")
    return Response(raw, media_type=JSON)


@router.post("/jobs/{job_id}/cancel", response_model=JobRecord, responses={404: _ERR, 409: _ERR},
             summary="Cancel a queued or running job")
async def cancel_job(svc: ServicesDep, job_id: str) -> Any:
    rec = await _record(svc, job_id)
    if rec.status == "cancelled":
        return Response(rec.dumps(), media_type=JSON)
    if rec.terminal:
        raise ApiError(409, f"job {job_id} already {rec.status}")
    log.info("cancellation requested while %s", rec.status, extra={"job_id": job_id})
    rec = await run_in_threadpool(q.cancel_queued, svc.rq_conn, svc.rq_queue, job_id)
    deadline = time.monotonic() + CANCEL_GRACE_S
    while rec is not None and not rec.terminal and time.monotonic() < deadline:
        await asyncio.sleep(0.02)
        rec = await store.get_async(svc.aredis, job_id)
    if rec is not None and not rec.terminal:
        rec = await run_in_threadpool(q.force_stop, svc.rq_conn, job_id)
    if rec is None:
        raise ApiError(404, f"no job {shown(job_id)}")
    if rec.status != "cancelled":
        raise ApiError(409, f"job {job_id} already {rec.status}")
    return Response(rec.dumps(), media_type=JSON)


@router.delete("/jobs/{job_id}", status_code=204, responses={404: _ERR, 409: _ERR},
               summary="Remove a finished job and its result")
async def delete_job(svc: ServicesDep, job_id: str) -> Response:
    rec = await _record(svc, job_id)
    if not rec.terminal:
        raise ApiError(409, f"job {job_id} is {rec.status}: cancel it first")
    await run_in_threadpool(q.delete, svc.rq_conn, job_id)
    log.info("deleted", extra={"job_id": job_id})
    return Response(status_code=204)


_EVENT_ID = re.compile(r"^[0-9]{1,18}$")


@router.get(
    "/jobs/{job_id}/events",
    responses={200: {"description": "text/event-stream: `progress` events (id = iteration), then one `end` event",
                     "content": {"text/event-stream": {"schema": {"type": "string"}}}}, 400: _ERR, 404: _ERR},
    summary="Server-Sent Events: one progress event per iteration, then end",
)
async def job_events(
    svc: ServicesDep,
    job_id: str,
    last_event_id: str | None = Header(
        None, alias="Last-Event-ID",
        description="Resume after this iteration: an integer from 0 to the iterations stored so far (else 400).",
    ),
) -> StreamingResponse:
    await _record(svc, job_id)
    start = 0
    if last_event_id is not None and last_event_id.strip():
        text = last_event_id.strip()
        stored = await store.events_count_async(svc.aredis, job_id)
        # an id this stream never sent is a client bug: say so rather than guess
        if not _EVENT_ID.match(text) or int(text) > stored:
            raise ApiError(400, f"Last-Event-ID must be an iteration from 0 to {stored} (the events stored so far), "
                                f"got {text[:40]!r}", field="Last-Event-ID")
        start = int(text)
    from service.events import stream

    assert svc.hub is not None  # opened by the lifespan
    return StreamingResponse(
        stream(svc.hub, svc.aredis, job_id, start), media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
