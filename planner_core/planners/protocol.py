"""What a planner is (docs/plugins.md): the interface every built-in planner and every plugin implements.

A planner class is registered under the ``pathchase.planners`` entry-point group, its name the
``algorithm`` name. It may have a nested pydantic model ``Params`` (its own settings; none
without it) and is built once per robot as::

    Cls(params, *, step, start, goal, rng, **more)

``params`` its validated ``Params`` (``None`` if it has none), ``step`` the robot's step (float),
``start`` and ``goal`` numpy arrays of shape (2,) (the robot's start and first goal), ``rng`` its
own ``numpy.random.Generator``, and ``more`` the keywords of :data:`MORE`, which a planner may
ignore (accept ``**more``). Each iteration the simulation asks ``plan(view, position, goal, k)``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from planner_core.world.view import View

__all__ = ["MORE", "Planner"]

#: The further keyword arguments every planner is built with (docs/plugins.md ``**more``).
MORE: dict[str, str] = {
    "chaser": "bool: true for the chaser (its goal is the target's observed position), false for the target",
    "capture_radius": "float: the scenario's capture_radius for the chaser, 0.0 for the target",
    "knowledge": 'str: the robot\'s planner.knowledge, "sensors" or "map" (docs/knowledge.md; the View already applies it)',
    "aim": 'str: the robot\'s planner.aim, "target" or "intercept" (the simulation already aims a planner '
           "that does not aim itself, see aims_itself)",
    "sensing_range": "float: the robot's planner.sensing_range",
    "hard_margin": "float: the robot's planner.hard_margin, the clearance an emitted move should keep",
}


@runtime_checkable
class Planner(Protocol):
    """One robot's planner.

    Optional class attributes the simulation reads: ``aims_itself`` (true: the planner finds its
    own meeting point, so ``aim = "intercept"`` does not wrap it; it gets ``capture_radius``),
    ``warm_up`` (a static method compiling its kernels once per process, outside run time).
    """

    def plan(self, view: View, position: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The robot's next position at iteration ``k`` (shape (2,), within ``step`` of
        ``position``; ``None``: no collision-free move exists) and a short mode string."""
        ...
