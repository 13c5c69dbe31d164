"""Sweeps in Redis and on the queue: admission against the queue limit, progress, cancel,
delete, retention, and the bookkeeping of a batch that RQ gave up on. The runs themselves run
in :mod:`service.sweeps.tasks`.

Keys (all under ``pathchase:``; ``{id}`` is the sweep's id):

================================  =========================================================
``sweeps``                        sorted set of sweep ids by creation time (listing)
``sweeps:pending``                set of sweeps with batches not yet handed to the queue
``sweeps:finished``               sorted set of finished sweeps by finish time (retention)
``sweep:{id}``                    hash: ``record`` (JSON: id, name, runs, batches, created_at,
                                  ...), ``started_at``, ``finished_at``, ``cancelled`` (a
                                  message), ``released`` (batches handed to the queue so far)
``sweep:{id}:plan``               the expanded sweep without its scenario documents (JSON)
``sweep:{id}:bases``              hash: scenario position → scenario document (JSON)
``sweep:{id}:batches``            hash: batch number → ``"start,end"`` (run indices, end excluded)
``sweep:{id}:done``               set of the batch numbers that ended (any way)
``sweep:{id}:rows``               hash: run index → run row (JSON), written once (``HSETNX``)
``sweep:{id}:failed``             hash: run index → 1 for the runs that ended without a result
``sweep:{id}:cancel``             set when a cancellation was requested
``sweep:{id}:results``            set of the run indices whose full result was asked for
``sweep:{id}:result:{i}``         run i's full result document (JSON), kept for the retention
``sweep:{id}:result-error:{i}``   why computing it failed (a few seconds: then it is retried)
``sweep:{id}:want:{i}``           set while some client waits for run i's result (short TTL)
``sweep:{id}:attempts``           hash: batch number → attempts of it started so far
``sweep:{id}:inflight``           hash: batch number → the run a retried attempt is running now
================================  =========================================================

The queue limit. A sweep's batches are queue jobs and count against ``PATHCHASE_MAX_QUEUED``
like any job, in the same atomic step that enqueues them (one Lua script: the queue's depth is
read and the batches pushed with no other command in between). A sweep is admitted batch by
batch: it keeps at most a window of batches in the queue or running (``PATHCHASE_SWEEP_WINDOW``,
by default twice the workers on the queue), and never more than the room below the limit; each
batch that ends hands the next ones to the queue (:func:`release`), and so does the API's
admission round for a sweep whose release found the queue full (:func:`release_pending`). So a
sweep never fills the queue for the jobs behind it, and a sweep of any size is accepted. A
submission when the queue is already at the limit is refused (429, ``QueueFull``: the depth and
the limit), and stores nothing.

Each batch is one RQ job, id ``sweep-{id}-{n}``, enqueued with the same retry policy as a job
(``Retry(max=max_attempts - 1)``) and a time limit of its runs' deadlines added up: each run has
its own deadline of ``PATHCHASE_JOB_TIMEOUT_S`` inside the batch, so RQ's limit is only the
backstop. A killed work-horse's batch is re-run by RQ and skips the runs whose rows exist. Rows
are keyed by run index and written with ``HSETNX`` (a Lua script that also marks a failed run in
the same step), so a re-run can neither duplicate nor lose a run, and progress is ``HLEN`` of
the two hashes: no shared record to contend for.

Status: ``cancelled`` once cancelled; else, when every run has a row, ``succeeded`` (or
``failed`` when some run ended without a result); else ``running`` once a batch started, else
``queued``.

Retention: a sweep that finished (or was cancelled) more than ``PATHCHASE_RETENTION_S`` ago is
deleted with every key above and its RQ jobs (:func:`expire`).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterable
from datetime import datetime
from typing import Any

import redis
from rq import Queue, Retry
from rq.job import Job, JobStatus
from rq.results import Result
from rq.serializers import JSONSerializer

from service import store
from service.models import utcnow
from service.rq_failures import failure_reason
from service.settings import Settings
from service.sweeps.models import SweepProgress, SweepRecord
from service.sweeps.plan import Plan

log = logging.getLogger("pathchase.sweeps")

TASK = "service.sweeps.tasks.run_batch"
BATCH_PREFIX = "sweep-"
RESULT_PREFIX = "sweepresult-"
RESULT_TASK = "service.sweeps.tasks.compute_result"
K_SWEEPS = store.PREFIX + "sweeps"
K_PENDING = store.PREFIX + "sweeps:pending"
K_FINISHED = store.PREFIX + "sweeps:finished"
#: RQ's limit of a batch beyond its runs' deadlines added up (scoring, row writes).
BATCH_GRACE_S = 30
# The workers' queue registration (RQ's key, as service.queue names it): a window's default.
_QUEUE_WORKERS_KEY = "rq:workers:pathchase"


def k_sweep(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}"


def k_plan(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:plan"


def k_bases(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:bases"


def k_batches(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:batches"


def k_done(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:done"


def k_rows(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:rows"


def k_failed(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:failed"


def k_cancel(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:cancel"


def k_results(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:results"


def k_result(sid: str, index: int) -> str:
    return f"{store.PREFIX}sweep:{sid}:result:{index}"


def k_result_error(sid: str, index: int) -> str:
    return f"{store.PREFIX}sweep:{sid}:result-error:{index}"


def k_want(sid: str, index: int) -> str:
    return f"{store.PREFIX}sweep:{sid}:want:{index}"


def k_attempts(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:attempts"


def k_inflight(sid: str) -> str:
    return f"{store.PREFIX}sweep:{sid}:inflight"


def sweep_keys(sid: str) -> list[str]:
    return [k_sweep(sid), k_plan(sid), k_bases(sid), k_batches(sid), k_done(sid), k_rows(sid), k_failed(sid),
            k_cancel(sid), k_results(sid), k_attempts(sid), k_inflight(sid)]


def batch_id(sid: str, n: int) -> str:
    return f"{BATCH_PREFIX}{sid}-{n}"


def result_job_id(sid: str, index: int) -> str:
    """The RQ job that computes run ``index``'s full result (not ``sweep-``: a cancel that drops
    the sweep's queued batches leaves it be)."""
    return f"{RESULT_PREFIX}{sid}-{index}"


