"""The job queue: RQ on Redis, the same code for the embedded server and a distributed Redis.

RQ carries only the job id (JSON serializer, never pickle); the scenario, the record, the
events and the result are JSON documents under ``pathchase:`` (see :mod:`service.store`).

Failure handling, in RQ's terms:

* every job is enqueued with ``Retry(max=max_attempts - 1)``, ``job_timeout`` (a hard limit on
  one attempt), ``result_ttl=-1`` and ``failure_ttl=-1`` (nothing expires silently; ``DELETE``
  removes a job);
* a work-horse killed mid-job is seen by its worker at once, which re-queues it or, after the
  last attempt, fails it (:class:`service.worker.PathchaseWorker` mirrors that into the record);
* a dead node (worker and horse gone) stops refreshing its job's heartbeat; :func:`reap` (run
  by every API process every ``reaper_interval_s``, one at a time through a lock) expires such
  executions in RQ's StartedJobRegistry after ``dead_worker_s`` and lets RQ retry or fail them;
* :func:`recover_after_restart` does the same at once for the embedded server, whose Redis
  belongs to it alone: after a restart no previous execution can still be running;
* a worker rides out a Redis outage: its connection (:func:`connect`) retries every command
  with backoff for about a minute, and a longer outage ends one ``work()`` round, after which
  :mod:`service.worker` hands its job back (:func:`abandon`) and starts again.

Limits and retention: :func:`submit` checks the queue depth and writes the job in one Lua
script (atomic: concurrent submissions cannot all pass the check); :func:`sweep_expired`
removes finished jobs older than ``PATHCHASE_RETENTION_S`` (``store.purge`` and RQ's keys).
"""

from __future__ import annotations

import logging
import socket
import time
import uuid
from collections.abc import Callable
from datetime import datetime, timezone
from typing import Any

import redis
from redis.backoff import ExponentialWithJitterBackoff, NoBackoff
from redis.retry import Retry as RedisRetry
from rq import Queue, Retry
from rq.exceptions import InvalidJobOperation, NoSuchJobError
from rq.job import Job, JobStatus
from rq.serializers import JSONSerializer
from rq.worker_registration import REDIS_WORKER_KEYS, WORKERS_BY_QUEUE_KEY

from service import store
from service.models import JobProgress, JobRecord, utcnow
from service.rq_failures import failure_reason
from service.settings import Settings

log = logging.getLogger("pathchase.queue")

QUEUE_NAME = "pathchase"
TASK = "service.tasks.run_job"
# RQ worker timing: the worker refreshes a running job's heartbeat every JOB_MONITORING_S;
# maintenance (RQ's own registry cleanup) runs every MAINTENANCE_S.
JOB_MONITORING_S = 5
MAINTENANCE_S = 10
# RQ's idle worker sends its heartbeat every WORKER_TTL_S - 15 s (its dequeue timeout): 5 s, the
# same as a busy one. A worker whose last heartbeat is older than WORKER_STALE_S is dead to
# the metrics (its registration itself lingers until RQ's key TTL, WORKER_TTL_S + 60 s).
WORKER_TTL_S = 20
WORKER_STALE_S = 3 * JOB_MONITORING_S
# The RQ keys of worker registrations (all workers; the workers of our queue): RQ's names.
WORKERS_KEY = REDIS_WORKER_KEYS
QUEUE_WORKERS_KEY = WORKERS_BY_QUEUE_KEY % QUEUE_NAME
# A worker's connection retries a command for about this long (backoff 50 ms doubling to 1 s)
# before the error reaches RQ: a Redis restart is a pause, not a crash.
WORKER_RETRIES = 70
# A queued record whose RQ job is missing (a crash between the two writes cannot happen, they
# are one transaction, but a restored backup can) is re-enqueued after this long.
ORPHAN_GRACE_S = 30.0


_RETRYABLE = (redis.ConnectionError, redis.TimeoutError, TimeoutError, ConnectionError, OSError)


def connect(url: str, **kwargs: Any) -> redis.Redis:
    """The blocking client of workers and tools (RQ needs raw bytes: no decode_responses). Its
    commands are retried through an outage of about a minute: every write of ours is safe to
    replay (see :mod:`service.store`), and so are RQ's heartbeats and registry updates."""
    kwargs.setdefault("retry", RedisRetry(ExponentialWithJitterBackoff(base=0.05, cap=1.0), WORKER_RETRIES,
                                          supported_errors=_RETRYABLE))
    kwargs.setdefault("socket_connect_timeout", 5)
    return redis.Redis.from_url(url, health_check_interval=30, **kwargs)


