"""What a worker runs for a sweep (in RQ's work-horse): ``run_batch(sweep_id, n)`` and
``compute_result(sweep_id, index)``.

A batch reads its run range and only the scenario documents it needs, skips every run whose
row exists (a re-run after a killed attempt), and runs the rest one after the other with
:func:`planner_core.run`. Rows are written in groups, one Lua call per group at most every
``FLUSH_S`` and at the end (a kill loses at most the runs since the last write, which the next
attempt runs again: the chase is deterministic, so their rows are the same). A run that raises
gets a failed row (not retried: it would fail the same way); a run that loses Redis (for longer
than the connection's retries) ends the attempt instead, and RQ runs the batch again.

Each run has its own deadline, ``PATHCHASE_JOB_TIMEOUT_S`` from its start, checked before every
iteration: a run past it ends ``failed`` with the limit named, and the batch goes on with the
next run. RQ's time limit of the batch is the runs' deadlines added up
(:func:`service.sweeps.store.batch_timeout`), so it never stops a batch whose runs keep theirs,
and a batch is never retried for a run that timed out.

The cancel flag is read at most every ``CANCEL_POLL_S``, between runs and during them (through
``should_stop``). When the batch ends, it leaves the sweep's window and the next batches are
queued (:func:`service.sweeps.store.batch_ended`).

A full result (``compute_result``) is a run computed again, on a worker like any job, for
``GET /v1/sweeps/{id}/runs/{index}/result``: it is kept for the retention time under
``sweep:{id}:result:{index}``, and abandoned (at its start, or mid-run) once no client waits for
it any more (the waiters' key expired).

A retried attempt (the last one's process died) writes each row as its run ends and marks the
run in flight (``sweep:{id}:inflight``): when the process dies again, the next attempt gives that
run a failed row and runs the others, so one run that ends its process (a planner calling
``os._exit``, a crash in native code) costs no other run its result.

Fault injection (``PATHCHASE_FAULT_INJECTION=1``, tests only): a run whose scenario is named
``__slow__`` sleeps 20 ms after every iteration, as a job does (:mod:`service.tasks`); one
named ``__crash__`` kills its work-horse.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import time
from typing import Any

import redis

from service.models import utcnow
from service.settings import Settings, get_settings
from service.sweeps import store as sq

log = logging.getLogger("pathchase.task")

CANCEL_POLL_S = 0.05
FLUSH_S = 0.25
#: The failed row's error of a run whose process died on two attempts of its batch.
DIED = ("the process running it died, twice (the run ends its process: os._exit, a signal, or a crash in "
        "native code, as a planner may); the other runs of its batch ran on")
#: How often a result computation checks that someone still waits for it.
WANT_POLL_S = 0.5


def _timeout_message(settings: Settings, iteration: int) -> str:
    return (f"the run ran longer than PATHCHASE_JOB_TIMEOUT_S ({settings.job_timeout_s} s) and was stopped after "
            f"{iteration} iterations; raise that setting for longer chases")


def run_batch(sweep_id: str, batch: int) -> str:
    """The RQ task. Returns a one-line summary (RQ keeps nothing: the rows are the product)."""
    from rq import get_current_job

    rq_job = get_current_job()
    conn = rq_job.connection if rq_job is not None else None
    if conn is None:  # pragma: no cover - only outside a worker
        raise RuntimeError("run_batch runs inside an RQ worker")
    settings = get_settings()
    # an exception goes to RQ, which retries the batch (or fails it for good: then
    # service.sweeps.store.reconcile_batch ends it): only a batch that returned has ended
    summary = _run_batch(conn, settings, sweep_id, batch)
    if summary != "deleted":
        from service.queue import make_queue

        sq.batch_ended(conn, make_queue(conn, settings), settings, sweep_id, batch)
    return summary


def _run_batch(conn: Any, settings: Settings, sweep_id: str, batch: int) -> str:
    extra = {"job_id": sweep_id}
    if not conn.exists(sq.k_sweep(sweep_id)):
        return "deleted"
    if conn.exists(sq.k_cancel(sweep_id)):
        return "cancelled"
    span = conn.hget(sq.k_batches(sweep_id), str(batch))
    if span is None:
        return "deleted"
    start, end = (int(x) for x in span.decode().split(","))
    indices = list(range(start, end))
    have = conn.hmget(sq.k_rows(sweep_id), [str(i) for i in indices])
    todo = [i for i, h in zip(indices, have) if h is None]
    sq.if_exists(conn, sweep_id, "HSETNX", sq.k_sweep(sweep_id), "started_at", utcnow().isoformat())
    sq.if_exists(conn, sweep_id, "HINCRBY", sq.k_attempts(sweep_id), str(batch), 1)
    attempt, died = conn.hget(sq.k_attempts(sweep_id), str(batch)), conn.hget(sq.k_inflight(sweep_id), str(batch))
    # a retried attempt: the last one's process died (a kill, or a run that ends the process: a
    # planner calling os._exit, a crash in native code); each row is written as its run ends and
    # the run in flight is marked, so that a run that kills the process again is the one to fail
    careful = int(attempt or 0) > 1
    if not todo:
        sq.mark_finished_if_complete(conn, sweep_id)
        return "nothing left"

    from rq.timeouts import JobTimeoutException

    from planner_core.errors import Cancelled
    from planner_core.simulation.loop import run
    from planner_core.suites.scoring import GeodesicCache
    from service.sweeps.rows import failed_row, run_row

    plan = sq.load_plan(conn, sweep_id, bases=[])
    if plan is None:
        return "deleted"
    if died is not None and int(died) in todo:
        gone = int(died)
        sq.write_rows(conn, sweep_id, [(gone, failed_row(plan, gone, DIED), True)])
        log.warning("sweep run %d killed its work-horse on two attempts: marked failed", gone, extra=extra)
        todo.remove(gone)
        if not todo:
            sq.mark_finished_if_complete(conn, sweep_id)
            return "nothing left"
    sq.fill_bases(conn, sweep_id, plan, [plan.decode(i)[0] for i in todo])
    slow = settings.fault_injection
    cache = GeodesicCache()
    state: dict[str, Any] = {"polled": time.monotonic(), "cancelled": False, "flushed": time.monotonic()}
    pending: list[tuple[int, dict[str, Any], bool]] = []
    counts = {"written": 0, "failed": 0}

    def cancelled() -> bool:
        now = time.monotonic()
        if now - state["polled"] >= CANCEL_POLL_S:
            state["polled"] = now
            state["cancelled"] = bool(conn.exists(sq.k_cancel(sweep_id)))
        return bool(state["cancelled"])

    def flush() -> None:
        if pending:
            counts["written"] += sq.write_rows(conn, sweep_id, pending)
            counts["failed"] += sum(1 for _, _, bad in pending if bad)
            pending.clear()
        state["flushed"] = time.monotonic()

    try:
        for k, index in enumerate(todo):
            if cancelled():
                log.info("sweep batch %d cancelled after %d runs", batch, k, extra=extra)
                return "cancelled"
            doc = plan.document(index)
            iteration = {"n": 0}
            if careful:
                sq.if_exists(conn, sweep_id, "HSET", sq.k_inflight(sweep_id), str(batch), str(index))
            if settings.fault_injection and doc.get("name") == "__crash__":
                log.warning("fault injection: killing this work-horse", extra=extra)
                os.kill(os.getpid(), signal.SIGKILL)

            def callback(p: Any, _slow: bool = slow and doc.get("name") == "__slow__", _it: dict[str, int] = iteration) -> None:
                _it["n"] = p.iteration
                if _slow:
                    time.sleep(0.02)

            deadline = time.monotonic() + settings.job_timeout_s
            timed_out = {"v": False}

            def should_stop(_deadline: float = deadline, _t: dict[str, bool] = timed_out) -> bool:
                if time.monotonic() > _deadline:
                    _t["v"] = True
                    return True
                return cancelled()

            try:
                result = run(doc, callback=callback, should_stop=should_stop,
                             interrupts=(JobTimeoutException,)).model_dump(mode="json")
                pending.append((index, run_row(plan, index, result, cache=cache), False))
            except Cancelled:
                if not timed_out["v"]:
                    return "cancelled"
                log.warning("sweep run %d stopped at its deadline (%d s)", index, settings.job_timeout_s, extra=extra)
                pending.append((index, failed_row(plan, index, _timeout_message(settings, iteration["n"])), True))
            except JobTimeoutException:
                # RQ's backstop (a run that stopped polling its deadline): this run and the rest fail
                message = _timeout_message(settings, iteration["n"])
                pending.extend((i, failed_row(plan, i, message if i == index else f"not run: run {index} of its batch "
                                                     f"ran past RQ's time limit of the batch"), True)
                               for i in todo[k:])
                return "stopped by RQ's time limit"
            except (redis.ConnectionError, redis.TimeoutError):
                raise  # Redis away for longer than the retries: RQ runs the batch again, as it would a job
            except Exception as exc:  # a bug in a planner: this run fails, the batch goes on
                message = " ".join(f"{type(exc).__name__}: {exc}".split())
                log.exception("sweep run %d failed: %s", index, message, extra=extra)
                pending.append((index, failed_row(plan, index, message), True))
            if careful or time.monotonic() - state["flushed"] >= FLUSH_S:
                flush()
        if careful:
            conn.hdel(sq.k_inflight(sweep_id), str(batch))  # the attempt ran to its end
    finally:
        flush()
        sq.mark_finished_if_complete(conn, sweep_id)
    return (f"batch {batch}: {counts['written']} runs written ({counts['failed']} failed), "
            f"{len(indices) - len(todo)} already there")


def compute_result(sweep_id: str, index: int, keep_s: int = 0) -> str:
    """The RQ task of a run's full result (see the module doc), kept ``keep_s`` seconds (0: until
    the sweep is deleted). The API that queues it says how long: it runs the retention."""
    from rq import get_current_job

    rq_job = get_current_job()
    conn = rq_job.connection if rq_job is not None else None
    if conn is None:  # pragma: no cover - only outside a worker
        raise RuntimeError("compute_result runs inside an RQ worker")
    settings = get_settings()
    if conn.exists(sq.k_result(sweep_id, index)):
        return "cached"
    if not conn.exists(sq.k_want(sweep_id, index)):
        return "abandoned"  # every client gave up before a worker took it

    from rq.timeouts import JobTimeoutException

    from planner_core.errors import Cancelled
    from planner_core.simulation.loop import run

    plan = sq.load_plan(conn, sweep_id, bases=[])
    if plan is None:
        return "deleted"
    sq.fill_bases(conn, sweep_id, plan, [plan.decode(index)[0]])
    deadline = time.monotonic() + settings.job_timeout_s
    state: dict[str, Any] = {"polled": time.monotonic(), "gone": False}

    def should_stop() -> bool:
        now = time.monotonic()
        if now > deadline:
            return True
        if now - state["polled"] >= WANT_POLL_S:
            state["polled"] = now
            state["gone"] = not conn.exists(sq.k_want(sweep_id, index))
        return bool(state["gone"])

    try:
        result = run(plan.document(index), should_stop=should_stop, interrupts=(JobTimeoutException,))
        text = json.dumps(result.model_dump(mode="json"), allow_nan=False)
    except Cancelled:
        if state["gone"]:
            log.info("result of run %d abandoned: no client waits for it", index, extra={"job_id": sweep_id})
            return "abandoned"
        sq.if_exists(conn, sweep_id, "SET", sq.k_result_error(sweep_id, index),
                     f"computing the result ran longer than PATHCHASE_JOB_TIMEOUT_S ({settings.job_timeout_s} s)", "EX", 10)
        return "timed out"
    except Exception as exc:
        sq.if_exists(conn, sweep_id, "SET", sq.k_result_error(sweep_id, index),
                     " ".join(f"{type(exc).__name__}: {exc}".split()), "EX", 10)
        raise
    if not sq.if_exists(conn, sweep_id, "SET", sq.k_result(sweep_id, index), text, *(("EX", keep_s) if keep_s > 0 else ())):
        return "deleted"
    return "computed"
