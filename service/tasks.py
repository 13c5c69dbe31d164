"""What a worker runs for one job (in RQ's work-horse process): ``run_job(job_id)``.

The RQ job carries only the id. The task reads the scenario (JSON) from Redis, runs
:func:`planner_core.run`, and writes:

* progress: every iteration's event is kept (for SSE replay), written in batches, at most
  ``1 / FLUSH_S`` = 10 writes per second per job, together with the record's progress;
* the result document once, in the same transaction as the ``succeeded`` state.

A re-run after a lost attempt writes only the events past those already stored: the chase is
deterministic, so they are the same, and a client streaming ``/events`` just sees it continue.
Every write is safe to replay (:func:`service.store.event_writer`, guarded mutations): the
worker's connection retries commands through a Redis restart (:func:`service.queue.connect`).

Errors inside the run (a bug, a timeout of the attempt) end the job ``failed`` with the reason;
they are not retried (they would fail the same way). Only a dead work-horse is retried (by RQ),
and so is an attempt that lost Redis for longer than its connection retries: that error is
not the job's, so it goes to RQ as it is.

Fault injection (tests only, when ``PATHCHASE_FAULT_INJECTION=1`` is set for the workers): a
scenario named ``__crash__`` kills its work-horse with SIGKILL at every attempt, ``__crash_once__``
at the first attempt only, ``__exit__`` ends it with ``os._exit(9)`` at every attempt (as a planner
calling it would), ``__slow__`` sleeps 20 ms after every iteration and ``__hang__`` sleeps until the
attempt's time limit (``PATHCHASE_JOB_TIMEOUT_S``) stops it.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import time
from typing import Any

import redis

from service import store
from service.models import JobRecord, utcnow
from service.settings import get_settings

log = logging.getLogger("pathchase.task")

FLUSH_S = 0.1  # at most 10 progress writes per second per job
CANCEL_POLL_S = 0.05


def _event(p: Any) -> str:
    return json.dumps(
        {
            "iteration": p.iteration,
            "max_iterations": p.max_iterations,
            "target": list(p.target),
            "chaser": list(p.chaser),
            "modes": dict(p.modes),
            "offsets": p.offsets,
        },
        allow_nan=False,
    )


def run_job(job_id: str) -> str:
    """The RQ task. Returns the job's final status (RQ keeps it; the record is the truth)."""
    from rq import get_current_job

    rq_job = get_current_job()
    conn = rq_job.connection if rq_job is not None else None
    if conn is None:  # pragma: no cover - only outside a worker
        raise RuntimeError("run_job runs inside an RQ worker")
    settings = get_settings()
    extra = {"job_id": job_id}

    rec = store.get_sync(conn, job_id)
    if rec is None:
        log.warning("no record for this job (deleted?)", extra=extra)
        return "missing"
    if rec.terminal:
        return rec.status
    if conn.exists(store.k_cancel(job_id)):
        rec = store.update_sync(conn, job_id, _terminal("cancelled", "cancelled by request"))
        return rec.status if rec else "missing"

    me = f"{socket.gethostname()}:{os.getpid()}"
    # This attempt is told from an earlier one by its start time, not by host:pid alone: a
    # container restarted after a kill has the same hostname and, often, the same pids, and its
    # re-run must count as a new attempt (else the record is left as the dead attempt's, which
    # the reaper then re-queues while the re-run goes on).
    started = utcnow()

    def start(r: JobRecord) -> JobRecord | None:
        if r.terminal or (r.status == "running" and r.worker == me and r.started_at == started):
            return None  # (the second: this very start, replayed after a lost connection)
        r.status, r.started_at, r.worker = "running", started, me
        r.attempts += 1
        return r

    rec = store.update_sync(conn, job_id, start)
    if rec is None or rec.status != "running":
        return rec.status if rec else "missing"
    log.info("attempt %d of %d started", rec.attempts, rec.max_attempts, extra=extra)

    from rq.timeouts import JobTimeoutException

    from planner_core import parse_scenario
    from planner_core.errors import Cancelled
    from planner_core.simulation.loop import run

    raw = conn.get(store.k_scenario(job_id))
    fault = settings.fault_injection
    pending: list[tuple[int, str]] = []
    state = {"flushed": time.monotonic(), "polled": 0.0, "iteration": 0}
    try:
        scenario = parse_scenario(raw or b"")
        if fault and (scenario.name == "__crash__" or (scenario.name == "__crash_once__" and rec.attempts == 1)):
            log.warning("fault injection: killing this work-horse", extra=extra)
            os.kill(os.getpid(), signal.SIGKILL)
        if fault and scenario.name == "__exit__":
            log.warning("fault injection: this work-horse exits with status 9", extra=extra)
            os._exit(9)
        slow = fault and scenario.name == "__slow__"
        if fault and scenario.name == "__hang__":
            time.sleep(10 * settings.job_timeout_s)
        already = int(conn.llen(store.k_events(job_id)))  # a re-run: those need not be queued again

        def flush(iteration: int) -> None:
            events = pending[:]
            pending.clear()
            state["flushed"] = time.monotonic()

            def progress(r: JobRecord) -> JobRecord | None:
                # Not only while the record says running: a lost attempt's execution cleaned up
                # twice (RQ's maintenance and the reaper) can mark the record queued while this
                # re-run goes on, and dropping its events then would leave a gap in the stream.
                if r.terminal:
                    return None
                r.progress.iteration = iteration
                return r

            watch, prepare, extra = store.event_writer(job_id, events)
            store.update_sync(conn, job_id, progress, extra, watch=watch, prepare=prepare)

        def on_progress(p: Any) -> None:
            state["iteration"] = p.iteration
            if p.iteration > already:
                pending.append((p.iteration, _event(p)))
            if slow:
                time.sleep(0.02)
            if time.monotonic() - state["flushed"] >= FLUSH_S:
                flush(p.iteration)

        def should_stop() -> bool:
            now = time.monotonic()
            if now - state["polled"] < CANCEL_POLL_S:
                return False
            state["polled"] = now
            return bool(conn.exists(store.k_cancel(job_id)))

        # RQ's time limit is raised wherever the attempt is, often inside a planner: it is not the planner's fault
        result = run(scenario, callback=on_progress, should_stop=should_stop, interrupts=(JobTimeoutException,))
    except Cancelled:
        watch, prepare, push = store.event_writer(job_id, pending[:])
        # the record's progress is where the events pushed with it end (the end event says so)
        rec = store.update_sync(conn, job_id, _terminal("cancelled", "cancelled by request", int(state["iteration"])), push,
                                watch=watch, prepare=prepare)
        log.info("cancelled at iteration %d", state["iteration"], extra=extra)
        return rec.status if rec else "missing"
    except (redis.ConnectionError, redis.TimeoutError):
        raise  # Redis away for longer than the retries: RQ (or the reaper) re-queues the attempt
    except Exception as exc:  # a bug or the attempt's time limit: not worth a retry
        if isinstance(exc, JobTimeoutException):
            message = (f"the attempt ran longer than PATHCHASE_JOB_TIMEOUT_S ({settings.job_timeout_s} s) "
                       "and was stopped; raise that setting for longer chases")
        else:
            message = " ".join(f"{type(exc).__name__}: {exc}".split())
        log.exception("job failed: %s", message, extra=extra)
        rec = store.update_sync(conn, job_id, _terminal("failed", message))
        return rec.status if rec else "missing"

    text = json.dumps(result.model_dump(mode="json"), allow_nan=False)
    events = pending[:]

    def done(r: JobRecord) -> JobRecord | None:
        if r.terminal:
            return None
        r.status, r.finished_at, r.outcome, r.error = "succeeded", utcnow(), result.outcome, None
        r.progress.iteration = result.iterations
        return r

    watch, prepare, push = store.event_writer(job_id, events)

    def write(pipe: Any, new: JobRecord) -> None:
        push(pipe, new)
        pipe.set(store.k_result(job_id), text)

    rec = store.update_sync(conn, job_id, done, write, watch=watch, prepare=prepare)
    log.info("succeeded: %s after %d iterations in %.3f s", result.outcome, result.iterations, result.elapsed_s, extra=extra)
    return rec.status if rec else "missing"


def _terminal(status: str, message: str | None, iteration: int | None = None) -> store.Mutation:
    def mutate(r: JobRecord) -> JobRecord | None:
        if r.terminal:
            return None
        r.status, r.finished_at, r.error = status, utcnow(), message  # type: ignore[assignment]
        if iteration is not None:
            r.progress.iteration = max(r.progress.iteration, iteration)
        return r

    return mutate
