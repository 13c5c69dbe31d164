"""Local search (LS, §4.2): candidate feasibility (17)–(20) and repair (21)–(22).

The paper tests obstacle grid points O against the line through the current position Wp and
the candidate Wpi: a candidate is infeasible when some O lies in the segment's box with
|Oy − (a·Ox + b)| ≤ s (17)–(20), which covers both "candidate inside an obstacle" and
"segment crosses an obstacle". The exact equivalent used here: the candidate is infeasible
when the segment Wp→Wpi passes within ``s`` of an obstacle. The repair finds Wq, the obstacle
point of that neighbourhood nearest to Wp (21), and pulls the candidate back along the same
direction to ``|Wp − Wq| − ds`` from Wp (22).

Separately from LS, :func:`valid_moves` is the hard invariant every emitted move satisfies,
whichever module proposed it.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import shapely

from planner_core.geometry.obstacles import Obstacles, repeated


def valid_moves(view: Obstacles, p: np.ndarray, qs: np.ndarray, k: int, margin: float) -> np.ndarray:
    """Whether each move p→q at iteration k is collision-free with clearance ``margin``.

    The move must end inside the room, its segment must keep ``margin`` from the static
    obstacles and from the dynamic ones where they are at the end of iteration k, and its end
    point must keep ``margin`` from the dynamic obstacles one iteration ahead (k + 1): they move
    before the robot does, so a robot standing where an obstacle is about to arrive would be
    hit before it could react. The prediction is the obstacle's own linear motion (7)–(8),
    which a robot observing the obstacle over two iterations can extrapolate.
    """
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    p = np.asarray(p, dtype=float)
    ok = view.room.inside(qs, margin)
    a = repeated(p, len(qs))
    ok &= view.segment_clearance(a, qs, k, 2 * margin) >= margin
    if view.n_dynamic:
        ok &= view.dynamic_point_clearance(qs, k + 1, 2 * margin) >= margin
    return ok


def band_width(view: Obstacles, p: np.ndarray, k: int, s: float) -> float:
    """Half-width of the neighbourhood N(Wp, Wpi): the grid scale ``s``, narrowed to 0.9 of
    the clearance Wp already has.

    Without the narrowing, a robot that is already within ``s`` of an obstacle (beside a
    corner, say) would find every move infeasible, and (22) would shrink each one towards
    zero for ever; with it, only moves that get closer to an obstacle than the robot is now
    are infeasible.
    """
    here = float(view.point_clearance(np.asarray(p, dtype=float), k, s)[0])
    return min(s, 0.9 * here)


def feasible(view: Obstacles, p: np.ndarray, qs: np.ndarray, k: int, s: float) -> np.ndarray:
    """(17)–(20): a candidate is feasible when no obstacle point lies in N(Wp, Wpi).

    N is the band of half-width :func:`band_width` around the segment Wp→Wpi; a candidate
    inside an obstacle (case 1) or a segment crossing one (case 2) always has one there.
    """
    qs = np.asarray(qs, dtype=float).reshape(-1, 2)
    a = repeated(np.asarray(p, dtype=float), len(qs))
    w = band_width(view, p, k, s)
    return view.segment_clearance(a, qs, k, 2 * s) >= w


def neighbourhood_distance(view: Obstacles, p: np.ndarray, q: np.ndarray, k: int, s: float) -> float:
    """(21): |Wp − Wq|, Wq = argmin over obstacle points O in N(Wp, Wpi) of |Wp − O|.

    N(Wp, Wpi) is the band of half-width :func:`band_width` around the segment. Returns
    ``inf`` when the band holds no obstacle point.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    best = np.inf
    s = band_width(view, p, k, s)
    if s <= 0.0:
        return 0.0
    seg = shapely.linestrings([p, q])
    band = shapely.buffer(seg, s)
    pt = shapely.points(p)
    if view.has_static():
        _, geoms, _ = view.static_query(band, "intersects")
        if geoms.size:
            parts = shapely.intersection(geoms, band)
            best = min(best, float(np.nanmin(shapely.distance(pt, parts))))
    if view.n_dynamic:
        off = view.offset(k)
        # Only obstacles whose box meets the band's box can hold a point of the band.
        blo, bhi = np.minimum(p, q) - s, np.maximum(p, q) + s
        ob = view.dynamic_bounds
        meets = np.all(ob[:, 2:] + off >= blo, axis=1) & np.all(ob[:, :2] + off <= bhi, axis=1)
        for j in np.nonzero(meets)[0]:
            # Work in the obstacle's frame: translate the query, not the shape.
            local = shapely.buffer(shapely.linestrings([p - off[j], q - off[j]]), s)
            if shapely.intersects(local, view.dynamic[j]):
                part = shapely.intersection(view.dynamic[j], local)
                best = min(best, float(shapely.distance(shapely.points(p - off[j]), part)))
    return best


def repair(view: Obstacles, p: np.ndarray, q: np.ndarray, k: int, s: float, ds: float) -> np.ndarray | None:
    """(22): Wpi' = Wp + (Wpi − Wp)·(|Wp − Wq| − ds) / |Wp − Wpi|.

    Returns the repaired candidate, or ``None`` when the obstacle is closer than ``ds`` so no
    move along this direction is safe.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    length = float(np.hypot(*(q - p)))
    if length == 0.0:
        return None
    dq = neighbourhood_distance(view, p, q, k, s)
    if not np.isfinite(dq):
        return q.copy()
    scale = (dq - ds) / length
    if scale <= 0.0:
        return None
    return cast("np.ndarray", p + (q - p) * min(scale, 1.0))
