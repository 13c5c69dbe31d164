"""Built-in scenario documents (plain dicts, valid ``pathchase.scenario/1``).

``paper`` is the set-up of the paper's Figure 15 (section 6): the robots' positions are the
paper's; the paper does not give the obstacles' coordinates, so the six static obstacles (of
different shapes and sizes) and the linearly moving ones are ours. The others are the cases a
user tries first. Gaps between obstacles, and between obstacles and walls, are at least 6 length
units (the corridor's two walls are attached to the room on purpose), so every one is solvable.

This module is data only: it imports neither numpy nor shapely.
"""

from __future__ import annotations

import copy
import math
from typing import Any

from planner_core.errors import ScenarioError


def _room(xmax: float, ymax: float) -> dict[str, float]:
    return {"xmin": 0.0, "ymin": 0.0, "xmax": xmax, "ymax": ymax}


def _circle(x: float, y: float, r: float) -> dict[str, Any]:
    return {"type": "circle", "center": [x, y], "radius": r}


def _rect(x0: float, y0: float, x1: float, y1: float) -> dict[str, Any]:
    return {"type": "rectangle", "min": [x0, y0], "max": [x1, y1]}


def _poly(*points: tuple[float, float]) -> dict[str, Any]:
    return {"type": "polygon", "points": [[x, y] for x, y in points]}


def _regular(cx: float, cy: float, r: float, n: int) -> dict[str, Any]:
    # coordinates rounded so the document reads well and round-trips exactly through JSON
    return _poly(*[
        (round(cx + r * math.cos(2 * math.pi * i / n), 3), round(cy + r * math.sin(2 * math.pi * i / n), 3))
        for i in range(n)
    ])


def _moving(shape: dict[str, Any], speed: float, heading_deg: float) -> dict[str, Any]:
    return {"shape": shape, "speed": speed, "heading_deg": heading_deg}


def _paper() -> dict[str, Any]:
    return {
        "schema": "pathchase.scenario/1",
        "name": "paper",
        "room": _room(200.0, 200.0),
        "static_obstacles": [
            _poly((40, 90), (70, 90), (70, 110), (40, 110)),  # block west of the target's way
            _circle(100, 40, 12),  # on the chaser's straight line to the meeting area
            _rect(130, 60, 150, 100),  # tall block between the two robots
            _poly((82, 96), (98, 96), (90, 112)),  # triangle on the target's straight line
            _poly((140, 145), (170, 145), (170, 155), (150, 155), (150, 175), (140, 175)),  # L shape
            _regular(40, 35, 8, 6),  # hexagon south of the goal
        ],
        "dynamic_obstacles": [
            _moving(_circle(60, 150, 5), 0.8, -20),
            _moving(_rect(100, 160, 108, 168), 0.5, 180),
            _moving(_poly((178, 30), (188, 30), (183, 40)), 0.6, 90),
            _moving(_circle(20, 188, 4), 0.6, 0),
        ],
        "target": {"start": [120.0, 120.0], "goal": [20.0, 60.0], "step": 1.0},
        "chaser": {"start": [160.0, 5.0], "step": 1.5},
        "capture_radius": 2.0,
        "max_iterations": 1000,
        "seed": 1,
    }


def _static_target() -> dict[str, Any]:
    return {
        "schema": "pathchase.scenario/1",
        "name": "static-target",
        "room": _room(100.0, 100.0),
        "static_obstacles": [
            _circle(45, 45, 10),
            _rect(62, 15, 72, 38),
            _poly((15, 60), (35, 60), (25, 75)),
        ],
        "target": {"start": [80.0, 80.0], "goal": [80.0, 80.0], "step": 1.0},
        "chaser": {"start": [10.0, 10.0], "step": 1.0},
        "capture_radius": 2.0,
        "max_iterations": 1000,
        "seed": 1,
    }


