"""Distributed mode on a real ``redis-server``: an API-only replica (``--workers 0``) and
``pathchase worker`` processes; a dead worker node's job is re-queued and finishes."""

from __future__ import annotations

import os
import signal
import subprocess

from svc_helpers import LONG, PATHCHASE, TINY, local_result, pid_alive, wait_status, wait_until


def _worker(url: str, tmp_path, env: dict[str, str]) -> subprocess.Popen:
    log = open(tmp_path / f"worker-{len(os.listdir(tmp_path))}.log", "ab")
    return subprocess.Popen([PATHCHASE, "worker", "--queue", url], stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, env=env, start_new_session=True)


def test_api_replicas_and_workers_on_redis(serve, redis_url, tmp_path) -> None:
    env = dict(os.environ, PATHCHASE_FAULT_INJECTION="1", PATHCHASE_DEAD_WORKER_S="12", PATHCHASE_REAPER_INTERVAL_S="1")
    api = serve("--queue", redis_url, "--workers", "0", env={"PATHCHASE_DEAD_WORKER_S": "12", "PATHCHASE_REAPER_INTERVAL_S": "1"})
    api2 = serve("--queue", redis_url, "--workers", "0")
    workers = [_worker(redis_url, tmp_path, env)]
    try:
        with api.client() as c, api2.client() as c2:
            job = c.post("/v1/jobs", json=TINY).json()
            # (the worker was not waited for: it takes the job once its kernels are loaded)
            assert wait_status(c2, job["id"], {"succeeded", "failed"}, timeout=300)["status"] == "succeeded"  # any replica answers
            result = c2.get(f"/v1/jobs/{job['id']}/result").json()
            result.pop("elapsed_s")
            assert result == local_result(TINY)

            # a worker node dies (worker and work-horse, kill -9): its job is re-queued and re-run
            slow = c.post("/v1/jobs", json=LONG).json()
            rec = wait_until(lambda: (r := c.get(f"/v1/jobs/{slow['id']}").json())["progress"]["iteration"] > 10 and r,
                             30, "running")
            horse = int(rec["worker"].rsplit(":", 1)[1])
            os.killpg(workers[0].pid, signal.SIGKILL)
            workers[0].wait()
            wait_until(lambda: not pid_alive(horse), 10, "the work-horse to die with its worker")
            workers.append(_worker(redis_url, tmp_path, env))
            # Re-queued after 12 s without a heartbeat + a reaper round, then re-run once the new
            # worker has loaded its kernels (~17 s on a quiet core, more on a loaded one); the
            # heartbeat comes every 5 s, so a shorter dead-worker time would also expire live jobs.
            wait_until(lambda: c.get(f"/v1/jobs/{slow['id']}").json()["attempts"] == 2, 300, "the job to be re-queued")
            rec = wait_status(c, slow["id"], {"succeeded", "failed", "cancelled"}, timeout=120)
            assert rec["status"] == "succeeded" and rec["attempts"] == 2, rec
            assert "no heartbeat" in rec["last_error"]
            result = c.get(f"/v1/jobs/{slow['id']}/result").json()
            result.pop("elapsed_s")
            assert result == local_result(LONG)
    finally:
        for w in workers:
            try:
                os.killpg(w.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            w.wait()


def test_progress_written_at_most_10_times_a_second(redis_url, tmp_path) -> None:
    import json

    import redis

    from service import queue as q
    from service import store
    from service.settings import Settings

    settings = Settings(queue_url=redis_url)
    conn = q.connect(redis_url)
    doc = dict(LONG)  # __slow__: ~20 ms per iteration, ~3 s in all
    from planner_core.documents import parse_scenario

    sc = parse_scenario(doc)
    rec = q.submit(conn, q.make_queue(conn, settings), settings, json.dumps(sc.model_dump(mode="json")), sc.name, sc.seed,
                   sc.max_iterations)
    conn.config_resetstat()
    env = dict(os.environ, PATHCHASE_FAULT_INJECTION="1")
    t0 = __import__("time").monotonic()
    subprocess.run([PATHCHASE, "worker", "--queue", redis_url, "--burst"], env=env, check=True, timeout=120,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    took = __import__("time").monotonic() - t0
    stats = redis.Redis.from_url(redis_url).info("commandstats")
    pushes = stats.get("cmdstat_rpush", {}).get("calls", 0)
    done = store.get_sync(conn, rec.id)
    assert done.status == "succeeded" and conn.llen(store.k_events(rec.id)) == done.progress.iteration > 100
    assert 10 <= pushes <= 10 * took + 2, (pushes, took)  # batched: far fewer writes than iterations