def parse_batch_id(job_id: str) -> tuple[str, int] | None:
    if not job_id.startswith(BATCH_PREFIX):
        return None
    sid, _, n = job_id[len(BATCH_PREFIX):].rpartition("-")
    return (sid, int(n)) if sid and n.isdigit() else None


# A row is written once: HSETNX, and a failed run is marked in the same atomic step; nothing is
# written for a deleted sweep (a cancelled batch may still finish its current run).
_WRITE_ROWS = """
if redis.call('EXISTS', KEYS[3]) == 0 then return 0 end
local written = 0
for i = 1, #ARGV, 3 do
  if redis.call('HSETNX', KEYS[1], ARGV[i], ARGV[i + 1]) == 1 then
    if ARGV[i + 2] == '1' then redis.call('HSET', KEYS[2], ARGV[i], '1') end
    written = written + 1
  end
end
return written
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

# Admission: hand batches to the queue within the limit, in one atomic step with the depth read.
# KEYS: the queue list, the sweep hash, its done set, the pending set.
# ARGV: limit (-1: none), window, released before (-1: a new sweep, whose commands come first),
#       the sweep's batch count, its id, then the new sweep's commands (a count, then each as its
#       argument count and arguments), then the batches' groups (a count, then each group as its
#       command count and commands).
# Returns {admitted, depth}; admitted -1: the queue is full, -2: the sweep exists already /
# is gone or cancelled, -3: another release came first (read again).
_ADMIT = """
local depth = redis.call('LLEN', KEYS[1])
local limit = tonumber(ARGV[1])
local room = 1e18
if limit >= 0 then room = limit - depth end
local before = tonumber(ARGV[3])
if before < 0 then
  if room <= 0 then return {-1, depth} end
  if redis.call('EXISTS', KEYS[2]) == 1 then return {-2, depth} end
  before = 0
else
  if redis.call('EXISTS', KEYS[2]) == 0 or redis.call('HEXISTS', KEYS[2], 'cancelled') == 1 then return {-2, depth} end
  if tonumber(redis.call('HGET', KEYS[2], 'released') or '0') ~= before then return {-3, depth} end
