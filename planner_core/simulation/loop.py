"""The chase loop (spec §1): dynamic obstacles move, then both robots plan and move.

Each robot is driven by the planner its settings name (:mod:`planner_core.planners.registry`; by
default the paper's PSO–BA + LS + ODA of :mod:`planner_core.paper.method`). Whatever proposes a move,
it is emitted only if :func:`~planner_core.paper.repair.valid_moves` holds on what the planner knows.

The loop owns the truth (:class:`~planner_core.world.truth.World`); planners never see it. Each robot
has an :class:`~planner_core.world.observer.Observer` that, every iteration, gives its planner's
:class:`~planner_core.world.view.View` only what spec §9 allows (its own positions, the
target's observed positions for the chaser, the static obstacles per ``planner.knowledge``, the
moving obstacles where they are now). The first observation is of iteration 0, so a planner
has two observations of every moving obstacle it sees from the start when it first moves. The
target's goal is its own fixed goal; the chaser's goal is the target's position at the start
of the iteration (both robots decide on the same state of the world). Every move is executed
as emitted and checked against the truth by the metrics: a collision is counted, never hidden.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner_core.documents import Result, Scenario, parse_scenario
from planner_core.errors import Cancelled
from planner_core.planners.registry import make_planner, warm_up
from planner_core.simulation.metrics import robot_metrics
from planner_core.world.observer import Observer
from planner_core.world.truth import World


@dataclass(frozen=True)
class Progress:
    """What a ``callback`` receives after every iteration."""

    iteration: int
    max_iterations: int
    target: tuple[float, float]
    chaser: tuple[float, float]
    modes: dict[str, str]
    offsets: list[list[float]]


def _rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    target_ss, chaser_ss = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(target_ss), np.random.default_rng(chaser_ss)


def run(
    scenario: Scenario | Mapping[str, Any] | str | bytes,
    *,
    callback: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> Result:
    """Run one chase and return the ``pathchase.result/1`` document as a :class:`Result`.

    Deterministic: the same scenario and seed give the same result, bit for bit (apart from
    ``elapsed_s``).

    Args:
        scenario: a validated :class:`Scenario`, or a ``pathchase.scenario/1`` document (a
            mapping, or its JSON text) to validate first.
        callback: called after every iteration with a :class:`Progress` (the iteration, both
            robots' positions and modes, the moving obstacles' offsets).
        should_stop: polled before every iteration; when it returns true the run stops.

    Returns:
        The result document: ``outcome`` ``"captured"``, ``"timeout"`` (``max_iterations``
        reached) or ``"failed"`` (a robot had no collision-free move; ``error`` says which),
        the trajectories, modes and metrics.

    Raises:
        ScenarioError: the document is invalid (every offending field named).
        Cancelled: ``should_stop`` returned true.
    """
    sc = scenario if isinstance(scenario, Scenario) else parse_scenario(scenario)
    warm_up({sc.planner.algorithm, sc.target_planner.algorithm})  # JIT: once per process, not run time
    t0 = time.perf_counter()
    world = World.from_scenario(sc)
    t_rng, c_rng = _rngs(int(sc.seed))
    tp = np.asarray(sc.target.start, dtype=float)
    cp = np.asarray(sc.chaser.start, dtype=float)
    tgoal = np.asarray(sc.target.goal, dtype=float)
    target = make_planner(sc.target_planner, sc.target.step, tp, tgoal, t_rng)
    chaser = make_planner(sc.planner, sc.chaser.step, cp, tp, c_rng, chaser=True,
                          capture_radius=float(sc.capture_radius))
    t_obs = Observer(world, sc.target_planner.knowledge, sc.target_planner.sensing_range)
    c_obs = Observer(world, sc.planner.knowledge, sc.planner.sensing_range, chaser=True)
    t_obs.observe(0, tp)
    c_obs.observe(0, cp, tp)
    t_path, c_path = [tp], [cp]
    t_modes: list[str] = []
    c_modes: list[str] = []
    outcome, error, capture = "timeout", None, None
    radius = float(sc.capture_radius)
    if np.hypot(*(cp - tp)) <= radius:
        outcome, capture = "captured", 0
    k = 0
    while outcome == "timeout" and k < sc.max_iterations:
        if should_stop is not None and should_stop():
            raise Cancelled(f"run cancelled before iteration {k + 1}")
        k += 1
        tq, tm = target.plan(t_obs.observe(k, tp), tp, tgoal, k)
        cq, cm = chaser.plan(c_obs.observe(k, cp, tp), cp, tp, k)
        if tq is None or cq is None:
            who = "target" if tq is None else "chaser"
            outcome = "failed"
            error = f"{who}: no collision-free move at iteration {k} (boxed in by obstacles)"
            k -= 1
            break
        tp, cp = tq, cq
        t_path.append(tp)
        c_path.append(cp)
        t_modes.append(tm)
        c_modes.append(cm)
        if np.hypot(*(cp - tp)) <= radius:
            outcome, capture = "captured", k
        if callback is not None:
            callback(
                Progress(
                    iteration=k,
                    max_iterations=int(sc.max_iterations),
                    target=(float(tp[0]), float(tp[1])),
                    chaser=(float(cp[0]), float(cp[1])),
                    modes={"target": tm, "chaser": cm},
                    offsets=world.offset(k).tolist(),
                )
            )
    iterations = k
    t_arr, c_arr = np.asarray(t_path), np.asarray(c_path)
    offsets = world.offsets_until(iterations)
    metrics = {
        "target": robot_metrics(world, t_arr),
        "chaser": robot_metrics(world, c_arr),
    }
    elapsed = time.perf_counter() - t0
    return Result(
        scenario=sc,
        outcome=outcome,
        iterations=iterations,
        capture_iteration=capture,
        trajectories={"target": t_arr.tolist(), "chaser": c_arr.tolist()},
        dynamic_obstacle_offsets=offsets.tolist(),
        modes={"target": t_modes, "chaser": c_modes},
        metrics=metrics,
        elapsed_s=elapsed,
        error=error,
    )
