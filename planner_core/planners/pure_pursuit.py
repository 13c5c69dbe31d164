"""``"pure-pursuit"``: the waypoint is one step straight at the goal, inside the paper's LS +
ODA + escape loop."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner_core.paper.method import RobotPlanner
from planner_core.planners.params import OdaParams, oda_config

__all__ = ["PurePursuit", "PurePursuitParams", "pure_pursuit_proposer"]


class PurePursuitParams(OdaParams):
    """``"pure-pursuit"``'s settings: the LS + ODA constants."""


def pure_pursuit_proposer(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
    """One step straight at the goal (the goal itself when within a step)."""
    d = goal - p
    dist = float(np.hypot(*d))
    if dist <= step:
        return np.array(goal, dtype=float)
    return np.asarray(p + d * (step / dist), dtype=float)


class PurePursuit(RobotPlanner):
    """Straight at the goal, one step at a time; the paper's LS + ODA around it."""

    Params = PurePursuitParams

    def __init__(self, params: PurePursuitParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        p = params if params is not None else PurePursuitParams()
        super().__init__(oda_config(p, sensing_range=sensing_range, hard_margin=hard_margin), step, start, goal, rng,
                         proposer=pure_pursuit_proposer, mode="pure-pursuit")