end
local i = 7
local function run_commands(n, execute)
  for _ = 1, n do
    local argc = tonumber(ARGV[i])
    if execute then redis.call(unpack(ARGV, i + 1, i + argc)) end
    i = i + argc + 1
  end
end
run_commands(tonumber(ARGV[6]), tonumber(ARGV[3]) < 0)
local groups = tonumber(ARGV[i])
i = i + 1
local inflight = before - redis.call('SCARD', KEYS[3])
local allowed = math.min(groups, room, tonumber(ARGV[2]) - inflight)
if allowed < 0 then allowed = 0 end
for _ = 1, allowed do
  local n = tonumber(ARGV[i])
  i = i + 1
  run_commands(n, true)
end
local released = before + allowed
redis.call('HSET', KEYS[2], 'released', released)
if released < tonumber(ARGV[4]) then redis.call('SADD', KEYS[4], ARGV[5]) else redis.call('SREM', KEYS[4], ARGV[5]) end
return {allowed, depth}
"""


# A write that must not re-create the hash of a deleted sweep (a batch or a result computation
# may end after its sweep was deleted): run only while KEYS[1] exists.
_IF_EXISTS = """
if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end
redis.call(unpack(ARGV))
return 1
"""


def if_exists(conn: Any, sid: str, *command: Any) -> bool:
    """Run ``command`` (a Redis command and its arguments) only while the sweep exists."""
    return bool(conn.eval(_IF_EXISTS, 1, k_sweep(sid), *command))


def write_rows(conn: Any, sid: str, rows: Iterable[tuple[int, dict[str, Any], bool]]) -> int:
    """Store these runs' rows (``(index, row, failed)``) unless they exist, in one round trip;
    returns how many this call wrote."""
    argv: list[str] = []
    for index, row, failed in rows:
        argv += [str(index), json.dumps(row, allow_nan=False, separators=(",", ":")), "1" if failed else "0"]
    if not argv:
        return 0
    return int(conn.eval(_WRITE_ROWS, 3, k_rows(sid), k_failed(sid), k_sweep(sid), *argv))


def write_row(conn: Any, sid: str, index: int, row: dict[str, Any], failed: bool = False) -> bool:
    """Store run ``index``'s row unless it exists; True when this call wrote it."""
    return write_rows(conn, sid, [(index, row, failed)]) == 1


# ============================================================================ admission


class QueueFull(Exception):
    """The queue holds ``limit`` jobs or more: the sweep was not stored (429)."""

    def __init__(self, depth: int, limit: int) -> None:
        super().__init__(f"queue full ({depth} jobs waiting, limit {limit}); a sweep needs room for at least one "
                         "of its batches; retry later")
        self.depth, self.limit = depth, limit


def window(conn: Any, settings: Settings) -> int:
    """Batches of one sweep in the queue or running at once (see the module doc)."""
    if settings.sweep_window > 0:
        return settings.sweep_window
    return max(2, 2 * int(conn.scard(_QUEUE_WORKERS_KEY) or 0))


def batch_timeout(settings: Settings, runs: int) -> int:
    """RQ's time limit of a batch of ``runs`` runs: their deadlines added up, and some grace."""
    return settings.job_timeout_s * max(1, runs) + BATCH_GRACE_S


def _enqueue_groups(conn: Any, queue: Queue, settings: Settings, sid: str,
                    spans: list[tuple[int, tuple[int, int]]]) -> list[list[tuple[Any, ...]]]:
    """RQ's enqueue commands of these batches (``(n, (start, end))``), one group per batch."""
    retries = settings.max_attempts - 1
    groups: list[list[tuple[Any, ...]]] = []
    with conn.pipeline(transaction=True) as pipe:
        pipe.multi()
        for n, (a, b) in spans:
            before = len(pipe.command_stack)
            queue.enqueue_call(
                TASK, args=(sid, n), job_id=batch_id(sid, n), timeout=batch_timeout(settings, b - a),
                result_ttl=0,  # the batch's product is its rows; RQ need not keep the job
                failure_ttl=-1, retry=Retry(max=retries) if retries > 0 else None,
                description=f"pathchase sweep {sid} batch {n}", pipeline=pipe,
            )
            groups.append([args for args, _options in pipe.command_stack[before:]])
        pipe.reset()
    return groups


