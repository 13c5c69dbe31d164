"""A job's progress events survive its record being marked ``queued`` while the attempt runs.

That happens when a lost attempt's execution is cleaned up twice (RQ's own maintenance re-runs
the job, then the reaper re-queues the record of the re-run already going): the attempt must
keep writing its events, or a client's ``/events`` stream has a gap (seen with a worker killed
under compose: events 1..243, then 968..988)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from svc_helpers import in_process_paper_job

from service import store, tasks


def test_every_progress_event_is_kept_when_the_record_is_requeued_mid_run(redis_url: str,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    conn, rec = in_process_paper_job(redis_url, monkeypatch, 60)
    monkeypatch.setattr(tasks, "FLUSH_S", 0.0)  # every iteration's event in a write of its own

    import planner_core.simulation.loop as loop

    real_run = loop.run

    def run(scenario: Any, *, callback: Any = None, **kw: Any) -> Any:
        def marked(p: Any) -> None:
            if p.iteration == 10:  # the reaper's mutation, as it lands on a re-run in progress
                def requeued(r: Any) -> Any:
                    r.status, r.worker = "queued", None
                    return r
                store.update_sync(conn, rec.id, requeued)
            callback(p)
        return real_run(scenario, callback=marked, **kw)

    monkeypatch.setattr(loop, "run", run)
    assert tasks.run_job(rec.id) == "succeeded"
    events = [json.loads(e) for e in conn.lrange(store.k_events(rec.id), 0, -1)]
    done = store.get_sync(conn, rec.id)
    assert done is not None and done.status == "succeeded"
    assert [e["iteration"] for e in events] == list(range(1, done.progress.iteration + 1))
    assert done.progress.iteration > 10