def connect_api(url: str, settings: Settings) -> redis.Redis:
    """The API's blocking client (RQ calls in the thread pool): a bounded pool that makes a
    caller wait at most ``redis_pool_timeout_s`` for a connection, and no retries, so a request
    during an outage gets its 503 at once instead of after a minute of backoff."""
    pool = redis.BlockingConnectionPool.from_url(
        url, max_connections=settings.redis_pool_size, timeout=settings.redis_pool_timeout_s,
        socket_connect_timeout=2, socket_timeout=10, health_check_interval=30,
        retry=RedisRetry(NoBackoff(), 0),
    )
    return redis.Redis(connection_pool=pool)


def connect_api_async(url: str, settings: Settings, max_connections: int | None = None) -> Any:
    """The asyncio client of the request path (``redis.asyncio.Redis``), bounded like
    :func:`connect_api`."""
    import redis.asyncio as aioredis
    from redis.asyncio.retry import Retry as AsyncRetry

    pool = aioredis.BlockingConnectionPool.from_url(
        url, max_connections=max_connections or settings.redis_pool_size, timeout=settings.redis_pool_timeout_s,
        socket_connect_timeout=2, socket_timeout=10, health_check_interval=30,
        retry=AsyncRetry(NoBackoff(), 0),
    )
    return aioredis.Redis(connection_pool=pool)


def make_queue(conn: redis.Redis, settings: Settings) -> Queue:
    return Queue(QUEUE_NAME, connection=conn, serializer=JSONSerializer, default_timeout=settings.job_timeout_s)


def new_job_id() -> str:
    return uuid.uuid4().hex


def _enqueue(queue: Queue, settings: Settings, job_id: str, pipe: Any, retries: int | None = None) -> None:
    retries = settings.max_attempts - 1 if retries is None else retries
    queue.enqueue_call(
        TASK,
        args=(job_id,),
        job_id=job_id,
        timeout=settings.job_timeout_s,
        result_ttl=-1,
        failure_ttl=-1,
        retry=Retry(max=retries) if retries > 0 else None,
        description=f"pathchase job {job_id}",
        pipeline=pipe,
    )


class QueueFull(Exception):
    """The queue holds ``limit`` jobs or more: the submission was not stored (429)."""

    def __init__(self, depth: int, limit: int) -> None:
        super().__init__(f"queue full ({depth} jobs waiting, limit {limit}); retry later")
        self.depth, self.limit = depth, limit


# Check the queue's depth and, below the limit, run the queued commands: one script, so the
# check and the writes are one atomic step (a MULTI cannot be conditional, and a WATCH on the
# queue would make concurrent submissions retry each other in turn). ARGV: limit (-1: none),
# the number of commands, then each command as its argument count and its arguments.
_SUBMIT_LUA = """
local depth = redis.call('LLEN', KEYS[1])
local limit = tonumber(ARGV[1])
if limit >= 0 and depth >= limit then return {0, depth} end
local i = 3
for _ = 1, tonumber(ARGV[2]) do
  local argc = tonumber(ARGV[i])
  redis.call(unpack(ARGV, i + 1, i + argc))
  i = i + argc + 1
end
return {1, depth}
"""


def _conditional(conn: redis.Redis, queue: Queue, limit: int | None, build: Callable[[Any], None]) -> None:
    """Run the commands that ``build(pipe)`` queues (ours and RQ's enqueue) atomically, only if
    fewer than ``limit`` jobs wait in ``queue``; raises :class:`QueueFull` otherwise."""
    encoder = conn.get_encoder()
    with conn.pipeline(transaction=True) as pipe:
        pipe.multi()
        build(pipe)
        stack = [args for args, _options in pipe.command_stack]
        pipe.reset()
    argv: list[Any] = [-1 if limit is None else int(limit), len(stack)]
    for args in stack:
        argv.append(len(args))
        argv.extend(encoder.encode(a) for a in args)
    # EVALSHA, falling back to EVAL after a Redis restart emptied the script cache
    ok, depth = conn.register_script(_SUBMIT_LUA)(keys=[queue.key], args=argv)
    if not ok:
        raise QueueFull(int(depth), int(limit or 0))


