"""``/v1/sweeps`` (docs/sweeps.md): submit an experiment, follow it, read its rows, runs and results."""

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
from service.errors import ApiError
from service.models import ErrorBody, shown
from service.sweeps import store as sq
from service.sweeps.models import SweepList, SweepRecord, SweepRow, SweepRun

router = APIRouter(tags=["sweeps"])
log = logging.getLogger("pathchase.api")

_ID = re.compile(r"^[0-9a-f]{32}$")
JSON = "application/json"
CSV = "text/csv"
_ERR = {"model": ErrorBody}
TERMINAL = ("succeeded", "failed", "cancelled")


def _svc(request: Request) -> Any:
    return request.app.state.services


async def _record(svc: Any, sid: str) -> SweepRecord:
    rec = await sq.get_async(svc.aredis, sid) if _ID.match(sid) else None
    if rec is None:
        raise ApiError(404, f"no sweep {shown(sid)}")
    return rec


def _prepare(body: bytes, workers: int) -> tuple[Any, list[tuple[int, int]]]:
    """Parse, expand and validate the sweep, and plan its batches (CPU work: thread pool)."""
    from service.bodies import load_json
    from service.sweeps import SweepError, plan_batches, prepare
    from service.sweeps.spec import field_name

    data = load_json(body, field_of=field_name)
    try:
        plan = prepare(data)
    except SweepError as exc:
        raise ApiError(422, exc.message, field=exc.field) from None
    except RecursionError:
        raise ApiError(422, "invalid JSON: nested too deeply", field="document") from None
    return plan, plan_batches(plan, workers)


SWEEP_BODY = {
    "requestBody": {
        "required": True,
        "content": {JSON: {"schema": {"$ref": "#/components/schemas/SweepSpec"}}},
        "description": "An experiment: scenarios × seeds × planners × knowledge × grid points × variants (docs/sweeps.md).",
    }
}


@router.post("/sweeps", status_code=202, response_model=SweepRecord, openapi_extra=SWEEP_BODY,
             responses={413: _ERR, 422: _ERR, 429: _ERR, 401: _ERR}, summary="Submit a sweep; its batches are queued")
async def submit_sweep(request: Request) -> Response:
    svc = _svc(request)
    body = await request.body()
    workers = int(await svc.aredis.scard(q.QUEUE_WORKERS_KEY)) or 1
    plan, batches = await run_in_threadpool(_prepare, body, workers)
    sid = q.new_job_id()
    try:  # the limit is checked in the same atomic step that stores the sweep and queues its first batches
        rec = await run_in_threadpool(sq.submit, svc.redis, svc.queue, svc.settings, sid, plan, batches)
    except sq.QueueFull as exc:
        raise ApiError(429, str(exc), headers={"Retry-After": str(svc.settings.retry_after_s)}) from None
    log.info("sweep %r accepted: %d runs in %d batches", plan.name, plan.total, len(batches), extra={"job_id": sid})
    return Response(rec.model_dump_json(), status_code=202, media_type=JSON, headers={"Location": f"/v1/sweeps/{sid}"})


@router.get("/sweeps", response_model=SweepList, summary="The sweeps, newest first")
async def list_sweeps(
    request: Request,
    limit: int = Query(50, ge=1, le=500, description="Page size."),
    offset: int = Query(0, ge=0, le=10**9, description="Sweeps to skip."),
) -> Response:
    svc = _svc(request)
    total = int(await svc.aredis.zcard(sq.K_SWEEPS))
    ids = [i.decode() for i in await svc.aredis.zrevrange(sq.K_SWEEPS, offset, offset + limit - 1)]
    recs = [r for r in [await sq.get_async(svc.aredis, i) for i in ids] if r is not None]
    nxt = offset + limit if offset + limit < total else None
    return Response(SweepList(sweeps=recs, total=total, offset=offset, limit=limit, next_offset=nxt).model_dump_json(),
                    media_type=JSON)


@router.get("/sweeps/{sweep_id}", response_model=SweepRecord, responses={404: _ERR}, summary="A sweep's state and progress")
async def get_sweep(request: Request, sweep_id: str) -> Response:
    return Response((await _record(_svc(request), sweep_id)).model_dump_json(), media_type=JSON)


