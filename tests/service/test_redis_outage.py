"""Issue 11: Redis killed -9 and restarted on the same data while jobs run, in both modes. The
workers stay alive, every job succeeds with the result of a local run, and ``/v1`` answers
503 with ``Retry-After`` (never 500) while Redis is down."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from svc_helpers import LONG, PATHCHASE, TINY, free_port, local_result, pid_alive, redis_server_binary, wait_status, wait_until

SLOW = [dict(LONG, seed=5), dict(LONG, seed=6)]  # ~5 s each (20 ms an iteration): running at the kill
QUICK = [dict(TINY, seed=s) for s in (31, 32, 33)]


class AofRedis:
    """A redis-server with AOF (``appendfsync always``, as the embedded one) on a fixed port, so
    that it can be killed and started again on the same data."""

    def __init__(self, tmp: Path) -> None:
        self.port = free_port()
        self.dir = tmp / "redis-aof"
        self.dir.mkdir()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        import redis

        self.proc = subprocess.Popen(
            [redis_server_binary(), "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "yes", "--appendfsync", "always", "--dir", str(self.dir)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        conn = redis.Redis(port=self.port)
        wait_until(lambda: _ping(conn), 30, "redis-server")

    def kill9(self) -> None:
        assert self.proc is not None
        os.kill(self.proc.pid, signal.SIGKILL)  # by its pid
        self.proc.wait()


def _ping(conn: Any) -> bool:
    try:
        return bool(conn.ping())
    except Exception:
        return False


@pytest.fixture
def aof_redis(tmp_path: Path) -> Iterator[AofRedis]:
    r = AofRedis(tmp_path)
    r.start()
    yield r
    if r.proc is not None and r.proc.poll() is None:
        r.kill9()


def _submit_and_wait_running(c: httpx.Client) -> tuple[list[str], list[str]]:
    slow = [c.post("/v1/jobs", json=doc).json()["id"] for doc in SLOW]
    quick = [c.post("/v1/jobs", json=doc).json()["id"] for doc in QUICK]
    for job_id in slow:
        wait_until(lambda j=job_id: c.get(f"/v1/jobs/{j}").json()["progress"]["iteration"] > 10, 60, "both jobs running")
    return slow, quick


def _answers_while_down(c: httpx.Client, job_id: str) -> list[httpx.Response]:
    return [c.get(f"/v1/jobs/{job_id}"), c.get("/v1/jobs"), c.get(f"/v1/jobs/{job_id}/result"),
            c.post("/v1/jobs", json=TINY), c.post(f"/v1/jobs/{job_id}/cancel")]


def _check_all_succeeded(c: httpx.Client, slow: list[str], quick: list[str]) -> None:
    for job_id, doc in zip(slow + quick, SLOW + QUICK, strict=True):
        rec = wait_status(c, job_id, {"succeeded", "failed", "cancelled"}, timeout=180)
        assert rec["status"] == "succeeded", rec
        result = c.get(f"/v1/jobs/{job_id}/result").json()
        result.pop("elapsed_s")
        assert result == local_result(doc)
        text = c.get(f"/v1/jobs/{job_id}/events").text
        its = [json.loads(line[6:])["iteration"] for line in text.splitlines() if line.startswith("data: {\"iteration")]
        assert its == list(range(1, result["iterations"] + 1))  # every iteration once, none twice
    # and the queue still serves new work
    new = c.post("/v1/jobs", json=dict(TINY, seed=40)).json()
    assert wait_status(c, new["id"], {"succeeded", "failed"}, timeout=60)["status"] == "succeeded"


def test_distributed_redis_restart_workers_survive(serve, aof_redis, tmp_path) -> None:
    env = dict(os.environ, PATHCHASE_FAULT_INJECTION="1")
    workers = [subprocess.Popen([PATHCHASE, "worker", "--queue", aof_redis.url],
                                stdout=open(tmp_path / f"worker-{i}.log", "ab"), stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env, start_new_session=True) for i in range(2)]
    try:
        api = serve("--queue", aof_redis.url, "--workers", "0")
        with api.client() as c:
            # both load their kernels side by side (~17 s each on a quiet core)
            wait_until(lambda: "pathchase_workers 2.0" in c.get("/metrics").text, 300, "two workers")
            slow, quick = _submit_and_wait_running(c)
            aof_redis.kill9()
            down = _answers_while_down(c, slow[0])
            # /readyz reuses its last PING answer for 0.5 s (documented): ask until that has
            # passed, Redis still down (a generous bound: on a loaded machine the answers are
            # slow; the workers ride out an outage of about a minute)
            until = time.monotonic() + 15
            ready = c.get("/readyz")
            while ready.status_code != 503 and time.monotonic() < until:
                time.sleep(0.1)
                ready = c.get("/readyz")
            time.sleep(1.0)  # Redis stays down a moment longer than a blip
            aof_redis.start()
            assert [r.status_code for r in down] == [503] * len(down), [(r.status_code, r.text) for r in down]
            assert all(r.headers.get("retry-after") and r.json()["detail"][0]["message"] for r in down)
            assert ready.status_code == 503
            _check_all_succeeded(c, slow, quick)
        assert all(w.poll() is None for w in workers), [w.returncode for w in workers]
    finally:
        for w in workers:
            if w.poll() is None:
                os.killpg(w.pid, signal.SIGKILL)
            w.wait()


def test_embedded_redis_restarted_by_serve(serve, tmp_path) -> None:
    data = tmp_path / "data"
    srv = serve("--workers", "2", "--data-dir", str(data))
    redis_pid, *worker_pids = json.loads((data / "serve.json").read_text())["children"]
    with srv.client() as c:
        slow, quick = _submit_and_wait_running(c)
        os.kill(redis_pid, signal.SIGKILL)
        seen: list[int] = []
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline:  # during the restart: answers or 503, never a 500
            for path in (f"/v1/jobs/{slow[0]}", "/v1/jobs", f"/v1/jobs/{slow[0]}/result"):
                seen.append(c.get(path).status_code)
        assert set(seen) <= {200, 409, 503}, seen
        wait_until(lambda: json.loads((data / "serve.json").read_text())["children"][0] != redis_pid, 30,
                   "serve to restart its redis")
        assert srv.proc.poll() is None and not pid_alive(redis_pid)
        _check_all_succeeded(c, slow, quick)
    assert json.loads((data / "serve.json").read_text())["children"][1:] == worker_pids  # the same workers
    assert all(pid_alive(p) for p in worker_pids)