def submit(conn: redis.Redis, queue: Queue, settings: Settings, scenario_json: str, name: str, seed: int,
           max_iterations: int, *, limit: int | None = -1) -> JobRecord:
    """Store a validated scenario and its record and enqueue it, in one atomic step (a Lua
    script; on disk, with ``appendfsync always``, before this returns) that also checks the
    queue limit: ``limit`` jobs waiting (default ``settings.max_queued``; ``None``: no limit)
    raise :class:`QueueFull` and store nothing."""
    job_id = new_job_id()
    now = utcnow()
    rec = JobRecord(
        id=job_id, status="queued", name=name, seed=seed,
        progress=JobProgress(iteration=0, max_iterations=max_iterations),
        created_at=now, max_attempts=settings.max_attempts,
    )

    def build(pipe: Any) -> None:
        pipe.set(store.k_scenario(job_id), scenario_json)
        store.write_record(pipe, None, rec)
        pipe.zadd(store.K_JOBS, {job_id: now.timestamp()})
        _enqueue(queue, settings, job_id, pipe)

    _conditional(conn, queue, settings.max_queued if limit == -1 else limit, build)
    return rec


def fetch_rq(conn: redis.Redis, job_id: str) -> Job | None:
    try:
        return Job.fetch(job_id, connection=conn, serializer=JSONSerializer)
    except NoSuchJobError:
        return None


def reconcile(conn: redis.Redis, queue: Queue, settings: Settings, job_id: str, reason: str | None = None) -> JobRecord | None:
    """Bring the record in line with RQ's view of the job after a failure outside the task
    (a killed work-horse, a lost worker, a stopped job)."""
    if job_id.startswith("sweep"):  # a sweep's batch (its runs get rows) or result: no job record
        from service.sweeps.store import reconcile_batch

        reconcile_batch(conn, job_id, reason, queue=queue, settings=settings)
        return None
    rec = store.get_sync(conn, job_id)
    if rec is None or rec.terminal:
        return rec
    job = fetch_rq(conn, job_id)
    if job is None:
        age = (utcnow() - rec.created_at).total_seconds()
        if age > ORPHAN_GRACE_S:
            log.warning("re-enqueueing a job whose queue entry is missing", extra={"job_id": job_id})
            with conn.pipeline(transaction=True) as pipe:
                pipe.multi()
                _enqueue(queue, settings, job_id, pipe, retries=max(0, rec.max_attempts - rec.attempts - 1))
                pipe.execute()
        return rec
    status = job.get_status(refresh=True)
    seen = rec.attempts
    if status == JobStatus.FAILED:
        why = failure_reason(job, reason)

        def fail(r: JobRecord) -> JobRecord | None:
            if r.terminal:
                return None
            r.status, r.finished_at = "failed", utcnow()
            r.error = f"failed after {r.attempts} attempt(s) of {r.max_attempts}: {why.strip().rstrip(';')}"
            return r

        rec = store.update_sync(conn, job_id, fail)
        log.warning("job failed: %s", rec.error if rec else why, extra={"job_id": job_id})
    elif status in (JobStatus.STOPPED, JobStatus.CANCELED):
        rec = store.update_sync(conn, job_id, _cancel_mutation("cancelled by request"))
    elif status in (JobStatus.QUEUED, JobStatus.SCHEDULED) and rec.status == "running":
        why = failure_reason(job, reason) if reason else "the worker running it was lost"

        def requeued(r: JobRecord) -> JobRecord | None:
            if r.status != "running" or r.attempts != seen:
                return None
            r.status, r.worker = "queued", None
            r.last_error = f"attempt {r.attempts}: {why.strip().rstrip(';')}"
            return r

        rec = store.update_sync(conn, job_id, requeued)
        log.warning("job re-queued after its attempt %d ended: %s", seen, why, extra={"job_id": job_id})
    return rec


def _cancel_mutation(message: str) -> store.Mutation:
    def cancel(r: JobRecord) -> JobRecord | None:
        if r.terminal:
            return None
        r.status, r.finished_at, r.error = "cancelled", utcnow(), message
        return r

    return cancel


def cancel_queued(conn: redis.Redis, queue: Queue, job_id: str) -> JobRecord | None:
    """Flag the job cancelled; a queued job is taken off the queue and ends ``cancelled`` now,
    a running one stops at its next iteration (the task polls the flag)."""
    conn.set(store.k_cancel(job_id), b"1")
    rec = store.get_sync(conn, job_id)
    if rec is None or rec.terminal:
        return rec
    if rec.status == "queued":
        job = fetch_rq(conn, job_id)
        if job is not None and job.get_status(refresh=True) in (JobStatus.QUEUED, JobStatus.SCHEDULED, JobStatus.DEFERRED):
            try:
                job.cancel()
            except InvalidJobOperation:
                pass

        def only_if_queued(r: JobRecord) -> JobRecord | None:
            return _cancel_mutation("cancelled by request")(r) if r.status == "queued" else None

        rec = store.update_sync(conn, job_id, only_if_queued)
    return rec


