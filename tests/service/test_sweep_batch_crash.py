"""A sweep run that ends its worker's process (a planner calling ``os._exit``, a crash in native
code) fails alone: the batch's retried attempt writes each row as its run ends and marks the run
in flight, so the attempt after it gives that run a failed row and runs the others of the batch
(docs/sweeps.md). Here the batch runs in this process, and the death is an exception no handler
of the batch catches."""

from __future__ import annotations

import json
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient
from svc_helpers import TINY

import planner_core.simulation.loop as loop
from service import create_app
from service.settings import Settings
from service.sweeps import store as sq
from service.sweeps.tasks import _run_batch


class _ProcessDied(BaseException):
    """Stands for the end of the work-horse: nothing in the batch handles it."""


def test_a_run_that_kills_its_process_fails_alone_and_its_batch_runs_on(redis_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    settings = Settings(queue_url=redis_url)
    doc = json.loads(json.dumps(dict(TINY, max_iterations=40)))
    with TestClient(create_app(settings)) as c:  # no worker: the batch is run here
        sweep = c.post("/v1/sweeps", json={"scenarios": [doc], "seeds": [1, 2, 3]}).json()
    sid = sweep["id"]
    conn = redis.Redis.from_url(redis_url)
    assert conn.hgetall(sq.k_batches(sid)) == {b"0": b"0,3"}  # one batch of the three runs
    real = loop.run
    started: list[int] = []

    def run(scenario: Any, **kw: Any) -> Any:
        started.append(int(scenario["seed"]))
        if scenario["seed"] == 2:
            raise _ProcessDied
        return real(scenario, **kw)

    monkeypatch.setattr(loop, "run", run)
    for _ in range(2):  # the first attempt, and the retried one: both die in the run of seed 2
        with pytest.raises(_ProcessDied):
            _run_batch(conn, settings, sid, 0)
    assert _run_batch(conn, settings, sid, 0).startswith("batch 0: 1 runs written")
    assert started == [1, 2, 2, 3]  # seed 2 is not run a third time; seed 3 is run once
    rows = {int(i): json.loads(r) for i, r in conn.hgetall(sq.k_rows(sid)).items()}
    assert sorted(rows) == [0, 1, 2]
    assert rows[0]["outcome"] == rows[2]["outcome"] == "captured" and rows[0]["error"] is None
    assert rows[1]["outcome"] == "failed" and rows[1]["error"].startswith("the process running it died, twice")
    assert conn.hkeys(sq.k_failed(sid)) == [b"1"]
    assert conn.hget(sq.k_inflight(sid), "0") is None
    with TestClient(create_app(settings)) as c:
        assert c.get(f"/v1/sweeps/{sid}").json()["progress"] == {"done": 2, "failed": 1, "total": 3}
        assert c.delete(f"/v1/sweeps/{sid}").status_code in (200, 204)
    assert not list(conn.scan_iter(f"{sq.k_sweep(sid)}*"))  # its bookkeeping goes with the sweep
