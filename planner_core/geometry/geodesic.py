"""Shortest paths around static polygonal obstacles, and the hindsight lower bound (docs/knowledge.md#the-hindsight-lower-bound).

A shortest path among polygonal obstacles in a convex room is a polyline that bends only at
*convex* obstacle vertices (vertices where the obstacle's interior angle is below 180°), and
each of its segments is *tangent* at the vertices it joins (both neighbours of the vertex lie on
the same side of the segment's line). :class:`Geodesic` keeps exactly those vertices and
searches the resulting reduced visibility graph with A* (Euclidean heuristic), testing an
edge's visibility only when the search wants it, in batches, by a compiled kernel
(:mod:`planner_core.geometry.segment_visibility`). So a query costs O(expanded nodes × vertices) cheap
numpy work plus the visibility tests of the edges that could improve the search, not the
O(V²) of a full visibility graph.

Geometry:

* the obstacles are united (touching or overlapping ones merge) and clipped to the room;
* an edge is *visible* when both ends are in the room (the room is convex) and the segment
  does not enter the interior of an obstacle: running along an edge or through a vertex is
  allowed (the geodesic is an infimum, so grazing is fine for a bound), and so is dipping
  less than a billionth of the coordinates' scale into one (a tangent edge that rounding
  puts inside its own vertex);
* ``inflate > 0`` first grows every obstacle by that distance with mitred joins (which
  contain the round buffer, so a path around the inflated obstacles keeps at least
  ``inflate`` from the real ones); :func:`outer_reduced` can first replace many-vertex convex
  obstacles (circles' 64-gons) by circumscribed polygons with fewer vertices, which keeps the
  graph small for a planner.

Big united obstacles (a Moving AI map's walls are one polygon) are cut into tiles for the
visibility tests only, along lines at non-integer coordinates offset from any round number, so
that no segment between two real vertices runs along a cut; the vertices come from the uncut
union.

:func:`hindsight_lower_bound` is docs/knowledge.md#the-hindsight-lower-bound: the smallest iteration k such that the geodesic from
the chaser's start to the target's position at k is at most ``k · chaser.step +
capture_radius``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import cast

import numpy as np
import shapely
from numba import njit
from numpy.typing import NDArray
from shapely import Geometry, Polygon

from planner_core.geometry import segment_visibility

__all__ = ["Geodesic", "graph_polygons", "hindsight_lower_bound", "outer_reduced", "path_length", "warm_up"]

_TILE_VERTICES = 200  # a united obstacle with more vertices is tiled for the visibility tests
_EPS = 1e-9
#: graphs with at most this many vertices answer :meth:`Geodesic.distance` from a table of
#: all vertex-to-vertex distances (n² visibility tests and n numpy passes once per graph;
#: then a query is two vectorised visibility tests and O(n) arithmetic instead of an A*)
_TABLE_VERTICES = 300


def path_length(points: np.ndarray | Sequence[Sequence[float]]) -> float:
    """The length of the polyline through ``points`` (0 for fewer than two)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0