def _admit(conn: Any, queue: Queue, settings: Settings, sid: str, before: int, total_batches: int,
           fixed: list[tuple[Any, ...]], groups: list[list[tuple[Any, ...]]], win: int) -> tuple[int, int]:
    encoder = conn.get_encoder()
    argv: list[Any] = [settings.max_queued, win, before, total_batches, sid, len(fixed)]
    for args in fixed:
        argv.append(len(args))
        argv.extend(encoder.encode(a) for a in args)
    argv.append(len(groups))
    for group in groups:
        argv.append(len(group))
        for args in group:
            argv.append(len(args))
            argv.extend(encoder.encode(a) for a in args)
    # EVALSHA, falling back to EVAL after a Redis restart emptied the script cache
    admitted, depth = conn.register_script(_ADMIT)(keys=[queue.key, k_sweep(sid), k_done(sid), K_PENDING], args=argv)
    return int(admitted), int(depth)


def submit(conn: redis.Redis, queue: Queue, settings: Settings, sid: str, plan: Plan,
           batches: list[tuple[int, int]]) -> SweepRecord:
    """Store the plan and queue its first batches (up to the window and the room below the
    limit): one atomic step. Raises :class:`QueueFull` (nothing stored) when the queue is full."""
    now = utcnow()
    rec = SweepRecord(id=sid, name=plan.name, status="queued", runs=plan.total, batches=len(batches),
                      progress=SweepProgress(done=0, failed=0, total=plan.total), created_at=now,
                      group_keys=list(plan.group(0)))
    meta = plan.to_json()
    meta["bases"] = None  # in their own hash: a batch reads only the documents it runs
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
        fixed = [args for args, _options in pipe.command_stack]
        pipe.reset()
    win = window(conn, settings)
    groups = _enqueue_groups(conn, queue, settings, sid, list(enumerate(batches[:win])))
    admitted, depth = _admit(conn, queue, settings, sid, -1, len(batches), fixed, groups, win)
    if admitted == -1:
        raise QueueFull(depth, settings.max_queued)
    if admitted < 0:  # pragma: no cover - a fresh uuid4 exists already
        raise RuntimeError(f"sweep {sid} exists already")
    rec.batches_released = admitted
    return rec


def release(conn: Any, queue: Queue, settings: Settings, sid: str) -> int:
    """Hand the sweep's next batches to the queue, within its window and the limit. Returns how
    many were queued (0: none waiting, the window is full, or the queue is)."""
    for _ in range(20):  # another release of the same sweep came first: read again
        with conn.pipeline(transaction=False) as pipe:
            pipe.hget(k_sweep(sid), "released")
            pipe.hlen(k_batches(sid))
            pipe.scard(k_done(sid))
            pipe.hexists(k_sweep(sid), "cancelled")
            raw_released, total, done, cancelled = pipe.execute()
        if raw_released is None or cancelled:
            conn.srem(K_PENDING, sid)
            return 0
        before, total = int(raw_released), int(total)
        win = window(conn, settings)
        want = min(total - before, win - (before - int(done)))
        if total - before <= 0:
            conn.srem(K_PENDING, sid)
            return 0
        if want <= 0:
            return 0
        numbers = list(range(before, before + want))
        spans = [(n, _span(raw)) for n, raw in zip(numbers, conn.hmget(k_batches(sid), [str(n) for n in numbers]))]
        groups = _enqueue_groups(conn, queue, settings, sid, spans)
        admitted, _depth = _admit(conn, queue, settings, sid, before, total, [], groups, win)
        if admitted != -3:
            return max(0, admitted)
    return 0


def _span(raw: bytes | str) -> tuple[int, int]:
    text = raw.decode() if isinstance(raw, bytes) else raw
    a, b = (int(x) for x in text.split(","))
    return a, b


