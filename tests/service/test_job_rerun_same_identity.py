"""A re-run on a process with the same host:pid as the dead attempt is a new attempt.

A worker container killed and started again keeps its hostname and often its pids, so the
re-run of the job it was running comes from the same ``host:pid`` as the dead attempt. It must
still count as a new attempt and mark the record running with its own start time; taking it
for the dead attempt's start replayed left the record as it was, and the reaper then
re-queued it while the re-run was going on (seen under compose with a worker killed)."""

from __future__ import annotations

import os
import socket
from datetime import datetime, timedelta

import pytest
from svc_helpers import in_process_paper_job

from service import store, tasks
from service.models import utcnow


def test_a_rerun_from_the_same_host_and_pid_counts_as_a_new_attempt(redis_url: str,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    conn, rec = in_process_paper_job(redis_url, monkeypatch, 20)
    dead_start = utcnow() - timedelta(seconds=30)

    def dead_attempt(r):  # the killed attempt, from the host:pid this process has
        r.status, r.worker, r.attempts, r.started_at = "running", f"{socket.gethostname()}:{os.getpid()}", 1, dead_start
        return r

    store.update_sync(conn, rec.id, dead_attempt)

    import planner_core.simulation.loop as loop

    real_run = loop.run
    seen: list[tuple[str, int, datetime | None]] = []

    def run(scenario, *, callback=None, **kw):
        def look(p):
            if p.iteration == 5:
                r = store.get_sync(conn, rec.id)
                assert r is not None
                seen.append((r.status, r.attempts, r.started_at))
            if callback is not None:
                callback(p)
        return real_run(scenario, callback=look, **kw)

    monkeypatch.setattr(loop, "run", run)
    assert tasks.run_job(rec.id) == "succeeded"
    ((status, attempts, started),) = seen
    assert status == "running" and attempts == 2
    assert started is not None and started > dead_start
    done = store.get_sync(conn, rec.id)
    assert done is not None and done.status == "succeeded" and done.attempts == 2