def outer_reduced(poly: Polygon, max_vertices: int = 16) -> Polygon:
    """A polygon with at most ``max_vertices`` vertices that contains ``poly``.

    Only convex polygons with more vertices are reduced: the intersection of the half-planes of
    a subset of their edges, spread evenly by direction, contains the polygon (each kept edge's
    line is a supporting line). Others are returned unchanged.
    """
    if poly.interiors:
        return poly
    ring = shapely.get_coordinates(poly.exterior)[:-1]
    n = len(ring)
    if n <= max_vertices:
        return poly
    a = ring
    d = np.roll(ring, -1, axis=0) - a
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    if np.all(cross <= 0):  # clockwise: walk the other way
        a = ring[::-1]
        d = np.roll(a, -1, axis=0) - a
        cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    if not np.all(cross >= 0):
        return poly  # not convex
    ang = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
    order = np.argsort(ang, kind="stable")
    gap = 2 * np.pi / max_vertices
    keep: list[int] = []
    for i in order:
        if not keep or ang[i] - ang[keep[-1]] >= gap - 1e-12:
            keep.append(int(i))
    if len(keep) > 1 and ang[keep[-1]] - ang[keep[0]] > 2 * np.pi - gap + 1e-12:
        keep.pop()  # the last one is too close (round the circle) to the first
    kept = ang[keep]
    gaps = np.diff(np.concatenate([kept, kept[:1] + 2 * np.pi]))
    if len(keep) < 3 or gaps.max() >= np.pi - 1e-9:
        return poly  # the intersection would be unbounded
    k = np.asarray(keep)
    p1, d1 = a[k], d[k]
    p2, d2 = np.roll(p1, -1, axis=0), np.roll(d1, -1, axis=0)
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    if np.any(np.abs(den) < 1e-15):
        return poly
    t = ((p2[:, 0] - p1[:, 0]) * d2[:, 1] - (p2[:, 1] - p1[:, 1]) * d2[:, 0]) / den
    return shapely.Polygon(p1 + t[:, None] * d1)


def graph_polygons(obstacles: Sequence[Geometry | None], reduce_to: int | None = None) -> list[Polygon]:
    """The polygons a :class:`Geodesic` is built on: multi-part pieces split, anything without
    area (a point, a line) dropped (it bounds nothing), each convex polygon with more than
    ``reduce_to`` vertices replaced by :func:`outer_reduced`. Already such polygons pass
    through unchanged, so a caller building several graphs on the same obstacles reduces once."""
    polys = [q for p in obstacles if p is not None for q in shapely.get_parts(p)
             if isinstance(q, Polygon) and not q.is_empty]
    if reduce_to is not None:
        polys = [outer_reduced(p, reduce_to) for p in polys]
    return polys


def _tiles(geom: Polygon, size: float) -> list[Polygon]:
    """``geom`` cut by a square grid of cell ``size`` (lines offset from any round coordinate)."""
    x0, y0, x1, y1 = geom.bounds
    gx0 = math.floor((x0 - 0.5) / size) * size + 0.5 + 0.0137 * size
    gy0 = math.floor((y0 - 0.5) / size) * size + 0.5 + 0.0171 * size
    out: list[Polygon] = []
    xs = np.arange(gx0, x1 + size, size)
    ys = np.arange(gy0, y1 + size, size)
    boxes = [shapely.box(x, y, x + size, y + size) for x in xs for y in ys]
    for piece in shapely.intersection(geom, np.asarray(boxes, dtype=object)):
        if piece.is_empty:
            continue
        for g in getattr(piece, "geoms", [piece]):
            if isinstance(g, Polygon) and g.area > 0.0:
                out.append(g)
    return out


@njit(cache=True, inline="always")
def _before(f1: float, x1: int, f2: float, x2: int) -> bool:
    """(f1, x1) < (f2, x2), as Python orders the tuples: the queue's order, ties by node."""
    return f1 < f2 or (f1 == f2 and x1 < x2)


@njit(cache=True)
def _push(hf: np.ndarray, hx: np.ndarray, size: int, f: float, x: int) -> int:
    i = size
    hf[i] = f
    hx[i] = x
    while i > 0:
        up = (i - 1) // 2
        if not _before(hf[i], hx[i], hf[up], hx[up]):
            break
        hf[i], hf[up] = hf[up], hf[i]
        hx[i], hx[up] = hx[up], hx[i]
        i = up
    return size + 1


@njit(cache=True)
def _pop(hf: np.ndarray, hx: np.ndarray, size: int) -> int:
    """Moves the least entry out of the heap (it is left at index ``size - 1``); the new size."""
    size -= 1
    hf[0], hf[size] = hf[size], hf[0]
    hx[0], hx[size] = hx[size], hx[0]
    i = 0
    while True:
        least = i
        left, right = 2 * i + 1, 2 * i + 2
        if left < size and _before(hf[left], hx[left], hf[least], hx[least]):
            least = left
        if right < size and _before(hf[right], hx[right], hf[least], hx[least]):
            least = right
        if least == i:
            return size
        hf[i], hf[least] = hf[least], hf[i]
        hx[i], hx[least] = hx[least], hx[i]
        i = least


