"""``"pso-ba"``: the paper's method, PSO–BA + LS + ODA (§4–§5), as a planner.

The method itself is :class:`~planner_core.paper.method.RobotPlanner` with Algorithm 1's pick
(:func:`~planner_core.paper.optimiser.pso_ba_pick`); this module gives it its settings
(:class:`~planner_core.planners.params.PsoBaParams`, every tuning constant of the paper with
its equation numbers) and the planner interface of docs/plugins.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner_core.paper import optimiser
from planner_core.paper.method import PSO_BA, RobotPlanner, pso_ba_proposer
from planner_core.planners.params import PsoBaParams, oda_config, optimiser_config

__all__ = ["PsoBa"]


class PsoBa(RobotPlanner):
    """The paper's method: PSO–BA proposes the waypoint, LS repairs it, ODA follows walls.

    PSO (9)–(10) searches BA's alpha and gamma; each particle runs BA (11)–(16) over waypoints
    within the step, scored by the fitness (1)–(6); LS (17)–(22) repairs an infeasible pick; ODA
    (23)–(24) follows a sensed wall round an obstacle in the way; an escape move is the last
    resort. Every constant is a setting (:class:`~planner_core.planners.params.PsoBaParams`).
    """

    Params = PsoBaParams
    warm_up = staticmethod(optimiser.warm_up)

    def __init__(self, params: PsoBaParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        p = params if params is not None else PsoBaParams()
        super().__init__(oda_config(p, sensing_range=sensing_range, hard_margin=hard_margin), step, start, goal, rng,
                         proposer=pso_ba_proposer(optimiser_config(p), bool(p.step_completion)), mode=PSO_BA)
