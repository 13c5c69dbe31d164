"""Redis keys and the job record's state changes, shared by the API (asyncio client) and the
workers (blocking client).

Everything stored is JSON text: the job record (:class:`~service.models.JobRecord`), the
scenario as validated, the result document, and one event per iteration for SSE replay.

Keys (all under ``pathchase:``):

========================  =====================================================
``job:{id}``              the job record (JSON)
``scenario:{id}``         the scenario document, defaults filled in (JSON)
``result:{id}``           the result document (JSON), written once, no TTL
``events:{id}``           list: one ``progress`` event (JSON) per iteration
``cancel:{id}``           set when a cancellation was requested
``jobs``                  sorted set of ids by creation time (listing)
``active``                set of ids not yet in a terminal state
``counts``                hash: status -> number of jobs (metrics)
``hist:{name}``           hash: cumulative histogram buckets, ``sum``, ``count``
========================  =====================================================

A record changes only through :func:`update_sync` / :func:`update_async`: an optimistic
transaction (WATCH/MULTI) that also keeps ``counts``, ``active`` and the histograms in step, so
that a terminal state is final and two writers cannot both win.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from datetime import datetime
from typing import Any

from redis.exceptions import WatchError

from service.models import TERMINAL, JobRecord

PREFIX = "pathchase:"
K_JOBS = PREFIX + "jobs"
K_ACTIVE = PREFIX + "active"
K_COUNTS = PREFIX + "counts"
REAPER_LOCK = PREFIX + "reaper-lock"

# Histogram buckets (seconds) of job durations and queue waits.
BUCKETS: tuple[float, ...] = (0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800, 3600, math.inf)
HIST_JOB = "job_duration"
HIST_WAIT = "queue_wait"


def k_job(job_id: str) -> str:
    return f"{PREFIX}job:{job_id}"


def k_scenario(job_id: str) -> str:
    return f"{PREFIX}scenario:{job_id}"


def k_result(job_id: str) -> str:
    return f"{PREFIX}result:{job_id}"


def k_events(job_id: str) -> str:
    return f"{PREFIX}events:{job_id}"


def k_cancel(job_id: str) -> str:
    return f"{PREFIX}cancel:{job_id}"


def k_hist(name: str) -> str:
    return f"{PREFIX}hist:{name}"


def bucket_label(le: float) -> str:
    return "+Inf" if math.isinf(le) else repr(float(le))


def observe(pipe: Any, name: str, seconds: float) -> None:
    """Queue the commands that add one observation to histogram ``name`` (cumulative buckets)."""
    seconds = max(0.0, float(seconds))
    key = k_hist(name)
    for le in BUCKETS:
        if seconds <= le:
            pipe.hincrby(key, bucket_label(le), 1)
    pipe.hincrby(key, "count", 1)
    pipe.hincrbyfloat(key, "sum", seconds)


def _seconds(a: datetime | None, b: datetime | None) -> float | None:
    if a is None or b is None:
        return None
    return (b - a).total_seconds()


def write_record(pipe: Any, old: JobRecord | None, new: JobRecord) -> None:
    """Queue the commands that store ``new`` (replacing ``old``) with its bookkeeping."""
    pipe.set(k_job(new.id), new.dumps())
    if old is not None and old.status == new.status:
        return
    if old is not None:
        pipe.hincrby(K_COUNTS, old.status, -1)
    pipe.hincrby(K_COUNTS, new.status, 1)
    if new.status in TERMINAL:
        pipe.srem(K_ACTIVE, new.id)
        took = _seconds(new.started_at, new.finished_at)
        if took is not None:
            observe(pipe, HIST_JOB, took)
    elif old is None:
        pipe.sadd(K_ACTIVE, new.id)
    if new.status == "running" and new.attempts == 1:
        wait = _seconds(new.created_at, new.started_at)
        if wait is not None:
            observe(pipe, HIST_WAIT, wait)


Mutation = Callable[[JobRecord], "JobRecord | None"]
Extra = Callable[[Any, JobRecord], None]


def parse_record(raw: bytes | str | None) -> JobRecord | None:
    return None if raw is None else JobRecord.model_validate_json(raw)


def get_sync(conn: Any, job_id: str) -> JobRecord | None:
    return parse_record(conn.get(k_job(job_id)))


def update_sync(conn: Any, job_id: str, mutate: Mutation, extra: Extra | None = None) -> JobRecord | None:
    """Apply ``mutate`` to the stored record atomically. ``mutate`` gets a copy and returns the
    new record, or ``None`` for no change (then ``extra`` is not run). Returns the stored record
    (``None`` when there is no such job)."""
    key = k_job(job_id)
    with conn.pipeline() as pipe:
        while True:
            try:
                pipe.watch(key)
                old = parse_record(pipe.get(key))
                if old is None:
                    pipe.unwatch()
                    return None
                new = mutate(old.model_copy(deep=True))
                if new is None:
                    pipe.unwatch()
                    return old
                pipe.multi()
                write_record(pipe, old, new)
                if extra is not None:
                    extra(pipe, new)
                pipe.execute()
                return new
            except WatchError:
                continue


async def get_async(conn: Any, job_id: str) -> JobRecord | None:
    return parse_record(await conn.get(k_job(job_id)))


async def update_async(conn: Any, job_id: str, mutate: Mutation, extra: Extra | None = None) -> JobRecord | None:
    """:func:`update_sync` for the asyncio client."""
    key = k_job(job_id)
    async with conn.pipeline() as pipe:
        while True:
            try:
                await pipe.watch(key)
                old = parse_record(await pipe.get(key))
                if old is None:
                    await pipe.unwatch()
                    return None
                new = mutate(old.model_copy(deep=True))
                if new is None:
                    await pipe.unwatch()
                    return old
                pipe.multi()
                write_record(pipe, old, new)
                if extra is not None:
                    extra(pipe, new)
                await pipe.execute()
                return new
            except WatchError:
                continue


def job_keys(job_id: str) -> list[str]:
    return [k_job(job_id), k_scenario(job_id), k_result(job_id), k_events(job_id), k_cancel(job_id)]
