#!/usr/bin/env python3
"""Throughput of sweeps (issue 12): N short runs (the paper scenario, ``max_iterations`` 10) as ONE
sweep, end to end: from ``POST /v1/sweeps`` until ``GET /v1/sweeps/{id}`` says succeeded (and
the run rows are read), against a ``pathchase serve --workers 2`` it starts itself (embedded
Redis, a temporary data dir) or an already running one (``--url``).

    .venv/bin/python scripts/bench_sweeps.py [--runs 600] [--workers 2] [--url URL] [--repeat 3] [--json]

The client runs on the same machine as the server: its CPU use is part of what is measured.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import sys
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_service import start_server  # noqa: E402  (the same server start-up as the jobs benchmark)


def one_sweep(c: httpx.Client, runs: int, seed0: int) -> dict[str, float]:
    spec = {"name": "throughput", "scenarios": ["paper"], "seeds": {"start": seed0, "count": runs},
            "grid": {"max_iterations": [10]}}
    t0 = time.perf_counter()
    r = c.post("/v1/sweeps", json=spec)
    r.raise_for_status()
    sid = r.json()["id"]
    accepted = time.perf_counter() - t0
    while True:
        rec = c.get(f"/v1/sweeps/{sid}").json()
        if rec["status"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.02)
    rows = c.get(f"/v1/sweeps/{sid}/runs").json()
    took = time.perf_counter() - t0
    if rec["status"] != "succeeded" or len(rows) != runs:
        raise SystemExit(f"sweep {sid} ended {rec['status']} with {len(rows)} rows")
    busy = sum(r["elapsed_s"] for r in rows)
    return {"runs": runs, "batches": rec["batches"], "accept_s": accepted, "end_to_end_s": took,
            "runs_per_s": runs / took, "run_elapsed_s_sum": busy}


def one_job_per_run(c: httpx.Client, runs: int, seed0: int, window: int = 32) -> dict[str, float]:
    """The same runs as ``runs`` single jobs (``POST /v1/jobs`` each, at most ``window`` in
    flight, each polled until done): the path a user had before sweeps, on the same server."""
    from planner_core import scenarios

    doc = scenarios.get("paper")
    doc["max_iterations"] = 10
    t0 = time.perf_counter()
    todo = list(range(runs))[::-1]
    flying: list[str] = []
    done = 0
    while todo or flying:
        while todo and len(flying) < window:
            n = todo.pop()
            r = c.post("/v1/jobs", json={**doc, "seed": seed0 + n})
            if r.status_code == 429:
                todo.append(n)
                break
            r.raise_for_status()
            flying.append(r.json()["id"])
        still = []
        for job_id in flying:
            st = c.get(f"/v1/jobs/{job_id}").json()["status"]
            if st in ("succeeded", "failed", "cancelled"):
                if st != "succeeded":
                    raise SystemExit(f"job {job_id} ended {st}")
                done += 1
            else:
                still.append(job_id)
        flying = still
        if flying:
            time.sleep(0.02)
    took = time.perf_counter() - t0
    return {"runs": done, "end_to_end_s": took, "runs_per_s": done / took}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=600)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3, help="Sweeps in a row; the median is reported.")
    ap.add_argument("--url", help="An already running server (else one is started).")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--compare", action="store_true",
                    help="Also run the same runs as one job each, alternating with the sweeps, and report the ratio "
                         "(a ratio measured side by side survives a loaded machine; absolute rates do not).")
    args = ap.parse_args()
    proc = tmp = None
    url = args.url
    if url is None:
        proc, url, tmp = start_server(args.workers)
    try:
        with httpx.Client(base_url=url, timeout=120) as c:
            one_sweep(c, min(args.runs, 20), 10**6)  # warm-up: imports, first forks
            results, singles = [], []
            for i in range(args.repeat):
                results.append(one_sweep(c, args.runs, 1000 * i))
                if args.compare:
                    singles.append(one_job_per_run(c, args.runs, 1000 * i))
    finally:
        if proc is not None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
            tmp.cleanup()
    out = {"machine": f"{os.cpu_count()} cores", "workers": args.workers, "sweeps": results,
           "median_runs_per_s": statistics.median(r["runs_per_s"] for r in results),
           "median_end_to_end_s": statistics.median(r["end_to_end_s"] for r in results)}
    if singles:
        out["one_job_per_run"] = singles
        out["median_jobs_runs_per_s"] = statistics.median(r["runs_per_s"] for r in singles)
        out["sweep_over_jobs"] = out["median_runs_per_s"] / out["median_jobs_runs_per_s"]
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for r in results:
            print(f"{r['runs']} runs in {r['batches']} batches: {r['end_to_end_s']:.2f} s end to end "
                  f"({r['runs_per_s']:.0f} runs/s; accepted in {1000 * r['accept_s']:.0f} ms; the runs' own time "
                  f"{r['run_elapsed_s_sum']:.2f} s)")
        print(f"median: {out['median_runs_per_s']:.0f} runs/s ({args.workers} workers, {out['machine']})")
        if singles:
            print(f"one job per run: median {out['median_jobs_runs_per_s']:.1f} runs/s; "
                  f"the sweep is {out['sweep_over_jobs']:.1f} x faster, measured side by side")


if __name__ == "__main__":
    main()
