"""``"apf"``: an artificial potential field (Khatib 1986), a classical baseline.

A unit pull towards the goal plus, from every obstacle point nearer than ``apf_influence``
(rho0; the nearest point of each obstacle, dynamic ones where they are now, and the room's
walls), a push of ``apf_gain · (1/u − 1)/u²`` with u = d/rho0. The robot moves one step along
the force; when that move is not safe it tries headings turned by up to ±90°, then half steps,
then :func:`~planner_core.paper.avoidance.escape` (mode ``"oda"``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely
from pydantic import Field

from planner_core.documents.fields import PositiveLength
from planner_core.geometry.obstacles import Obstacles
from planner_core.paper.avoidance import comfortable, escape
from planner_core.paper.method import ODA
from planner_core.paper.repair import valid_moves
from planner_core.planners.moves import first_safe
from planner_core.planners.params import OdaParams, PosSmall, oda_config
from planner_core.world.view import View

__all__ = ["ApfParams", "ApfPlanner"]



class ApfParams(OdaParams):
    """``"apf"``'s settings: the field's gain and reach, and the LS + ODA constants (its
    safety checks and escape)."""

    apf_gain: PosSmall = Field(
        0.2,
        description=(
            "Repulsive gain; an obstacle at distance d < apf_influence pushes with "
            "apf_gain * (1/u - 1) / u**2, u = d / apf_influence (Khatib's field, dimensionless), "
            "against a unit pull towards the goal. Ours."
        ),
    )
    apf_influence: PositiveLength = Field(
        5.0, description="Distance beyond which an obstacle does not repel (rho0). Ours."
    )


class ApfPlanner:
    """Artificial potential field (Khatib 1986): a unit pull to the goal, a push from every
    obstacle point nearer than ``apf_influence``.

    The robot moves one step along the force; when that move is not safe it tries headings
    turned by up to ±90°, then half steps, then the escape move. No local-minimum handling:
    that is the classical method, and its known weakness.
    """

    Params = ApfParams
    mode = "apf"

    def __init__(self, params: ApfParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """See :mod:`planner_core.planners.protocol` for the keywords."""
        p = params if params is not None else ApfParams()
        self.step = float(step)
        self.cfg = oda_config(p, sensing_range=sensing_range, hard_margin=hard_margin)
        self.gain = float(p.apf_gain)
        self.rho = float(p.apf_influence)

    def force(self, view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
        """The field's force at ``p``: the unit pull to ``goal`` plus every near obstacle's push."""
        d = goal - p
        dist = float(np.hypot(*d))
        f = d / dist if dist > 1e-12 else np.zeros(2)
        near = view.nearby(p, k, self.rho)
        pts: list[np.ndarray] = []
        if near:
            lines = shapely.shortest_line(shapely.points(p), np.asarray(near, dtype=object))
            pts.append(shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 1, :])
        r = view.room
        walls = np.array([[r.xmin, p[1]], [r.xmax, p[1]], [p[0], r.ymin], [p[0], r.ymax]])
        pts.append(walls)
        c = np.concatenate(pts)
        away = p - c
        dd = np.hypot(*away.T)
        use = (dd > 1e-12) & (dd < self.rho)
        if use.any():
            u = dd[use] / self.rho
            mag = self.gain * (1.0 / u - 1.0) / (u * u)
            f = f + (mag[:, None] * away[use] / dd[use][:, None]).sum(axis=0)
        return f

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """One step along the force (docs/plugins.md's ``plan``)."""
        dist = float(np.hypot(*(goal - p)))
        if dist < 1e-12:
            if valid_moves(view, p, p, k, self.cfg.hard_margin)[0] and comfortable(view, p, k, self.cfg)[0]:
                return p.copy(), self.mode
            return escape(view, p, goal, k, self.step, self.cfg), ODA
        if dist <= self.step:
            q = np.asarray(goal, dtype=float).copy()
            if valid_moves(view, p, q, k, self.cfg.hard_margin)[0] and comfortable(view, q, k, self.cfg)[0]:
                return q, self.mode
        f = self.force(view, p, goal, k)
        heading = math.atan2(f[1], f[0]) if np.hypot(*f) > 1e-12 else math.atan2(goal[1] - p[1], goal[0] - p[0])
        move = first_safe(view, p, heading, min(self.step, dist), k, self.cfg)
        if move is not None:
            return move, self.mode
        return escape(view, p, goal, k, self.step, self.cfg), ODA
