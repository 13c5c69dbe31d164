"""The batch plan: consecutive runs packed into queue jobs by their estimated cost.

Each batch is planned to take about :data:`BATCH_TARGET_S` by :func:`estimate_run_s`, shorter
for a small sweep so that every worker gets a share of its tail, and never more than
:data:`MAX_BATCH_RUNS` runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from service.sweeps.plan import Plan

#: A batch is planned to take about this long (seconds, by the estimate)...
BATCH_TARGET_S = 1.0
#: ...but a sweep shorter than ``TAIL_SHARES × workers`` batch targets gets smaller batches,
#: so that all workers share its end; never below this:
MIN_BATCH_S = 0.2
TAIL_SHARES = 8
MAX_BATCH_RUNS = 1_000


def _optimiser_budget(settings: Mapping[str, Any]) -> float:
    """The PSO–BA work per move relative to the defaults (5 × 5 particles × iterations, 10 × 10 bats × iterations)."""
    if settings.get("algorithm", "pso-ba") not in ("pso-ba", "pso", "ba"):
        return 0.0
    s = {"pso_particles": 5, "pso_iterations": 5, "ba_bats": 10, "ba_iterations": 10, **settings}
    return s["pso_particles"] * s["pso_iterations"] * s["ba_bats"] * s["ba_iterations"] / 2500.0


def estimate_run_s(doc: Mapping[str, Any]) -> float:
    """A run's expected wall time (s), from its document. Calibrated on this project's machine
    (2 cores, 2024, paper scenario ~1.1 ms per iteration of both robots with pso-ba): a fixed
    3 ms (world, metrics, scoring) plus iterations × (0.25 ms + the optimisers' share + 0.015 ms
    per moving and 0.01 ms per static obstacle). Iterations: the max_iterations, or fewer when
    the chaser should catch the target sooner (twice the straight-line distance over its step)."""
    chaser, target = doc.get("chaser") or {}, doc.get("target") or {}
    try:
        dist = math.dist(chaser["start"], target["start"])
        iters = min(float(doc.get("max_iterations", 1000)), 20.0 + 2.0 * dist / float(chaser["step"]))
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        iters = float(doc.get("max_iterations", 1000))
    per_iter_ms = (0.25 + 0.3 * _optimiser_budget(doc.get("planner") or {})
                   + 0.2 * _optimiser_budget(doc.get("target_planner") or {})
                   + 0.015 * len(doc.get("dynamic_obstacles") or []) + 0.01 * len(doc.get("static_obstacles") or []))
    return 0.003 + iters * per_iter_ms / 1000.0


def plan_batches(plan: Plan, workers: int = 1) -> list[tuple[int, int]]:
    """Consecutive run ranges ``[start, end)`` of about :data:`BATCH_TARGET_S` each by the estimate
    (smaller for a short sweep, so that ``workers`` share its tail)."""
    # one estimate per distinct document but the seed: the seed does not change the estimate
    cost: dict[tuple[int, ...], float] = {}

    def est(i: int) -> float:
        b, _, p, k, g, v = plan.decode(i)
        key = (b, p, k, g, v)
        if key not in cost:
            cost[key] = estimate_run_s(plan.document(i))
        return cost[key]

    costs = [est(i) for i in range(plan.total)]
    target = min(BATCH_TARGET_S, max(MIN_BATCH_S, sum(costs) / (TAIL_SHARES * max(1, workers))))
    batches: list[tuple[int, int]] = []
    start, acc = 0, 0.0
    for i, c in enumerate(costs):
        acc += c
        if acc >= target or i + 1 - start >= MAX_BATCH_RUNS:
            batches.append((start, i + 1))
            start, acc = i + 1, 0.0
    if start < plan.total:
        batches.append((start, plan.total))
    return batches
