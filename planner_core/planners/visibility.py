"""``"visibility"``: a strong reference for static worlds.

Every iteration it plans the shortest path to the goal on a visibility graph around the known
static obstacles inflated by ``visibility_margin``
(:class:`~planner_core.geometry.geodesic.Geodesic`; circles' 64-gons first replaced by
circumscribed 16-gons) and moves one step along it; dynamic obstacles are only sidestepped
(headings turned by up to ±90°), then :func:`~planner_core.paper.avoidance.escape`. When the
goal does not move and the robot is where the last plan put it, the rest of the last path *is*
the new shortest path, so it is reused instead of searched again (same answer, less work).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import Field

from planner_core.documents.fields import PositiveLength
from planner_core.geometry.geodesic import Geodesic
from planner_core.paper.avoidance import escape
from planner_core.paper.method import ODA
from planner_core.planners.moves import KnownPolygons, first_safe, head_for_goal, route_move
from planner_core.planners.params import OdaParams, oda_config
from planner_core.world.view import View

__all__ = ["VisibilityParams", "VisibilityPlanner"]


class VisibilityParams(OdaParams):
    """``"visibility"``'s settings: the inflation it plans around, and the LS + ODA constants
    (its safety checks and escape)."""

    visibility_margin: PositiveLength = Field(
        0.5, description="Inflation of the static obstacles around which the path is planned (at least 2 x hard_margin is used). Ours."
    )


class VisibilityPlanner:
    """Shortest path on a visibility graph round the inflated known obstacles, replanned every
    iteration, one step along it.

    A strong reference for static worlds; moving obstacles are only sidestepped (headings
    turned by up to ±90°), then the escape move.
    """

    Params = VisibilityParams
    mode = "visibility"

    def __init__(self, params: VisibilityParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        settings = params if params is not None else VisibilityParams()
        self.step = float(step)
        self.cfg = oda_config(settings, sensing_range=sensing_range, hard_margin=hard_margin)
        # Plan around the obstacles inflated by visibility_margin; where that finds no path
        # (the robot or the goal is closer to an obstacle than that, e.g. after a part of a
        # wall was sensed right beside it) by 2 x hard_margin, then around the bare obstacles.
        self.margins = (max(float(settings.visibility_margin), 2.0 * self.cfg.hard_margin), 2.0 * self.cfg.hard_margin, 0.0)
        self._version = -1  # the view's static_version the graphs were built on
        self._built_k = -1  # the iteration whose view the graphs were built on
        self._graphs: dict[float, Geodesic] = {}
        self._known = KnownPolygons()
        self._path: np.ndarray | None = None  # the last plan, from the position it put us at
        self._goal: np.ndarray | None = None
        self._len = math.inf
        self.searches = 0  # A* runs (for the bench's diagnostics)

    def _graph(self, view: View, margin: float) -> Geodesic:
        g = self._graphs.get(margin)
        if g is None:
            self._built_k = view.k
            r = view.room
            g = Geodesic(self._known(view), (r.xmin, r.ymin, r.xmax, r.ymax), inflate=margin)
            self._graphs[margin] = g
        return g

    def _forget(self) -> None:
        self._graphs = {}
        self._path = self._goal = None
        self._len = math.inf

    def _stale(self, view: View, path: np.ndarray) -> bool:
        """Whether ``path`` runs closer than the wanted clearance to a static obstacle the view
        knows now but the graph was built without (a part only just sensed)."""
        if self._built_k == view.k or len(path) < 2:
            return False
        want = 0.5 * self.margins[0]
        c = view.segment_clearance(path[:-1], path[1:], view.k, want, dynamic=False)
        return bool(np.any(c < 0.9 * want))

    def _plan_path(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        if view.static_version != self._version:
            # The robot learnt static obstacles (always, under "sensors", as it explores):
            # plan on what it knows now, the unknown assumed free. The last path is no
            # shortcut any more.
            self._version = view.static_version
            self._forget()
        path = self._search(view, p, goal)
        if path is not None and self._stale(view, path):
            # The graph predates the current scan, which shows an obstacle on the way: plan
            # again on everything known now (else the robot would step back and forth at the
            # rim of its sensing range).
            self._forget()
            path = self._search(view, p, goal)
        return path

    def _search(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        if (self._path is not None and self._goal is not None and np.array_equal(goal, self._goal)
                and np.array_equal(p, self._path[0])):
            return self._path
        bound = math.inf
        if self._path is not None and self._goal is not None and math.isfinite(self._len):
            # The last path, from where the robot is now and to where the goal is now: the new
            # shortest path is not longer, unless those links are blocked (then search again).
            bound = self._len + float(np.hypot(*(p - self._path[0]))) + float(np.hypot(*(goal - self._goal))) + 1e-6
        for margin in self.margins:
            g = self._graph(view, margin)
            self.searches += 1
            path = g.shortest_path(p, goal, bound=bound)
            if path is None and math.isfinite(bound):
                self.searches += 1
                path = g.shortest_path(p, goal)
            if path is not None:
                return path
        return None

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """One step along the shortest path on what the robot knows (docs/plugins.md's ``plan``)."""
        goal = np.asarray(goal, dtype=float)
        cfg = self.cfg
        path = self._plan_path(view, p, goal)
        self._path = None
        if path is None:
            # No path around the inflated obstacles (goal or robot inside them): head for the goal.
            return head_for_goal(view, p, goal, k, self.step, cfg, self.mode)
        total = float(np.hypot(*np.diff(path, axis=0).T).sum())
        move = route_move(view, p, path, k, self.step, cfg, 0.5 * self.margins[0])
        if move is not None:
            q, i = move
            self._path = np.concatenate([q[None, :], path[i:]])
            self._goal = goal.copy()
            self._len = float(np.hypot(*np.diff(self._path, axis=0).T).sum())
            return q, self.mode
        d = path[1] - p if len(path) > 1 else goal - p
        dist = float(np.hypot(*d))
        if dist > 1e-12:
            side = first_safe(view, p, math.atan2(d[1], d[0]), min(self.step, total), k, cfg)
            if side is not None:
                return side, self.mode  # sidestep (a moving obstacle is in the way)
        return escape(view, p, goal, k, self.step, cfg), ODA
