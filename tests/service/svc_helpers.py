"""Helpers and fixtures of the service tests: a live ``pathchase serve`` subprocess on loopback (embedded
Redis in a tmp data dir, or a distributed real ``redis-server``), and short scenarios.

``redis-server`` comes from Debian's package (``.ci/run`` installs it); without it the
distributed tests fail loudly rather than skip.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
PATHCHASE = str(Path(sys.executable).parent / "pathchase")

# A short chase: captured after 30 iterations.
TINY: dict[str, Any] = {
    "name": "tiny",
    "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [30, 20], "radius": 5}],
    "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0},
    "chaser": {"start": [8, 20], "step": 1.5},
    "max_iterations": 400,
    "seed": 3,
}

# About 250 iterations: with the __slow__ fault injection (20 ms per iteration) ~5 s, long
# enough to act on a running job even on a loaded machine.
LONG: dict[str, Any] = {
    "name": "__slow__",
    "room": {"xmin": 0, "ymin": 0, "xmax": 400, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [200, 20], "radius": 4}],
    "target": {"start": [380, 20], "goal": [390, 30], "step": 1.0},
    "chaser": {"start": [10, 20], "step": 1.5},
    "max_iterations": 400,  # tests/clients/test_cli_remote.py reads "N/400" off a progress bar
    "seed": 5,
}

# __slow__ with the chaser ~30,000 from the target at 1.5 a step: about 20,000 iterations, at
# least 400 s of 20 ms sleeps however fast the machine. A job still running whenever the test
# acts on it (holds a worker, keeps the queue full, is cancelled mid-run); cancel it at the end.
UNTIL_CANCELLED: dict[str, Any] = dict(
    LONG, room={"xmin": 0, "ymin": 0, "xmax": 30000, "ymax": 40},
    target={"start": [29980, 20], "goal": [29990, 30], "step": 1.0}, max_iterations=30000)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def local_result(doc: dict[str, Any]) -> dict[str, Any]:
    """The result document of the same scenario run here, as ``pathchase run --json`` prints it."""
    from planner_core import run

    res = json.loads(json.dumps(run(doc).model_dump(mode="json"), allow_nan=False))
    res.pop("elapsed_s")
    return res


class Server:
    """``pathchase serve`` in its own process group; ``kill9()`` kills the whole group."""

    def __init__(self, tmp: Path, *args: str, env: dict[str, str] | None = None, name: str = "serve") -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.tmp = tmp
        self.args = list(args)
        self.env = dict(os.environ, PATHCHASE_FAULT_INJECTION="1", PATHCHASE_LOG_LEVEL="INFO", **(env or {}))
        self.log = tmp / f"{name}-{self.port}.log"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout: float = 300) -> "Server":
        # ready means the workers registered, after their kernels were loaded or compiled: ~17 s
        # on a quiet core with numba's cache warm, minutes with it cold (a clean clone) or loaded
        fh = open(self.log, "ab")
        self.proc = subprocess.Popen(
            [PATHCHASE, "serve", "--host", "127.0.0.1", "--port", str(self.port), *self.args],
            stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=self.env, cwd=self.tmp,
            start_new_session=True,
        )
        fh.close()
        workers = int(self.args[self.args.index("--workers") + 1]) if "--workers" in self.args else 0
        deadline = time.monotonic() + timeout
        # one client for the whole wait: each httpx.get() builds a client and its TLS context
        # (~40 ms of CPU), 10 times a second while the workers compile, beside them on the same cores
        with httpx.Client(base_url=self.url, timeout=2) as probe:
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    raise AssertionError(f"serve exited with {self.proc.returncode}:\n{self.log_text()}")
                try:
                    if probe.get("/readyz", timeout=1).status_code == 200:
                        # ready, and (when it runs workers here) they have registered on the queue
                        if workers == 0 or f"pathchase_workers {workers}.0" in probe.get("/metrics").text:
                            return self
                except httpx.HTTPError:
                    pass
                time.sleep(0.1)
        raise AssertionError(f"serve did not become ready:\n{self.log_text()}")

    def log_text(self) -> str:
        try:
            return self.log.read_text(errors="replace")[-4000:]
        except OSError:
            return ""

    def client(self, **kw: Any) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30, **kw)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill9()
        self._reap_group()

    def kill9(self) -> None:
        if self.proc is not None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()

    def _reap_group(self) -> None:
        if self.proc is not None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def wait_status(client: httpx.Client, job_id: str, statuses: set[str], timeout: float = 60) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    rec: dict[str, Any] = {}
    while time.monotonic() < deadline:
        rec = client.get(f"/v1/jobs/{job_id}").json()
        if rec.get("status") in statuses:
            return rec
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} did not reach {statuses} in {timeout} s: {rec}")


def wait_until(pred, timeout: float = 30, what: str = "condition") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@contextmanager
def worker(redis_url: str, env: dict[str, str] | None = None) -> Iterator[subprocess.Popen[bytes]]:
    """A ``pathchase worker`` on the queue while the block runs (``env`` added to this process's)."""
    import redis

    proc = subprocess.Popen([PATHCHASE, "worker", "--queue", redis_url], env=dict(os.environ, **(env or {})),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        # registered on the queue (imports and JIT done): a request made now is served
        conn = redis.Redis.from_url(redis_url)
        wait_until(lambda: proc.poll() is None and conn.scard("rq:workers:pathchase") > 0, 300, "the worker to start")
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except OSError:
        return False


@pytest.fixture
def serve(tmp_path: Path) -> Iterator[Any]:
    """A factory of live servers; all are stopped at the end of the test."""
    started: list[Server] = []

    def make(*args: str, env: dict[str, str] | None = None, start: bool = True) -> Server:
        srv = Server(tmp_path, *args, env=env)
        started.append(srv)
        return srv.start() if start else srv

    yield make
    for srv in started:
        srv.stop()


def redis_server_binary() -> str:
    exe = shutil.which("redis-server")
    if exe is None:
        pytest.fail("redis-server is not on PATH: `apt-get install redis-server` (.ci/run does it)")
    return exe


@pytest.fixture
def redis_url(tmp_path: Path) -> Iterator[str]:
    """A real redis-server (Debian's package) on a free loopback port, for the distributed mode."""
    port = free_port()
    d = tmp_path / "redis"
    d.mkdir()
    proc = subprocess.Popen(
        [redis_server_binary(), "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no",
         "--dir", str(d)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    import redis

    conn = redis.Redis(port=port)
    wait_until(lambda: _ping(conn), 20, "redis-server")
    yield f"redis://127.0.0.1:{port}/0"
    proc.kill()
    proc.wait()


def _ping(conn: Any) -> bool:
    try:
        return bool(conn.ping())
    except Exception:
        return False


def in_process_paper_job(redis_url: str, monkeypatch: pytest.MonkeyPatch, max_iterations: int) -> tuple[Any, Any]:
    """(connection, record) of a paper-scenario job of ``max_iterations`` queued on
    ``redis_url``, with ``rq.get_current_job`` answering that connection, so that
    ``service.tasks.run_job`` runs it here as a worker's work-horse would."""
    import copy
    import types

    from planner_core import scenarios
    from service import queue as q
    from service.settings import Settings

    settings = Settings()
    conn = q.connect(redis_url)
    doc = copy.deepcopy(scenarios.get("paper"))
    doc["max_iterations"] = max_iterations
    rec = q.submit(conn, q.make_queue(conn, settings), settings, json.dumps(doc), "paper", 0, max_iterations)
    monkeypatch.setattr("rq.get_current_job", lambda: types.SimpleNamespace(connection=conn))
    return conn, rec