@router.post("/sweeps/{sweep_id}/cancel", response_model=SweepRecord, responses={404: _ERR, 409: _ERR},
             summary="Cancel a sweep: queued batches are dropped, running ones stop at their next run")
async def cancel_sweep(request: Request, sweep_id: str) -> Response:
    svc = _svc(request)
    rec = await _record(svc, sweep_id)
    if rec.status == "cancelled":
        return Response(rec.model_dump_json(), media_type=JSON)
    if rec.status in TERMINAL:
        raise ApiError(409, f"sweep {sweep_id} already {rec.status}")
    rec = await run_in_threadpool(sq.cancel, svc.redis, svc.queue, sweep_id)
    if rec is None:
        raise ApiError(404, f"no sweep {shown(sweep_id)}")
    return Response(rec.model_dump_json(), media_type=JSON)


@router.delete("/sweeps/{sweep_id}", status_code=204, responses={404: _ERR, 409: _ERR},
               summary="Remove a finished sweep, its rows and its batches")
async def delete_sweep(request: Request, sweep_id: str) -> Response:
    svc = _svc(request)
    rec = await _record(svc, sweep_id)
    if rec.status not in TERMINAL:
        raise ApiError(409, f"sweep {sweep_id} is {rec.status}: cancel it first")
    await run_in_threadpool(sq.delete, svc.redis, svc.queue, sweep_id)
    return Response(status_code=204)


async def _raw_rows(svc: Any, sid: str) -> list[bytes]:
    """The run rows as stored (JSON text), in run order: nothing parsed."""
    raw = await svc.aredis.hgetall(sq.k_rows(sid))
    return [text for _, text in sorted(raw.items(), key=lambda kv: int(kv[0]))]


def _parse_rows(raw: list[bytes]) -> list[dict[str, Any]]:
    return [json.loads(r) for r in raw]


async def _plan(svc: Any, sid: str, bases: list[int] | None = None) -> Any:
    plan = await run_in_threadpool(sq.load_plan, svc.redis, sid, [] if bases is None else bases)
    if plan is None:
        raise ApiError(404, f"no sweep {shown(sid)}")
    return plan


@router.get("/sweeps/{sweep_id}/rows", response_model=list[SweepRow], responses={404: _ERR},
            summary="Bench rows (docs/benchmarks.md#metrics) per group, with means and 95 % intervals of the ratios")
async def sweep_rows(request: Request, sweep_id: str) -> Response:
    from service.sweeps import group_rows

    svc = _svc(request)
    await _record(svc, sweep_id)
    plan = await _plan(svc, sweep_id)
    raw = await _raw_rows(svc, sweep_id)
    out = await run_in_threadpool(lambda: group_rows(plan, _parse_rows(raw)))
    return Response(json.dumps(out, allow_nan=False), media_type=JSON)


@router.get(
    "/sweeps/{sweep_id}/runs", response_model=list[SweepRun],
    responses={200: {"content": {CSV: {"schema": {"type": "string"}}}, "description": "JSON list, or CSV with Accept: text/csv"},
               404: _ERR},
    summary="One row per finished run (JSON, or CSV with Accept: text/csv)",
)
async def sweep_runs(request: Request, sweep_id: str, accept: str | None = Header(None)) -> Response:
    from service.sweeps import runs_csv

    svc = _svc(request)
    rec = await _record(svc, sweep_id)
    raw = await _raw_rows(svc, sweep_id)
    if accept and CSV in accept and JSON not in accept:
        text = await run_in_threadpool(lambda: runs_csv(_parse_rows(raw), rec.group_keys))
        return Response(text, media_type=CSV, headers={"Content-Disposition": f'attachment; filename="sweep-{sweep_id}.csv"'})
    return Response(b"[" + b",".join(raw) + b"]", media_type=JSON)


