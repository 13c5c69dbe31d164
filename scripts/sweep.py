#!/usr/bin/env python
"""Sweep generated scenarios through the planner and judge them with the independent checker.

    .venv/bin/python scripts/sweep.py --count 6
    .venv/bin/python scripts/sweep.py --families trap,busy --count 20 --seed 3 --jobs 2 \\
        --out /tmp/pathchase_failures

One line per case (family, name, outcome, iterations, chaser/target collisions counted by
``tests/core/independent_geometry.py``, elapsed), then a summary. A case fails when it is not
captured, has a collision, makes a step longer than the robot's step, its result document is
inconsistent with docs/result.md (``check_document``), or the run raised. With ``--out DIR`` each
failing case is written as ``DIR/<name>-s<seed>.scenario.json`` (feed it to ``pathchase run``)
and, when there is one, ``DIR/<name>-s<seed>.result.json``.

Exit code 0 when every case passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests" / "core"))  # independent_geometry
if str(REPO) not in sys.path:
    sys.path.insert(1, str(REPO))

import independent_geometry as ig  # noqa: E402

from planner_core.suites.generators import FAMILIES, generate  # noqa: E402


def run_case(family: str, seed: int, scenario: dict, timeout: float) -> dict:
    """Run one case (in a worker process) and judge it; the result document only on failure."""
    from planner_core.simulation import loop as simulation

    t0 = time.perf_counter()
    row: dict = {"family": family, "name": scenario["name"], "seed": seed, "notes": []}

    def should_stop() -> bool:
        return time.perf_counter() - t0 > timeout

    try:
        doc = simulation.run(scenario, should_stop=should_stop).model_dump(mode="json")
    except Exception as exc:  # noqa: BLE001 - a sweep reports every failure
        row.update(outcome="exception", iterations=-1, collisions={"chaser": -1, "target": -1},
                   elapsed=time.perf_counter() - t0, ok=False, scenario=scenario, result=None)
        row["notes"].append(f"{type(exc).__name__}: {exc}")
        row["traceback"] = traceback.format_exc()
        return row
    row.update(outcome=doc["outcome"], iterations=doc["iterations"],
               elapsed=time.perf_counter() - t0, elapsed_s=doc.get("elapsed_s"))
    ok = doc["outcome"] == "captured"
    if doc["outcome"] == "failed":
        row["notes"].append(f"error: {doc.get('error')}")
    row["collisions"] = {}
    for robot in ig.ROBOTS:
        details = ig.collision_details(doc, robot)
        row["collisions"][robot] = len(details)
        if details:
            ok = False
            k = next(iter(details))
            row["notes"].append(f"{robot} collides at {list(details)[:8]}"
                                f"{'...' if len(details) > 8 else ''}; first k={k}: "
                                f"{', '.join(details[k])} at {doc['trajectories'][robot][k]}")
        step = float(doc["scenario"][robot]["step"])
        longest = ig.max_step(doc, robot)
        if longest > step + 1e-9:
            ok = False
            row["notes"].append(f"{robot} step {longest:.6g} > {step}")
    try:
        ig.check_document(doc)
    except AssertionError as exc:
        ok = False
        row["notes"].append(f"check_document: {exc}")
    for robot in ig.ROBOTS:
        mine, theirs = ig.smoothness_deg(doc, robot), doc["metrics"][robot]["smoothness_deg"]
        if abs(mine - theirs) > 1e-6 * max(1.0, abs(mine)):
            row["notes"].append(f"(info) {robot} smoothness_deg {theirs:.6g} vs {mine:.6g}")
    row["ok"] = ok
    row["scenario"] = None if ok else scenario
    row["result"] = None if ok else doc
    return row


def _line(row: dict) -> str:
    c = row["collisions"]
    status = "ok  " if row["ok"] else "FAIL"
    line = (f"{status} {row['family']:<5} {row['name']:<10} s={row['seed']:<6} "
            f"{row['outcome']:<9} it={row['iterations']:>5}  coll c/t={c['chaser']}/{c['target']}  "
            f"{row['elapsed']:7.2f}s")
    if row["notes"]:
        line += "  | " + " | ".join(row["notes"])
    return line


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"comma-separated, from {','.join(FAMILIES)} (default: all)")
    ap.add_argument("--count", type=int, default=6, help="cases per family (default 6)")
    ap.add_argument("--seed", type=int, default=1, help="generator seed (default 1)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--out", type=Path, default=None, help="write failing cases here as JSON")
    ap.add_argument("--timeout", type=float, default=600.0,
                    help="stop a run after this many seconds (default 600)")
    ap.add_argument("--paper", action="store_true", help="also run the built-in paper scenario")
    args = ap.parse_args(argv)

    families = [f.strip() for f in args.families.split(",") if f.strip()]
    unknown = sorted(set(families) - set(FAMILIES))
    if unknown:
        ap.error(f"unknown families {unknown}; choose from {', '.join(FAMILIES)}")
    cases = [(f, args.seed, doc) for f in families for doc in generate(f, args.count, args.seed)]
    if args.paper:
        from planner_core import scenarios

        cases.insert(0, ("paper", args.seed, scenarios.get("paper")))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)

    rows = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(run_case, f, s, doc, args.timeout) for f, s, doc in cases]
        for fut in as_completed(futures):
            row = fut.result()
            rows.append(row)
            print(_line(row), flush=True)
            if not row["ok"] and args.out is not None:
                stem = args.out / f"{row['name']}-s{row['seed']}"
                stem.with_suffix(".scenario.json").write_text(json.dumps(row["scenario"], indent=1))
                if row["result"] is not None:
                    stem.with_suffix(".result.json").write_text(json.dumps(row["result"]))
                if row.get("traceback"):
                    stem.with_suffix(".traceback.txt").write_text(row["traceback"])
    wall = time.perf_counter() - t0

    print()
    print(f"{'family':<6} {'captured':>9} {'clean':>7} {'coll c/t':>9} {'median s':>9}")
    order = (["paper"] if args.paper else []) + families
    for fam in order:
        rs = [r for r in rows if r["family"] == fam]
        if not rs:
            continue
        cap = sum(r["outcome"] == "captured" for r in rs)
        clean = sum(r["ok"] for r in rs)
        cc = sum(max(r["collisions"]["chaser"], 0) for r in rs)
        tc = sum(max(r["collisions"]["target"], 0) for r in rs)
        med = sorted(r["elapsed"] for r in rs)[len(rs) // 2]
        print(f"{fam:<6} {cap:>4}/{len(rs):<4} {clean:>3}/{len(rs):<3} {cc:>4}/{tc:<4} {med:9.2f}")
    total = len(rows)
    captured = sum(r["outcome"] == "captured" for r in rows)
    collisions = sum(max(r["collisions"]["chaser"], 0) + max(r["collisions"]["target"], 0)
                     for r in rows)
    failed = sorted((r for r in rows if not r["ok"]), key=lambda r: (r["family"], r["name"]))
    print(f"captured {captured}/{total}, collisions total {collisions}, "
          f"clean {total - len(failed)}/{total}, wall {wall:.1f}s with {args.jobs} jobs")
    if failed:
        print("failing: " + ", ".join(f"{r['name']}(s{r['seed']})" for r in failed))
        if args.out is not None:
            print(f"failing documents in {args.out}")
    return 0 if not failed else 1


if __name__ == "__main__":
    sys.exit(main())
