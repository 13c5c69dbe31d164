"""Sweeps in Redis and on the queue: submit, progress, cancel, delete, and the bookkeeping of a
batch that RQ gave up on. The runs themselves run in :mod:`service.sweep_tasks`.

Keys (all under ``pathchase:``; ``{id}`` is the sweep's id):

===========================  ==============================================================
``sweeps``                   sorted set of sweep ids by creation time (listing)
``sweep:{id}``               hash: ``record`` (JSON: id, name, runs, batches, created_at, ...),
                             ``started_at``, ``finished_at``, ``cancelled`` (a message)
``sweep:{id}:plan``          the expanded sweep without its scenario documents (JSON)
``sweep:{id}:bases``         hash: scenario position → scenario document (JSON)
``sweep:{id}:batches``       hash: batch number → ``"start,end"`` (run indices, end excluded)
``sweep:{id}:rows``          hash: run index → run row (JSON), written once (``HSETNX``)
``sweep:{id}:failed``        hash: run index → 1 for the runs that ended without a result
``sweep:{id}:cancel``        set when a cancellation was requested
===========================  ==============================================================

Each batch is one RQ job, id ``sweep-{id}-{n}``, enqueued with the same retry policy as a job
(``Retry(max=max_attempts - 1)``): a killed work-horse's batch is re-run by RQ and skips the
runs whose rows exist. Rows are keyed by run index and written with ``HSETNX`` (a Lua script
that also marks a failed run in the same step), so a re-run can neither duplicate nor lose a
run, and progress is ``HLEN`` of the two hashes: no shared record to contend for.

Status: ``cancelled`` once cancelled; else, when every run has a row, ``succeeded`` (or
``failed`` when some run ended without a result); else ``running`` once a batch started, else
``queued``.
"""

from __future__ import annotations

import json
import logging
from typing import Any

import redis
from rq import Queue, Retry
from rq.job import Job, JobStatus
from rq.serializers import JSONSerializer

from service import store
from service.models import utcnow
from service.rq_failures import last_failure
from service.settings import Settings
from service.sweep_models import SweepProgress, SweepRecord
from service.sweeps import Plan

log = logging.getLogger("pathchase.sweeps")

TASK = "service.sweep_tasks.run_batch"
BATCH_PREFIX = "sweep-"
K_SWEEPS = store.PREFIX + "sweeps"


def k_sweep(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}"


