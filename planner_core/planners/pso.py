"""``"pso"``: an ablation of the paper's method, PSO (9)–(10) alone proposing the waypoint.

PSO runs directly over waypoints in the step disc, ``pso_particles × ba_bats`` particles for
``pso_iterations × ba_iterations`` iterations (50 × 50: 2,550 fitness (6) evaluations, about
PSO–BA's ``pso_particles × pso_iterations × ba_bats × (1 + ba_iterations)``, 2,750 by
default), with the paper's c1, c2 and inertia, velocity clamped to one step, positions projected
onto the disc, and the same ``step_completion``; inside the same LS + ODA + escape loop as the
paper's method (:class:`~planner_core.paper.method.RobotPlanner`). A numba kernel, pinned down by
a numpy reference built from :mod:`planner_core.paper.optimiser`'s per-equation functions
(:func:`pso_pick_reference`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from planner_core.paper.fitness import fitness
from planner_core.paper.method import Proposer, RobotPlanner
from planner_core.paper.optimiser import (
    PsoBaConfig,
    _first_argmax,
    _fitness_scalar,
    _keep_better,
    _stretch_to_step,
    complete_step,
    project_to_disc,
    pso_velocity,
)
from planner_core.planners.params import BudgetParams, FitnessParams, OdaParams, PsoCoefficients, oda_config, optimiser_config

__all__ = ["Pso", "PsoParams", "draw_pso", "pso_budget", "pso_pick", "pso_pick_reference", "pso_proposer", "warm_up"]



def pso_budget(params: BudgetParams) -> tuple[int, int]:
    """(particles, iterations) of PSO alone: the hybrid's budget."""
    return (int(params.pso_particles) * int(params.ba_bats),
            int(params.pso_iterations) * int(params.ba_iterations))


