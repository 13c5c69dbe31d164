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
  belongs to it alone: after a restart no previous execution can still be running.
"""

from __future__ import annotations

import logging
import socket
import uuid
from datetime import datetime, timezone
from typing import Any

import redis
from rq import Queue, Retry
from rq.exceptions import InvalidJobOperation, NoSuchJobError
from rq.job import Job, JobStatus
from rq.serializers import JSONSerializer

from service import store
from service.models import JobProgress, JobRecord, utcnow
from service.settings import Settings

log = logging.getLogger("pathchase.queue")

QUEUE_NAME = "pathchase"
TASK = "service.tasks.run_job"
# RQ worker timing: the worker refreshes a running job's heartbeat every JOB_MONITORING_S;
# maintenance (RQ's own registry cleanup) runs every MAINTENANCE_S.
JOB_MONITORING_S = 5
MAINTENANCE_S = 10
WORKER_TTL_S = 35
# A queued record whose RQ job is missing (a crash between the two writes cannot happen, they
# are one transaction, but a restored backup can) is re-enqueued after this long.
ORPHAN_GRACE_S = 30.0


def connect(url: str, **kwargs: Any) -> redis.Redis:
    """A blocking client (RQ needs raw bytes: no decode_responses)."""
    return redis.Redis.from_url(url, health_check_interval=30, **kwargs)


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


def submit(conn: redis.Redis, queue: Queue, settings: Settings, scenario_json: str, name: str, seed: int,
           max_iterations: int) -> JobRecord:
    """Store a validated scenario and its record and enqueue it: one MULTI transaction, so an
    accepted job is either fully there or not at all (and on disk, with ``appendfsync always``)."""
    job_id = new_job_id()
    now = utcnow()
    rec = JobRecord(
        id=job_id, status="queued", name=name, seed=seed,
        progress=JobProgress(iteration=0, max_iterations=max_iterations),
        created_at=now, max_attempts=settings.max_attempts,
    )
    with conn.pipeline(transaction=True) as pipe:
        pipe.multi()  # RQ adds to an explicit transaction
        pipe.set(store.k_scenario(job_id), scenario_json)
        store.write_record(pipe, None, rec)
        pipe.zadd(store.K_JOBS, {job_id: now.timestamp()})
        _enqueue(queue, settings, job_id, pipe)
        pipe.execute()
    return rec


def queue_depth(conn: redis.Redis, queue: Queue) -> int:
    return int(conn.llen(queue.key))


def fetch_rq(conn: redis.Redis, job_id: str) -> Job | None:
    try:
        return Job.fetch(job_id, connection=conn, serializer=JSONSerializer)
    except NoSuchJobError:
        return None


def _last_failure(job: Job) -> str:
    text = ""
    try:
        res = job.latest_result()
        if res is not None and res.exc_string:
            text = res.exc_string
    except Exception:  # pragma: no cover - older result formats
        pass
    if not text:
        text = getattr(job, "exc_info", None) or ""
    lines = [ln.strip() for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1].rstrip(";") if lines else "unknown reason"


def reconcile(conn: redis.Redis, queue: Queue, settings: Settings, job_id: str, reason: str | None = None) -> JobRecord | None:
    """Bring the record in line with RQ's view of the job after a failure outside the task
    (a killed work-horse, a lost worker, a stopped job)."""
    if job_id.startswith("sweep-"):  # a sweep's batch: its runs get rows, there is no job record
        from service.sweep_queue import reconcile_batch

        reconcile_batch(conn, job_id, reason)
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
        why = reason or _last_failure(job)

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
        why = reason or "the worker running it was lost"

        def requeued(r: JobRecord) -> JobRecord | None:
            if r.status != "running" or r.attempts != seen:
                return None
            r.status, r.worker = "queued", None
            r.last_error = f"attempt {r.attempts}: {why.strip().rstrip(';')}"
            return r

        rec = store.update_sync(conn, job_id, requeued)
        log.warning("job re-queued after its attempt %d ended: %s", seen, why, extra={"job_id": job_id})
    return rec


def _cancel_mutation(message: str):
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
    job = fetch_rq(conn, job_id)
    with conn.pipeline(transaction=True) as pipe:
        rec = store.get_sync(conn, job_id)
        pipe.delete(*store.job_keys(job_id))
        pipe.zrem(store.K_JOBS, job_id)
        pipe.srem(store.K_ACTIVE, job_id)
        if rec is not None:
            pipe.hincrby(store.K_COUNTS, rec.status, -1)
        pipe.execute()
    if job is not None:
        try:
            job.delete()
        except Exception:  # pragma: no cover - best effort: RQ's own bookkeeping
            log.exception("could not delete the RQ job", extra={"job_id": job_id})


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


def reap(conn: redis.Redis, queue: Queue, settings: Settings, *, all_dead: bool = False) -> list[str]:
    """One round of dead-worker detection and record reconciliation (see the module doc).
    Returns the ids of the jobs it touched. Runs in one process at a time (a Redis lock)."""
    if not conn.set(store.REAPER_LOCK, socket.gethostname(), nx=True, ex=60):
        return []
    touched: list[str] = []
    try:
        now = datetime.now(timezone.utc)
        dead: list[bytes] = []
        for member in _started_members(conn, queue):
            job_id = member.decode().split(":", 1)[0]
            job = fetch_rq(conn, job_id)
            beat = None if job is None else (job.last_heartbeat or job.started_at)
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


WORKERS_KEY = "rq:workers"
QUEUE_WORKERS_KEY = f"rq:workers:{QUEUE_NAME}"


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