def k_plan(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:plan"


def k_bases(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:bases"


def k_batches(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:batches"


def k_rows(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:rows"


def k_failed(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:failed"


def k_cancel(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:cancel"


def sweep_keys(sid: str) -> list[str]:
    return [k_sweep(sid), k_plan(sid), k_bases(sid), k_batches(sid), k_rows(sid), k_failed(sid), k_cancel(sid)]


def batch_id(sid: str, n: int) -> str:
    return f"{BATCH_PREFIX}{sid}-{n}"


def parse_batch_id(job_id: str) -> tuple[str, int] | None:
    if not job_id.startswith(BATCH_PREFIX):
        return None
    sid, _, n = job_id[len(BATCH_PREFIX):].rpartition("-")
    return (sid, int(n)) if sid and n.isdigit() else None


# A row is written once: HSETNX, and a failed run is marked in the same atomic step; nothing is
# written for a deleted sweep (a cancelled batch may still finish its current run).
_WRITE_ROW = """
if redis.call('EXISTS', KEYS[3]) == 0 then return 0 end
if redis.call('HSETNX', KEYS[1], ARGV[1], ARGV[2]) == 1 then
  if ARGV[3] == '1' then redis.call('HSET', KEYS[2], ARGV[1], '1') end
  return 1
end
return 0
"""

# Cancel: drop this sweep's batches from the queue list in one step (O(queue), not one LREM
# per batch) and mark their RQ jobs canceled.
_DROP_QUEUED = """
local items = redis.call('LRANGE', KEYS[1], 0, -1)
local keep, dropped = {}, 0
for _, id in ipairs(items) do
  if string.sub(id, 1, string.len(ARGV[1])) == ARGV[1] then
    redis.call('HSET', 'rq:job:' .. id, 'status', 'canceled')
    dropped = dropped + 1
  else
    table.insert(keep, id)
  end
end
if dropped > 0 then
  redis.call('DEL', KEYS[1])
  for i = 1, #keep, 5000 do
    redis.call('RPUSH', KEYS[1], unpack(keep, i, math.min(i + 4999, #keep)))
  end
end
return dropped
"""


def write_row(conn: Any, sid: str, index: int, row: dict[str, Any], failed: bool = False) -> bool:
    """Store run ``index``'s row unless it exists; True when this call wrote it."""
    text = json.dumps(row, allow_nan=False, separators=(",", ":"))
    return bool(conn.eval(_WRITE_ROW, 3, k_rows(sid), k_failed(sid), k_sweep(sid), str(index), text, "1" if failed else "0"))


# ============================================================================ submit


def submit(conn: redis.Redis, queue: Queue, settings: Settings, sid: str, plan: Plan,
           batches: list[tuple[int, int]]) -> SweepRecord:
    """Store the plan and enqueue its batches: one MULTI transaction (all or nothing)."""
    now = utcnow()
    rec = SweepRecord(id=sid, name=plan.name, status="queued", runs=plan.total, batches=len(batches),
                      progress=SweepProgress(done=0, failed=0, total=plan.total), created_at=now,
                      group_keys=list(plan.group(0)))
    meta = plan.to_json()
    meta["bases"] = None  # in their own hash: a batch reads only the documents it runs
    retries = settings.max_attempts - 1
    with conn.pipeline(transaction=True) as pipe:
        pipe.multi()
        pipe.set(k_plan(sid), json.dumps(meta, allow_nan=False))
        for start in range(0, len(plan.bases), 500):
            pipe.hset(k_bases(sid), mapping={str(i): json.dumps(plan.bases[i], allow_nan=False)
                                             for i in range(start, min(start + 500, len(plan.bases)))})
        for start in range(0, len(batches), 2000):
            pipe.hset(k_batches(sid), mapping={str(n): f"{a},{b}" for n, (a, b) in
                                               enumerate(batches[start:start + 2000], start)})
        pipe.hset(k_sweep(sid), "record", rec.model_dump_json())
        pipe.zadd(K_SWEEPS, {sid: now.timestamp()})
        for n in range(len(batches)):
            queue.enqueue_call(
                TASK, args=(sid, n), job_id=batch_id(sid, n), timeout=settings.job_timeout_s,
                result_ttl=0,  # the batch's product is its rows; RQ need not keep the job
                failure_ttl=-1, retry=Retry(max=retries) if retries > 0 else None,
                description=f"pathchase sweep {sid} batch {n}", pipeline=pipe,
            )
        pipe.execute()
    return rec


def fill_bases(conn: Any, sid: str, plan: Plan, positions: list[int]) -> None:
    """Read the scenario documents at ``positions`` into a plan loaded with ``bases=[]``."""
    wanted = sorted(set(positions))
    for i, raw_doc in zip(wanted, conn.hmget(k_bases(sid), [str(i) for i in wanted]) if wanted else []):
        plan.bases[i] = json.loads(raw_doc)


def load_plan(conn: Any, sid: str, bases: list[int] | None = None) -> Plan | None:
    """The sweep's plan; only the scenario documents at positions ``bases`` (all when None)."""
    raw = conn.get(k_plan(sid))
    if raw is None:
        return None
    meta = json.loads(raw)
    n = len(meta["base_set"])
    if bases is None:
        docs = conn.hgetall(k_bases(sid))
        meta["bases"] = [json.loads(docs[str(i).encode()]) for i in range(n)]
    else:
        meta["bases"] = [{} for _ in range(n)]
        wanted = sorted(set(bases))
        for i, raw_doc in zip(wanted, conn.hmget(k_bases(sid), [str(i) for i in wanted]) if wanted else []):
            meta["bases"][i] = json.loads(raw_doc)
    return Plan.from_json(meta)


# ============================================================================ state


def _text(v: Any) -> str | None:
    return v.decode() if isinstance(v, bytes) else v


def record_from(h: dict[Any, Any], done_and_failed: tuple[int, int]) -> SweepRecord | None:
    """The answered record from the sweep hash and the row counts."""
    raw = h.get(b"record") or h.get("record")
    if raw is None:
        return None
    rec = SweepRecord.model_validate_json(raw)
    rows, failed = done_and_failed
    rec.progress = SweepProgress(done=rows - failed, failed=failed, total=rec.runs)
    started, finished, cancelled = (_text(h.get(k) or h.get(k.encode())) for k in ("started_at", "finished_at", "cancelled"))
    from datetime import datetime

    rec.started_at = datetime.fromisoformat(started) if started else None
    rec.finished_at = datetime.fromisoformat(finished) if finished else None
    if cancelled:
        rec.status, rec.error = "cancelled", cancelled
    elif rows >= rec.runs:
        rec.status = "failed" if failed else "succeeded"
        rec.error = f"{failed} of {rec.runs} runs ended without a result (see their rows' error)" if failed else None
    elif started:
        rec.status = "running"
    else:
        rec.status = "queued"
    return rec


def get_sync(conn: Any, sid: str) -> SweepRecord | None:
    with conn.pipeline(transaction=False) as pipe:
        pipe.hgetall(k_sweep(sid))
        pipe.hlen(k_rows(sid))
        pipe.hlen(k_failed(sid))
        h, rows, failed = pipe.execute()
    return record_from(h, (int(rows), int(failed))) if h else None


async def get_async(aconn: Any, sid: str) -> SweepRecord | None:
    async with aconn.pipeline(transaction=False) as pipe:
        pipe.hgetall(k_sweep(sid))
        pipe.hlen(k_rows(sid))
        pipe.hlen(k_failed(sid))
        h, rows, failed = await pipe.execute()
    return record_from(h, (int(rows), int(failed))) if h else None


def mark_finished_if_complete(conn: Any, sid: str) -> bool:
    """Set ``finished_at`` (once) when every run has a row."""
    raw = conn.hget(k_sweep(sid), "record")
    if raw is None:
        return False
    total = SweepRecord.model_validate_json(raw).runs
    if int(conn.hlen(k_rows(sid))) >= total:
        conn.hsetnx(k_sweep(sid), "finished_at", utcnow().isoformat())
        return True
    return False


def reconcile_batch(conn: redis.Redis, job_id: str, reason: str | None = None) -> None:
    """After RQ handled a failed attempt of a batch: when it will not be retried (FAILED), the
    runs it did not finish get failed rows, so the sweep still ends."""
    parsed = parse_batch_id(job_id)
    if parsed is None:
        return
    sid, n = parsed
    try:
        job = Job.fetch(job_id, connection=conn, serializer=JSONSerializer)
    except Exception:  # deleted with its sweep
        return
    if job.get_status(refresh=True) != JobStatus.FAILED:
        return  # re-queued by RQ's retry (or still running): the next attempt finishes it
    span = conn.hget(k_batches(sid), str(n))
    if span is None or conn.exists(k_cancel(sid)):
        return
    a, b = (int(x) for x in span.decode().split(","))
    indices = list(range(a, b))
    have = conn.hmget(k_rows(sid), [str(i) for i in indices])
    missing = [i for i, h in zip(indices, have) if h is None]
    if not missing:
        return

    why = reason or last_failure(job)
    why = " ".join(str(why).split()).strip().rstrip(";")
    plan = load_plan(conn, sid, bases=[])
    if plan is None:
        return
    from service.sweeps import failed_row

    for i in missing:
        write_row(conn, sid, i, failed_row(plan, i, f"batch {n} failed after its last attempt: {why}"), failed=True)
    log.warning("sweep batch %d failed for good; %d runs marked failed", n, len(missing), extra={"job_id": sid})
    mark_finished_if_complete(conn, sid)


# ============================================================================ cancel, delete


def cancel(conn: redis.Redis, queue: Queue, sid: str) -> SweepRecord | None:
    """Stop the sweep: the flag stops running batches at their next run (and a running chase at
    its next iteration); queued batches are taken off the queue at once."""
    rec = get_sync(conn, sid)
    if rec is None or rec.status in ("succeeded", "failed", "cancelled"):
        return rec
    conn.set(k_cancel(sid), b"1")
    conn.hsetnx(k_sweep(sid), "cancelled", "cancelled by request")
    conn.hsetnx(k_sweep(sid), "finished_at", utcnow().isoformat())
    dropped = conn.eval(_DROP_QUEUED, 1, queue.key, f"{BATCH_PREFIX}{sid}-")
    log.info("sweep cancelled; %s queued batches dropped", dropped, extra={"job_id": sid})
    return get_sync(conn, sid)


def delete(conn: redis.Redis, queue: Queue, sid: str) -> None:
    n = int(conn.hlen(k_batches(sid)))
    ids = [batch_id(sid, i) for i in range(n)]
    with conn.pipeline(transaction=True) as pipe:
        pipe.delete(*sweep_keys(sid))
        pipe.zrem(K_SWEEPS, sid)
        for start in range(0, len(ids), 1000):
            chunk = ids[start:start + 1000]
            pipe.delete(*[Job.key_for(i) for i in chunk], *[Job.key_for(i) + ":results" for i in chunk])
            pipe.zrem(queue.failed_job_registry.key, *chunk)
            pipe.zrem(queue.canceled_job_registry.key, *chunk)
        pipe.execute()