def draw_pso(n: int, iters: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every random number of one PSO pick: initial (radius, angle) fractions, r1, r2 of (9)."""
    buf = rng.random(n * 2 + 2 * iters * n * 2)
    init = buf[: n * 2].reshape(n, 2)
    r1 = buf[n * 2 : n * 2 + iters * n * 2].reshape(iters, n, 2)
    r2 = buf[n * 2 + iters * n * 2 :].reshape(iters, n, 2)
    return init, r1, r2


@njit(cache=True)
def _pso_kernel(px: float, py: float, gx: float, gy: float, step: float, ref: float, goal_in_disc: bool,
                step_completion: bool, w1: float, w2: float, e: float, floor: float,
                c1: float, c2: float, inertia: float,
                init: np.ndarray, r1: np.ndarray, r2: np.ndarray) -> tuple[float, float, float]:
    n = init.shape[0]
    iters = r1.shape[0]
    x = np.empty((n, 2))
    v = np.zeros((n, 2))
    pb = np.empty((n, 2))
    pbf = np.empty(n)
    two_pi = 2.0 * math.pi
    for i in range(n):
        rad = step * math.sqrt(init[i, 0])
        ang = two_pi * init[i, 1]
        x[i, 0] = px + rad * math.cos(ang)
        x[i, 1] = py + rad * math.sin(ang)
    if goal_in_disc:
        x[0, 0] = gx
        x[0, 1] = gy
    gi = 0
    for i in range(n):
        pb[i, 0] = x[i, 0]
        pb[i, 1] = x[i, 1]
        pbf[i] = _fitness_scalar(x[i, 0], x[i, 1], px, py, gx, gy, ref, w1, w2, e, floor)
        if pbf[i] > pbf[gi]:
            gi = i
    for t in range(iters):
        gbx = pb[gi, 0]
        gby = pb[gi, 1]
        for i in range(n):
            for d in range(2):
                gbd = gbx if d == 0 else gby
                nv = inertia * v[i, d] + c1 * r1[t, i, d] * (pb[i, d] - x[i, d]) + c2 * r2[t, i, d] * (gbd - x[i, d])
                if nv > step:
                    nv = step
                elif nv < -step:
                    nv = -step
                v[i, d] = nv
                x[i, d] = x[i, d] + nv
            dx = x[i, 0] - px
            dy = x[i, 1] - py
            nn = math.sqrt(dx * dx + dy * dy)
            if nn > step:
                scale = step / nn
                x[i, 0] = px + dx * scale
                x[i, 1] = py + dy * scale
            f = _fitness_scalar(x[i, 0], x[i, 1], px, py, gx, gy, ref, w1, w2, e, floor)
            _keep_better(pb, pbf, i, x[i, 0], x[i, 1], f)
        gi = _first_argmax(pbf)
    bx, by, bf = pb[gi, 0], pb[gi, 1], pbf[gi]
    if step_completion and not goal_in_disc:
        bx, by, bf = _stretch_to_step(bx, by, bf, px, py, gx, gy, step, ref, w1, w2, e, floor)
    return bx, by, bf


def pso_pick(p: np.ndarray, goal: np.ndarray, step: float, ref: float, config: PsoBaConfig, n: int, iters: int,
             draws: tuple[np.ndarray, np.ndarray, np.ndarray], *, step_completion: bool = True) -> tuple[np.ndarray, float]:
    """PSO alone over waypoints in the step disc (numba kernel); returns (waypoint, fitness (6))."""
    init, r1, r2 = draws
    goal_in_disc = bool(math.hypot(goal[0] - p[0], goal[1] - p[1]) <= step)
    c = config
    x, y, f = _pso_kernel(float(p[0]), float(p[1]), float(goal[0]), float(goal[1]), float(step), float(ref),
                          goal_in_disc, bool(step_completion), float(c.w1), float(c.w2), float(c.e),
                          float(c.distance_floor), float(c.pso_c1), float(c.pso_c2), float(c.pso_inertia),
                          init, r1, r2)
    return np.array([x, y]), float(f)


def pso_pick_reference(p: np.ndarray, goal: np.ndarray, step: float, ref: float, config: PsoBaConfig,
                       draws: tuple[np.ndarray, np.ndarray, np.ndarray], *,
                       step_completion: bool = True) -> tuple[np.ndarray, float]:
    """:func:`pso_pick` in plain numpy from the per-equation functions (9), (10) and (6)."""
    init, r1, r2 = draws
    p = np.asarray(p, dtype=float)
    goal = np.asarray(goal, dtype=float)
    c = config

    def fit(pts: np.ndarray) -> np.ndarray:
        return fitness(pts, p, goal, ref, w1=c.w1, w2=c.w2, e=c.e, distance_floor=c.distance_floor)

    goal_in_disc = bool(np.hypot(*(goal - p)) <= step)
    rad = step * np.sqrt(init[:, 0])
    ang = 2.0 * math.pi * init[:, 1]
    x = np.stack([p[0] + rad * np.cos(ang), p[1] + rad * np.sin(ang)], axis=-1)
    if goal_in_disc:
        x[0] = goal
    v = np.zeros_like(x)
    pb, pbf = x.copy(), fit(x)
    for t in range(r1.shape[0]):
        gb = pb[int(np.argmax(pbf))]
        v = pso_velocity(v, x, pb, gb, r1[t], r2[t], c.pso_c1, c.pso_c2, c.pso_inertia, v_max=step)  # (9)
        x = project_to_disc(x + v, p, step)  # (10), then back into the step disc
        f = fit(x)
        better = f > pbf
        pb = np.where(better[:, None], x, pb)
        pbf = np.where(better, f, pbf)
    k = int(np.argmax(pbf))
    best, best_f = pb[k].copy(), float(pbf[k])
    if step_completion and not goal_in_disc:
        full = complete_step(best, p, step)
        ff = float(fit(full))
        if ff >= best_f:
            best, best_f = full, ff
    return best, best_f


def pso_proposer(params: PsoParams) -> Proposer:
    """PSO alone's waypoint pick with ``params``' coefficients and the hybrid's budget."""
    config = optimiser_config(params)
    n, iters = pso_budget(params)
    completion = bool(params.step_completion)

    def propose(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
        q, _ = pso_pick(p, goal, step, ref, config, n, iters, draw_pso(n, iters, rng), step_completion=completion)
        return q

    return propose


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the PSO kernel with a tiny call."""
    p, g = np.zeros(2), np.ones(2)
    pso_pick(p, g, 1.0, 2.0, PsoBaConfig(), 2, 1, draw_pso(2, 1, np.random.default_rng(0)))


class PsoParams(FitnessParams, BudgetParams, PsoCoefficients, OdaParams):
    """``"pso"``'s settings: PSO–BA's fitness, sizes (they set PSO's budget: ``pso_particles ×
    ba_bats`` particles for ``pso_iterations × ba_iterations`` iterations) and PSO coefficients,
    and the LS + ODA constants."""


class Pso(RobotPlanner):
    """PSO alone proposes the waypoint, with PSO–BA's budget; the paper's LS + ODA around it.

    An ablation of the paper's method (``planner_core.planners.pso``'s module doc).
    """

    Params = PsoParams
    warm_up = staticmethod(warm_up)

    def __init__(self, params: PsoParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        p = params if params is not None else PsoParams()
        super().__init__(oda_config(p, sensing_range=sensing_range, hard_margin=hard_margin), step, start, goal, rng,
                         proposer=pso_proposer(p), mode="pso")
