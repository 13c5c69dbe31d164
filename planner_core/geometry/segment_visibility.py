"""Whether segments enter the interior of polygons: compiled tests for :class:`~planner_core.geometry.geodesic.Geodesic`.

The visibility graph's edges run *through* obstacle vertices and *along* obstacle edges by
construction (a shortest path is tangent where it bends), so the test that matters is whether
the open segment meets an obstacle's open interior, not whether it meets the obstacle. The
shapely spelling of that is ``intersects & ~touches``; it is exact, and it cost a graph ~20 µs
per segment (most of a replanning chaser's visibility work went to building line strings and
querying a tree). These kernels answer the same question over flat edge arrays:

* :func:`pack` turns polygons (holes allowed) into one edge array, each polygon's edges a
  contiguous run, with the polygons' bounding boxes;
* a segment a→b is split at every parameter t where it crosses an edge and where a vertex
  lies on it (within ``tol``); between two such points the open piece does not cross the
  boundary, so it is wholly inside or wholly outside and its midpoint decides;
* a point is *inside* when the even–odd rule says so and it is farther than ``tol`` from
  every edge.

So the semantics is "enters the interior by more than ``tol``": a segment grazing a vertex or
running along an edge is visible, as with shapely; one that dips less than ``tol`` (a
billionth of the coordinates' scale, :func:`tolerance`) into a corner is also visible, where
shapely's exact predicates would block it. Planners check every move they emit against the
real obstacles with their own clearance tests, so this only decides which routes are
searched, never whether a move is safe.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import shapely
from numba import njit
from numpy.typing import NDArray

__all__ = ["Packed", "pack", "seg_dist2", "tolerance", "visible", "warm_up"]

Packed = tuple[np.ndarray, np.ndarray, np.ndarray]  # boxes (P, 4), starts (P + 1,), edges (E, 4)


def tolerance(scale: float) -> float:
    """The distance under which a point counts as on a boundary, for coordinates of ``scale``
    (also what the geodesics and the views simplify united obstacles by: it moves no vertex
    measurably)."""
    return 1e-9 * max(1.0, float(scale))


def pack(polygons: Sequence[object] | NDArray[np.object_]) -> Packed:
    """The polygons as flat arrays: bounding boxes (x0, y0, x1, y1), the first edge of each
    polygon (and one past the last), and every ring's edges (x0, y0, x1, y1). Multi-part
    geometries are split into their parts; parts without area (points, lines) are dropped."""
    parts = shapely.get_parts(np.asarray(list(polygons), dtype=object))
    geoms = np.asarray([q for q in parts if isinstance(q, shapely.Polygon) and not q.is_empty], dtype=object)
    if not len(geoms):
        return np.zeros((0, 4)), np.zeros(1, dtype=np.int64), np.zeros((0, 4))
    rings, poly_of = shapely.get_rings(geoms, return_index=True)
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    same = ring_of[1:] == ring_of[:-1]  # consecutive points of one (closed) ring: an edge
    edges = np.ascontiguousarray(np.concatenate([coords[:-1][same], coords[1:][same]], axis=1))
    edge_poly = poly_of[ring_of[:-1][same]]
    starts = np.searchsorted(edge_poly, np.arange(len(geoms) + 1)).astype(np.int64)
    boxes = np.ascontiguousarray(shapely.bounds(geoms), dtype=np.float64)
    return boxes, starts, edges


@njit(cache=True)
def seg_dist2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Squared distance from the point (px, py) to the segment (ax, ay)→(bx, by)."""
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    t = 0.0
    if L > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / L
        t = min(1.0, max(0.0, t))
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return ex * ex + ey * ey


@njit(cache=True)
def _inside(x: float, y: float, edges: np.ndarray, lo: int, hi: int, tol: float) -> bool:
    """Even–odd rule over edges lo..hi, and farther than ``tol`` from all of them."""
    odd = False
    t2 = tol * tol
    for e in range(lo, hi):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        if seg_dist2(x, y, ax, ay, bx, by) <= t2:
            return False  # on the boundary
        if (ay > y) != (by > y):
            if x < ax + (y - ay) * (bx - ax) / (by - ay):
                odd = not odd
    return odd


