"""Where the chaser heads (``planner.aim``, docs/knowledge.md): the target, or the meeting point.

``"target"`` (the paper) heads for the target's observed position. ``"intercept"`` predicts
the target's motion from its observed positions only (constant velocity from the last
displacement: the target's goal and planner are unknown to the chaser) and heads for the
earliest predicted position the chaser can reach in time: the smallest t ≥ 0 with
``D(p, T(t)) ≤ t · step + capture_radius``, D the planner's own distance estimate, the
geodesic around the static obstacles it knows (straight-line where the straight segment is
clear of them). Any planner takes either aim: :class:`Aimed` only changes the goal it is given
(for the paper's method, the goal of the fitness (1)–(6)).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from planner_core.geometry.geodesic import Geodesic
from planner_core.world.view import View

__all__ = ["Aimed", "KnownDistance", "intercept_point", "predict_track"]

_MAX_GEODESICS = 24  # geodesic queries per meeting-point search before settling for the target
_BOUNDED_SKIP = 8  # iterations of slack a bounded geodesic search allows


class _Planner(Protocol):
    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]: ...


def predict_track(track: np.ndarray, horizon: int, room: Any) -> np.ndarray:
    """The target's predicted positions for 0..horizon iterations ahead, (horizon + 1, 2).

    Constant velocity from the last observed displacement, stopped at the room's walls. With
    fewer than two observations the target is assumed still.
    """
    track = np.asarray(track, dtype=float).reshape(-1, 2)
    last = track[-1]
    v = track[-1] - track[-2] if len(track) >= 2 else np.zeros(2)
    t = np.arange(horizon + 1, dtype=float)[:, None]
    pts = last + t * v
    lo = np.array([room.xmin, room.ymin])
    hi = np.array([room.xmax, room.ymax])
    return np.clip(pts, lo, hi)


class KnownDistance:
    """The planner's own distance estimate: geodesic around the static obstacles it knows."""

    def __init__(self) -> None:
        self._version = -1
        self._geo: Geodesic | None = None

    def geodesic(self, view: View) -> Geodesic:
        if self._geo is None or view.static_version != self._version:
            r = view.room
            # Circles' 64-gons as circumscribed 16-gons: a slightly longer estimate, a much
            # smaller graph.
            self._geo = Geodesic(view.known_obstacles(), r.bounds, reduce_to=16)
            self._version = view.static_version
        return self._geo

    def straight_clear(self, view: View, p: np.ndarray, q: np.ndarray) -> bool:
        if not view.has_static():
            return True
        return bool(view.segment_clearance(p[None, :], q[None, :], view.k, 1e-9, dynamic=False)[0] > 0.0)

    def __call__(self, view: View, p: np.ndarray, q: np.ndarray, bound: float = math.inf) -> float:
        """Distance p → q (``inf`` when unreachable or, with ``bound``, longer than it)."""
        if self.straight_clear(view, p, q):
            return float(np.hypot(*(q - p)))
        return self.geodesic(view).distance(p, q, bound=bound)


def intercept_point(view: View, p: np.ndarray, step: float, radius: float, distance: KnownDistance) -> np.ndarray:
    """The earliest predicted target position the chaser can reach in time (see module doc)."""
    track = view.target_track
    now = track[-1]
    r = view.room
    diag = math.hypot(r.xmax - r.xmin, r.ymax - r.ymin)
    speed = float(np.hypot(*(track[-1] - track[-2]))) if len(track) >= 2 else 0.0
    if speed <= 1e-12:
        return now.copy()
    horizon = int(math.ceil(2.0 * diag / max(step, 1e-12))) + 1
    pts = predict_track(track, horizon, r)
    t = np.arange(horizon + 1, dtype=float)
    euclid = np.hypot(*(pts - p).T)
    reach = t * step + radius
    ok = np.nonzero(euclid <= reach)[0]
    if not ok.size:
        return now.copy()  # the target outruns the chaser on this prediction: follow it
    i = int(ok[0])
    skip = _BOUNDED_SKIP * (step + speed)
    for _ in range(_MAX_GEODESICS):
        if i > horizon:
            break
        # A search bounded a few iterations' worth past what is needed: cheaper, and enough
        # to know how far ahead the next candidate is.
        d = distance(view, p, pts[i], bound=reach[i] + skip)
        gap = d - reach[i]
        if gap <= 0.0:
            return pts[i].copy()
        # The gap shrinks by at most step + speed per iteration: no earlier meeting is skipped.
        i += max(1, math.ceil(gap / (step + speed))) if math.isfinite(gap) else _BOUNDED_SKIP
    return now.copy()


class Aimed:
    """A planner heading for the meeting point instead of the target's observed position."""

    def __init__(self, inner: _Planner, step: float, capture_radius: float) -> None:
        self.inner = inner
        self.step = float(step)
        self.radius = float(capture_radius)
        self.distance = KnownDistance()

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        aim = intercept_point(view, p, self.step, self.radius, self.distance) if len(view.target_track) else goal
        return self.inner.plan(view, p, aim, k)
