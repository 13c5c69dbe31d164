"""The fitness of a waypoint for a route-following chaser (``predictive``): length, security
and smoothness, with conflicting optima (see :mod:`planner_core.planners.predictive`).

Pure numba functions, so that Algorithm 1's one kernel (:mod:`planner_core.paper.optimiser`) can
evaluate it beside the paper's fitness (1)–(6). The parameters travel as one tuple of floats
(``PARAMS`` names its slots) and the clearance lattice as a 2-D array.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["PARAMS", "clearance_at", "route_fitness", "route_fitness_many"]

#: the slots of the parameter array: v (the route vertex after the straight step), the route's
#: length from v on, its length from the robot, the last heading h, the lattice's origin and
#: spacing, the clearance wanted, the weights of length, security and smoothness, e of (6)
PARAMS = ("vx", "vy", "rest", "togo", "hx", "hy", "ox", "oy", "cell", "want", "w_length", "w_security",
          "w_turn", "e")


@njit(cache=True)
def clearance_at(field: np.ndarray, ox: float, oy: float, cell: float, x: float, y: float) -> float:
    """Bilinear interpolation of the lattice ``field`` (origin ox, oy; spacing cell) at (x, y)."""
    n = field.shape[0]
    u = (x - ox) / cell
    w = (y - oy) / cell
    u = min(max(u, 0.0), n - 1.000001)
    w = min(max(w, 0.0), n - 1.000001)
    i = int(u)
    j = int(w)
    fu = u - i
    fw = w - j
    return float((1 - fu) * (1 - fw) * field[i, j] + fu * (1 - fw) * field[i + 1, j]
                 + (1 - fu) * fw * field[i, j + 1] + fu * fw * field[i + 1, j + 1])


@njit(cache=True, inline="always")
def route_fitness(cx: float, cy: float, px: float, py: float, step: float, f: tuple[float, ...],
                  field: np.ndarray) -> float:
    """1 / (w_length · length + w_security · security + w_turn · turn + e) of waypoint (cx, cy)
    from (px, py): the terms of :mod:`planner_core.planners.predictive`'s module doc. ``f``: the
    parameters in the slots of :data:`PARAMS`, a tuple (held in registers by a kernel)."""
    vx, vy, rest, togo, hx, hy = f[0], f[1], f[2], f[3], f[4], f[5]
    ox, oy, cell, want, wl, ws, wt, e = f[6], f[7], f[8], f[9], f[10], f[11], f[12], f[13]
    r = math.sqrt((cx - vx) ** 2 + (cy - vy) ** 2) + rest
    length = max(0.0, r - (togo - step)) / step
    c = clearance_at(field, ox, oy, cell, cx, cy)
    sec = 0.0
    if c < want:
        sec = (1.0 - max(c, 0.0) / want) ** 2
    turn = 0.0
    mx = cx - px
    my = cy - py
    if hx * hx + hy * hy > 0.0 and mx * mx + my * my > 1e-24:
        turn = abs(math.atan2(hx * my - hy * mx, hx * mx + hy * my)) / math.pi
    return float(1.0 / (wl * length + ws * sec + wt * turn + e))


@njit(cache=True)
def route_fitness_many(qs: np.ndarray, px: float, py: float, step: float, fa: np.ndarray,
                       field: np.ndarray) -> np.ndarray:
    """:func:`route_fitness` of each waypoint (n, 2), the parameters ``fa`` an array."""
    f = (fa[0], fa[1], fa[2], fa[3], fa[4], fa[5], fa[6], fa[7], fa[8], fa[9], fa[10], fa[11], fa[12], fa[13])
    out = np.empty(qs.shape[0])
    for i in range(qs.shape[0]):
        out[i] = route_fitness(qs[i, 0], qs[i, 1], px, py, step, f, field)
    return out