def batch_ended(conn: Any, queue: Queue, settings: Settings, sid: str, n: int) -> int:
    """Batch ``n`` ended (its runs all have rows, or it stopped for good): count it out of the
    sweep's window and queue the next batches. Returns how many were queued."""
    if not if_exists(conn, sid, "SADD", k_done(sid), str(n)):
        return 0
    return release(conn, queue, settings, sid)


def release_pending(conn: Any, queue: Queue, settings: Settings) -> int:
    """The admission round (the API, every second): a sweep whose last release found the queue
    full gets its next batches when there is room again."""
    queued = 0
    for raw in conn.smembers(K_PENDING):
        queued += release(conn, queue, settings, raw.decode() if isinstance(raw, bytes) else raw)
    return queued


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
    started, finished, cancelled, released = (_text(h.get(k) or h.get(k.encode()))
                                              for k in ("started_at", "finished_at", "cancelled", "released"))
    rec.started_at = datetime.fromisoformat(started) if started else None
    rec.finished_at = datetime.fromisoformat(finished) if finished else None
    # a sweep stored before admission by batches had every batch queued at once
    rec.batches_released = int(released) if released is not None else rec.batches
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


def _finished(pipe: Any, sid: str) -> None:
    """Queue the commands that set ``finished_at`` (once) and start the retention clock."""
    now = utcnow()
    pipe.hsetnx(k_sweep(sid), "finished_at", now.isoformat())
    pipe.zadd(K_FINISHED, {sid: now.timestamp()}, nx=True)


def mark_finished_if_complete(conn: Any, sid: str) -> bool:
    """Set ``finished_at`` (once) when every run has a row."""
    raw = conn.hget(k_sweep(sid), "record")
    if raw is None:
        return False
    total = SweepRecord.model_validate_json(raw).runs
    if int(conn.hlen(k_rows(sid))) >= total and conn.exists(k_sweep(sid)):
        with conn.pipeline(transaction=True) as pipe:
            _finished(pipe, sid)
            pipe.execute()
        return True
    return False


def reconcile_batch(conn: redis.Redis, job_id: str, reason: str | None = None, queue: Queue | None = None,
                    settings: Settings | None = None) -> None:
    """After RQ handled a failed attempt of a batch: when it will not be retried (FAILED), the
    runs it did not finish get failed rows, so the sweep still ends, and the batch leaves the
    sweep's window."""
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
    a, b = _span(span)
    indices = list(range(a, b))
    have = conn.hmget(k_rows(sid), [str(i) for i in indices])
    missing = [i for i, h in zip(indices, have) if h is None]
    if missing:
        why = failure_reason(job, reason)
        why = " ".join(str(why).split()).strip().rstrip(";")
        plan = load_plan(conn, sid, bases=[])
        if plan is None:
            return
        from service.sweeps.rows import failed_row

        write_rows(conn, sid, [(i, failed_row(plan, i, f"batch {n} failed after its last attempt: {why}"), True)
                               for i in missing])
        log.warning("sweep batch %d failed for good; %d runs marked failed", n, len(missing), extra={"job_id": sid})
        mark_finished_if_complete(conn, sid)
    if queue is not None and settings is not None:
        batch_ended(conn, queue, settings, sid, n)


# ============================================================================ cancel, delete, retention


def cancel(conn: redis.Redis, queue: Queue, sid: str) -> SweepRecord | None:
    """Stop the sweep: the flag stops running batches at their next run (and a running chase at
    its next iteration); queued batches are taken off the queue at once, and no more are
    queued."""
    rec = get_sync(conn, sid)
    if rec is None or rec.status in ("succeeded", "failed", "cancelled"):
        return rec
    with conn.pipeline(transaction=True) as pipe:
        pipe.set(k_cancel(sid), b"1")
        pipe.hsetnx(k_sweep(sid), "cancelled", "cancelled by request")
        _finished(pipe, sid)
        pipe.srem(K_PENDING, sid)
        pipe.execute()
    dropped = conn.eval(_DROP_QUEUED, 1, queue.key, f"{BATCH_PREFIX}{sid}-")
    log.info("sweep cancelled; %s queued batches dropped", dropped, extra={"job_id": sid})
    return get_sync(conn, sid)


