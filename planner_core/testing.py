"""The planner contract of docs/plugins.md, for plugin authors and for pathchase's own planners.

    >>> from planner_core.testing import check_planner
    >>> report = check_planner("pso-ba")        # raises PlannerCheckError if a rule fails
    >>> report.ok
    True

:func:`check_planner` runs a planner (by its registered name) as the chaser on a small suite of
built-in scenarios and checks four rules, each of which :data:`RULES` names and describes.
:func:`temporary_planner` registers a class in this process only, so that a planner can be
checked (and run) before it is packaged.
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner_core.documents import Result
from planner_core.errors import ScenarioError
from planner_core.planners import registry
from planner_core.simulation.loop import STEP_ROUNDING, run
from planner_core.suites import scenarios

__all__ = ["RULES", "SUITE", "CheckReport", "PlannerCheckError", "check_planner", "temporary_planner"]

#: The contract's rules: name -> what a planner must do.
RULES: dict[str, str] = {
    "determinism": "the same scenario and seed give the same moves and modes, bit for bit",
    "step": "every move is finite, inside the room and no longer than the robot's step; no exception",
    "capture": "on every scenario of the suite: the target captured, no collision",
    "far-obstacle": 'under knowledge "sensors", an obstacle farther than sensing_range from every position '
                    "either robot occupies changes nothing (docs/knowledge.md)",
}

#: The built-in scenarios the contract runs on: the paper's room with static and moving
#: obstacles, and a corridor between two long blocks. (A target behind obstacles that cup a
#: local planner, ``static-target``, is left out: the potential field, a classical baseline, is
#: known to stall there.)
SUITE: tuple[str, ...] = ("paper", "corridor")


class PlannerCheckError(AssertionError):
    """A planner broke the contract: the message lists each broken rule and why."""


@dataclass
class CheckReport:
    """What :func:`check_planner` found: each rule's failures (empty: the rule holds)."""

    name: str
    failures: dict[str, list[str]] = field(default_factory=lambda: {rule: [] for rule in RULES})

    @property
    def ok(self) -> bool:
        """Every rule holds."""
        return not any(self.failures.values())

    def lines(self) -> list[str]:
        """One line per rule: ``ok`` or the first reason it fails."""
        out = []
        for rule, why in self.failures.items():
            out.append(f"{rule}: ok" if not why else f"{rule}: FAILED: {why[0]}" + (f" (and {len(why) - 1} more)" if len(why) > 1 else ""))
        return out


def _doc(scenario: str, name: str, settings: dict[str, Any] | None, knowledge: str) -> dict[str, Any]:
    doc = scenarios.get(scenario)
    doc["planner"] = {**(settings or {}), "algorithm": name, "knowledge": knowledge}
    return doc


def _moves(result: Result, robot: str) -> np.ndarray:
    return np.asarray(result.trajectories[robot], dtype=float)


def _same(a: Result, b: Result) -> bool:
    return (a.trajectories.model_dump() == b.trajectories.model_dump() and a.modes.model_dump() == b.modes.model_dump()
            and a.outcome == b.outcome)


def _far_spot(doc: dict[str, Any], result: Result, clearance: float) -> tuple[float, float] | None:
    """The centre of a 2 x 2 square in the room, outside every obstacle's box, farther than
    ``clearance`` from every position either robot occupied (``None``: no room for one)."""
    room = doc["room"]
    goal = np.asarray([doc["target"]["goal"]], dtype=float)  # the document must stay valid: the goal outside it
    pts = np.concatenate([_moves(result, "chaser"), _moves(result, "target"), goal])
    xs = np.linspace(room["xmin"] + 2.0, room["xmax"] - 2.0, 41)
    ys = np.linspace(room["ymin"] + 2.0, room["ymax"] - 2.0, 41)
    best: tuple[float, tuple[float, float]] | None = None
    for x in xs:
        for y in ys:
            d = float(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y))) - math.sqrt(2.0)
            if d > clearance and (best is None or d > best[0]):
                best = (d, (float(x), float(y)))
    return None if best is None else best[1]


