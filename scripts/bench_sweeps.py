#!/usr/bin/env python3
"""Throughput of sweeps (issue 12): N short runs (the paper scenario, ``max_iterations`` 10) as ONE
sweep, end to end: from ``POST /v1/sweeps`` until ``GET /v1/sweeps/{id}`` says succeeded (and
the run rows are read), against a ``pathchase serve --workers 2`` it starts itself (embedded
Redis, a temporary data dir) or an already running one (``--url``).

    .venv/bin/python scripts/bench_sweeps.py [--runs 600] [--workers 2] [--url URL] [--repeat 3] [--json]
    .venv/bin/python scripts/bench_sweeps.py --old /path/to/old/checkout [--runs 600] [--repeat 3]

With each sweep it prints the compute ceiling measured in the same run: the cores divided by
the CPU time of one short run in process (``scripts/bench_speed.py``'s ``short`` figure: parse,
run, the result's JSON, with that side's interpreter), and the sweep's share of it; and the CPU
the server's processes (API, Redis, workers and their work-horses) spent per run, read from
``/proc``. ``--old`` starts a second server from an older checkout (its own ``.venv``) and
alternates the two, sweep by sweep (old, new, old, new, ...), so both see the same load.

The client runs on the same machine as the server: its CPU use is part of what is measured
(it polls the sweep's record every ``POLL_S``).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_service import start_server  # noqa: E402  (the same server start-up as the jobs benchmark)

#: Seconds between two reads of the sweep's record (the end is known to within this).
POLL_S = 0.05
_TICK = os.sysconf("SC_CLK_TCK")


def server_cpu_s(pgid: int) -> float:
    """CPU seconds (user + system, with reaped children: the work-horses) of every process in
    the process group ``pgid`` (the server started with its own session)."""
    total = 0.0
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid:
            total += sum(int(x) for x in fields[11:15]) / _TICK
    return total


def short_run_cpu_ms(checkout: Path) -> float:
    """The CPU ms of one short run in process on ``checkout`` (bench_speed's ``short`` figure)."""
    cmd = [str(checkout / ".venv" / "bin" / "python"), str(Path(__file__).resolve().parent / "bench_speed.py"),
           "--worker", "short", "--repeat", "5"]
    out = subprocess.run(cmd, cwd=checkout, env={**os.environ, "PYTHONPATH": str(checkout)},
                         capture_output=True, text=True, check=True)
    return float(json.loads(out.stdout.strip().splitlines()[-1])["cpu_ms"])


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
        time.sleep(POLL_S)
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
    ap.add_argument("--old", type=Path, help="An older checkout (with its own .venv) to alternate with.")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--compare", action="store_true",
                    help="Also run the same runs as one job each, alternating with the sweeps, and report the ratio "
                         "(a ratio measured side by side survives a loaded machine; absolute rates do not).")
    args = ap.parse_args()
    if args.url and args.old:
        raise SystemExit("--old starts both servers itself: leave out --url")
    here = Path(__file__).resolve().parent.parent
    sides: list[tuple[str, Path]] = ([("old", args.old.resolve())] if args.old else []) + [("new", here)]
    servers: dict[str, tuple[Any, str, Any]] = {}
    out: dict[str, Any] = {"machine": f"{os.uname().nodename}, {os.cpu_count()} cores", "workers": args.workers,
                           "load_at_start": round(os.getloadavg()[0], 1)}
    try:
        for name, path in sides:
            servers[name] = (None, args.url, None) if args.url else start_server(args.workers, None if path == here else path)
        clients = {name: httpx.Client(base_url=servers[name][1], timeout=120) for name, _ in sides}
        for name, _ in sides:
            one_sweep(clients[name], min(args.runs, 20), 10**6)  # warm-up: imports, first forks
        per: dict[str, dict[str, list[Any]]] = {name: {"sweeps": [], "singles": []} for name, _ in sides}
        for i in range(args.repeat):
            for name, path in sides:
                proc = servers[name][0]
                cpu_ms = short_run_cpu_ms(path)
                before = server_cpu_s(proc.pid) if proc is not None else None
                r = one_sweep(clients[name], args.runs, 1000 * i)
                if before is not None:
                    r["server_cpu_ms_per_run"] = 1000.0 * (server_cpu_s(proc.pid) - before) / args.runs
                r["short_run_cpu_ms"] = cpu_ms
                r["ceiling_runs_per_s"] = 1000.0 * (os.cpu_count() or 1) / cpu_ms
                r["share_of_ceiling"] = r["runs_per_s"] / r["ceiling_runs_per_s"]
                r["load"] = round(os.getloadavg()[0], 1)
                per[name]["sweeps"].append(r)
                if args.compare:
                    per[name]["singles"].append(one_job_per_run(clients[name], args.runs, 1000 * i))
        for c in clients.values():
            c.close()
    finally:
        for proc, _, tmp in servers.values():
            if proc is not None:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout=30)
                tmp.cleanup()
    for name, _ in sides:
        results, singles = per[name]["sweeps"], per[name]["singles"]
        side: dict[str, Any] = {"sweeps": results,
                                "median_runs_per_s": statistics.median(r["runs_per_s"] for r in results),
                                "median_end_to_end_s": statistics.median(r["end_to_end_s"] for r in results),
                                "median_share_of_ceiling": statistics.median(r["share_of_ceiling"] for r in results)}
        if singles:
            side["one_job_per_run"] = singles
            side["median_jobs_runs_per_s"] = statistics.median(r["runs_per_s"] for r in singles)
            side["sweep_over_jobs"] = side["median_runs_per_s"] / side["median_jobs_runs_per_s"]
        out[name] = side
    if args.old:
        out["new_over_old"] = out["new"]["median_runs_per_s"] / out["old"]["median_runs_per_s"]
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"machine: {out['machine']}, load {out['load_at_start']} at the start; {args.workers} workers")
    for name, _ in sides:
        side = out[name]
        for r in side["sweeps"]:
            cpu = f"; server CPU {r['server_cpu_ms_per_run']:.1f} ms/run" if "server_cpu_ms_per_run" in r else ""
            print(f"{name}: {r['runs']} runs in {r['batches']} batches: {r['end_to_end_s']:.2f} s end to end "
                  f"({r['runs_per_s']:.1f} runs/s; accepted in {1000 * r['accept_s']:.0f} ms; the runs' own time "
                  f"{r['run_elapsed_s_sum']:.2f} s{cpu}); short run {r['short_run_cpu_ms']:.2f} ms CPU, ceiling "
                  f"{r['ceiling_runs_per_s']:.0f} runs/s, {100 * r['share_of_ceiling']:.0f} % of it (load {r['load']})")
        print(f"{name}: median {side['median_runs_per_s']:.1f} runs/s, {100 * side['median_share_of_ceiling']:.0f} % "
              f"of the ceiling")
        if "sweep_over_jobs" in side:
            print(f"{name}: one job per run: median {side['median_jobs_runs_per_s']:.1f} runs/s; "
                  f"the sweep is {side['sweep_over_jobs']:.1f} x faster, measured side by side")
    if args.old:
        print(f"new / old: {out['new_over_old']:.2f} x (median runs/s, alternating)")


if __name__ == "__main__":
    main()
