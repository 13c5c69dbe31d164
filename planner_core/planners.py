"""Planners selectable as ``planner.algorithm`` (one registry, one interface).

A planner is built per robot by :func:`make_planner` and answers ``plan(world, p, goal, k) ->
(next position or None, mode)``. Every planner obeys the same invariant: an emitted move
satisfies :func:`~planner_core.repair.valid_moves`; ``None`` means no collision-free move
exists (the run then ends ``failed``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from planner_core.method import RobotPlanner
from planner_core.world import World


class Planner(Protocol):
    def plan(self, world: World, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]: ...


#: (settings, step, start, first goal, rng) -> Planner
Factory = Callable[[Any, float, np.ndarray, np.ndarray, np.random.Generator], Planner]

PLANNERS: dict[str, Factory] = {
    "pso-ba": lambda settings, step, start, goal, rng: RobotPlanner(settings, step, start, goal, rng),
}

from planner_core import baselines  # noqa: E402  (pso, ba, pure-pursuit, apf, visibility)
from planner_core import optimiser  # noqa: E402

PLANNERS.update(baselines.FACTORIES)

# The compiled kernels each planner uses; compiling is a one-off per process, not run time.
_KERNELS: dict[str, tuple[Callable[[], None], ...]] = {
    "pso-ba": (optimiser.warm_up,),
    "ba": (optimiser.warm_up,),
    "pso": (baselines.warm_up,),
}


def warm_up(algorithms: set[str] | None = None) -> None:
    """Compile (or load from numba's on-disk cache) the kernels of these planners (all: None)."""
    for name in sorted(PLANNERS if algorithms is None else algorithms):
        for kernel in _KERNELS.get(name, ()):
            kernel()


def make_planner(settings: Any, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator) -> Planner:
    """The planner named by ``settings.algorithm``, for one robot."""
    return PLANNERS[settings.algorithm](settings, float(step), start, first_goal, rng)
