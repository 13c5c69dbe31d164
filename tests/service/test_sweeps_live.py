"""Sweeps on a live ``pathchase serve``: the CLI (``pathchase sweep``, ``pathchase bench
--server``), the Python clients, and a worker killed -9 mid-sweep in distributed mode."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
from pathlib import Path
from typing import Any

from svc_helpers import LONG, PATHCHASE, TINY, wait_until
from test_distributed import _worker

# Timing aside, every field of a bench row is the same wherever the runs ran.
TIMING = ("median_wall_s", "median_iteration_ms", "median_loop_ms", "median_cpu_iteration_ms")


def _cli(*args: str, env: dict[str, str] | None = None, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([PATHCHASE, *args], capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ, **(env or {})))


def _stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def test_bench_server_gives_the_local_rows_and_the_sweep_cli(serve, tmp_path: Path) -> None:
    srv = serve("--workers", "2", "--data-dir", str(tmp_path / "data"))
    args = ["bench", "--suite", "random", "--count", "2", "--planners", "pso-ba,apf", "--json"]
    remote = _cli(*args, "--server", srv.url)
    assert remote.returncode == 0, remote.stderr
    local = _cli(*args, "--local")
    assert local.returncode == 0, local.stderr
    assert _stable(json.loads(remote.stdout)) == _stable(json.loads(local.stdout))
    with srv.client() as c:  # one sweep, no job
        assert c.get("/v1/sweeps").json()["total"] == 1 and c.get("/v1/jobs").json()["total"] == 0

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"name": "cli", "scenarios": [TINY], "seeds": [1, 2, 3], "planners": ["pso-ba", "apf"]}))
    out = _cli("sweep", str(spec), "--json", "--csv", str(tmp_path / "runs.csv"), "--server", srv.url)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [(r["group"]["planner"], r["runs"]) for r in rows] == [("pso-ba", 3), ("apf", 3)]
    lines = (tmp_path / "runs.csv").read_text().strip("\n").split("\n")
    assert len(lines) == 7 and lines[0].startswith("index,scenario,seed,")
    queued = _cli("sweep", str(spec), "--server", srv.url)
    assert queued.returncode == 0 and "6 runs" in queued.stdout
    spec.write_text(json.dumps({"scenarios": [TINY], "grid": {"planner.w9": [1]}}))
    bad = _cli("sweep", str(spec), "--server", srv.url)
    assert bad.returncode == 2 and 'grid["planner.w9"]' in bad.stderr and "Traceback" not in bad.stderr
    down = _cli("sweep", str(spec), "--server", "http://127.0.0.1:9")
    assert down.returncode == 3


def test_python_clients_submit_wait_and_read(serve, tmp_path: Path) -> None:
    from clients import AsyncPathchaseClient, ConflictError, InvalidRequestError, NotFoundError, PathchaseClient

    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"))
    spec = {"scenarios": [TINY], "seeds": {"start": 0, "count": 3}}
    with PathchaseClient(base_url=srv.url) as pc:
        sweep = pc.submit_sweep(spec)
        assert sweep.runs == 3 and sweep.status == "queued"
        seen: list[int] = []
        done = pc.wait_sweep(sweep.id, on_progress=lambda s: seen.append(s.progress.done), poll_interval=0.05)
        assert done.status == "succeeded" and done.progress.done == 3 and seen[-1] == 3
        assert pc.sweep(sweep.id).terminal
        runs = pc.sweep_runs(sweep.id)
        assert [r.index for r in runs] == [0, 1, 2] and [r.seed for r in runs] == [0, 1, 2]
        rows = pc.sweep_rows(sweep.id)
        assert len(rows) == 1 and rows[0].runs == 3
        assert len(pc.sweep_runs_csv(sweep.id).strip().split("\n")) == 4
        result = pc.sweep_result(sweep.id, 2)
        assert result["scenario"]["seed"] == 2 and result["outcome"] == runs[2].outcome
        try:
            pc.submit_sweep({"scenarios": ["paper"], "planners": ["nope"]})
            raise AssertionError("accepted an unknown planner")
        except InvalidRequestError as exc:
            assert exc.errors[0].field == "planners[0]"

    async def main() -> None:
        async with AsyncPathchaseClient(base_url=srv.url) as ac:
            s = await ac.submit_sweep(spec)
            seen: list[int] = []

            async def note(rec: Any) -> None:
                seen.append(rec.progress.done)

            final = await ac.wait_sweep(s.id, on_progress=note, poll_interval=0.05)
            assert final.status == "succeeded" and seen[-1] == 3
            again = await ac.sweep_runs(s.id)
            assert [{**r.model_dump(), "elapsed_s": 0, "iteration_ms": 0} for r in again] == \
                [{**r.model_dump(), "elapsed_s": 0, "iteration_ms": 0} for r in runs]  # deterministic
            assert len(await ac.sweep_rows(s.id)) == 1
            try:
                await ac.cancel_sweep(s.id)
                raise AssertionError("cancelled a finished sweep")
            except ConflictError as exc:
                assert "already succeeded" in str(exc)
            await ac.delete_sweep(s.id)
            try:
                await ac.sweep(s.id)
                raise AssertionError("a deleted sweep is still there")
            except NotFoundError:
                pass

    asyncio.run(main())


def _rows_without_timing(c: Any, sid: str) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in ("elapsed_s", "iteration_ms")} for r in c.get(f"/v1/sweeps/{sid}/runs").json()]


def _mid_batch(redis_url: str, sid: str, slow: set[int], workers: list[subprocess.Popen]) -> subprocess.Popen | None:
    """The one of ``workers`` that RQ says runs a batch of sweep ``sid`` with at least two of its
    ``slow`` runs still to write (>= 1.2 s of sleeps: the kill lands before the batch can end)."""
    import redis

    from service.sweeps import store as sq

    conn = redis.Redis.from_url(redis_url)
    by_pid = {w.pid: w for w in workers if w.poll() is None}
    for key in conn.scan_iter(match=f"rq:job:sweep-{sid}-*"):
        status, name = conn.hmget(key, "status", "worker_name")
        span = conn.hget(sq.k_batches(sid), key.decode().rsplit("-", 1)[1])
        if status != b"started" or not name or span is None:
            continue
        first, end = (int(x) for x in span.decode().split(","))
        left = [i for i in range(first, end) if i in slow and not conn.hexists(sq.k_rows(sid), str(i))]
        pid = conn.hget(f"rq:worker:{name.decode()}", "pid")
        if len(left) >= 2 and pid is not None and int(pid) in by_pid:
            return by_pid[int(pid)]
    return None


def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_run(serve, redis_url, tmp_path: Path) -> None:
    # __slow__ runs (20 ms per iteration, fault injection): a batch runs for seconds, so a worker
    # can be killed in the middle of one
    slow = dict(LONG, max_iterations=60)
    spec = {"name": "kill", "scenarios": [slow, TINY], "seeds": {"start": 0, "count": 6}}
    env = dict(os.environ, PATHCHASE_FAULT_INJECTION="1", PATHCHASE_DEAD_WORKER_S="12", PATHCHASE_REAPER_INTERVAL_S="1")
    api = serve("--queue", redis_url, "--workers", "0", env={"PATHCHASE_DEAD_WORKER_S": "12", "PATHCHASE_REAPER_INTERVAL_S": "1"})
    workers = [_worker(redis_url, tmp_path, env), _worker(redis_url, tmp_path, env)]
    try:
        with api.client() as c:
            sweep = c.post("/v1/sweeps", json=spec).json()
            assert sweep["runs"] == 12
            # the worker in the middle of a batch once a row is written: not whichever worker came
            # first, which may have finished its short batches and be idle (then nothing is lost)
            from service.sweeps import prepare

            plan = prepare(json.loads(json.dumps(spec)))
            slow_runs = {i for i in range(plan.total) if plan.document(i)["name"] == "__slow__"}
            victim = wait_until(lambda: 0 < c.get(f"/v1/sweeps/{sweep['id']}").json()["progress"]["done"]
                                and _mid_batch(redis_url, sweep["id"], slow_runs, workers), 300, "a batch under way")
            os.killpg(victim.pid, signal.SIGKILL)  # worker and work-horse
            victim.wait()
            rec = wait_until(lambda: (r := c.get(f"/v1/sweeps/{sweep['id']}").json())["status"] in
                             ("succeeded", "failed", "cancelled") and r, 300, "the sweep to end")
            assert rec["status"] == "succeeded" and rec["progress"] == {"done": 12, "failed": 0, "total": 12}, rec
            disturbed = _rows_without_timing(c, sweep["id"])
            assert [r["index"] for r in disturbed] == list(range(12))  # each index once
            # the kill cut a batch short: the reaper found its execution without a worker
            assert "the worker of a running job is gone" in api.log.read_text(errors="replace")

            again = c.post("/v1/sweeps", json=spec).json()  # the same sweep, undisturbed
            wait_until(lambda: c.get(f"/v1/sweeps/{again['id']}").json()["status"] == "succeeded", 300, "the re-run")
            assert _rows_without_timing(c, again["id"]) == disturbed
    finally:
        for w in workers:
            try:
                os.killpg(w.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            w.wait()


def test_a_run_that_kills_its_work_horse_fails_alone(serve, tmp_path: Path) -> None:
    # one batch of three short runs, the middle one's work-horse killed (fault injection: a planner
    # calling os._exit, or crashing the interpreter, ends the process the same way)
    short = dict(TINY, max_iterations=40)
    spec = {"scenarios": [dict(short, name="first"), dict(short, name="__crash__"), dict(short, name="last")]}
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"))
    with srv.client() as c:
        sweep = c.post("/v1/sweeps", json=spec).json()
        assert sweep["runs"] == 3 and sweep["batches"] == 1, sweep
        rec = wait_until(lambda: (r := c.get(f"/v1/sweeps/{sweep['id']}").json())["status"] in
                         ("succeeded", "failed", "cancelled") and r, 300, "the sweep to end")
        assert rec["progress"] == {"done": 2, "failed": 1, "total": 3}, rec
        runs = {r["index"]: r for r in c.get(f"/v1/sweeps/{sweep['id']}/runs").json()}
        assert runs[0]["outcome"] == runs[2]["outcome"] == "captured", runs
        assert runs[1]["outcome"] == "failed" and runs[1]["error"].startswith("the process running it died, twice"), runs[1]
        # the worker lives on
        again = c.post("/v1/sweeps", json={"scenarios": [short]}).json()
        assert wait_until(lambda: c.get(f"/v1/sweeps/{again['id']}").json()["status"] == "succeeded", 300, "the next sweep")