def check_planner(name: str, *, settings: dict[str, Any] | None = None, suite: Sequence[str] = SUITE,
                  raise_on_failure: bool = True) -> CheckReport:
    """Check the planner registered as ``name`` against the contract (:data:`RULES`), as the
    chaser, with ``settings`` (its own ``Params`` fields; defaults if none) on ``suite``.

    Raises :class:`PlannerCheckError` listing every broken rule (unless ``raise_on_failure`` is
    false: then read the returned report). Bad ``settings`` or an unknown name raise
    :class:`~planner_core.errors.ScenarioError`.
    """
    # the check sets these itself: the planner checked, and "sensors" (the far-obstacle rule is
    # about what sensors see)
    why = {"algorithm": "it is the name checked", "knowledge": 'every rule runs under "sensors"'}
    fixed = [(f"settings.{k}", f"set by check_planner ({why[k]}), not a setting to pass")
             for k in sorted(why) if settings and k in settings]
    if fixed:
        raise ScenarioError(fixed)
    report = CheckReport(name)
    fail = report.failures
    for scenario in suite:
        doc = _doc(scenario, name, settings, "sensors")
        first = run(doc)
        step = float(doc["chaser"]["step"])
        where = f"{scenario}"
        if first.outcome == "failed" and first.error and first.error.startswith(f'chaser planner "{name}"'):
            fail["step"].append(f"{where}: {first.error}")
        moves = _moves(first, "chaser")
        if len(moves) > 1:
            lengths = np.hypot(*np.diff(moves, axis=0).T)
            worst = int(np.argmax(lengths))
            if not np.all(np.isfinite(moves)) or lengths[worst] > step * (1.0 + STEP_ROUNDING):
                fail["step"].append(f"{where}: move {worst + 1} is {lengths[worst]:.6g} long, step {step:g}")
        if first.outcome != "captured":
            fail["capture"].append(f"{where}: {first.outcome} after {first.iterations} iterations"
                                   + (f" ({first.error})" if first.error else ""))
        if first.metrics["chaser"].collisions:
            fail["capture"].append(f"{where}: {first.metrics['chaser'].collisions} collisions")
        again = run(copy.deepcopy(doc))
        if not _same(first, again):
            fail["determinism"].append(f"{where}: a second run with seed {doc['seed']} moved differently")
        reach = max(float(first.scenario.planner.sensing_range), float(first.scenario.target_planner.sensing_range))
        spot = _far_spot(doc, first, reach + 1.0)
        if spot is not None:
            far = copy.deepcopy(doc)
            x, y = spot
            far["static_obstacles"] = [*far.get("static_obstacles", []),
                                       {"type": "rectangle", "min": [x - 1.0, y - 1.0], "max": [x + 1.0, y + 1.0]}]
            if not _same(first, run(far)):
                fail["far-obstacle"].append(f"{where}: an obstacle at ({x:.1f}, {y:.1f}), farther than sensing_range "
                                            "from both robots, changed the moves")
    if raise_on_failure and not report.ok:
        raise PlannerCheckError(f'planner "{name}" breaks the contract: ' + "; ".join(
            line for line in report.lines() if "FAILED" in line))
    return report


@contextlib.contextmanager
def temporary_planner(name: str, cls: type[Any]) -> Iterator[None]:
    """Register ``cls`` as ``name`` in this process for the duration of the block (a planner
    under development, or one made to break a rule)."""
    previous = registry._TEMPORARY.get(name)
    registry._TEMPORARY[name] = registry.PlannerEntry(name, f"{cls.__module__}:{cls.__qualname__}", "(this process)",
                                                      "", cls)
    try:
        yield
    finally:
        if previous is None:
            registry._TEMPORARY.pop(name, None)
        else:
            registry._TEMPORARY[name] = previous
