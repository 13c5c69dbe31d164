"""Sweeps held to the limits of jobs: bounded before expansion, admitted against the queue limit,
a deadline per run, retention, full results from workers, one source for a run's seed. Each
test reproduces a way a legitimate but hostile user broke the service before; the expected
values are computed here (key scans, queue lengths, the runs' own documents), not read back
from the code under test."""

from __future__ import annotations

import json
import threading
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient
from svc_helpers import TINY, local_result, wait_until, worker

from service import create_app
from service.settings import Settings

QUEUE = "rq:queue:pathchase"

# A target that cannot be reached: static, inside four walls. The chase never ends.
BOXED: dict[str, Any] = {
    "name": "boxed",
    "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
    "static_obstacles": [
        {"type": "rectangle", "min": [40, 14], "max": [56, 16]},
        {"type": "rectangle", "min": [40, 24], "max": [56, 26]},
        {"type": "rectangle", "min": [40, 14], "max": [42, 26]},
        {"type": "rectangle", "min": [54, 14], "max": [56, 26]},
    ],
    "target": {"start": [48, 20], "goal": [48, 20], "step": 1.0},
    "chaser": {"start": [8, 20], "step": 1.5},
    "max_iterations": 100000,
    "seed": 1,
}
# 4 grid paths of 100 values: 100,000,000 runs from a body of a few KB.
HUGE_GRID = {"scenarios": ["paper"], "grid": {f"planner.x{i}": list(range(100)) for i in range(4)}}


def client(redis_url: str, **kw: Any) -> TestClient:
    return TestClient(create_app(Settings(queue_url=redis_url, **kw)))


def wait_status(c: TestClient, sid: str, timeout: float) -> dict[str, Any]:
    box: dict[str, Any] = {}

    def done() -> bool:
        box["rec"] = c.get(f"/v1/sweeps/{sid}").json()
        return box["rec"]["status"] in ("succeeded", "failed", "cancelled")

    wait_until(done, timeout, f"sweep {sid} to end")
    return box["rec"]


def keys_of(conn: redis.Redis, sid: str) -> list[bytes]:
    return sorted(conn.scan_iter(match=f"*{sid}*", count=10_000))


# ----------------------------------------------------------------------------- 1. size before expansion


def test_a_huge_grid_is_refused_before_anything_is_built(redis_url) -> None:
    from service.sweeps import SweepError, prepare

    tracemalloc.start()
    with pytest.raises(SweepError) as err:
        prepare(HUGE_GRID)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert err.value.field == "document" and "100000000 runs" in err.value.message and "at most 10000" in err.value.message
    assert peak < 5 * 2**20, f"{peak / 2**20:.1f} MB allocated to refuse it"  # the product would need GBs
    with client(redis_url) as c:
        r = c.post("/v1/sweeps", json=HUGE_GRID)
        assert r.status_code == 422
        assert r.json()["detail"][0]["field"] == "document" and "100000000" in r.json()["detail"][0]["message"]


# ----------------------------------------------------------------------------- 6. one source for the seed


@pytest.mark.parametrize("spec,field", [
    ({"scenarios": ["paper"], "grid": {"seed": [1, 2]}, "seeds": [7]}, 'grid["seed"]'),
    ({"scenarios": ["paper"], "variants": [{}, {"seed": 3}], "seeds": {"start": 0, "count": 2}}, "variants[1].seed"),
])
def test_seed_next_to_seeds_is_refused_naming_the_field(redis_url, spec, field) -> None:
    with client(redis_url) as c:
        r = c.post("/v1/sweeps", json=spec)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["field"] == field and "seeds" in r.json()["detail"][0]["message"]


def test_a_grid_seed_alone_is_the_runs_seed_and_its_label(redis_url) -> None:
    spec = {"scenarios": [TINY], "grid": {"seed": [1, 2]}}
    with client(redis_url) as c, worker(redis_url):
        sid = c.post("/v1/sweeps", json=spec).json()["id"]
        wait_status(c, sid, 120)
        runs = c.get(f"/v1/sweeps/{sid}/runs").json()
        assert [(r["seed"], r["group"]["seed"]) for r in runs] == [(1, 1), (2, 2)]
        for r in runs:  # the row is the run of that seed, as run alone
            want = local_result(dict(TINY, seed=r["seed"]))
            assert (r["outcome"], r["capture_iteration"]) == (want["outcome"], want["capture_iteration"])


