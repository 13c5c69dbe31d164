"""Measure PSO–BA pick time and quality against the budget (NP × IP × NB × IB).

    .venv/bin/python scripts/optimiser_budget.py [--cases 500] [--calls 2000] [--seed 0]

For each budget (pso_particles × pso_iterations × ba_bats × ba_iterations) it prints:
- the time per pick of :func:`planner_core.paper.optimiser.pso_ba_pick` (numba kernel after
  ``warm_up()``, random draws included), the median over ``--calls`` calls;
- the pick's quality in free space over ``--cases`` random cases (goal farther than one step):
  the angle error (degrees) between the move and the line to the goal, and the distance from
  the pick to the ideal point one step along that line, in % of the step (mean, p95, max).

Both with the step completion (the default of ``pso_ba_pick``) and without it (the literal
Algorithm 1). The output is the markdown tables of ``docs/optimiser_budget.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from planner_core.paper.optimiser import PsoBaConfig, pso_ba_pick, warm_up

BUDGETS: list[tuple[int, int, int, int]] = [
    (3, 3, 5, 5),
    (2, 2, 10, 10),
    (3, 3, 8, 8),
    (3, 3, 10, 10),
    (4, 3, 8, 8),
    (4, 3, 10, 10),
    (4, 4, 10, 10),
    (5, 4, 10, 10),
    (5, 5, 10, 10),
    (5, 5, 12, 12),
    (4, 3, 10, 15),
    (6, 6, 12, 12),
    (8, 8, 15, 15),
    (10, 10, 20, 20),
]


def random_cases(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Free-space cases in a 200 × 200 room: (position, goal, step, ref_distance).

    A fifth of the goals are close (1.05–5 steps away), where the distance term matters most;
    ST (``ref_distance``) is the current distance times U(1, 3), as for a robot partway from
    its start to the goal.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        p = rng.uniform(0.0, 200.0, 2)
        step = float(rng.uniform(0.5, 2.0))
        if rng.random() < 0.2:
            heading = rng.uniform(0.0, 2.0 * math.pi)
            dist = step * rng.uniform(1.05, 5.0)
            g = p + dist * np.array([math.cos(heading), math.sin(heading)])
        else:
            g = rng.uniform(0.0, 200.0, 2)
        d = float(np.linalg.norm(g - p))
        if d <= 1.05 * step:
            continue
        cases.append((p, g, step, d * float(rng.uniform(1.0, 3.0))))
    return cases


def errors(pick: np.ndarray, p: np.ndarray, g: np.ndarray, step: float) -> tuple[float, float]:
    """(angle error in degrees, distance to the ideal point in % of step)."""
    u = (g - p) / np.linalg.norm(g - p)
    m = pick - p
    angle = math.degrees(math.atan2(abs(m[0] * u[1] - m[1] * u[0]), m[0] * u[0] + m[1] * u[1]))
    miss = float(np.linalg.norm(pick - (p + step * u))) / step * 100.0
    return angle, miss


def measure(cfg: PsoBaConfig, cases: list, calls: int, seed: int,
            step_completion: bool) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    angles, misses = [], []
    for p, g, step, ref in cases:
        pick, _ = pso_ba_pick(p, g, step, ref, cfg, rng, step_completion=step_completion)
        a, m = errors(pick, p, g, step)
        angles.append(a)
        misses.append(m)
    times = []
    for k in range(calls):
        p, g, step, ref = cases[k % len(cases)]
        t0 = time.perf_counter_ns()
        pso_ba_pick(p, g, step, ref, cfg, rng, step_completion=step_completion)
        times.append(time.perf_counter_ns() - t0)
    a_arr, m_arr = np.array(angles), np.array(misses)
    return {
        "us": float(np.median(times)) / 1e3,
        "ang_mean": float(a_arr.mean()), "ang_p95": float(np.percentile(a_arr, 95)),
        "ang_max": float(a_arr.max()),
        "miss_mean": float(m_arr.mean()), "miss_p95": float(np.percentile(m_arr, 95)),
        "miss_max": float(m_arr.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=500)
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    warm_up()
    cases = random_cases(args.cases, args.seed)
    base = PsoBaConfig()
    for completion in (True, False):
        title = ("with the step completion (default)" if completion
                 else "literal Algorithm 1 (`step_completion=False`)")
        print(f"\n#### {title}\n")
        print("| NP×IP×NB×IB | evaluations | time/pick (µs) | angle mean (°) | angle p95 (°) "
              "| angle max (°) | miss mean (% step) | miss p95 (% step) | miss max (% step) |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for n_p, i_p, n_b, i_b in BUDGETS:
            cfg = dataclasses.replace(base, pso_particles=n_p, pso_iterations=i_p,
                                      ba_bats=n_b, ba_iterations=i_b)
            r = measure(cfg, cases, args.calls, args.seed + 1, completion)
            mark = " (default)" if cfg == base else ""
            print(f"| {n_p}×{i_p}×{n_b}×{i_b}{mark} | {cfg.evaluations} | {r['us']:.0f} "
                  f"| {r['ang_mean']:.3f} | {r['ang_p95']:.3f} | {r['ang_max']:.2f} "
                  f"| {r['miss_mean']:.3f} | {r['miss_p95']:.3f} | {r['miss_max']:.2f} |",
                  flush=True)

if __name__ == "__main__":
    main()