@njit(cache=True, inline="always")
def _tangent_to(V: np.ndarray, A: np.ndarray, B: np.ndarray, i: int, x: float, y: float) -> bool:
    """Whether the line through vertex i and (x, y) is tangent to the obstacle at vertex i (both
    ring neighbours on one side): :meth:`Geodesic._tangent`'s arithmetic (the search also tests it
    from the vertex's end: negating both differences leaves the product exactly as it is)."""
    vx, vy = V[i, 0], V[i, 1]
    dx, dy = vx - x, vy - y
    s1 = dx * (A[i, 1] - vy) - dy * (A[i, 0] - vx)
    s2 = dx * (B[i, 1] - vy) - dy * (B[i, 0] - vx)
    return bool(s1 * s2 >= 0.0)


@njit(cache=True)
def _search(V: np.ndarray, A: np.ndarray, B: np.ndarray, a: np.ndarray, b: np.ndarray, limit: float,
            boxes: np.ndarray, starts: np.ndarray, edges: np.ndarray, tol: float, room: np.ndarray) -> np.ndarray:
    """A* from a to b over the vertices V (ring neighbours A, B) with the Euclidean heuristic,
    pruning paths longer than ``limit``: the node ids of the path (start n + 1 first, goal n
    last; empty when there is none). An edge is tried only from an unclosed node to an open
    vertex it could improve and is tangent at both ends, then tested for visibility."""
    n = V.shape[0]
    goal, start = n, n + 1
    px_ = np.empty(n + 2)
    py_ = np.empty(n + 2)
    for i in range(n):
        px_[i] = V[i, 0]
        py_[i] = V[i, 1]
    px_[goal], py_[goal] = b[0], b[1]
    px_[start], py_[start] = a[0], a[1]
    h = np.empty(n + 2)
    for i in range(n + 2):
        h[i] = math.hypot(px_[i] - b[0], py_[i] - b[1])
    g = np.full(n + 2, math.inf)
    parent = np.full(n + 2, -1, dtype=np.int64)
    closed = np.zeros(n + 2, dtype=np.bool_)
    hf = np.empty(4 * (n + 2))
    hx = np.empty(4 * (n + 2), dtype=np.int64)
    g[start] = 0.0
    size = _push(hf, hx, 0, h[start], start)
    has_room = room.shape[0] > 0
    cand = np.empty(n + 1, dtype=np.int64)
    dists = np.empty(n + 1)
    while size:
        size = _pop(hf, hx, size)
        f, x = hf[size], hx[size]
        if closed[x] or f > g[x] + h[x] + 1e-12:
            continue
        if x == goal:
            break
        closed[x] = True
        ax, ay = px_[x], py_[x]
        gx = g[x]
        reach = min(limit, g[goal])
        m = 0
        for j in range(n):
            if closed[j]:
                continue
            d = math.hypot(V[j, 0] - ax, V[j, 1] - ay)
            if not (gx + d < g[j] - 1e-12 and gx + d + h[j] <= reach):
                continue
            if not _tangent_to(V, A, B, j, ax, ay):
                continue
            if x < n and not _tangent_to(V, A, B, x, V[j, 0], V[j, 1]):
                continue
            cand[m] = j
            dists[m] = d
            m += 1
        to_goal = gx + h[x]
        if to_goal < g[goal] - 1e-12 and to_goal <= limit and (x >= n or _tangent_to(V, A, B, x, b[0], b[1])):
            cand[m] = goal
            dists[m] = h[x]
            m += 1
        for t in range(m):
            w = cand[t]
            bx, by = px_[w], py_[w]
            if has_room and not (room[0] <= ax <= room[2] and room[1] <= ay <= room[3]
                                 and room[0] <= bx <= room[2] and room[1] <= by <= room[3]):
                continue
            if segment_visibility.enters(ax, ay, bx, by, boxes, starts, edges, tol):
                continue
            ng = gx + dists[t]
            if ng < g[w]:
                g[w] = ng
                parent[w] = x
                if size == hf.shape[0]:  # the queue grows by doubling
                    hf = np.concatenate((hf, np.empty(size)))
                    hx = np.concatenate((hx, np.empty(size, dtype=np.int64)))
                size = _push(hf, hx, size, ng + h[w], w)
    if not math.isfinite(g[goal]):
        return np.zeros(0, dtype=np.int64)
    back = [goal]
    while back[-1] != start:
        back.append(parent[back[-1]])
    return np.array(back[::-1], dtype=np.int64)


