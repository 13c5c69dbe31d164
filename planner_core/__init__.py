"""pathchase's numeric core: the paper's PSO–BA + LS + ODA moving-target chase.

    >>> import planner_core
    >>> result = planner_core.run(planner_core.suites.scenarios.get("paper"))
    >>> result.outcome
    'captured'

Pure library: no web, queue or environment access; deterministic for a given seed.
"""

from planner_core.documents import Result, Scenario
from planner_core.errors import Cancelled, PathchaseError, ScenarioError
from planner_core.planners.registry import parse_scenario
from planner_core.simulation.loop import Progress, run
from planner_core.suites import scenarios

__all__ = [
    "Cancelled",
    "PathchaseError",
    "Progress",
    "Result",
    "Scenario",
    "ScenarioError",
    "parse_scenario",
    "run",
    "scenarios",
]
