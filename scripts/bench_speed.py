"""CPU cost of the simulation, this checkout against an older one, side by side.

Prints, for this checkout and for ``--old`` (another checkout of the project with its own
``.venv``), each figure of the speed work:

* ``paper``: the paper scenario's chase (pso-ba, both robots), CPU ms per iteration;
* ``short``: a short run (the paper scenario, ``max_iterations`` 10), CPU ms per run,
  parse + run + the result's JSON, in process, as a sweep's worker runs it: the same map
  again (its geometry is built once per process and map);
* ``short-new-map``: the same, each run on a map of its own (every obstacle moved by a
  different millionth), as a one-off run pays it;
* ``scaling-1000`` / ``scaling-1000-static``: the bench's scaling worlds of 1000 obstacles
  (40 % of them moving / all static), CPU ms per iteration;
* ``random``: predictive (sensors, aim intercept) on the bench's first ``--random`` random
  chases, the median over them of the CPU ms per iteration.

Every figure is ``time.process_time`` (the process's own CPU time, which a shared, loaded
machine disturbs far less than wall time), the best of ``--repeat`` runs inside one process.
The two checkouts run alternately, one figure at a time, ``--rounds`` times each (old, new,
old, new, ...), so both see the same load; the table shows the best round of each and
old / new. Each side runs this same file as a worker with its own interpreter, so it works
on any checkout that has ``planner_core.run``, ``parse_scenario`` and ``clients.bench``::

    .venv/bin/python scripts/bench_speed.py --old /path/to/old/checkout
    make bench-speed OLD=/path/to/old/checkout
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

FIGURES = ("paper", "short", "short-new-map", "scaling-1000", "scaling-1000-static", "random")
UNITS = {"paper": "ms/iteration", "short": "ms/run", "short-new-map": "ms/run", "scaling-1000": "ms/iteration",
         "scaling-1000-static": "ms/iteration", "random": "ms/iteration (median)"}
_PREDICTIVE = {"algorithm": "predictive", "knowledge": "sensors", "aim": "intercept"}


def _docs(figure: str, n_random: int) -> list[dict[str, Any]]:
    from planner_core import scenarios

    if figure == "paper":
        return [scenarios.get("paper")]
    if figure in ("short", "short-new-map"):
        doc = copy.deepcopy(scenarios.get("paper"))
        doc["max_iterations"] = 10
        return [doc]
    if figure.startswith("scaling-1000"):
        from clients.bench import scaling_world

        return [scaling_world(1000, 0, moving_share=0.0) if figure.endswith("static") else scaling_world(1000, 0)]
    if figure == "random":
        from clients.bench import random_cases

        out = []
        for c in random_cases(n_random, 0):
            d = copy.deepcopy(c.doc)
            d["planner"] = {**d.get("planner", {}), **_PREDICTIVE}
            out.append(d)
        return out
    raise ValueError(f"figure: {figure!r} is not one of {FIGURES}")


def _moved(doc: dict[str, Any], d: float) -> dict[str, Any]:
    """``doc`` with every obstacle moved by (d, d): the same chase's cost on a map no run has had."""
    def shift(shape: dict[str, Any]) -> dict[str, Any]:
        out = dict(shape)
        for key in ("center", "min", "max"):
            if key in out:
                out[key] = [out[key][0] + d, out[key][1] + d]
        if "points" in out:
            out["points"] = [[x + d, y + d] for x, y in out["points"]]
        return out

    return {**doc, "static_obstacles": [shift(s) for s in doc.get("static_obstacles", [])],
            "dynamic_obstacles": [{**o, "shape": shift(o["shape"])} for o in doc.get("dynamic_obstacles", [])]}


def measure(figure: str, repeat: int, n_random: int) -> dict[str, Any]:
    """One figure in this process: the best of ``repeat`` CPU times (median over chases for
    ``random``)."""
    from planner_core import parse_scenario, run, scenarios

    run(parse_scenario(scenarios.get("paper")))  # compile or load the kernels outside the measurement
    per_doc = []
    iterations = 0
    for doc in _docs(figure, n_random):
        best = float("inf")
        sc = parse_scenario(doc)
        for k in range(repeat):
            t = time.process_time()
            if figure.startswith("short"):  # the whole of a run as a sweep's worker does it
                one = _moved(doc, 1e-6 * (len(per_doc) * repeat + k + 1)) if figure == "short-new-map" else doc
                t = time.process_time()
                r = run(parse_scenario(one))
                r.model_dump_json()
                best = min(best, time.process_time() - t)
            else:
                r = run(sc)
                best = min(best, (time.process_time() - t) / max(r.iterations, 1))
            iterations = r.iterations
        per_doc.append(1000.0 * best)
    value = statistics.median(per_doc)
    return {"figure": figure, "cpu_ms": round(value, 4), "iterations": iterations, "runs": len(per_doc)}


def _worker(checkout: Path, figure: str, repeat: int, n_random: int) -> dict[str, Any]:
    python = checkout / ".venv" / "bin" / "python"
    cmd = [str(python), str(Path(__file__).resolve()), "--worker", figure,
           "--repeat", str(repeat), "--random", str(n_random)]
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    out = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{checkout}: {figure} failed:\n{out.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def _commit(checkout: Path) -> str:
    out = subprocess.run(["git", "-C", str(checkout), "rev-parse", "--short", "HEAD"],
                         capture_output=True, text=True, check=False)
    return out.stdout.strip() or "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", type=Path, help="the older checkout (with its own .venv) to compare with")
    ap.add_argument("--figures", default=",".join(FIGURES), help=f"comma-separated, of {', '.join(FIGURES)}")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of old and new per figure")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure inside one process (the best counts)")
    ap.add_argument("--random", type=int, default=60, help="random chases for the 'random' figure")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(measure(args.worker, args.repeat, args.random)))
        return
    new = Path(__file__).resolve().parent.parent
    sides = [("old", args.old.resolve()), ("new", new)] if args.old else [("new", new)]
    print(f"machine: {os.uname().nodename}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; "
          + ", ".join(f"{name} {path} at {_commit(path)}" for name, path in sides), flush=True)
    print(f"{'figure':22} {'unit':24} " + " ".join(f"{name:>10}" for name, _ in sides)
          + ("   old/new" if args.old else ""), flush=True)
    for figure in [f.strip() for f in args.figures.split(",") if f.strip()]:
        best: dict[str, float] = {}
        for _ in range(args.rounds):
            for name, path in sides:
                r = _worker(path, figure, args.repeat, args.random)
                best[name] = min(best.get(name, float("inf")), float(r["cpu_ms"]))
        line = f"{figure:22} {UNITS.get(figure, ''):24} " + " ".join(f"{best[name]:10.3f}" for name, _ in sides)
        if args.old:
            line += f"   {best['old'] / best['new']:7.2f}x"
        print(line, flush=True)


if __name__ == "__main__":
    sys.exit(main())
