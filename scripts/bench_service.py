#!/usr/bin/env python3
"""Benchmark of the REST service (issue 3), against a ``pathchase serve`` it starts itself
(embedded Redis, 2 workers, a temporary data dir) or an already running one (``--url``).

1. overhead: the paper scenario end to end through the service (POST, poll GET every 2 ms,
   GET the result) minus the run's own ``elapsed_s``; and the same scenario run locally;
2. throughput: N short jobs (max_iterations 10) submitted at once, jobs/s until all succeeded;
3. latency: 50 concurrent pollers of ``GET /v1/jobs/{id}``, p50/p99.

    .venv/bin/python scripts/bench_service.py [--url http://127.0.0.1:8000] [--json]

The client runs on the same machine as the server (2 cores here): its own CPU use is part of
what is measured.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

SHORT = {
    "name": "short",
    "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [30, 20], "radius": 5}],
    "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0},
    "chaser": {"start": [8, 20], "step": 1.5},
    "max_iterations": 10,
    "seed": 3,
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(workers: int, checkout: Path | None = None) -> tuple[subprocess.Popen, str, tempfile.TemporaryDirectory]:
    """``pathchase serve`` of this interpreter's environment, or of another ``checkout`` (its
    own ``.venv``, run from it)."""
    tmp = tempfile.TemporaryDirectory(prefix="pathchase-bench-")
    port = _free_port()
    exe = str((checkout / ".venv" / "bin" if checkout else Path(sys.executable).parent) / "pathchase")
    env = dict(os.environ, PATHCHASE_LOG_LEVEL="WARNING", PATHCHASE_MAX_QUEUED="100000")
    if checkout:
        env["PYTHONPATH"] = str(checkout)
    proc = subprocess.Popen(
        [exe, "serve", "--port", str(port), "--workers", str(workers), "--data-dir", os.path.join(tmp.name, "data")],
        stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp.name, "serve.log"), "wb"), start_new_session=True,
        env=env, cwd=checkout,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            if httpx.get(url + "/readyz", timeout=1).status_code == 200:
                # workers warm up (numba) after the API is ready: wait for them to register
                if "pathchase_workers %d.0" % workers in httpx.get(url + "/metrics").text:
                    return proc, url, tmp
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    proc.kill()
    raise SystemExit("the server did not start")


def wait_done(c: httpx.Client, job_id: str, poll: float = 0.005) -> dict:
    while True:
        rec = c.get(f"/v1/jobs/{job_id}").json()
        if rec["status"] in ("succeeded", "failed", "cancelled"):
            return rec
        time.sleep(poll)


def bench_overhead(c: httpx.Client, runs: int) -> dict:
    from planner_core import run, scenarios

    doc = c.get("/v1/scenarios/paper").json()
    run(scenarios.get("paper"))  # JIT warm-up
    local = []
    for _ in range(runs):
        t0 = time.perf_counter()
        run(scenarios.get("paper"))
        local.append(time.perf_counter() - t0)
    wait_done(c, c.post("/v1/jobs", json=doc).json()["id"])  # warm the path
    e2e, over, inside = [], [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        job = c.post("/v1/jobs", json=doc).json()
        wait_done(c, job["id"])
        result = c.get(f"/v1/jobs/{job['id']}/result").json()
        dt = time.perf_counter() - t0
        e2e.append(dt)
        inside.append(result["elapsed_s"])
        over.append(dt - result["elapsed_s"])
    return {
        "runs": runs,
        "local_run_s_median": statistics.median(local),
        "service_end_to_end_s_median": statistics.median(e2e),
        "service_run_elapsed_s_median": statistics.median(inside),
        "overhead_ms_median": 1000 * statistics.median(over),
        "overhead_ms_max": 1000 * max(over),
        "overhead_vs_local_ms_median": 1000 * (statistics.median(e2e) - statistics.median(local)),
    }


async def _submit_all(url: str, n: int) -> list[str]:
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=httpx.Limits(max_connections=20)) as c:
        sem = asyncio.Semaphore(20)

        async def one() -> str:
            async with sem:
                r = await c.post("/v1/jobs", json=SHORT)
                r.raise_for_status()
                return r.json()["id"]

        return await asyncio.gather(*(one() for _ in range(n)))


def _terminal_count(c: httpx.Client) -> int:
    total = 0
    for line in c.get("/metrics").text.splitlines():
        if line.startswith("pathchase_jobs{") and any(f'"{s}"' in line for s in ("succeeded", "failed", "cancelled")):
            total += int(float(line.rsplit(" ", 1)[1]))
    return total


def bench_throughput(c: httpx.Client, url: str, n: int) -> dict:
    """Wall time from the first POST until all n jobs are terminal (read from /metrics)."""
    base = _terminal_count(c)
    t0 = time.perf_counter()
    ids = asyncio.run(_submit_all(url, n))
    submitted = time.perf_counter() - t0
    while _terminal_count(c) < base + n:
        time.sleep(0.02)
    took = time.perf_counter() - t0
    failed = [i for i in ids[-5:] if c.get(f"/v1/jobs/{i}").json()["status"] != "succeeded"]
    assert not failed, failed
    return {"jobs": n, "submit_s": submitted, "all_done_s": took, "jobs_per_s": n / took}


async def _poll(url: str, job_id: str, pollers: int, per: int) -> list[float]:
    """Closed-loop pollers, each on its own keep-alive HTTP/1.1 connection. A minimal client
    (asyncio streams) rather than httpx, whose own overhead on these 2 cores would dominate."""
    from urllib.parse import urlsplit

    u = urlsplit(url)
    request = f"GET /v1/jobs/{job_id} HTTP/1.1\r\nHost: {u.netloc}\r\n\r\n".encode()
    lat: list[float] = []

    async def poller() -> None:
        reader, writer = await asyncio.open_connection(u.hostname, u.port)
        try:
            for _ in range(per):
                t0 = time.perf_counter()
                writer.write(request)
                await writer.drain()
                head = await reader.readuntil(b"\r\n\r\n")
                assert head.startswith(b"HTTP/1.1 200"), head[:40]
                length = next(int(line.split(b":", 1)[1]) for line in head.split(b"\r\n")
                              if line.lower().startswith(b"content-length:"))
                await reader.readexactly(length)
                lat.append(time.perf_counter() - t0)
        finally:
            writer.close()

    await asyncio.gather(*(poller() for _ in range(pollers)))
    return lat


def bench_latency(c: httpx.Client, url: str, pollers: int, per: int) -> dict:
    job_id = c.post("/v1/jobs", json=SHORT).json()["id"]
    wait_done(c, job_id)
    asyncio.run(_poll(url, job_id, pollers, 5))  # connections up
    t0 = time.perf_counter()
    lat = sorted(asyncio.run(_poll(url, job_id, pollers, per)))
    took = time.perf_counter() - t0
    q = lambda p: 1000 * lat[min(len(lat) - 1, int(p * len(lat)))]  # noqa: E731
    return {"pollers": pollers, "requests": len(lat), "p50_ms": q(0.50), "p99_ms": q(0.99), "max_ms": 1000 * lat[-1],
            "requests_per_s": len(lat) / took}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", help="a running server (default: start one with 2 workers)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", type=int, default=10, help="paper-scenario runs for the overhead")
    ap.add_argument("--jobs", type=int, default=300, help="short jobs for the throughput")
    ap.add_argument("--pollers", type=int, default=50)
    ap.add_argument("--per-poller", type=int, default=100)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    proc = tmp = None
    url = args.url
    if url is None:
        proc, url, tmp = start_server(args.workers)
    try:
        with httpx.Client(base_url=url, timeout=60) as c:
            out = {
                "cores": os.cpu_count(),
                "workers": args.workers,
                "overhead": bench_overhead(c, args.runs),
                "throughput": bench_throughput(c, url, args.jobs),
                "latency": bench_latency(c, url, args.pollers, args.per_poller),
            }
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
            tmp.cleanup()
    if args.json:
        print(json.dumps(out, indent=2))
        return
    o, t, lt = out["overhead"], out["throughput"], out["latency"]
    print(f"overhead, paper scenario ({o['runs']} runs, medians): local run {1000 * o['local_run_s_median']:.1f} ms; "
          f"service end to end {1000 * o['service_end_to_end_s_median']:.1f} ms (its run's elapsed_s "
          f"{1000 * o['service_run_elapsed_s_median']:.1f} ms): overhead over the local run "
          f"{o['overhead_vs_local_ms_median']:.1f} ms, beyond the run itself {o['overhead_ms_median']:.1f} ms")
    print(f"throughput, {t['jobs']} short jobs on {out['workers']} workers: {t['jobs_per_s']:.1f} jobs/s "
          f"(submitted in {t['submit_s']:.2f} s, all done in {t['all_done_s']:.2f} s)")
    print(f"GET /v1/jobs/{{id}}, {lt['pollers']} concurrent pollers, {lt['requests']} requests: p50 {lt['p50_ms']:.1f} ms, "
          f"p99 {lt['p99_ms']:.1f} ms, max {lt['max_ms']:.1f} ms ({lt['requests_per_s']:.0f} req/s)")


if __name__ == "__main__":
    main()
