"""CPU cost per iteration of a few fixed chases, for comparing two versions side by side.

Runs the paper scenario and the bench's scaling worlds (10 and 1000 obstacles, 40 % of them
moving, and 1000 all static) with the default planner, each ``--repeat`` times, and prints
the fastest CPU time per iteration (``time.process_time``: the process's own CPU time, which a
shared, loaded machine disturbs far less than wall time). To compare two versions, run this
same file with each version's interpreter, alternating, e.g.::

    for i in 1 2 3; do
      /path/to/old/.venv/bin/python scripts/chase_cost.py --label old
      .venv/bin/python scripts/chase_cost.py --label new
    done

Options only the new version knows (``--planner``) are left out of the scenario when not
given, so the script runs on older checkouts too. ``--random N`` measures the bench's first N
``random`` chases instead and prints the median over them (the bench's own statistic), e.g.
``--random 24 --planner '{"algorithm": "predictive", "knowledge": "sensors", "aim": "intercept"}'``.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from typing import Any


def cases() -> list[tuple[str, dict[str, Any]]]:
    from clients.bench import scaling_world
    from planner_core import scenarios

    return [
        ("paper", scenarios.get("paper")),
        ("scaling-10", scaling_world(10, 0)),
        ("scaling-1000", scaling_world(1000, 0)),
        ("scaling-1000-static", scaling_world(1000, 0, moving_share=0.0)),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--label", default="this")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--planner", type=json.loads, default=None, help='e.g. \'{"knowledge": "map"}\'')
    ap.add_argument("--random", type=int, default=0, help="the first N random chases; print their median")
    args = ap.parse_args()
    from planner_core import parse_scenario, run

    run(parse_scenario(scenarios_paper()))  # compile the kernels outside the measurement
    out: dict[str, Any] = {"label": args.label}
    chosen = cases()
    if args.random:
        from clients.bench import random_cases

        chosen = [(c.name, c.doc) for c in random_cases(args.random, 0)]
    for name, doc in chosen:
        d = copy.deepcopy(doc)
        if args.planner:
            d["planner"] = {**d.get("planner", {}), **args.planner}
        sc = parse_scenario(d)
        best = float("inf")
        iterations = 0
        for _ in range(args.repeat):
            t = time.process_time()
            r = run(sc)
            best = min(best, (time.process_time() - t) / max(r.iterations, 1))
            iterations = r.iterations
        out[name] = {"iterations": iterations, "cpu_ms_per_iteration": round(1000.0 * best, 3)}
    if args.random:
        import statistics

        per = [v["cpu_ms_per_iteration"] for k, v in out.items() if k != "label"]
        out = {"label": args.label, "random": args.random, "median_cpu_ms_per_iteration": round(statistics.median(per), 3)}
    print(json.dumps(out))


def scenarios_paper() -> dict[str, Any]:
    from planner_core import scenarios

    return scenarios.get("paper")


if __name__ == "__main__":
    main()
