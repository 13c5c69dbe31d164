"""The chase loop (spec §1): dynamic obstacles move, then both robots plan and move.

Each robot is driven by a :class:`RobotPlanner`: PSO–BA proposes the next waypoint within the
robot's step, LS repairs it when infeasible, ODA wall following takes over when an obstacle is
sensed on the way to the goal, and :func:`~planner_core.avoidance.escape` is the last resort.
Whatever proposes a move, it is emitted only if :func:`~planner_core.repair.valid_moves` holds,
so no emitted move collides. The target's goal is its own fixed goal; the chaser's goal is the
target's position at the start of the iteration (both robots decide on the same observation).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner_core.avoidance import (
    OdaConfig,
    WallFollowing,
    blocking_obstacle,
    choose_side,
    comfortable,
    escape,
    leave_ok,
    wall_follow,
)
from planner_core.errors import Cancelled
from planner_core.metrics import robot_metrics
from planner_core.optimiser import PsoBaConfig, pso_ba_pick, warm_up
from planner_core.repair import feasible, repair, valid_moves
from planner_core.schema import Result, Scenario, parse_scenario
from planner_core.world import World

PSO_BA = "pso-ba"
ODA = "oda"


@dataclass(frozen=True)
class Progress:
    """What a ``callback`` receives after every iteration."""

    iteration: int
    max_iterations: int
    target: tuple[float, float]
    chaser: tuple[float, float]
    modes: dict[str, str]
    offsets: list[list[float]]


class RobotPlanner:
    """PSO–BA + LS + ODA for one robot (the paper's method, §4–§5)."""

    def __init__(self, settings: Any, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator) -> None:
        self.step = float(step)
        self.rng = rng
        self.opt: PsoBaConfig = settings.optimiser_config()
        self.step_completion = bool(settings.step_completion)
        self.oda = OdaConfig(
            n_sensors=int(settings.n_sensors),
            sensing_range=float(settings.sensing_range),
            ds=float(settings.ds),
            ls_scale=float(settings.ls_scale),
            wall_distance=float(settings.wall_distance),
            memory_radius=float(settings.memory_radius),
            hard_margin=float(settings.hard_margin),
        )
        # ST of §2.1.2: the distance from the start to the destination.
        self.st0 = max(float(np.hypot(*(first_goal - start))), self.step)
        self.following: WallFollowing | None = None

    def _pso_ba_move(self, world: World, p: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray | None:
        ref = max(self.st0, float(np.hypot(*(goal - p))) + self.step)
        q, _ = pso_ba_pick(p, goal, self.step, ref, self.opt, self.rng, step_completion=self.step_completion)
        q = np.asarray(q, dtype=float)
        moving = float(np.hypot(*(q - p))) > 1e-9  # holding still at the goal needs no LS
        if moving and not feasible(world, p, q, k, self.oda.ls_scale)[0]:
            q = repair(world, p, q, k, self.oda.ls_scale, self.oda.ds)  # LS (21)–(22)
            if q is None:
                return None
        if valid_moves(world, p, q, k, self.oda.hard_margin)[0] and comfortable(world, q, k, self.oda)[0]:
            return q
        return None

    def plan(self, world: World, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The robot's next position at iteration k (``None``: no collision-free move exists)."""
        if self.following is not None and leave_ok(world, p, goal, k, self.following, self.oda):
            self.following = None
        if self.following is None:
            blocker = blocking_obstacle(world, p, goal, k, self.oda)
            if blocker is None:
                q = self._pso_ba_move(world, p, goal, k)
                if q is not None:
                    return q, PSO_BA
                # LS could not make the pick safe: follow the nearest static wall if one is
                # close, else (a moving obstacle is in the way) sidestep it.
                near = world.nearest_obstacle_point(p, k, self.oda.sensing_range, dynamic=False)
                blocker = near[2] if near is not None and near[0] < 2.0 * self.oda.wall_distance else None
            if blocker is not None:
                side = choose_side(world, p, goal, k, self.oda)
                self.following = WallFollowing(side=side, hit_point=p.copy(), obstacle=blocker)
        if self.following is None:
            return escape(world, p, goal, k, self.step, self.oda), ODA
        q = wall_follow(world, p, k, self.following, self.step, self.oda)
        if self.following.lost:
            self.following = None
        if q is not None and comfortable(world, q, k, self.oda)[0]:
            return q, ODA
        return escape(world, p, goal, k, self.step, self.oda), ODA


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

    ``callback`` is called after every iteration; ``should_stop`` is polled before every
    iteration and raises :class:`~planner_core.errors.Cancelled` when it returns true.
    Deterministic: the same scenario and seed give the same result, bit for bit (apart from
    ``elapsed_s``).
    """
    sc = scenario if isinstance(scenario, Scenario) else parse_scenario(scenario)
    warm_up()  # JIT compilation is a one-off per process, not part of a run's time
    t0 = time.perf_counter()
    world = World.from_scenario(sc)
    t_rng, c_rng = _rngs(int(sc.seed))
    tp = np.asarray(sc.target.start, dtype=float)
    cp = np.asarray(sc.chaser.start, dtype=float)
    tgoal = np.asarray(sc.target.goal, dtype=float)
    target = RobotPlanner(sc.target_planner, sc.target.step, tp, tgoal, t_rng)
    chaser = RobotPlanner(sc.planner, sc.chaser.step, cp, tp, c_rng)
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
        tq, tm = target.plan(world, tp, tgoal, k)
        cq, cm = chaser.plan(world, cp, tp, k)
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
