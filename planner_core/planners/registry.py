"""Planners selectable as ``planner.algorithm`` (one registry, one interface).

A planner is built per robot by :func:`make_planner` and answers ``plan(view, p, goal, k) ->
(next position or None, mode)``. It sees the world only through ``view``, a
:class:`~planner_core.world.view.View` of what its robot has observed (spec §9), never the
simulation's :class:`~planner_core.world.truth.World`. Every planner obeys the same invariant: an
emitted move satisfies :func:`~planner_core.paper.repair.valid_moves` on what it knows (which, with
the knowledge rules, keeps it collision-free in the truth; the simulation counts any collision
anyway); ``None`` means no collision-free move exists (the run then ends ``failed``).
For the chaser, ``planner.aim = "intercept"`` wraps any planner in
:class:`~planner_core.planners.aim.Aimed`, which hands it the meeting point as its goal.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from planner_core.geometry import obstacles, packed, segment_visibility
from planner_core.paper import optimiser
from planner_core.paper.method import RobotPlanner
from planner_core.planners import baselines, predictive
from planner_core.planners.aim import Aimed
from planner_core.planners.ompl_planner import OmplPlanner  # imports ompl itself only when used
from planner_core.world.view import View


class Planner(Protocol):
    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]: ...


#: (settings, step, start, first goal, rng) -> Planner
Factory = Callable[[Any, float, np.ndarray, np.ndarray, np.random.Generator], Planner]

PLANNERS: dict[str, Factory] = {
    "pso-ba": lambda settings, step, start, goal, rng: RobotPlanner(settings, step, start, goal, rng),
}


PLANNERS.update(baselines.FACTORIES)
PLANNERS["ompl"] = OmplPlanner  # OMPL RRTConnect; the schema refuses it without the peers extra
PLANNERS.update(predictive.FACTORIES)

# The compiled kernels each planner uses; compiling is a one-off per process, not run time.
_KERNELS: dict[str, tuple[Callable[[], None], ...]] = {
    "pso-ba": (optimiser.warm_up,),
    "ba": (optimiser.warm_up,),
    "pso": (baselines.warm_up,),
    **predictive.KERNELS,
}


_WARM: set[str] = set()  # the planners whose kernels this process has compiled or loaded


def warm_up(algorithms: set[str] | None = None) -> None:
    """Compile (or load from numba's on-disk cache) the kernels of these planners (all: None),
    and the geodesics' (several planners use them, and every run's hindsight bound, spec §8).
    Once per planner per process: every run calls it."""
    segment_visibility.warm_up()
    obstacles.warm_up()
    packed.warm_up()
    for name in sorted(PLANNERS if algorithms is None else algorithms):
        if name in _WARM:
            continue
        for kernel in _KERNELS.get(name, ()):
            kernel()
        _WARM.add(name)


def make_planner(settings: Any, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator, *, chaser: bool = False, capture_radius: float = 0.0) -> Planner:
    """The planner named by ``settings.algorithm``, for one robot (the chaser's aimed by
    ``settings.aim``; the target ignores ``aim``)."""
    planner = PLANNERS[settings.algorithm](settings, float(step), start, first_goal, rng)
    if not chaser:
        return planner
    if getattr(planner, "aims_itself", False):
        # it finds its own meeting point (an attribute of such planners, not of the protocol)
        setattr(planner, "capture_radius", float(capture_radius))  # noqa: B010
    elif getattr(settings, "aim", "target") == "intercept":
        return Aimed(planner, float(step), float(capture_radius))
    return planner