# ----------------------------------------------------------------------------- 2. the queue limit


def test_concurrent_sweeps_are_admitted_within_the_queue_limit(redis_url) -> None:
    limit = 20
    spec = {"scenarios": ["paper"], "seeds": {"start": 0, "count": 50}}  # many batches each
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url, max_queued=limit) as c:
        with ThreadPoolExecutor(50) as pool:
            answers = list(pool.map(lambda _: c.post("/v1/sweeps", json=spec), range(50)))
        accepted = [a.json() for a in answers if a.status_code == 202]
        refused = [a for a in answers if a.status_code == 429]
        assert len(accepted) + len(refused) == 50
        assert conn.llen(QUEUE) <= limit
        assert sum(a["batches_released"] for a in accepted) == conn.llen(QUEUE) <= limit
        assert all(a["batches"] > a["batches_released"] for a in accepted)  # the rest wait in the sweep
        for r in refused:
            assert r.headers["retry-after"]
            message = r.json()["detail"][0]["message"]
            assert f"limit {limit}" in message and "jobs waiting" in message
        # a job in the same race is held to the same count
        assert c.post("/v1/jobs", json=TINY).status_code == (202 if conn.llen(QUEUE) < limit else 429)


def test_a_big_sweep_leaves_room_for_jobs_and_still_runs_every_batch(redis_url) -> None:
    spec = {"scenarios": [TINY], "seeds": {"start": 0, "count": 300}, "grid": {"max_iterations": [3]}}
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url, max_queued=20, sweep_window=3) as c:
        sweep = c.post("/v1/sweeps", json=spec).json()
        assert sweep["batches"] > 3 and sweep["batches_released"] == 3 and conn.llen(QUEUE) == 3
        job = c.post("/v1/jobs", json=TINY)
        assert job.status_code == 202  # the sweep holds 3 places of 20, not all of them
        with worker(redis_url):
            rec = wait_status(c, sweep["id"], 300)
            wait_until(lambda: c.get(f"/v1/jobs/{job.json()['id']}").json()["status"] == "succeeded", 120, "the job")
        assert rec["status"] == "succeeded" and rec["progress"]["done"] == 300
        assert rec["batches_released"] == rec["batches"]
        assert sorted(r["seed"] for r in c.get(f"/v1/sweeps/{sweep['id']}/runs").json()) == list(range(300))


def test_a_sweep_refused_when_the_queue_is_full_stores_nothing(redis_url) -> None:
    with client(redis_url, max_queued=2) as c:
        for _ in range(2):
            assert c.post("/v1/jobs", json=TINY).status_code == 202
        r = c.post("/v1/sweeps", json={"scenarios": [TINY]})
        assert r.status_code == 429 and "2 jobs waiting, limit 2" in r.json()["detail"][0]["message"]
        assert c.get("/v1/sweeps").json()["total"] == 0
        assert not list(redis.Redis.from_url(redis_url).scan_iter(match="pathchase:sweep:*"))


# ----------------------------------------------------------------------------- 3. a deadline per run


def test_an_endless_run_fails_at_its_deadline_and_its_batch_goes_on(redis_url) -> None:
    timeout = 10
    # run 0 is short, run 1 never ends: one batch (the estimate closes it after the long run)
    spec = {"scenarios": [TINY], "variants": [{}, {k: v for k, v in BOXED.items() if k != "seed"}]}
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url, job_timeout_s=timeout) as c:
        sweep = c.post("/v1/sweeps", json=spec).json()
        assert sweep["batches"] == 1
        with worker(redis_url, env={"PATHCHASE_JOB_TIMEOUT_S": str(timeout)}):
            rec = wait_status(c, sweep["id"], timeout + 60)
        runs = c.get(f"/v1/sweeps/{sweep['id']}/runs").json()
    assert rec["status"] == "failed" and rec["progress"] == {"done": 1, "failed": 1, "total": 2}
    assert runs[0]["outcome"] == local_result(TINY)["outcome"] and runs[0]["error"] is None
    assert runs[1]["outcome"] == "failed" and "PATHCHASE_JOB_TIMEOUT_S (10 s)" in runs[1]["error"]
    # not retried: the batch ended once, normally (RQ kept no failed attempt of it)
    assert conn.zcard("rq:failed:pathchase") == 0 and not conn.exists(f"rq:job:sweep-{sweep['id']}-0")


