"""Load and soak figures of ``pathchase serve --workers 2`` (issue 11), on 127.0.0.1 only.

    .venv/bin/python scripts/soak_service.py load            # the overload burst
    .venv/bin/python scripts/soak_service.py soak --jobs 10000 --retention 5
    .venv/bin/python scripts/soak_service.py sweeps [--only grid admission deadline results retention]

``load``: 300 concurrent ``POST /v1/jobs``, then 250 concurrent GETs (a job, the list,
``/readyz``) and 150 concurrent SSE streams at once; counts the answers by status (none may be
>= 500), checks that every accepted job succeeds and that every stream ends with ``end``.

``soak``: N short jobs (``max_iterations`` 10) through the service, at most ``--window`` in
flight, with ``PATHCHASE_RETENTION_S`` small: counts lost jobs and errors, compares every
100th result with a local ``planner_core.run``, and samples the RSS of the API process and of
the workers, and Redis' ``used_memory`` and key count, every 1,000 jobs.

``sweeps``: sweeps held to the limits of jobs (issue 24), each figure on its own server:

* ``grid``: ``POST /v1/sweeps`` of 4 grid paths × 100 values (10^8 runs): the answer's time,
  the API's RSS growth, and ``/healthz`` answered meanwhile;
* ``admission``: ``PATHCHASE_MAX_QUEUED=20``, 50 concurrent sweep POSTs: answers by status,
  batches queued (the sum of ``batches_released``, the queue's length), a job's POST after;
* ``deadline``: ``PATHCHASE_JOB_TIMEOUT_S=10``, one batch of a short run and an endless one (a
  static target boxed in by four rectangles, ``max_iterations`` 100000): the seconds until the
  sweep ends, both runs' outcome, RQ's failed attempts;
* ``results``: ``POST /v1/jobs`` timed alone, then while 45 concurrent ``GET .../runs/0/result``
  of a run of several seconds wait; then 45 clients leave a longer run's result after 3 s: the
  API's CPU seconds in the 10 s after, and whether the worker abandoned the computation;
* ``retention``: ``PATHCHASE_RETENTION_S=5``, a finished sweep (with a kept result) and a
  cancelled one: their keys before, and the seconds until none is left.

Each prints a JSON document of its figures (``--out FILE`` also writes it).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
PATHCHASE = str(Path(sys.executable).parent / "pathchase")

SHORT: dict[str, Any] = {
    "name": "soak",
    "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [30, 20], "radius": 5}],
    "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0},
    "chaser": {"start": [8, 20], "step": 1.5},
    "max_iterations": 10,
    "seed": 0,
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Serve:
    """``pathchase serve --workers N`` on a temporary data dir (its own process group)."""

    def __init__(self, workers: int, env: dict[str, str]) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="pathchase-soak-"))
        self.data = self.tmp / "data"
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = open(self.tmp / "serve.log", "ab")
        full_env = dict(os.environ, PATHCHASE_LOG_LEVEL="WARNING", **env)
        self.proc = subprocess.Popen(
            [PATHCHASE, "serve", "--host", "127.0.0.1", "--port", str(self.port), "--workers", str(workers),
             "--data-dir", str(self.data)],
            stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=full_env, start_new_session=True,
        )
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SystemExit(f"serve exited: {(self.tmp / 'serve.log').read_text()[-2000:]}")
            try:
                if httpx.get(self.url + "/readyz", timeout=1).status_code == 200 and \
                        f"pathchase_workers {workers}.0" in httpx.get(self.url + "/metrics", timeout=2).text:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise SystemExit("serve did not become ready")

    def children(self) -> list[int]:
        return list(json.loads((self.data / "serve.json").read_text())["children"])

    def redis(self) -> Any:
        import redis

        return redis.Redis(unix_socket_path=str(self.data / "redis.sock"))

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


def rss_mb(pid: int) -> float:
    import psutil

    return float(psutil.Process(pid).memory_info().rss) / 2**20


# --------------------------------------------------------------------------------------- load


async def _load(url: str, posts: int, gets: int, streams: int) -> dict[str, Any]:
    limits = httpx.Limits(max_connections=posts + gets + streams + 10, max_keepalive_connections=0)
    statuses: Counter[str] = Counter()
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as c:
        async def post(i: int) -> str | None:
            r = await c.post("/v1/jobs", json=dict(SHORT, seed=i))
            statuses[f"POST {r.status_code}"] += 1
            return r.json()["id"] if r.status_code == 202 else None

        t0 = time.monotonic()
        ids = [i for i in await asyncio.gather(*(post(i) for i in range(posts))) if i]
        post_s = time.monotonic() - t0

        async def get(n: int) -> None:
            path = ("/v1/jobs/" + ids[n % len(ids)], "/v1/jobs", "/readyz")[n % 3]
            r = await c.get(path)
            statuses[f"GET {path.split('/')[-1] if n % 3 else 'job'} {r.status_code}"] += 1

        async def sse(n: int) -> bool:
            async with c.stream("GET", f"/v1/jobs/{ids[n % len(ids)]}/events") as r:
                statuses[f"SSE {r.status_code}"] += 1
                text = (await r.aread()).decode()
            return "event: end" in text

        t0 = time.monotonic()
        results = await asyncio.gather(*(get(n) for n in range(gets)), *(sse(n) for n in range(streams)))
        mixed_s = time.monotonic() - t0
        ended = sum(1 for r in results[gets:] if r)
        final: Counter[str] = Counter()
        deadline = time.monotonic() + 300
        pending = list(ids)
        while pending and time.monotonic() < deadline:
            recs = await asyncio.gather(*(c.get(f"/v1/jobs/{i}") for i in pending))
            pending = [i for i, r in zip(pending, recs, strict=True) if r.json()["status"] not in ("succeeded", "failed", "cancelled")]
            if pending:
                await asyncio.sleep(0.5)
        for i in ids:
            final[(await c.get(f"/v1/jobs/{i}")).json()["status"]] += 1
    return {"answers": dict(sorted(statuses.items())), "accepted": len(ids), "final_status": dict(final),
            "streams_ended_with_end": ended, "streams": streams, "post_burst_s": round(post_s, 2),
            "mixed_burst_s": round(mixed_s, 2),
            "answers_5xx": sum(v for k, v in statuses.items() if int(k.rsplit(" ", 1)[1]) >= 500)}


def cmd_load(args: argparse.Namespace) -> dict[str, Any]:
    srv = Serve(2, {})
    try:
        out = asyncio.run(_load(srv.url, args.posts, args.gets, args.streams))
    finally:
        srv.stop()
    return {"mode": "load", **out}


# --------------------------------------------------------------------------------------- soak


def _local(seed: int) -> dict[str, Any]:
    from planner_core import run

    res = json.loads(json.dumps(run(dict(SHORT, seed=seed)).model_dump(mode="json"), allow_nan=False))
    res.pop("elapsed_s")
    return res


async def _soak(srv: Serve, jobs: int, window: int, seeds: int) -> dict[str, Any]:
    local = {s: _local(s) for s in range(seeds)}
    api_pid = srv.proc.pid
    redis_pid, *worker_pids = srv.children()
    r = srv.redis()
    samples: list[dict[str, Any]] = []
    counts: Counter[str] = Counter()
    mismatches = 0
    done = 0
    t0 = time.monotonic()
    # keep-alive expiry shorter than the server's (15 s): no reuse of a connection being closed
    limits = httpx.Limits(max_connections=window + 8, keepalive_expiry=2.0)
    async with httpx.AsyncClient(base_url=srv.url, timeout=60, limits=limits) as c:
        sem = asyncio.Semaphore(window)

        async def one(n: int) -> None:
            try:
                await _one(n)
            except httpx.TransportError as exc:  # counted as an error, never hidden
                counts[f"transport {type(exc).__name__}"] += 1

        async def _one(n: int) -> None:
            nonlocal done, mismatches
            async with sem:
                resp = await c.post("/v1/jobs", json=dict(SHORT, seed=n % seeds))
                while resp.status_code == 429:  # the queue is full: what a client does
                    await asyncio.sleep(float(resp.headers.get("retry-after", "1")))
                    resp = await c.post("/v1/jobs", json=dict(SHORT, seed=n % seeds))
                if resp.status_code != 202:
                    counts[f"submit {resp.status_code}"] += 1
                    return
                job_id = resp.json()["id"]
                deadline = time.monotonic() + 300
                status = "queued"
                while time.monotonic() < deadline:
                    rec = await c.get(f"/v1/jobs/{job_id}")
                    if rec.status_code != 200:
                        counts[f"status {rec.status_code}"] += 1
                        return
                    status = rec.json()["status"]
                    if status in ("succeeded", "failed", "cancelled"):
                        break
                    await asyncio.sleep(0.05)
                counts[status] += 1
                if status == "succeeded" and n % 100 == 0:
                    res = await c.get(f"/v1/jobs/{job_id}/result")
                    doc = res.json()
                    doc.pop("elapsed_s", None)
                    if doc != local[n % seeds]:
                        mismatches += 1
                done += 1
                if done % 1000 == 0:
                    info = r.info("memory")
                    samples.append({
                        "jobs": done, "s": round(time.monotonic() - t0, 1), "api_rss_mb": round(rss_mb(api_pid), 1),
                        "worker_rss_mb": [round(rss_mb(p), 1) for p in worker_pids if _alive(p)],
                        "redis_used_mb": round(info["used_memory"] / 2**20, 2), "redis_keys": int(r.dbsize()),
                    })
                    print(json.dumps(samples[-1]), file=sys.stderr, flush=True)

        await asyncio.gather(*(one(n) for n in range(jobs)))
    took = time.monotonic() - t0
    first, last = samples[0], samples[-1]

    def growth(a: float, b: float) -> float:
        return round(100.0 * (b - a) / a, 1)

    return {
        "jobs": jobs, "seconds": round(took, 1), "jobs_per_s": round(jobs / took, 1), "outcomes": dict(counts),
        "lost": jobs - counts["succeeded"] - counts["failed"] - counts["cancelled"],
        "errors": sum(v for k, v in counts.items() if k != "succeeded"), "result_mismatches": mismatches,
        "workers_restarted": sorted(set(srv.children()[1:]) - set(worker_pids)) != [],
        "api_rss_growth_pct": growth(first["api_rss_mb"], last["api_rss_mb"]),
        "worker_rss_growth_pct": [growth(a, b) for a, b in zip(first["worker_rss_mb"], last["worker_rss_mb"], strict=True)],
        "redis_used_mb_first_last": [first["redis_used_mb"], last["redis_used_mb"]],
        "samples": samples,
    }


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False


def cmd_soak(args: argparse.Namespace) -> dict[str, Any]:
    srv = Serve(2, {"PATHCHASE_RETENTION_S": str(args.retention)})
    try:
        out = asyncio.run(_soak(srv, args.jobs, args.window, args.seeds))
        time.sleep(args.retention + 3)  # everything finished is past its retention now
        out["redis_keys_after_retention"] = int(srv.redis().dbsize())
        out["redis_used_mb_after_retention"] = round(srv.redis().info("memory")["used_memory"] / 2**20, 2)
    finally:
        srv.stop()
    return {"mode": "soak", "retention_s": args.retention, "window": args.window, **out}


# --------------------------------------------------------------------------------------- sweeps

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
}


def _wait_sweep(c: httpx.Client, sid: str, timeout: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec: dict[str, Any] = c.get(f"/v1/sweeps/{sid}").json()
        if rec["status"] in ("succeeded", "failed", "cancelled"):
            return rec
        time.sleep(0.1)
    raise SystemExit(f"sweep {sid} did not end in {timeout} s")


def _sweep_grid() -> dict[str, Any]:
    srv = Serve(2, {})
    try:
        pid = srv.proc.pid
        spec = {"scenarios": ["paper"], "grid": {f"planner.x{i}": list(range(100)) for i in range(4)}}
        with httpx.Client(base_url=srv.url, timeout=60) as c:
            c.post("/v1/sweeps", json={"scenarios": ["paper"], "grid": {"planner.w1": [0.4]}})  # warm (422)
            before = rss_mb(pid)
            health: list[float] = []
            stop = [False]

            def probe() -> None:
                with httpx.Client(base_url=srv.url, timeout=60) as h:
                    while not stop[0]:
                        t = time.perf_counter()
                        h.get("/healthz")
                        health.append(time.perf_counter() - t)
                        time.sleep(0.005)

            import threading

            th = threading.Thread(target=probe)
            th.start()
            time.sleep(0.3)
            times = []
            for _ in range(5):
                t = time.perf_counter()
                r = c.post("/v1/sweeps", json=spec)
                times.append(time.perf_counter() - t)
            stop[0] = True
            th.join()
            after = rss_mb(pid)
        return {"status": r.status_code, "message": r.json()["detail"][0]["message"],
                "answer_ms": [round(1000 * x, 1) for x in times], "rss_growth_mb": round(after - before, 1),
                "healthz_max_ms": round(1000 * max(health), 1) if health else None, "body_bytes": len(json.dumps(spec))}
    finally:
        srv.stop()


async def _post_many(url: str, n: int, spec: dict[str, Any]) -> list[httpx.Response]:
    async with httpx.AsyncClient(base_url=url, timeout=60) as c:
        return list(await asyncio.gather(*(c.post("/v1/sweeps", json=spec) for _ in range(n))))


def _sweep_admission() -> dict[str, Any]:
    import threading

    srv = Serve(2, {"PATHCHASE_MAX_QUEUED": "20"})
    try:
        spec = {"scenarios": ["paper"], "seeds": {"start": 0, "count": 200}}
        conn = srv.redis()
        depths: list[int] = []
        stop = [False]

        def sample() -> None:
            while not stop[0]:
                depths.append(int(conn.llen("rq:queue:pathchase")))
                time.sleep(0.002)

        th = threading.Thread(target=sample)
        th.start()
        answers = asyncio.run(_post_many(srv.url, 50, spec))
        stop[0] = True
        th.join()
        accepted = [a.json() for a in answers if a.status_code == 202]
        depth = int(conn.llen("rq:queue:pathchase"))
        # what the workers took meanwhile: every batch ever queued is queued, running or done
        taken = sum(int(conn.scard(f"pathchase:sweep:{a['id']}:done")) for a in accepted) + int(
            conn.zcard("rq:wip:pathchase"))
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            job = c.post("/v1/jobs", json=SHORT).status_code
            for a in accepted:
                c.post(f"/v1/sweeps/{a['id']}/cancel")
        return {"limit": 20, "answers": dict(Counter(a.status_code for a in answers)),
                "batches_queued_by_accepted": sum(a["batches_released"] for a in accepted),
                "batches_of_accepted": sum(a["batches"] for a in accepted), "queue_depth_after": depth,
                "queue_depth_max_sampled": max(depths), "depth_samples": len(depths), "taken_by_workers_meanwhile": taken,
                "a_429_says": next((a.json()["detail"][0]["message"] for a in answers if a.status_code == 429), None),
                "job_post_after": job}
    finally:
        srv.stop()


def _sweep_deadline() -> dict[str, Any]:
    timeout = 10
    srv = Serve(2, {"PATHCHASE_JOB_TIMEOUT_S": str(timeout)})
    try:
        spec = {"scenarios": [SHORT], "variants": [{}, BOXED]}
        with httpx.Client(base_url=srv.url, timeout=30) as c:
            t = time.monotonic()
            sweep = c.post("/v1/sweeps", json=spec).json()
            rec = _wait_sweep(c, sweep["id"], 200)
            took = time.monotonic() - t
            runs = c.get(f"/v1/sweeps/{sweep['id']}/runs").json()
        return {"timeout_s": timeout, "batches": sweep["batches"], "sweep_ended_after_s": round(took, 2),
                "status": rec["status"], "runs": [{k: r[k] for k in ("index", "outcome", "error")} for r in runs],
                "rq_failed_attempts": int(srv.redis().zcard("rq:failed:pathchase"))}
    finally:
        srv.stop()


async def _results(url: str, sid: str, index: int, clients: int, leave_after: float) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=url, timeout=leave_after) as c:
        async def one() -> str:
            try:
                return str((await c.get(f"/v1/sweeps/{sid}/runs/{index}/result")).status_code)
            except httpx.TimeoutException:
                return "left"

        async def posts() -> list[float]:
            out = []
            async with httpx.AsyncClient(base_url=url, timeout=60) as p:
                for _ in range(8):
                    await asyncio.sleep(0.5)
                    t = time.perf_counter()
                    r = await p.post("/v1/jobs", json=SHORT)
                    out.append(time.perf_counter() - t)
                    assert r.status_code == 202, r.text
            return out

        got = await asyncio.gather(posts(), *(one() for _ in range(clients)))
        return {"job_post_s": [round(x, 3) for x in got[0]], "result_answers": dict(Counter(got[1:]))}


def _sweep_results() -> dict[str, Any]:
    import psutil

    from service.sweeps.results import WANT_TTL_S

    srv = Serve(2, {})
    try:
        # run 0 about as long as the (9.4 s), run 1 longer: its result is abandoned
        spec = {"scenarios": [dict(BOXED, name="boxed")], "grid": {"max_iterations": [600, 1500]}}
        with httpx.Client(base_url=srv.url, timeout=60) as c:
            sweep = c.post("/v1/sweeps", json=spec).json()
            rec = _wait_sweep(c, sweep["id"], 600)
            run_s = [r["elapsed_s"] for r in c.get(f"/v1/sweeps/{sweep['id']}/runs").json()]
        api = psutil.Process(srv.proc.pid)
        conn = srv.redis()
        baseline = asyncio.run(_results(srv.url, sweep["id"], 0, 0, leave_after=30.0))["job_post_s"]
        waited = asyncio.run(_results(srv.url, sweep["id"], 0, 45, leave_after=30.0))
        left = asyncio.run(_results(srv.url, sweep["id"], 1, 45, leave_after=3.0))
        cpu0 = sum(api.cpu_times()[:2])
        time.sleep(10)
        cpu1 = sum(api.cpu_times()[:2])
        time.sleep(WANT_TTL_S)
        return {"run_elapsed_s": run_s, "status": rec["status"], "job_post_s_with_no_result_request": baseline,
                "waiting_clients": waited, "leaving_clients": left,
                "api_cpu_s_in_10_s_after_they_left": round(cpu1 - cpu0, 2),
                "run_1_result_kept": bool(conn.exists(f"pathchase:sweep:{sweep['id']}:result:1")),
                "workers_busy_after_abandon": int(conn.zcard("rq:wip:pathchase"))}
    finally:
        srv.stop()


def _sweep_retention() -> dict[str, Any]:
    srv = Serve(2, {"PATHCHASE_RETENTION_S": "5"})
    try:
        conn = srv.redis()

        def keys(sid: str) -> int:
            return len(list(conn.scan_iter(match=f"*{sid}*", count=10_000)))

        with httpx.Client(base_url=srv.url, timeout=60) as c:
            done = c.post("/v1/sweeps", json={"scenarios": [SHORT], "seeds": [1, 2]}).json()["id"]
            cancelled = c.post("/v1/sweeps", json={"scenarios": ["paper"], "seeds": {"start": 0, "count": 100}}).json()["id"]
            time.sleep(0.5)
            c.post(f"/v1/sweeps/{cancelled}/cancel")
            _wait_sweep(c, done, 60)
            assert c.get(f"/v1/sweeps/{done}/runs/0/result").status_code == 200
            before = {"finished": keys(done), "cancelled": keys(cancelled)}
            t = time.monotonic()
            while keys(done) or keys(cancelled):
                if time.monotonic() - t > 60:
                    break
                time.sleep(0.2)
            gone_after = time.monotonic() - t
            answers = {p: c.get(f"/v1/sweeps/{done}{p}").status_code for p in ("", "/rows", "/runs", "/runs/0/result")}
        return {"retention_s": 5, "keys_before": before, "keys_after": {"finished": keys(done), "cancelled": keys(cancelled)},
                "all_gone_after_s": round(gone_after, 1), "answers_after": answers}
    finally:
        srv.stop()


SWEEP_FIGURES = {"grid": _sweep_grid, "admission": _sweep_admission, "deadline": _sweep_deadline,
                 "results": _sweep_results, "retention": _sweep_retention}


def cmd_sweeps(args: argparse.Namespace) -> dict[str, Any]:
    names = args.only or list(SWEEP_FIGURES)
    return {"mode": "sweeps", **{name: SWEEP_FIGURES[name]() for name in names}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    lo = sub.add_parser("load")
    lo.add_argument("--posts", type=int, default=300)
    lo.add_argument("--gets", type=int, default=250)
    lo.add_argument("--streams", type=int, default=150)
    so = sub.add_parser("soak")
    so.add_argument("--jobs", type=int, default=10_000)
    so.add_argument("--window", type=int, default=32, help="jobs in flight at most")
    so.add_argument("--retention", type=int, default=5, help="PATHCHASE_RETENTION_S of the service")
    so.add_argument("--seeds", type=int, default=20)
    sw = sub.add_parser("sweeps")
    sw.add_argument("--only", nargs="*", choices=list(SWEEP_FIGURES), help="some of the figures (default: all)")
    for p in (lo, so, sw):
        p.add_argument("--out", type=Path)
    args = ap.parse_args()
    out = {"load": cmd_load, "soak": cmd_soak, "sweeps": cmd_sweeps}[args.cmd](args)
    text = json.dumps(out, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