@njit(cache=True)
def _enters(ax: float, ay: float, bx: float, by: float, boxes: np.ndarray, starts: np.ndarray,
            edges: np.ndarray, tol: float) -> bool:
    """Whether the open segment a→b enters some polygon's interior by more than ``tol``."""
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    L = np.sqrt(L2)
    sx0, sx1 = min(ax, bx) - tol, max(ax, bx) + tol
    sy0, sy1 = min(ay, by) - tol, max(ay, by) + tol
    for i in range(boxes.shape[0]):
        if boxes[i, 0] > sx1 or boxes[i, 2] < sx0 or boxes[i, 1] > sy1 or boxes[i, 3] < sy0:
            continue
        lo, hi = starts[i], starts[i + 1]
        if L2 == 0.0:
            if _inside(ax, ay, edges, lo, hi, tol):
                return True
            continue
        ts = np.empty(2 * (hi - lo) + 2)  # 0, 1 and at most two contacts per edge
        n = 0
        ts[n] = 0.0
        n += 1
        ts[n] = 1.0
        n += 1
        for e in range(lo, hi):
            px, py, qx, qy = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            wx, wy = px - ax, py - ay
            # the edge's start (each vertex once) within tol of the segment: a contact where
            # it projects. A segment running a rounding error inside an edge meets the
            # boundary nowhere else where the ring turns away from it at a reflex vertex.
            along = (wx * dx + wy * dy) / L2
            if 0.0 < along < 1.0 and abs(wx * dy - wy * dx) <= tol * L:
                ts[n] = along
                n += 1
            ex, ey = qx - px, qy - py
            den = dx * ey - dy * ex
            if abs(den) <= 1e-12 * L * np.sqrt(ex * ex + ey * ey):
                continue  # parallel: its ends are vertices, contacts above when on the segment
            t = (wx * ey - wy * ex) / den
            s = (wx * dy - wy * dx) / den
            if 0.0 < t < 1.0 and -1e-12 <= s <= 1.0 + 1e-12:
                ts[n] = t
                n += 1
        ts = np.sort(ts[:n])
        for j in range(n - 1):
            t0, t1 = ts[j], ts[j + 1]
            if n > 2 and (t1 - t0) * L <= tol:
                continue  # a piece this short between contacts only grazes (a whole segment is tested)
            m = 0.5 * (t0 + t1)
            if _inside(ax + m * dx, ay + m * dy, edges, lo, hi, tol):
                return True
    return False


@njit(cache=True)
def _visible(a: np.ndarray, b: np.ndarray, boxes: np.ndarray, starts: np.ndarray, edges: np.ndarray,
             tol: float, room: np.ndarray) -> np.ndarray:
    n = max(a.shape[0], b.shape[0])
    out = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        ia, ib = min(k, a.shape[0] - 1), min(k, b.shape[0] - 1)  # one point: against every other
        ax, ay, bx, by = a[ia, 0], a[ia, 1], b[ib, 0], b[ib, 1]
        if room.shape[0] and not (room[0] <= ax <= room[2] and room[1] <= ay <= room[3]
                                  and room[0] <= bx <= room[2] and room[1] <= by <= room[3]):
            continue
        out[k] = not _enters(ax, ay, bx, by, boxes, starts, edges, tol)
    return out


#: no room: :func:`visible` without one
NO_ROOM = np.zeros(0)
#: :func:`_enters`, for the compiled searches that test edges one at a time
enters = _enters


def visible(a: np.ndarray, b: np.ndarray, packed: Packed, tol: float,
            room: np.ndarray | None = None) -> np.ndarray:
    """For each segment a[i]→b[i] ((n, 2) each, or one of them (1, 2): from or to that one
    point), whether it keeps both ends in ``room`` (x0, y0, x1, y1; convex, so the segment is
    in it too) and enters no packed polygon's interior by more than ``tol`` (a point segment:
    whether the point is not inside)."""
    boxes, starts, edges = packed
    a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2)
    if len(a) != len(b) and min(len(a), len(b)) != 1:
        raise ValueError(f"a and b: {len(a)} and {len(b)} points (equal counts, or one point)")
    return _visible(a, b, boxes, starts, edges, float(tol), NO_ROOM if room is None else room)


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) the kernels (once per process)."""
    visible(np.array([[-1.0, 0.5]]), np.array([[2.0, 0.5]]), pack([shapely.box(0.0, 0.0, 1.0, 1.0)]), 1e-9,
            np.array([-2.0, -2.0, 2.0, 2.0]))