@njit(cache=True)
def _in_room_and_boxes(pts: np.ndarray, room: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point: whether it is in ``room`` (walls included; every point without one), and
    whether it is in some box of ``boxes`` (x0, y0, x1, y1; edges included)."""
    n = pts.shape[0]
    ok = np.ones(n, dtype=np.bool_)
    boxed = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        x, y = pts[i, 0], pts[i, 1]
        if room.shape[0]:
            ok[i] = room[0] <= x <= room[2] and room[1] <= y <= room[3]
        for j in range(boxes.shape[0]):
            if boxes[j, 0] <= x <= boxes[j, 2] and boxes[j, 1] <= y <= boxes[j, 3]:
                boxed[i] = True
                break
    return ok, boxed


@njit(cache=True)
def _arrival_kernel(row: np.ndarray, V: np.ndarray, A: np.ndarray, B: np.ndarray, bx: float, by: float,
                    boxes: np.ndarray, starts: np.ndarray, edges: np.ndarray, tol: float,
                    room: np.ndarray) -> tuple[int, np.ndarray]:
    """:meth:`Geodesic._arrival`: the vertex v that (bx, by) sees, tangent at v, with the least
    row[v] + |v − b| (−1: none; ties: the lowest v), and those sums for every vertex. The
    candidates are tested in ascending order of the sum (stable): the first one b sees is the
    answer, so most queries test a handful of segments."""
    n = V.shape[0]
    total = np.empty(n)
    cand = np.empty(n, dtype=np.int64)
    m = 0
    for v in range(n):
        total[v] = row[v] + math.hypot(V[v, 0] - bx, V[v, 1] - by)
        if math.isfinite(total[v]) and _tangent_to(V, A, B, v, bx, by):
            cand[m] = v
            m += 1
    cand = cand[:m]
    order = np.argsort(total[cand], kind="mergesort")
    has_room = room.shape[0] > 0
    if has_room and not (room[0] <= bx <= room[2] and room[1] <= by <= room[3]):
        return -1, total
    for o in range(m):
        v = cand[order[o]]
        vx, vy = V[v, 0], V[v, 1]
        if has_room and not (room[0] <= vx <= room[2] and room[1] <= vy <= room[3]):
            continue
        if not segment_visibility.enters(bx, by, vx, vy, boxes, starts, edges, tol):
            return v, total
    return -1, total


@njit(cache=True)
def _floyd_warshall(w: np.ndarray) -> None:
    """All shortest distances over the edge lengths ``w`` (n, n; inf: no edge), in place. Row and
    column k do not change in pass k (w[k, k] is 0), so updating in place adds the same sums
    as a pass over a copy would."""
    n = w.shape[0]
    row = np.empty(n)
    for k in range(n):
        row[:] = w[k]  # a copy the inner loop reads: no aliasing with the row it writes
        for i in range(n):
            wik = w[i, k]
            if wik == math.inf:
                continue  # inf + anything improves nothing
            out = w[i]
            for j in range(n):
                out[j] = min(out[j], wik + row[j])


class Geodesic:
    """Shortest paths around static polygons inside a room (reduced visibility graph + A*)."""

    def __init__(
        self,
        obstacles: Sequence[Geometry | None],
        room: tuple[float, float, float, float] | None = None,
        *,
        inflate: float = 0.0,
        reduce_to: int | None = None,
    ) -> None:
        """The graph around ``obstacles`` (any geometries: see :func:`graph_polygons`) inside
        ``room`` (xmin, ymin, xmax, ymax; unbounded without), grown by ``inflate``, convex
        obstacles reduced to at most ``reduce_to`` vertices."""
        polys = graph_polygons(obstacles, reduce_to)
        if inflate > 0.0 and polys:
            polys = list(shapely.buffer(np.asarray(polys, dtype=object), inflate, join_style="mitre", mitre_limit=10.0))
        self.room = None if room is None else (float(room[0]), float(room[1]), float(room[2]), float(room[3]))
        self._room = None if room is None else np.asarray(self.room)
        self.inflate = float(inflate)
        united = shapely.union_all(np.asarray(polys, dtype=object)) if polys else shapely.Polygon()
        if self.room is not None and not united.is_empty:
            united = shapely.intersection(united, shapely.box(*self.room))
        # Drop collinear and nearly coincident vertices (a union of many clipped pieces leaves
        # vertices a rounding error apart, whose tangent tests then fail both ways and cut
        # the graph); 1e-9 of the coordinates' scale moves no vertex measurably.
        scale = max(1.0, float(np.abs(shapely.get_coordinates(united)).max())) if not united.is_empty else 1.0
        united = shapely.simplify(united, segment_visibility.tolerance(scale))
        self.united = united
        pieces = [g for g in getattr(united, "geoms", [united]) if isinstance(g, Polygon) and not g.is_empty]
        self.pieces = pieces
        self._vertices(pieces)
        test: list[Polygon] = []
        for g in pieces:
            n = len(g.exterior.coords) + sum(len(r.coords) for r in g.interiors)
            if n > _TILE_VERTICES:
                x0, y0, x1, y1 = g.bounds
                size = max(8.0, math.sqrt(max((x1 - x0) * (y1 - y0), 1e-12) * _TILE_VERTICES / n))
                test.extend(_tiles(g, size))
            else:
                test.append(g)
        self._test = np.asarray(test, dtype=object)  # the polygons the visibility tests use
        self._packed = segment_visibility.pack(self._test)
        self._tree = shapely.STRtree(self._test) if len(self._test) else None  # for free()
        self._tol = segment_visibility.tolerance(scale)
        self._table: np.ndarray | None = None  # vertex-to-vertex distances (see _vertex_table)
        self._from: tuple[tuple[float, float], np.ndarray] | None = None  # the last source's row

    # ----------------------------------------------------------------- graph vertices
    def _vertices(self, pieces: list[Polygon]) -> None:
        """The convex vertices of every ring, with their ring neighbours (vectorised)."""
        self.V = self._A = self._B = np.zeros((0, 2))
        if not pieces:
            return
        # exterior counter-clockwise, holes clockwise: the obstacle's interior is on the left
        oriented = shapely.orient_polygons(np.asarray(pieces, dtype=object), exterior_cw=False)
        rings = shapely.get_rings(oriented)
        coords, ring_of = shapely.get_coordinates(rings, return_index=True)
        counts = np.bincount(ring_of, minlength=len(rings))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        n = counts - 1  # closed rings repeat their first point
        keep = np.ones(len(coords), dtype=bool)
        keep[starts + n] = False  # drop the closing point
        c = coords[keep]
        first = np.repeat(np.cumsum(np.concatenate([[0], n[:-1]])), n)
        pos = np.arange(len(c)) - first
        size = np.repeat(n, n)
        prev = first + (pos - 1) % size
        nxt = first + (pos + 1) % size
        a, b = c[prev], c[nxt]
        cross = (c[:, 0] - a[:, 0]) * (b[:, 1] - c[:, 1]) - (c[:, 1] - a[:, 1]) * (b[:, 0] - c[:, 0])
        scale = max(1.0, float(np.abs(c).max()))
        convex = (cross > _EPS * scale) & (size >= 3)
        if self.room is not None:
            x0, y0, x1, y1 = self.room
            tol = 1e-9 * scale
            on_wall = ((np.abs(c[:, 0] - x0) <= tol) | (np.abs(c[:, 0] - x1) <= tol)
                       | (np.abs(c[:, 1] - y0) <= tol) | (np.abs(c[:, 1] - y1) <= tol))
            convex &= ~on_wall  # never a useful bend: the free angle there is below 180°
        self.V, self._A, self._B = c[convex], a[convex], b[convex]

    @property
    def n_vertices(self) -> int:
        """The number of graph vertices (the obstacles' convex vertices off the walls)."""
        return len(self.V)

    # ----------------------------------------------------------------- queries
    def in_room(self, pts: np.ndarray) -> np.ndarray:
        """Whether each point (n, 2) is inside the room, walls included (all, without a room)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if self.room is None:
            return np.ones(len(pts), dtype=bool)
        x0, y0, x1, y1 = self.room
        return (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)

    def free(self, pts: np.ndarray) -> np.ndarray:
        """Whether each point is in the room and not inside (the interior of) an obstacle.

        Exact (shapely's predicates), unlike :meth:`visible`'s tolerance: a search starts only
        from a point outside every obstacle, so that the tangent tests at its first vertex
        hold (a robot kept at exactly the inflation from an obstacle is a rounding error
        inside it or outside; inside, no line from it is tangent to that obstacle).
        """
        pts = np.ascontiguousarray(pts, dtype=np.float64).reshape(-1, 2)
        ok, boxed = _in_room_and_boxes(pts, segment_visibility.NO_ROOM if self._room is None else self._room,
                                       self._packed[0])
        if self._tree is not None and boxed.any():
            # only a point in some obstacle's bounding box (closed) can intersect it
            idx = np.nonzero(boxed)[0]
            geoms = cast("NDArray[np.object_]", shapely.points(pts[idx]))  # (n, 2) points: an array
            qi, oi = self._tree.query(geoms, predicate="intersects")
            if qi.size:
                inside = ~shapely.touches(geoms[qi], self._test[oi])  # intersects, not on the boundary
                ok[idx[qi[inside]]] = False
        return ok

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment a[i]→b[i] stays in the room without entering an obstacle
        (by more than a billionth of the coordinates' scale: :mod:`planner_core.geometry.segment_visibility`).
        One of a and b may be a single point: the segments from (or to) it."""
        return segment_visibility.visible(a, b, self._packed, self._tol, self._room)

    def _tangent(self, x: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """Whether the line from x (one point, or one per candidate) to each candidate vertex is
        tangent to the obstacle there."""
        v = self.V[cand]
        d = v - x
        s1 = d[:, 0] * (self._A[cand, 1] - v[:, 1]) - d[:, 1] * (self._A[cand, 0] - v[:, 0])
        s2 = d[:, 0] * (self._B[cand, 1] - v[:, 1]) - d[:, 1] * (self._B[cand, 0] - v[:, 0])
        return cast("NDArray[np.bool_]", s1 * s2 >= 0.0)

    def shortest_path(self, a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *,
                      bound: float = math.inf) -> np.ndarray | None:
        """The shortest path a → b as an (n, 2) array of points (a first, b last), or ``None``.

        ``None`` when a or b is not free or b cannot be reached; with ``bound``, also when the
        shortest path is longer than ``bound`` (the search prunes everything longer).
        """
        a = np.asarray(a, dtype=float).reshape(2)
        b = np.asarray(b, dtype=float).reshape(2)
        if not self.free(np.stack([a, b])).all():
            return None
        if self.visible(a, b)[0]:
            return np.stack([a, b])
        boxes, starts, edges = self._packed
        nodes = _search(self.V, self._A, self._B, a, b, bound * (1.0 + 1e-12) + 1e-12, boxes, starts, edges,
                        self._tol, segment_visibility.NO_ROOM if self._room is None else self._room)
        if not len(nodes):
            return None
        pos = np.concatenate([self.V, b[None, :], a[None, :]])
        return cast("np.ndarray", pos[nodes])

    def distance(self, a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, *,
                 bound: float = math.inf) -> float:
        """Geodesic distance a → b (``inf`` when unreachable, or longer than ``bound``).

        On graphs of at most ``_TABLE_VERTICES`` vertices it is read from the all-pairs table
        (the same graph, edges and tangency rules as :meth:`shortest_path`'s search, so the
        same distance up to rounding); many queries from one ``a`` (a meeting-point search)
        share the source's row.
        """
        a = np.asarray(a, dtype=float).reshape(2)
        b = np.asarray(b, dtype=float).reshape(2)
        if self.tabled:
            d = self._table_distance(a, b)
            return d if d <= bound * (1.0 + 1e-12) + 1e-12 else math.inf
        path = self.shortest_path(a, b, bound=bound)
        return math.inf if path is None else path_length(path)

    def first_point(self, a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> np.ndarray | None:
        """The point after a on a shortest path a → b (b itself when a sees it), or ``None``
        when there is none (:meth:`first_points` for one point)."""
        first = self.first_points(a, np.asarray(b, dtype=float).reshape(1, 2))[0]
        return None if math.isnan(first[0]) else first

    @property
    def tabled(self) -> bool:
        """Whether routes are read from the all-pairs vertex table (at most ``_TABLE_VERTICES``
        vertices): then many queries from one point cost one pass each, not a search each."""
        return 0 < len(self.V) <= _TABLE_VERTICES

    def first_points(self, a: Sequence[float] | np.ndarray, bs: np.ndarray) -> np.ndarray:
        """The point after ``a`` on a shortest path from a to each of ``bs`` (n, 2) (b itself
        when a sees it), as (n, 2) with NaN rows where there is none. On a :attr:`tabled`
        graph it is read from the table (the first vertex v minimising |a − v| + table[v, u] +
        |u − b|, u the last vertex :meth:`distance` finds), with a's visibility and table row
        computed once for all of ``bs``; else from :meth:`shortest_path`, one search each."""
        a = np.asarray(a, dtype=float).reshape(2)
        bs = np.asarray(bs, dtype=float).reshape(-1, 2)
        out = np.full((len(bs), 2), math.nan)
        if not len(bs) or not self.free(a[None, :])[0]:
            return out
        ok = self.free(bs)
        if not ok.any():
            return out
        seen = np.zeros(len(bs), dtype=bool)
        seen[ok] = self.visible(a, bs[ok])
        out[seen] = bs[seen]
        rest = np.flatnonzero(ok & ~seen)
        if not len(rest):
            return out
        if not self.tabled:
            for i in rest:
                path = self.shortest_path(a, bs[i])
                if path is not None:
                    out[i] = path[1]
            return out
        ends = self._ends(a)
        row = self._source_row(a, ends)
        table = self._vertex_table()
        for i in rest:
            u = self._last_vertex(row, bs[i])
            if u < 0:
                continue
            first = ends + table[:, u]
            v = int(np.argmin(first))
            if math.isfinite(first[v]):
                out[i] = self.V[v]
        return out

    def _source_row(self, a: np.ndarray, ends: np.ndarray | None = None) -> np.ndarray:
        """The least distance from a to every vertex, over a first vertex it sees (``ends``, from
        :meth:`_ends`, when known) and the table: kept for the last source, since many queries
        in a row share it (a meeting-point search)."""
        key = (float(a[0]), float(a[1]))
        if self._from is None or self._from[0] != key:
            self._from = (key, np.min((self._ends(a) if ends is None else ends)[:, None] + self._vertex_table(), axis=0))
        return self._from[1]

    def _last_vertex(self, row: np.ndarray, b: np.ndarray) -> int:
        """The vertex :meth:`_last_leg` arrives at b from (−1: none)."""
        return self._arrival(row, b)[0]

    def _arrival(self, row: np.ndarray, b: np.ndarray) -> tuple[int, np.ndarray]:
        """The vertex v that b sees (tangent at v) with the least row[v] + |v − b| (−1: none),
        and those sums for every vertex (:func:`_arrival_kernel`)."""
        boxes, starts, edges = self._packed
        u, total = _arrival_kernel(row, self.V, self._A, self._B, float(b[0]), float(b[1]), boxes, starts, edges,
                                   self._tol, segment_visibility.NO_ROOM if self._room is None else self._room)
        return int(u), total

    def _vertex_table(self) -> np.ndarray:
        """All shortest vertex-to-vertex distances over the tangent visibility edges."""
        if self._table is None:
            n = len(self.V)
            i, j = np.triu_indices(n, 1)
            keep = self._tangent(self.V[i], j) & self._tangent(self.V[j], i)
            i, j = i[keep], j[keep]
            vis = self.visible(self.V[i], self.V[j])
            i, j = i[vis], j[vis]
            w = np.full((n, n), math.inf)
            np.fill_diagonal(w, 0.0)
            d = np.hypot(*(self.V[i] - self.V[j]).T)
            w[i, j] = d
            w[j, i] = d
            _floyd_warshall(w)
            self._table = w
        return self._table

    def _ends(self, x: np.ndarray) -> np.ndarray:
        """Straight distance from x to each vertex it sees with a tangent arrival (inf else)."""
        n = len(self.V)
        all_v = np.arange(n)
        ok = self._tangent(x, all_v)
        out = np.full(n, math.inf)
        if ok.any():
            idx = all_v[ok]
            vis = self.visible(x, self.V[idx])
            out[idx[vis]] = np.hypot(*(self.V[idx[vis]] - x).T)
        return out

    def _table_distance(self, a: np.ndarray, b: np.ndarray) -> float:
        if not self.free(np.stack([a, b])).all():
            return math.inf
        if self.visible(a, b)[0]:
            return float(np.hypot(*(b - a)))
        return self._last_leg(self._source_row(a), b)

    def _last_leg(self, row: np.ndarray, b: np.ndarray) -> float:
        """The minimum over the vertices v that b sees (tangent at v) of row[v] + |v − b|."""
        u, total = self._arrival(row, b)
        return float(total[u]) if u >= 0 else math.inf


def hindsight_lower_bound(
    geodesic: Geodesic,
    chaser_start: Sequence[float],
    target_trajectory: np.ndarray | Sequence[Sequence[float]],
    chaser_step: float,
    capture_radius: float,
) -> int | None:
    """docs/knowledge.md#the-hindsight-lower-bound: the smallest k with geodesic(chaser start → target at k) ≤ k·step + radius.

    ``target_trajectory[k]`` is the target's position at the end of iteration k. Returns
    ``None`` when no k of the trajectory qualifies. Exact: the geodesic is computed only where
    cheaper lower bounds of it (the straight-line distance, and the last computed geodesic minus
    how far the target has driven since) do not already rule k out.
    """
    s = np.asarray(chaser_start, dtype=float).reshape(2)
    traj = np.asarray(target_trajectory, dtype=float).reshape(-1, 2)
    if not len(traj):
        return None
    driven = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(traj, axis=0).T))])
    straight = np.hypot(*(traj - s).T)
    last_k, last_g = -1, 0.0
    for k in range(len(traj)):
        reach = k * float(chaser_step) + float(capture_radius) + 1e-9
        low = straight[k]
        if last_k >= 0:
            low = max(low, last_g - (driven[k] - driven[last_k]))
        if low > reach:
            continue
        d = geodesic.distance(s, traj[k])
        if d <= reach:
            return k
        if math.isfinite(d):
            last_k, last_g = k, d
    return None


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) the search's and the table's kernels (once
    per process)."""
    segment_visibility.warm_up()
    g = Geodesic([shapely.box(0.0, 0.0, 1.0, 1.0)], (-2.0, -2.0, 2.0, 2.0))
    g.shortest_path((-1.0, 0.5), (2.0, 0.5))
    g.distance((-1.0, 0.5), (2.0, 0.5))