def force_stop(conn: redis.Redis, job_id: str) -> JobRecord | None:
    """The fallback of a cancellation that the task did not honour in time: kill the work-horse
    (RQ's stop-job command) and mark the job cancelled."""
    from rq.command import send_stop_job_command

    try:
        send_stop_job_command(conn, job_id, serializer=JSONSerializer)
    except (InvalidJobOperation, NoSuchJobError):
        pass
    return store.update_sync(conn, job_id, _cancel_mutation("cancelled by request (work-horse stopped)"))


def delete(conn: redis.Redis, job_id: str) -> None:
    """Remove a job: our keys and indexes (:func:`service.store.purge`), then RQ's job, its
    results and its registry entries."""
    job = fetch_rq(conn, job_id)
    store.purge(conn, job_id)
    if job is not None:
        try:
            job.delete()
        except Exception:  # pragma: no cover - best effort: RQ's own bookkeeping
            log.exception("could not delete the RQ job", extra={"job_id": job_id})


def sweep_expired(conn: redis.Redis, settings: Settings, *, now: float | None = None, batch: int = 500) -> int:
    """Remove every job that finished more than ``retention_s`` ago (nothing when it is 0).
    Returns how many were removed. Safe to run in several processes at once (purge is watched)."""
    if settings.retention_s <= 0:
        return 0
    cutoff = (time.time() if now is None else now) - settings.retention_s
    removed = 0
    while True:
        ids = [i.decode() for i in conn.zrangebyscore(store.K_FINISHED, "-inf", cutoff, start=0, num=batch)]
        gone = 0
        for job_id in ids:
            # RQ's own bookkeeping of the attempt may still be under way in the work-horse (our
            # record is written first): deleting now would let it re-create RQ keys. Next round.
            if conn.hget(Job.key_for(job_id), "status") == b"started":
                continue
            delete(conn, job_id)
            gone += 1
        removed += gone
        if len(ids) < batch or gone == 0:
            return removed


#: Set once every finished job and sweep of this Redis is in its retention index.
RETENTION_INDEXED = store.PREFIX + "retention-indexed"


def index_for_retention(conn: redis.Redis, *, chunk: int = 500,
                        index_sweeps: Callable[[redis.Redis], int] | None = None) -> int:
    """Jobs (and, through ``index_sweeps``, sweeps) that finished before their finish time was
    indexed (stored by a release without retention) get it now, from their ``finished_at``, so
    that retention removes them too. Once per Redis (a marker key); safe to run in several
    processes at once. Returns how many were indexed."""
    if conn.exists(RETENTION_INDEXED):
        return 0
    indexed = 0
    total = int(conn.zcard(store.K_JOBS))
    for start in range(0, total, chunk):
        ids = [i.decode() for i in conn.zrange(store.K_JOBS, start, start + chunk - 1)]
        with conn.pipeline(transaction=False) as pipe:
            for job_id in ids:
                pipe.zscore(store.K_FINISHED, job_id)
            scores = pipe.execute()
        todo = [i for i, score in zip(ids, scores) if score is None]
        if not todo:
            continue
        marks: dict[str, float] = {}
        for job_id, raw in zip(todo, conn.mget([store.k_job(i) for i in todo])):
            rec = store.parse_record(raw)
            if rec is not None and rec.terminal:
                marks[job_id] = (rec.finished_at or rec.created_at).timestamp()
        if marks:
            conn.zadd(store.K_FINISHED, marks, nx=True)
            indexed += len(marks)
    if index_sweeps is not None:
        indexed += index_sweeps(conn)
    conn.set(RETENTION_INDEXED, b"1")
    if indexed:
        log.info("%d finished jobs and sweeps from before retention are now in its index", indexed)
    return indexed


def abandon(conn: redis.Redis, queue: Queue, settings: Settings, job_id: str, reason: str) -> None:
    """A worker that lost Redis while running this job, and has stopped its work-horse, hands
    the job back: its execution is expired now (RQ retries it, as for a dead worker) rather
    than after ``dead_worker_s``."""
    members = [m for m in _started_members(conn, queue) if m.decode().split(":", 1)[0] == job_id]
    if _expire(conn, queue, members):
        reconcile(conn, queue, settings, job_id, reason=reason)


def _started_members(conn: redis.Redis, queue: Queue) -> list[bytes]:
    return list(conn.zrange(queue.started_job_registry.key, 0, -1))


