"""Hashes of every run's trajectories and modes, for proving that a change leaves behaviour alone.

Runs the bench's suites (``paper``, ``random``, ``movingai``, ...) with each planner under each
knowledge value and aim, and writes one JSON line per run: suite, case, planner label, capture
iteration and the SHA-256 of the result's trajectories, modes and dynamic-obstacle offsets (the
numbers as the result document holds them). It uses only what every version of the project has
(``clients.bench.build_suite`` / ``with_planner``, ``planner_core.run``), so the same file runs
on an older checkout with that checkout's interpreter::

    /path/to/old/.venv/bin/python scripts/trajectory_hashes.py --out old.jsonl
    .venv/bin/python scripts/trajectory_hashes.py --out new.jsonl
    .venv/bin/python scripts/trajectory_hashes.py --compare old.jsonl new.jsonl

``--compare`` prints the runs whose hash or capture iteration differ, the share of identical
capture iterations, and exits 1 if any hash differs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

DEFAULT_PLANNERS = "pso-ba,pso,ba,pure-pursuit,apf,visibility,ompl,predictive,predictive-pso-ba"


def digest(result: dict[str, Any]) -> str:
    """SHA-256 of what a run did: both trajectories, both robots' modes, the obstacles' offsets."""
    what = {k: result.get(k) for k in ("trajectories", "modes", "dynamic_obstacle_offsets", "outcome", "iterations")}
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()


def _one(task: tuple[str, str, dict[str, Any], str]) -> dict[str, Any]:
    from clients.bench import with_planner
    from planner_core import parse_scenario, run

    suite, case, doc, label = task
    result = run(parse_scenario(with_planner(doc, label))).model_dump(mode="json")
    return {"suite": suite, "case": case, "planner": label, "outcome": result["outcome"],
            "capture_iteration": result.get("capture_iteration"), "hash": digest(result)}


def tasks(suites: Sequence[str], counts: dict[str, int], planners: Sequence[str], knowledge: Sequence[str],
          aims: Sequence[str], data: str | None) -> list[tuple[str, str, dict[str, Any], str]]:
    from clients.bench import build_suite, variant

    out = []
    for suite in suites:
        for case in build_suite(suite, counts.get(suite), 0, data):
            for p in planners:
                for kn in knowledge:
                    for aim in aims:
                        out.append((suite, case.name, case.doc, variant(p, kn, aim)))
    return out


def compare(old_path: str, new_path: str) -> int:
    def load(path: str) -> dict[tuple[str, str, str], dict[str, Any]]:
        with open(path, encoding="utf-8") as fh:
            return {(r["suite"], r["case"], r["planner"]): r for r in map(json.loads, fh) if r}

    old, new = load(old_path), load(new_path)
    common = sorted(set(old) & set(new))
    differ = [k for k in common if old[k]["hash"] != new[k]["hash"]]
    same_capture = sum(old[k]["capture_iteration"] == new[k]["capture_iteration"] for k in common)
    for k in differ:
        print(f"differs: {'/'.join(k)}: capture {old[k]['capture_iteration']} -> {new[k]['capture_iteration']}")
    only = len(set(old) ^ set(new))
    print(f"{len(common)} runs compared ({only} in one file only): {len(common) - len(differ)} identical, "
          f"{len(differ)} differ; capture iteration identical in {same_capture} ({100.0 * same_capture / max(1, len(common)):.1f} %)")
    return 1 if differ else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suites", default="paper,random,movingai")
    ap.add_argument("--count", action="append", default=[], metavar="SUITE=N",
                    help="cases of a suite (default: paper=1, random=60, the bench's default otherwise)")
    ap.add_argument("--planners", default=DEFAULT_PLANNERS)
    ap.add_argument("--knowledge", default="sensors,map")
    ap.add_argument("--aim", default="target,intercept")
    ap.add_argument("--data", default=None, help="the benchmark data folder (movingai/, barn/), if not the packaged one")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default="-")
    ap.add_argument("--compare", nargs=2, metavar=("OLD", "NEW"))
    args = ap.parse_args()
    if args.compare:
        return compare(*args.compare)
    counts = {"paper": 1, "random": 60}
    for item in args.count:
        name, _, n = item.partition("=")
        counts[name] = int(n)
    todo = tasks(args.suites.split(","), counts, args.planners.split(","), args.knowledge.split(","),
                 args.aim.split(","), args.data)
    out = sys.stdout if args.out == "-" else open(args.out, "w", encoding="utf-8")
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(_one, todo, chunksize=4):
            out.write(json.dumps(row) + "\n")
            out.flush()
    if out is not sys.stdout:
        out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
