"""Issue 11: the service under load, at its limits, and what it keeps (live ``pathchase serve``).

No timing assertions here (the machine is shared): the speed figures are those of
``scripts/soak_service.py``, in the README.
"""

from __future__ import annotations

import asyncio
import importlib.util
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
from svc_helpers import REPO, TINY, wait_status, wait_until


def _soak_script() -> Any:
    spec = importlib.util.spec_from_file_location("soak_service", REPO / "scripts" / "soak_service.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_overload_burst_never_5xx_every_job_succeeds_every_stream_ends(serve, tmp_path) -> None:
    """300 concurrent POSTs, then 250 concurrent GETs (job, list, readyz) with 150 SSE streams."""
    srv = serve("--workers", "2", "--data-dir", str(tmp_path / "data"))
    out = asyncio.run(_soak_script()._load(srv.url, 300, 250, 150))
    assert out["answers_5xx"] == 0, out["answers"]
    assert out["accepted"] == 300 and out["final_status"] == {"succeeded": 300}, out
    assert out["streams_ended_with_end"] == 150, out
    assert out["answers"]["GET readyz 200"] == 83, out["answers"]  # busy is not "not ready"


def test_queue_limit_holds_under_concurrent_posts(serve, tmp_path) -> None:
    """90 concurrent POSTs with PATHCHASE_MAX_QUEUED=50 and no worker: 50 accepted, 40 × 429."""
    srv = serve("--workers", "0", "--data-dir", str(tmp_path / "data"),
                env={"PATHCHASE_MAX_QUEUED": "50", "PATHCHASE_RETRY_AFTER_S": "3"})

    async def burst() -> list[httpx.Response]:
        limits = httpx.Limits(max_connections=100, max_keepalive_connections=0)
        async with httpx.AsyncClient(base_url=srv.url, timeout=60, limits=limits) as c:
            return list(await asyncio.gather(*(c.post("/v1/jobs", json=dict(TINY, seed=i)) for i in range(90))))

    answers = asyncio.run(burst())
    codes = sorted(r.status_code for r in answers)
    assert codes == [202] * 50 + [429] * 40, codes
    assert all(r.headers["retry-after"] == "3" for r in answers if r.status_code == 429)
    with srv.client() as c:
        assert c.get("/v1/jobs").json()["total"] == 50
        assert "pathchase_queue_depth 50.0" in c.get("/metrics").text


def test_retention_removes_a_finished_job_and_its_keys(serve, tmp_path) -> None:
    data = tmp_path / "data"
    # 10 s: the record, the result and the keys are read after the job has finished, inside
    # its retention, even when the machine is loaded
    srv = serve("--workers", "1", "--data-dir", str(data), env={"PATHCHASE_RETENTION_S": "10"})
    import redis

    r = redis.Redis(unix_socket_path=str(data / "redis.sock"))
    with srv.client() as c:
        job = c.post("/v1/jobs", json=TINY).json()
        rec = wait_status(c, job["id"], {"succeeded", "failed"})
        assert rec["status"] == "succeeded"
        assert c.get(f"/v1/jobs/{job['id']}/result").status_code == 200
        ours = [k for k in r.keys("*") if job["id"].encode() in k]
        assert len(ours) >= 4, ours  # record, scenario, events, result, RQ's job and results
        wait_until(lambda: c.get(f"/v1/jobs/{job['id']}").status_code == 404, 60, "the job to expire")
        gone_at = datetime.now().astimezone()
        finished = datetime.fromisoformat(rec["finished_at"].replace("Z", "+00:00"))
        assert (gone_at - finished).total_seconds() >= 10.0  # not before its retention
        for path in ("/result", "/events"):
            assert c.get(f"/v1/jobs/{job['id']}{path}").status_code == 404
        assert [k for k in r.keys("*") if job["id"].encode() in k] == []
        assert all(r.zscore(z, job["id"]) is None for z in ("pathchase:jobs", "pathchase:finished"))
        assert c.get("/v1/jobs").json()["total"] == 0
        assert 'pathchase_jobs{status="succeeded"} 0.0' in c.get("/metrics").text


def test_job_timeout_names_the_setting(serve, tmp_path) -> None:
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"), env={"PATHCHASE_JOB_TIMEOUT_S": "10"})
    with srv.client() as c:
        job = c.post("/v1/jobs", json=dict(TINY, name="__hang__")).json()
        rec = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, timeout=90)
        assert rec["status"] == "failed" and "PATHCHASE_JOB_TIMEOUT_S (10 s)" in rec["error"], rec


def test_job_timeout_inside_a_planner_is_the_jobs_timeout_not_a_planner_fault(serve, tmp_path) -> None:
    # ~18 ms per iteration in PSO-BA's swarm (a quiet core), a chaser that never arrives: RQ's
    # time limit is raised (from its signal handler) while the planner's code runs. At 0.001 a
    # step the chaser needs ~45,000 iterations to reach the target: ~800 s here, so the chase
    # outlasts the 10 s limit even on a machine 50 times faster.
    busy = dict(TINY, name="busy", max_iterations=100_000, chaser={"start": [8, 20], "step": 0.001},
                planner={"pso_particles": 40, "pso_iterations": 40})
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"), env={"PATHCHASE_JOB_TIMEOUT_S": "10"})
    with srv.client() as c:
        job = c.post("/v1/jobs", json=busy).json()
        rec = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, timeout=90)
        assert rec["status"] == "failed" and "PATHCHASE_JOB_TIMEOUT_S (10 s)" in rec["error"], rec
        assert rec["outcome"] is None and c.get(f"/v1/jobs/{job['id']}/result").status_code == 409


def test_killed_worker_leaves_the_metric_quickly(serve, tmp_path) -> None:
    """A worker killed -9 has no chance to unregister: it stops counting once its heartbeat is
    stale (15 s), not when RQ's registration expires (80 s)."""
    import json
    import os
    import signal

    from service.queue import WORKER_STALE_S, WORKER_TTL_S

    assert WORKER_STALE_S < WORKER_TTL_S + 60
    data = tmp_path / "data"
    srv = serve("--workers", "2", "--data-dir", str(data))
    worker = json.loads((data / "serve.json").read_text())["children"][1]
    with srv.client() as c:
        assert "pathchase_workers 2.0" in c.get("/metrics").text
        os.kill(worker, signal.SIGKILL)
        # the supervisor starts a replacement at once (3 registrations, 2 alive); the dead one
        # must drop out of the count while its registration still exists. The registrations are
        # read first: the count read after them is of those 3 (read the other way round, a count
        # of 2 taken before the replacement registered would pass with the dead one counted).
        wait_until(lambda: len(_registered(data)) == 3 and "pathchase_workers 2.0" in c.get("/metrics").text,
                   60, "the dead worker to stop counting")


def _registered(data: Path) -> set[bytes]:
    import redis

    r = redis.Redis(unix_socket_path=str(data / "redis.sock"))
    return {k for k in r.smembers("rq:workers:pathchase") if r.exists(k)}