# ----------------------------------------------------------------------------- 4. retention


def test_retention_removes_every_key_of_finished_and_cancelled_sweeps(redis_url) -> None:
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url, retention_s=8) as c:
        done = c.post("/v1/sweeps", json={"scenarios": [TINY], "seeds": [1, 2]}).json()["id"]
        cancelled = c.post("/v1/sweeps", json={"scenarios": ["paper"], "seeds": {"start": 0, "count": 40}}).json()["id"]
        assert c.post(f"/v1/sweeps/{cancelled}/cancel").json()["status"] == "cancelled"
        had_cancelled = keys_of(conn, cancelled)
        with worker(redis_url):
            assert wait_status(c, done, 120)["status"] == "succeeded"
            assert c.get(f"/v1/sweeps/{done}/runs/0/result").status_code == 200  # a kept result too
            had_done = keys_of(conn, done)
        assert {f"pathchase:sweep:{cancelled}{k}".encode() for k in ("", ":plan", ":bases", ":batches", ":cancel")} <= \
            set(had_cancelled) and any(k.startswith(b"rq:job:sweep-") for k in had_cancelled)
        assert {f"pathchase:sweep:{done}{k}".encode() for k in ("", ":plan", ":rows", ":done", ":result:0")} <= set(had_done)
        wait_until(lambda: not keys_of(conn, done) and not keys_of(conn, cancelled), 30, "retention")
        for sid in (done, cancelled):
            for path in ("", "/rows", "/runs", "/runs/0/result"):
                assert c.get(f"/v1/sweeps/{sid}{path}").status_code == 404
        assert c.get("/v1/sweeps").json()["total"] == 0


def test_jobs_and_sweeps_finished_before_retention_get_it(redis_url) -> None:
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url) as c:
        job = c.post("/v1/jobs", json=TINY).json()["id"]
        sid = c.post("/v1/sweeps", json={"scenarios": [TINY]}).json()["id"]
        with worker(redis_url):
            wait_until(lambda: c.get(f"/v1/jobs/{job}").json()["status"] == "succeeded", 120, "the job")
            wait_status(c, sid, 120)
    # as a release without retention left them: no finish index, no marker
    conn.delete("pathchase:finished", "pathchase:sweeps:finished", "pathchase:retention-indexed")
    with client(redis_url, retention_s=2) as c:
        wait_until(lambda: c.get(f"/v1/jobs/{job}").status_code == 404 and c.get(f"/v1/sweeps/{sid}").status_code == 404,
                   30, "retention of the old job and sweep")
    assert not keys_of(conn, job) and not keys_of(conn, sid)


# ----------------------------------------------------------------------------- 5. full results on workers


def test_full_results_come_from_a_worker_and_are_kept(redis_url) -> None:
    conn = redis.Redis.from_url(redis_url)
    with client(redis_url, retention_s=3600) as c:
        sid = c.post("/v1/sweeps", json={"scenarios": [TINY], "seeds": [4, 5]}).json()["id"]
        with worker(redis_url):
            wait_status(c, sid, 120)
            with ThreadPoolExecutor(8) as pool:  # concurrent requests: one computation
                answers = list(pool.map(lambda _: c.get(f"/v1/sweeps/{sid}/runs/1/result"), range(8)))
        assert {a.status_code for a in answers} == {200}
        want = local_result(dict(TINY, seed=5))
        for a in answers:
            got = a.json()
            got.pop("elapsed_s")
            assert got == want
        assert 3500 < conn.ttl(f"pathchase:sweep:{sid}:result:1") <= 3600
        # no worker now: the kept result is answered at once
        again = c.get(f"/v1/sweeps/{sid}/runs/1/result")
        assert again.status_code == 200 and again.content == answers[0].content


