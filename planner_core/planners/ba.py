"""``"ba"``: an ablation of the paper's method, BA (11)–(16) alone proposing the waypoint.

One BA run with fixed alpha = ``ba_alpha`` and gamma = ``ba_gamma`` (no PSO over them),
``pso_particles × ba_bats`` bats for ``pso_iterations × ba_iterations`` iterations (PSO–BA's
budget): Algorithm 1's own kernel with a one-particle, one-iteration PSO, the same
``step_completion``, inside the same LS + ODA + escape loop as the paper's method.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from pydantic import Field

from planner_core.paper import optimiser
from planner_core.paper.method import Proposer, RobotPlanner, pso_ba_proposer
from planner_core.paper.optimiser import PsoBaConfig
from planner_core.planners.params import (
    BatParams,
    BudgetParams,
    FitnessParams,
    Gamma,
    OdaParams,
    OpenUnit,
    oda_config,
    optimiser_config,
)

__all__ = ["Ba", "BaParams", "ba_config", "ba_proposer"]


class BaParams(FitnessParams, BudgetParams, BatParams, OdaParams):
    """``"ba"``'s settings: PSO–BA's fitness, sizes (they set BA's budget) and bat constants,
    BA's fixed alpha and gamma, and the LS + ODA constants."""

    ba_alpha: OpenUnit = Field(0.9, description="alpha of (15), fixed (no PSO over it). Ours (Yang's usual 0.9).")
    ba_gamma: Gamma = Field(0.9, description="gamma of (16), fixed (no PSO over it). Ours (Yang's usual 0.9).")


def ba_config(params: BaParams) -> PsoBaConfig:
    """Algorithm 1's configuration reduced to one BA run with fixed alpha and gamma."""
    base = optimiser_config(params)
    a, g = float(params.ba_alpha), float(params.ba_gamma)
    return replace(base, pso_particles=1, pso_iterations=1, alpha_min=a, alpha_max=a, gamma_min=g, gamma_max=g,
                   ba_bats=int(params.pso_particles) * int(params.ba_bats),
                   ba_iterations=int(params.pso_iterations) * int(params.ba_iterations))


def ba_proposer(params: BaParams) -> Proposer:
    """BA alone's waypoint pick."""
    return pso_ba_proposer(ba_config(params), bool(params.step_completion))


class Ba(RobotPlanner):
    """BA alone, with fixed alpha and gamma and PSO–BA's budget, proposes the waypoint; the
    paper's LS + ODA around it (an ablation of the paper's method)."""

    Params = BaParams
    warm_up = staticmethod(optimiser.warm_up)

    def __init__(self, params: BaParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        p = params if params is not None else BaParams()
        super().__init__(oda_config(p, sensing_range=sensing_range, hard_margin=hard_margin), step, start, goal, rng,
                         proposer=ba_proposer(p), mode="ba")
