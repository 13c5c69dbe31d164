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
``finished``              sorted set of ids by the time they finished (retention)
``active``                set of ids not yet in a terminal state
``counts``                hash: status -> number of jobs (metrics)
``hist:{name}``           hash: cumulative histogram buckets, ``sum``, ``count``
========================  =====================================================

A record changes only through :func:`update_sync`: an optimistic transaction (WATCH/MULTI)
that also keeps ``counts``, ``active``, ``finished`` and the histograms in step, so that a
terminal state is final and two writers cannot both win. Every mutation is written so that
running it twice is harmless: a transaction whose connection broke is retried from the read
(redis-py turns a lost connection while watching into a ``WatchError``), and the first attempt
may have been applied by Redis before it died.

A job leaves Redis only through :func:`purge` (``DELETE``, or retention once it is older than
``PATHCHASE_RETENTION_S``, see :func:`service.queue.sweep_expired`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from datetime import datetime
from typing import Any

from redis.exceptions import WatchError

from service.models import TERMINAL, JobRecord, utcnow

PREFIX = "pathchase:"
K_JOBS = PREFIX + "jobs"
K_ACTIVE = PREFIX + "active"
K_COUNTS = PREFIX + "counts"
K_FINISHED = PREFIX + "finished"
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
        # the retention clock starts here (service.queue.sweep_expired)
        pipe.zadd(K_FINISHED, {new.id: (new.finished_at or utcnow()).timestamp()})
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
# Runs while the keys are watched, before MULTI: reads what ``extra`` needs (e.g. how many
# events are stored already), so that a replayed transaction does not write them twice.
Prepare = Callable[[Any], Any]


def parse_record(raw: bytes | str | None) -> JobRecord | None:
    return None if raw is None else JobRecord.model_validate_json(raw)


def get_sync(conn: Any, job_id: str) -> JobRecord | None:
    return parse_record(conn.get(k_job(job_id)))


def update_sync(conn: Any, job_id: str, mutate: Mutation, extra: Extra | None = None,
                watch: tuple[str, ...] = (), prepare: Prepare | None = None) -> JobRecord | None:
    """Apply ``mutate`` to the stored record atomically. ``mutate`` gets a copy and returns the
    new record, or ``None`` for no change (then ``extra`` is not run). ``watch`` names more keys
    whose change restarts the transaction; ``prepare(pipe)`` runs after the WATCH and may read
    them (see :func:`event_writer`). Returns the stored record (``None``: no such job)."""
    key = k_job(job_id)
    with conn.pipeline() as pipe:
        while True:
            try:
                pipe.watch(key, *watch)
                if prepare is not None:
                    prepare(pipe)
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


def event_writer(job_id: str, events: list[tuple[int, str]]) -> tuple[tuple[str, ...], Prepare, Extra]:
    """``(watch, prepare, extra)`` for :func:`update_sync` that append the events of these
    iterations (``(iteration, json)``, in order) past those already stored: event k sits at
    index k - 1, so a replayed transaction, or a re-run of a job after a lost attempt, never
    stores an iteration twice."""
    stored = [0]

    def prepare(pipe: Any) -> None:
        stored[0] = int(pipe.llen(k_events(job_id)))

    def extra(pipe: Any, new: JobRecord) -> None:
        todo = [text for k, text in events if k > stored[0]]
        if todo:
            pipe.rpush(k_events(job_id), *todo)

    return (k_events(job_id),), prepare, extra


def job_keys(job_id: str) -> list[str]:
    return [k_job(job_id), k_scenario(job_id), k_result(job_id), k_events(job_id), k_cancel(job_id)]


def purge(conn: Any, job_id: str) -> JobRecord | None:
    """Remove the job's keys and its entries in the indexes, and take it out of the counts: one
    transaction, watched, so that a ``DELETE`` racing the retention sweep counts it once.
    Returns the record that was removed (``None``: it was gone already; the indexes are
    cleaned all the same)."""
    key = k_job(job_id)
    with conn.pipeline() as pipe:
        while True:
            try:
                pipe.watch(key)
                rec = parse_record(pipe.get(key))
                pipe.multi()
                pipe.delete(*job_keys(job_id))
                pipe.zrem(K_JOBS, job_id)
                pipe.zrem(K_FINISHED, job_id)
                pipe.srem(K_ACTIVE, job_id)
                if rec is not None:
                    pipe.hincrby(K_COUNTS, rec.status, -1)
                pipe.execute()
                return rec
            except WatchError:
                continue


# ----------------------------------------------------------------------------- reads (API)
# The API's routes read through these (asyncio client), never with Redis commands of their own.


async def get_raw_async(conn: Any, job_id: str) -> bytes | None:
    """The record's JSON text as stored (answered as it is: no parse, no re-serialisation)."""
    raw: bytes | None = await conn.get(k_job(job_id))
    return raw


async def get_result_async(conn: Any, job_id: str) -> bytes | None:
    raw: bytes | None = await conn.get(k_result(job_id))
    return raw


#: One page of the listing in one round trip on one pooled connection: the count, the ids and
#: their records, read atomically (a burst of listings would otherwise hold the request pool
#: twice as long, each waiting for the first answer before it asks for the second).
_PAGE_LUA = """
local ids = redis.call('ZREVRANGE', KEYS[1], ARGV[1], ARGV[2])
local out = {redis.call('ZCARD', KEYS[1])}
for _, id in ipairs(ids) do
  local raw = redis.call('GET', ARGV[3] .. id)
  if raw then out[#out + 1] = raw end
end
return out
"""


async def list_page_async(conn: Any, offset: int, limit: int) -> tuple[int, list[bytes]]:
    """``(total, records)``: one page of the records, newest first, as stored (JSON text)."""
    total, *raws = await conn.eval(_PAGE_LUA, 1, K_JOBS, offset, offset + limit - 1, k_job(""))
    return int(total), list(raws)


async def events_async(conn: Any, job_id: str, start: int, count: int) -> list[bytes]:
    """Up to ``count`` events from index ``start`` (iteration ``start + 1``)."""
    batch: list[bytes] = await conn.lrange(k_events(job_id), start, start + count - 1)
    return batch


async def events_count_async(conn: Any, job_id: str) -> int:
    return int(await conn.llen(k_events(job_id)))