def _u_trap() -> dict[str, Any]:
    # The chaser starts inside a U whose mouth faces away (west) from the target (east):
    # the straight line to the target runs into the U's base, so it must back out first.
    return {
        "schema": "pathchase.scenario/1",
        "name": "u-trap",
        "room": _room(200.0, 150.0),
        "static_obstacles": [
            _poly((40, 40), (90, 40), (90, 110), (40, 110), (40, 104), (84, 104), (84, 46), (40, 46)),
        ],
        "target": {"start": [170.0, 75.0], "goal": [175.0, 120.0], "step": 1.0},
        "chaser": {"start": [70.0, 75.0], "step": 1.5},
        "capture_radius": 2.0,
        "max_iterations": 1000,
        "seed": 1,
    }


def _crowd() -> dict[str, Any]:
    # A 5 x 4 lattice of small moving obstacles, speeds up to 0.8 x the target's step, with
    # headings spread so that they cross each other's and the robots' ways. No static obstacles:
    # the moving ones reflect off the walls only, so none ever overlaps a static one.
    dynamic = []
    for i in range(5):
        for j in range(4):
            k = 4 * i + j
            x, y = 30.0 + 35.0 * i, 40.0 + 40.0 * j
            speed = round(0.3 + 0.5 * ((7 * k) % 11) / 10, 3)  # in [0.3, 0.8]
            heading = (47.0 * k) % 360.0
            shape = _circle(x, y, 3.0 + (k % 3)) if k % 2 == 0 else _rect(x - 3, y - 3, x + 3, y + 3)
            dynamic.append(_moving(shape, speed, heading))
    return {
        "schema": "pathchase.scenario/1",
        "name": "crowd",
        "room": _room(200.0, 200.0),
        "dynamic_obstacles": dynamic,
        "target": {"start": [185.0, 185.0], "goal": [185.0, 20.0], "step": 1.0},
        "chaser": {"start": [12.0, 12.0], "step": 1.3},
        "capture_radius": 2.0,
        "max_iterations": 1000,
        "seed": 1,
    }


def _corridor() -> dict[str, Any]:
    # Two long blocks attached to the bottom and top walls leave a 10-unit corridor:
    # the only way from the chaser (west) to the target (east).
    return {
        "schema": "pathchase.scenario/1",
        "name": "corridor",
        "room": _room(200.0, 100.0),
        "static_obstacles": [
            _rect(60, 0, 140, 45),
            _rect(60, 55, 140, 100),
        ],
        "target": {"start": [175.0, 50.0], "goal": [180.0, 20.0], "step": 1.0},
        "chaser": {"start": [20.0, 50.0], "step": 1.5},
        "capture_radius": 2.0,
        "max_iterations": 1000,
        "seed": 1,
    }


_BUILTINS: dict[str, tuple[str, Any]] = {
    "paper": ("the paper's Figure 15: target (120,120)->(20,60), chaser from (160,5), 6 static, 4 moving obstacles", _paper),
    "static-target": ("a target that stays at its start (start == goal) behind three static obstacles", _static_target),
    "u-trap": ("the chaser starts inside a U-shaped obstacle whose mouth faces away from the target", _u_trap),
    "crowd": ("20 moving obstacles, speeds up to 0.8x the target's step, across the room", _crowd),
    "corridor": ("the chaser must go through a 10-unit corridor between two long blocks", _corridor),
}

# Built once: the documents are constants; get() hands out deep copies.
_DOCUMENTS: dict[str, dict[str, Any]] = {name: build() for name, (_, build) in _BUILTINS.items()}


def names() -> list[str]:
    """The built-in scenario names, ``paper`` first."""
    return list(_BUILTINS)


def describe(name: str) -> str:
    """A one-line description of a built-in scenario."""
    _check(name)
    return _BUILTINS[name][0]


def get(name: str) -> dict[str, Any]:
    """A deep copy of the built-in scenario document ``name``; ``ScenarioError`` if unknown."""
    _check(name)
    return copy.deepcopy(_DOCUMENTS[name])


def _check(name: str) -> None:
    if name not in _BUILTINS:
        raise ScenarioError("scenario", f"unknown scenario {name!r} (known: {', '.join(_BUILTINS)})")


__all__ = ["describe", "get", "names"]