def test_a_result_nobody_waits_for_is_abandoned(redis_url) -> None:
    from service.sweeps import store as sq

    conn = redis.Redis.from_url(redis_url)
    with client(redis_url) as c:
        sid = c.post("/v1/sweeps", json={"scenarios": [TINY]}).json()["id"]
        with worker(redis_url):
            wait_status(c, sid, 120)
            # a request that gave up: its computation is queued, the waiters' key has expired
            from rq import Queue
            from rq.serializers import JSONSerializer

            from service.sweeps.results import _enqueue

            settings = Settings(queue_url=redis_url)
            _enqueue(conn, Queue("pathchase", connection=conn, serializer=JSONSerializer), settings, sid, 0)
            wait_until(lambda: conn.llen(QUEUE) == 0 and not conn.exists(f"rq:job:{sq.result_job_id(sid, 0)}"), 60,
                       "the computation to be taken")
        assert not conn.exists(sq.k_result(sid, 0))  # abandoned, not computed


# ----------------------------------------------------------------------------- smaller HTTP items


def test_http_manners(redis_url) -> None:
    with client(redis_url) as c:
        for path in ("/", "/healthz", "/viewer/api.js", "/openapi.json"):
            get, head = c.get(path), c.head(path)
            if get.status_code == 404:
                continue  # a viewer file of another name: the others cover HEAD
            assert head.status_code == get.status_code == 200, path
            assert head.content == b"" and head.headers.get("content-type") == get.headers.get("content-type")
        job = c.post("/v1/jobs", json=TINY).json()["id"]
        assert c.head(f"/v1/jobs/{job}").status_code == 200
        # a trailing-slash redirect names the path, not the Host the client sent
        r = c.get("/v1/jobs/", headers={"Host": "evil.example"}, follow_redirects=False)
        assert r.status_code in (307, 308) and r.headers["location"] == "/v1/jobs"
        # a 404 does not echo a 65 KB path
        r = c.get("/v1/jobs/" + "a" * 65_000)
        assert r.status_code == 404 and len(r.content) < 1000
        r = c.get("/v1/sweeps/" + "b" * 65_000)
        assert r.status_code == 404 and len(r.content) < 1000
        # a 5000-digit integer: a field error, not Python's message
        big = "9" * 5000
        body = json.dumps(TINY).replace('"max_iterations": 400', f'"max_iterations": {big}')
        r = c.post("/v1/jobs", content=body, headers={"Content-Type": "application/json"})
        assert r.status_code == 422, r.text
        item = r.json()["detail"][0]
        assert item["field"] == "max_iterations" and "5000 digits" in item["message"] and "sys." not in item["message"]
        r = c.post("/v1/sweeps", content=f'{{"scenarios": ["paper"], "seeds": [1, {big}]}}',
                   headers={"Content-Type": "application/json"})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "seeds[1]"


def test_head_on_an_event_stream_ends_after_the_headers(redis_url) -> None:
    with client(redis_url) as c:
        sid = c.post("/v1/sweeps", json={"scenarios": [TINY]}).json()["id"]  # never runs: no worker
        box: dict[str, Any] = {}
        t = threading.Thread(target=lambda: box.setdefault("r", c.head(f"/v1/sweeps/{sid}/events")), daemon=True)
        t.start()
        t.join(20)
        assert not t.is_alive(), "HEAD on an SSE stream did not end"
        assert box["r"].status_code == 200 and box["r"].content == b""
        assert box["r"].headers["content-type"].startswith("text/event-stream")


def test_a_client_slow_to_send_its_headers_is_disconnected(serve) -> None:
    import socket

    srv = serve(env={"PATHCHASE_HEADER_TIMEOUT_S": "1"})
    with socket.create_connection(("127.0.0.1", srv.port), timeout=10) as s:
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")  # and never the end of the headers
        assert s.recv(1024) == b""  # closed by the server (our own 10 s timeout would raise)
    with socket.create_connection(("127.0.0.1", srv.port), timeout=10) as s:
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        assert s.recv(1024).startswith(b"HTTP/1.1 200")
