"""What a worker runs for one batch of a sweep (in RQ's work-horse): ``run_batch(sweep_id, n)``.

The batch reads its run range and only the scenario documents it needs, skips every run whose
row exists (a re-run after a killed attempt), and runs the rest one after the other with
:func:`planner_core.run`, writing each run's row as soon as it is scored (so a kill loses at
most the run in progress, which the next attempt runs again: the chase is deterministic, so
its row is the same). A run that raises gets a failed row (not retried: it would fail the same
way). The cancel flag is read before every run and, through ``should_stop``, during it.

Fault injection (``PATHCHASE_FAULT_INJECTION=1``, tests only): a run whose scenario is named
``__slow__`` sleeps 20 ms after every iteration, as a job does (:mod:`service.tasks`).
"""

from __future__ import annotations

import logging
import time
from typing import Any

from service import sweep_queue as sq
from service.models import utcnow
from service.settings import get_settings

log = logging.getLogger("pathchase.task")

CANCEL_POLL_S = 0.05


def run_batch(sweep_id: str, batch: int) -> str:
    """The RQ task. Returns a one-line summary (RQ keeps nothing: the rows are the product)."""
    from rq import get_current_job

    rq_job = get_current_job()
    conn = rq_job.connection if rq_job is not None else None
    if conn is None:  # pragma: no cover - only outside a worker
        raise RuntimeError("run_batch runs inside an RQ worker")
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
    conn.hsetnx(sq.k_sweep(sweep_id), "started_at", utcnow().isoformat())
    if not todo:
        sq.mark_finished_if_complete(conn, sweep_id)
        return "nothing left"

    from planner_core.errors import Cancelled
    from planner_core.simulation.loop import run
    from planner_core.suites.scoring import GeodesicCache
    from service.sweeps import Plan, failed_row, run_row

    plan: Plan | None = sq.load_plan(conn, sweep_id, bases=[])
    if plan is None:
        return "deleted"
    sq.fill_bases(conn, sweep_id, plan, [plan.decode(i)[0] for i in todo])
    slow = get_settings().fault_injection
    cache = GeodesicCache()
    state = {"polled": 0.0}

    def should_stop() -> bool:
        now = time.monotonic()
        if now - state["polled"] < CANCEL_POLL_S:
            return False
        state["polled"] = now
        return bool(conn.exists(sq.k_cancel(sweep_id)))

    written = failed = 0
    for index in todo:
        if conn.exists(sq.k_cancel(sweep_id)):
            log.info("sweep batch %d cancelled after %d runs", batch, written, extra=extra)
            return "cancelled"
        doc = plan.document(index)
        callback: Any = None
        if slow and doc.get("name") == "__slow__":
            def callback(_: Any) -> None:
                time.sleep(0.02)
        try:
            result = run(doc, callback=callback, should_stop=should_stop).model_dump(mode="json")
            row, bad = run_row(plan, index, result, cache=cache), False
        except Cancelled:
            return "cancelled"
        except Exception as exc:  # a bug in a planner: this run fails, the batch goes on
            message = " ".join(f"{type(exc).__name__}: {exc}".split())
            log.exception("sweep run %d failed: %s", index, message, extra=extra)
            row, bad = failed_row(plan, index, message), True
        if sq.write_row(conn, sweep_id, index, row, failed=bad):
            written += 1
            failed += bad
    sq.mark_finished_if_complete(conn, sweep_id)
    return f"batch {batch}: {written} runs written ({failed} failed), {len(indices) - len(todo)} already there"
