"""The move selection the baselines and the route-following planners share: the first safe
heading near a wanted one, and one step along a planned route."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planner_core.geometry.geodesic import graph_polygons
from planner_core.geometry.obstacles import Obstacles, repeated
from planner_core.paper.avoidance import OdaConfig, comfortable, escape
from planner_core.paper.method import ODA
from planner_core.paper.repair import valid_moves
from planner_core.world.view import View

__all__ = ["KnownPolygons", "advance", "first_safe", "head_for_goal", "leave_disc", "route_move"]

_TURNS = np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])



def first_safe(view: Obstacles, p: np.ndarray, heading: float, length: float, k: int, cfg: OdaConfig,
                clearance: float = 0.0) -> np.ndarray | None:
    """The first safe move along ``heading`` turned by 0, ±15°, … ±90°, at full then half length.

    Safe: :func:`valid_moves` and :func:`comfortable`, and (when ``clearance`` > 0) the move's
    segment keeps ``clearance`` (or 0.9 of the current clearance, if less) from static obstacles.
    """
    if length <= 0.0:
        return None
    for f, turns in ((1.0, _TURNS[:1]), (1.0, _TURNS[1:]), (0.5, _TURNS)):  # straight on first: cheap
        hs = heading + turns
        qs = p + f * length * np.stack([np.cos(hs), np.sin(hs)], axis=1)
        ok = valid_moves(view, p, qs, k, cfg.hard_margin) & comfortable(view, qs, k, cfg)
        if clearance > 0.0 and ok.any():
            here = float(view.segment_clearance(p[None, :], p[None, :], k, clearance, static=True)[0])
            need = min(clearance, 0.9 * here)
            ok &= view.segment_clearance(repeated(p, len(qs)), qs, k, clearance) >= need
        idx = np.flatnonzero(ok)
        if idx.size:
            return np.array(qs[idx[0]], dtype=float)
    return None


def advance(path: np.ndarray, length: float) -> tuple[np.ndarray, int]:
    """The point at arc length ``length`` along ``path`` (or its end), and the index of the
    path vertex that follows it."""
    remaining = length
    for i in range(1, len(path)):
        seg = path[i] - path[i - 1]
        n = float(np.hypot(*seg))
        if n >= remaining:
            if n <= 0.0:
                continue
            return path[i - 1] + seg * (remaining / n), i
        remaining -= n
    return path[-1].copy(), len(path)


def leave_disc(path: np.ndarray, radius: float) -> tuple[np.ndarray, int]:
    """Where ``path`` first leaves the disc of ``radius`` round its start (its end if it never
    does), and the index of the path vertex that follows that point.

    Unlike :func:`advance` (arc length ``radius``), a corner inside the disc is cut: the chord
    from the start is a full ``radius`` long and gains the arc length the corner would lose.
    Whether the chord is free is the caller's to check (it passes inside the route's inflation).
    """
    p = path[0]
    for i in range(1, len(path)):
        b = path[i]
        if float(np.hypot(*(b - p))) <= radius:
            continue
        a = path[i - 1]
        d = b - a
        # |a + t d - p| = radius for t in [0, 1]: a is inside the disc, b outside, one root
        f = a - p
        qa = float(d @ d)
        qb = 2.0 * float(f @ d)
        qc = float(f @ f) - radius * radius
        t = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        return a + min(max(t, 0.0), 1.0) * d, i
    return path[-1].copy(), len(path)


def head_for_goal(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, step: float, cfg: OdaConfig,
                  mode: str) -> tuple[np.ndarray | None, str]:
    """The fallback of the route-following planners when they have no route (the robot or
    the goal within the inflation, or no path on what they know): wait at the goal, else the
    first safe move towards it, else :func:`~planner_core.paper.avoidance.escape`."""
    d = goal - p
    dist = float(np.hypot(*d))
    if dist < 1e-12:
        ok = valid_moves(view, p, p, k, cfg.hard_margin)[0] and comfortable(view, p, k, cfg)[0]
        return (p.copy(), mode) if ok else (escape(view, p, goal, k, step, cfg), ODA)
    q = first_safe(view, p, math.atan2(d[1], d[0]), min(step, dist), k, cfg)
    if q is not None:
        return q, mode
    return escape(view, p, goal, k, step, cfg), ODA


class KnownPolygons:
    """A view's known obstacles as the polygons a graph is built on
    (:func:`~planner_core.geometry.geodesic.graph_polygons`, convex ones cut to 16 vertices), reduced
    once per iteration and knowledge version: every graph a planner builds in one iteration
    (one per inflation, and the distance graph) shares them."""

    def __init__(self) -> None:
        """Nothing reduced yet."""
        self._key: tuple[int, int] | None = None
        self._polygons: list[Any] = []

    def __call__(self, view: View) -> list[Any]:
        """The view's known obstacles as graph polygons (reduced again only when they change)."""
        key = (view.k, view.static_version)  # the scan changes with k, the memory with the version
        if key != self._key:
            self._key, self._polygons = key, graph_polygons(view.known_obstacles(), 16)
        return self._polygons


def route_move(view: Obstacles, p: np.ndarray, path: np.ndarray, k: int, step: float, cfg: OdaConfig,
               want: float) -> tuple[np.ndarray, int] | None:
    """The route-following planners' move along ``path`` (from p): one step of arc along it,
    else, when that chord cuts a corner, the stop at the corner; the first that passes
    ``valid_moves`` and ``comfortable`` and keeps ``want`` from the obstacles (or, nearer
    than that now, 0.9 of what the robot has), with the index of the path vertex after it.
    ``None``: neither is safe (a moving obstacle is in the way)."""
    chord, nxt = advance(path, step)
    moves = [(chord, nxt)]
    if len(path) > 2 and nxt > 1:  # the chord cuts a corner: also try stopping at the corner
        moves.append((path[1].copy(), 2))
    here = float(view.segment_clearance(p[None, :], p[None, :], k, want, static=True)[0])
    for q, i in moves:
        ok = valid_moves(view, p, q, k, cfg.hard_margin)[0] and comfortable(view, q, k, cfg)[0]
        if ok and not np.array_equal(q, p):
            ok = view.segment_clearance(p[None, :], q[None, :], k, want)[0] >= min(want, 0.9 * here)
        if ok:
            return q, i
    return None
