"""Shared fixtures of the planner_core tests: the independent checker on sys.path, hand-made
result documents, and a per-process cache of chase runs."""

from __future__ import annotations

import copy
import importlib
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # `import independent_geometry` from any test module or script
    sys.path.insert(0, str(HERE))

import independent_geometry as ig  # noqa: E402

REPO = HERE.parent.parent


def require(name: str):
    """Import ``planner_core.<name>``."""
    return importlib.import_module(f"planner_core.{name}")


def base_scenario(**over) -> dict:
    """A small scenario document with defaults filled in, for hand-made results."""
    scn = {
        "schema": "pathchase.scenario/1",
        "name": "hand",
        "room": {"xmin": 0.0, "ymin": 0.0, "xmax": 100.0, "ymax": 100.0},
        "static_obstacles": [],
        "dynamic_obstacles": [],
        "target": {"start": [90.0, 90.0], "goal": [95.0, 95.0], "step": 1.0},
        "chaser": {"start": [8.0, 17.5], "step": 5.0},
        "capture_radius": 2.0,
        "max_iterations": 100,
        "seed": 1,
        "planner": {"algorithm": "pso-ba"},
        "target_planner": {"algorithm": "pso-ba"},
    }
    scn.update(copy.deepcopy(over))
    return scn


def hand_result(scenario: dict, chaser: list, target: list | None = None,
                outcome: str = "timeout", offsets=None) -> dict:
    """A result document around the given trajectories, consistent by construction (metrics from
    the independent checker itself), so a test can break one thing at a time."""
    n = len(chaser) - 1
    if target is None:
        target = [scenario["target"]["start"]] * (n + 1)
    scenario = copy.deepcopy(scenario)
    if outcome == "timeout":
        scenario["max_iterations"] = n
    if offsets is None:
        offsets = ig.recompute_offsets(scenario, n).tolist()
    doc = {
        "schema": "pathchase.result/1",
        "scenario": scenario,
        "outcome": outcome,
        "iterations": n,
        "capture_iteration": n if outcome == "captured" else None,
        "trajectories": {"target": [list(map(float, p)) for p in target],
                         "chaser": [list(map(float, p)) for p in chaser]},
        "dynamic_obstacle_offsets": offsets,
        "modes": {"target": ["pso-ba"] * n, "chaser": ["pso-ba"] * n},
        "metrics": {},
        "elapsed_s": 0.0,
    }
    if outcome == "failed":
        doc["error"] = "stuck"
    for robot in ig.ROBOTS:
        doc["metrics"][robot] = {
            "path_length": ig.path_length(doc, robot),
            "smoothness_deg": ig.smoothness_deg(doc, robot),
            "min_clearance": min(ig.point_clearance(doc, robot), 1e9),
            "collisions": ig.count_collisions(doc, robot),
        }
    return doc


_RUNS: dict[str, dict] = {}


def run_document(scenario: dict, key: str | None = None) -> dict:
    """``planner_core.simulation.loop.run(scenario).model_dump(mode="json")``, cached per process by
    ``key`` (so several tests can look at one run)."""
    simulation = require("simulation.loop")
    if key is not None and key in _RUNS:
        return _RUNS[key]
    doc = simulation.run(copy.deepcopy(scenario)).model_dump(mode="json")
    if key is not None:
        _RUNS[key] = doc
    return doc


class Helpers:
    """The helpers above, for tests (conftest modules are not imported by name)."""

    base_scenario = staticmethod(base_scenario)
    hand_result = staticmethod(hand_result)
    run_document = staticmethod(run_document)
    require = staticmethod(require)


@pytest.fixture(scope="session")
def helpers() -> type[Helpers]:
    return Helpers