@router.get(
    "/sweeps/{sweep_id}/runs/{index}/result",
    responses={200: {"description": "The run's result document (pathchase.result/1)",
                     "content": {JSON: {"schema": {"$ref": "#/components/schemas/Result"}}}},
               404: _ERR, 409: _ERR, 429: _ERR, 503: _ERR},
    summary="A run's full result document (computed again by a worker, kept for the retention time)",
)
async def sweep_run_result(request: Request, sweep_id: str, index: int) -> Response:
    from service.sweeps.results import ClientGone, ResultFailed, ResultPending, wait_result
    from service.sweeps.rows import has_result

    svc = _svc(request)
    rec = await _record(svc, sweep_id)
    if not 0 <= index < rec.runs:
        raise ApiError(404, f"sweep {sweep_id} has runs 0 … {rec.runs - 1}, not {index}")
    row = await svc.aredis.hget(sq.k_rows(sweep_id), str(index))
    if row is None:
        raise ApiError(409, f"run {index} of sweep {sweep_id} has not finished")
    parsed = json.loads(row)
    if not has_result(parsed):
        raise ApiError(409, f"run {index} of sweep {sweep_id} ended without a result: {parsed['error']}")
    retry = {"Retry-After": str(svc.settings.retry_after_s)}
    try:
        text = await wait_result(svc, request, sweep_id, index)
    except q.QueueFull as exc:
        raise ApiError(429, f"{exc}: the result is computed by a worker like a job", headers=retry) from None
    except ResultPending:
        raise ApiError(503, f"the result of run {index} is still being computed by a worker; retry", headers=retry) from None
    except ResultFailed as exc:
        raise ApiError(503, f"computing the result of run {index} failed ({exc}); retry", headers=retry) from None
    except ClientGone:
        return Response(status_code=499)
    return Response(text, media_type=JSON)


@router.get(
    "/sweeps/{sweep_id}/events",
    responses={200: {"description": "text/event-stream: `progress` events ({done, failed, total, status}) when they change, then `end`",
                     "content": {"text/event-stream": {"schema": {"type": "string"}}}}, 404: _ERR},
    summary="Server-Sent Events: the sweep's progress, then end",
)
async def sweep_events(request: Request, sweep_id: str) -> StreamingResponse:
    svc = _svc(request)
    await _record(svc, sweep_id)
    return StreamingResponse(_stream(request, svc, sweep_id), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


async def _stream(request: Request, svc: Any, sid: str) -> AsyncIterator[bytes]:
    last: tuple[Any, ...] | None = None
    last_sent = time.monotonic()
    n = 0
    failures = 0
    pause = max(svc.settings.sse_poll_s, 0.2)
    while True:
        try:
            rec = await sq.get_async(svc.aredis, sid)
            failures = 0
        except Exception as exc:  # Redis away (restarting): the stream waits with keep-alives until it is back
            failures += 1
            if failures == 1:
                log.warning("sweep event stream: Redis unavailable (%s: %s); waiting", type(exc).__name__, exc,
                            extra={"job_id": sid})
            if await request.is_disconnected():
                return
            if time.monotonic() - last_sent > 15:
                yield b": keep-alive\n\n"
                last_sent = time.monotonic()
            await asyncio.sleep(min(2.0, pause * 2 ** min(failures, 4)))
            continue
        if rec is None:
            yield b"event: end\ndata: %s\n\n" % json.dumps({"status": "deleted"}).encode()
            return
        state = (rec.progress.done, rec.progress.failed, rec.status)
        if state != last:
            n += 1
            data = {"done": rec.progress.done, "failed": rec.progress.failed, "total": rec.progress.total, "status": rec.status}
            yield b"id: %d\nevent: progress\ndata: %s\n\n" % (n, json.dumps(data).encode())
            last, last_sent = state, time.monotonic()
        if rec.status in TERMINAL:
            end = {"status": rec.status, "done": rec.progress.done, "failed": rec.progress.failed,
                   "total": rec.progress.total, "error": rec.error}
            yield b"event: end\ndata: %s\n\n" % json.dumps(end).encode()
            return
        if await request.is_disconnected():
            return
        if time.monotonic() - last_sent > 15:
            yield b": keep-alive\n\n"
            last_sent = time.monotonic()
        await asyncio.sleep(pause)