def _rq_ids(conn: Any, sid: str) -> list[str]:
    """The ids of every RQ job this sweep may have: its batches and its result computations."""
    n = int(conn.hlen(k_batches(sid)))
    results = [int(i) for i in conn.smembers(k_results(sid))]
    return [batch_id(sid, i) for i in range(n)] + [result_job_id(sid, i) for i in results]


def delete(conn: redis.Redis, queue: Queue, sid: str) -> None:
    """Remove the sweep: every key of the module doc's table, its RQ jobs and their registry
    entries (one transaction)."""
    results = [int(i) for i in conn.smembers(k_results(sid))]
    ids = _rq_ids(conn, sid)
    with conn.pipeline(transaction=True) as pipe:
        pipe.delete(*sweep_keys(sid))
        for start in range(0, len(results), 1000):
            chunk = results[start:start + 1000]
            pipe.delete(*[k_result(sid, i) for i in chunk], *[k_result_error(sid, i) for i in chunk],
                        *[k_want(sid, i) for i in chunk])
        pipe.zrem(K_SWEEPS, sid)
        pipe.zrem(K_FINISHED, sid)
        pipe.srem(K_PENDING, sid)
        for start in range(0, len(ids), 1000):
            jobs = ids[start:start + 1000]
            # RQ's job hash, its results stream and its executions (RQ's own key names)
            pipe.delete(*[Job.key_for(i) for i in jobs], *[Result.get_key(i) for i in jobs],
                        *[f"rq:executions:{i}" for i in jobs])
            for registry in (queue.failed_job_registry, queue.canceled_job_registry, queue.finished_job_registry):
                pipe.zrem(registry.key, *jobs)
        pipe.execute()


def _running(conn: Any, sid: str) -> bool:
    """Whether a work-horse may still be on one of the sweep's RQ jobs (then RQ's own
    bookkeeping of it is not done: deleting now would let it re-create keys)."""
    ids = _rq_ids(conn, sid)
    for start in range(0, len(ids), 1000):
        with conn.pipeline(transaction=False) as pipe:
            for i in ids[start:start + 1000]:
                pipe.hget(Job.key_for(i), "status")
            if any(s == b"started" for s in pipe.execute()):
                return True
    return False


def expire(conn: Any, queue: Queue, settings: Settings, *, now: float | None = None, batch: int = 100) -> int:
    """Delete every sweep that finished more than ``retention_s`` ago (nothing when it is 0).
    Returns how many were deleted."""
    if settings.retention_s <= 0:
        return 0
    cutoff = (time.time() if now is None else now) - settings.retention_s
    removed = 0
    for raw in conn.zrangebyscore(K_FINISHED, "-inf", cutoff, start=0, num=batch):
        sid = raw.decode()
        if _running(conn, sid):
            continue
        delete(conn, queue, sid)
        removed += 1
    return removed


def index_for_retention(conn: Any) -> int:
    """Sweeps that finished before their finish time was indexed get it now (their
    ``finished_at``), so that retention sees them. Returns how many were indexed."""
    indexed = 0
    total = int(conn.zcard(K_SWEEPS))
    for start in range(0, total, 500):
        ids = [i.decode() for i in conn.zrange(K_SWEEPS, start, start + 499)]
        with conn.pipeline(transaction=False) as pipe:
            for sid in ids:
                pipe.hgetall(k_sweep(sid))
                pipe.hlen(k_rows(sid))
                pipe.hlen(k_failed(sid))
                pipe.zscore(K_FINISHED, sid)
            answers = pipe.execute()
        for j, sid in enumerate(ids):
            h, rows, failed, score = answers[4 * j:4 * j + 4]
            if score is not None or not h:
                continue
            rec = record_from(h, (int(rows), int(failed)))
            if rec is None or rec.status not in ("succeeded", "failed", "cancelled"):
                continue
            when = (rec.finished_at or utcnow()).timestamp()
            conn.zadd(K_FINISHED, {sid: when}, nx=True)
            conn.hsetnx(k_sweep(sid), "finished_at", datetime.fromtimestamp(when, tz=utcnow().tzinfo).isoformat())
            indexed += 1
    return indexed