def _expire(conn: redis.Redis, queue: Queue, members: list[bytes]) -> list[str]:
    """Make these executions expired in RQ's StartedJobRegistry and let RQ clean them up:
    retry when retries are left, else FailedJobRegistry (AbandonedJobError)."""
    if not members:
        return []
    registry = queue.started_job_registry
    conn.zadd(registry.key, {m: 0 for m in members}, xx=True)
    registry.cleanup(timestamp=1)
    return sorted({m.decode().split(":", 1)[0] for m in members})


# Started executions seen without any heartbeat yet, and since when (this process's view).
_beatless: dict[bytes, float] = {}


def reap(conn: redis.Redis, queue: Queue, settings: Settings, *, all_dead: bool = False) -> list[str]:
    """One round of dead-worker detection and record reconciliation (see the module doc).
    Returns the ids of the jobs it touched. Runs in one process at a time (a Redis lock)."""
    if not conn.set(store.REAPER_LOCK, socket.gethostname(), nx=True, ex=60):
        return []
    touched: list[str] = []
    try:
        now = datetime.now(timezone.utc)
        dead: list[bytes] = []
        members = _started_members(conn, queue)
        for gone in set(_beatless) - set(members):  # finished meanwhile: forget them
            _beatless.pop(gone, None)
        for member in members:
            job_id = member.decode().split(":", 1)[0]
            job = fetch_rq(conn, job_id)
            if job is None:  # the entry of a deleted job (nothing runs it): drop it, quietly
                conn.zrem(queue.started_job_registry.key, member)
                continue
            beat = job.last_heartbeat or job.started_at
            if beat is None and not all_dead:
                # RQ puts an execution in the registry a moment before the job's hash says when
                # it started: no beat yet is a job starting, not a dead one (seen under load:
                # live jobs were expired and re-run). Dead only if it stays so.
                first = _beatless.setdefault(member, time.monotonic())
                if time.monotonic() - first > settings.dead_worker_s:
                    dead.append(member)
                continue
            _beatless.pop(member, None)
            if all_dead or beat is None or (now - beat.replace(tzinfo=beat.tzinfo or timezone.utc)).total_seconds() > settings.dead_worker_s:
                dead.append(member)
        lost = _expire(conn, queue, dead)
        for job_id in lost:
            log.warning("the worker of a running job is gone; RQ retries or fails it", extra={"job_id": job_id})
            reconcile(conn, queue, settings, job_id, reason="the worker running it died (no heartbeat)")
        touched.extend(lost)
        if all_dead:
            # jobs a dead worker had taken off the queue but not yet started
            inter = queue.intermediate_queue_key
            for raw in conn.lrange(inter, 0, -1):
                job_id = raw.decode()
                conn.lrem(inter, 1, raw)
                job = fetch_rq(conn, job_id)
                if job is not None and job.get_status(refresh=True) == JobStatus.QUEUED:
                    queue.push_job_id(job_id, at_front=True)
        ids = [i.decode() for i in conn.smembers(store.K_ACTIVE)]
        for start in range(0, len(ids), 500):
            chunk = ids[start:start + 500]
            for job_id, raw in zip(chunk, conn.mget([store.k_job(i) for i in chunk])):
                rec = store.parse_record(raw)
                if rec is None:
                    conn.srem(store.K_ACTIVE, job_id)
                    continue
                if rec.status == "queued":
                    if (now - rec.created_at).total_seconds() <= ORPHAN_GRACE_S:
                        continue
                    rq_status = conn.hget(Job.key_for(job_id), "status")
                    if rq_status in (b"queued", b"scheduled", b"started", b"deferred"):
                        continue
                after = reconcile(conn, queue, settings, job_id)
                if after is not None and after.status != rec.status:
                    touched.append(job_id)
    finally:
        conn.delete(store.REAPER_LOCK)
    return touched


def forget_workers(conn: redis.Redis) -> int:
    """Drop every worker registration (embedded start-up: none of them is alive)."""
    keys = [k.decode() for k in conn.smembers(WORKERS_KEY)]
    with conn.pipeline(transaction=True) as pipe:
        for key in keys:
            pipe.delete(key, f"{key}:executions")
        pipe.delete(WORKERS_KEY, QUEUE_WORKERS_KEY)
        pipe.execute()
    return len(keys)


def recover_after_restart(conn: redis.Redis, settings: Settings) -> list[str]:
    """Embedded server start-up: nothing of the previous run is alive, so every started
    execution is dead now (each costs the job one attempt), and so is every registered worker."""
    conn.delete(store.REAPER_LOCK)
    touched = reap(conn, make_queue(conn, settings), settings, all_dead=True)
    forget_workers(conn)
    return touched
