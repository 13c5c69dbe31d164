"""Distances from segments to polygons over flat arrays: the clearance queries' compiled path.

The planners ask, many times per move, how far a few short segments (or points) keep from
the static obstacles. Asked of shapely, each such query builds line strings, queries a tree
and calls GEOS per pair, and the interpreter's share of that dwarfs the arithmetic. Here the
entries are packed once (:func:`pack_entries`: every ring's edges in one array, each entry's a
contiguous run, with the entries' bounding boxes) and a query is one compiled loop.

The arithmetic is GEOS's own (``DistanceOp`` over ``Distance::segmentToSegment`` and
``Distance::pointToSegment``, the same formulas in the same order), so a distance is the
number ``shapely.distance`` gives, bit for bit; the tests compare the two on random and on
the planners' own queries. The one difference is inside-or-on-the-boundary, which GEOS
decides with robust predicates and this with the even-odd rule: they can disagree only for
a point within rounding of an edge, where both distances are within rounding of zero.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import shapely
from numba import njit

__all__ = [
    "Packed",
    "cells_within",
    "clear_over",
    "entries_within",
    "join",
    "owner_distances",
    "owner_minima",
    "pack_entries",
    "pair_distances",
    "segment_distances",
    "translated_distances",
    "warm_up",
]

#: boxes (P, 4), first edge of each entry (P + 1,), edges (E, 4)
Packed = tuple[np.ndarray, np.ndarray, np.ndarray]

_EMPTY: Packed = (np.zeros((0, 4)), np.zeros(1, dtype=np.int64), np.zeros((0, 4)))


def pack_entries(geoms: Sequence[object] | np.ndarray) -> Packed:
    """Every entry (a polygon, or several polygons in one geometry) as one run of edges, in
    entry order, with its bounding box. Parts without area contribute their edges too, so
    the distance to an entry is the distance to all of it."""
    arr = np.asarray(geoms, dtype=object).reshape(-1)
    if not len(arr):
        return _EMPTY
    parts, entry_of = shapely.get_parts(arr, return_index=True)
    rings, part_of = shapely.get_rings(parts, return_index=True)
    if len(rings) != len(parts) and not all(isinstance(q, shapely.Polygon) for q in parts):
        raise ValueError("entries must be polygons")
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    edges = np.empty((max(len(coords) - 1, 0), 4))
    starts = np.zeros(len(arr) + 1, dtype=np.int64)
    n = _edges(np.ascontiguousarray(coords, dtype=np.float64), _plain(ring_of, np.int64),
               _plain(entry_of[part_of], np.int64), edges, starts)
    boxes = np.ascontiguousarray(shapely.bounds(arr), dtype=np.float64).reshape(-1, 4)
    return boxes, starts, edges[:n]


@njit(cache=True)
def _edges(coords: np.ndarray, ring_of: np.ndarray, entry_of_ring: np.ndarray, edges: np.ndarray,
           starts: np.ndarray) -> int:
    """Consecutive points of one (closed) ring make an edge; ``starts[i]`` becomes the first
    edge of entry i (entries in order, rings in order within each). Returns the edge count."""
    n = 0
    for c in range(coords.shape[0] - 1):
        if ring_of[c] == ring_of[c + 1]:
            edges[n, 0] = coords[c, 0]
            edges[n, 1] = coords[c, 1]
            edges[n, 2] = coords[c + 1, 0]
            edges[n, 3] = coords[c + 1, 1]
            starts[entry_of_ring[ring_of[c]] + 1] = n + 1
            n += 1
    # entries without edges start where the previous one ends
    for i in range(1, starts.shape[0]):
        if starts[i] < starts[i - 1]:
            starts[i] = starts[i - 1]
    return n


def join(first: Packed, second: Packed) -> Packed:
    """The entries of ``first``, then those of ``second``, packed (as :func:`pack_entries` of
    both lists)."""
    boxes, starts, edges = first
    b2, s2, e2 = second
    return (np.concatenate([boxes, b2]), np.concatenate([starts[:-1], s2 + starts[-1]]), np.concatenate([edges, e2]))


@njit(cache=True, inline="always")
def _point_distance(px: float, py: float, qx: float, qy: float) -> float:
    dx = px - qx
    dy = py - qy
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _point_to_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """GEOS ``Distance::pointToSegment``."""
    if ax == bx and ay == by:
        return _point_distance(px, py, ax, ay)
    len2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay)
    r = ((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / len2
    if r <= 0.0:
        return _point_distance(px, py, ax, ay)
    if r >= 1.0:
        return _point_distance(px, py, bx, by)
    s = ((ay - py) * (bx - ax) - (ax - px) * (by - ay)) / len2
    return abs(s) * math.sqrt(len2)


@njit(cache=True)
def _segment_to_segment(ax: float, ay: float, bx: float, by: float,
                        cx: float, cy: float, dx: float, dy: float) -> float:
    """GEOS ``Distance::segmentToSegment``."""
    if ax == bx and ay == by:
        return _point_to_segment(ax, ay, cx, cy, dx, dy)
    if cx == dx and cy == dy:
        return _point_to_segment(dx, dy, ax, ay, bx, by)
    crossing = False
    # Envelope::intersects(A, B, C, D)
    if not (min(cx, dx) > max(ax, bx) or max(cx, dx) < min(ax, bx)
            or min(cy, dy) > max(ay, by) or max(cy, dy) < min(ay, by)):
        denom = (bx - ax) * (dy - cy) - (by - ay) * (dx - cx)
        if denom != 0.0:
            r_num = (ay - cy) * (dx - cx) - (ax - cx) * (dy - cy)
            s_num = (ay - cy) * (bx - ax) - (ax - cx) * (by - ay)
            s = s_num / denom
            r = r_num / denom
            crossing = not (r < 0.0 or r > 1.0 or s < 0.0 or s > 1.0)
    if crossing:
        return 0.0
    return min(min(_point_to_segment(ax, ay, cx, cy, dx, dy), _point_to_segment(bx, by, cx, cy, dx, dy)),
               min(_point_to_segment(cx, cy, ax, ay, bx, by), _point_to_segment(dx, dy, ax, ay, bx, by)))


@njit(cache=True)
def _inside(x: float, y: float, edges: np.ndarray, lo: int, hi: int) -> bool:
    """The even-odd rule over edges lo..hi (every ring of an entry: holes count out)."""
    odd = False
    for e in range(lo, hi):
        ay, by = edges[e, 1], edges[e, 3]
        if (ay > y) != (by > y):
            ax, bx = edges[e, 0], edges[e, 2]
            if x < ax + (y - ay) * (bx - ax) / (by - ay):
                odd = not odd
    return odd


@njit(cache=True)
def _entry_distance(ax: float, ay: float, bx: float, by: float, edges: np.ndarray, lo: int, hi: int) -> float:
    """GEOS ``DistanceOp`` of the segment (a point when a == b) and one entry: zero when its
    first point is inside, else the least segment-to-edge distance."""
    if _inside(ax, ay, edges, lo, hi):
        return 0.0
    best = np.inf
    point = ax == bx and ay == by
    for e in range(lo, hi):
        if point:
            d = _point_to_segment(ax, ay, edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3])
        else:
            d = _segment_to_segment(ax, ay, bx, by, edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3])
        if d < best:
            best = d
            if best <= 0.0:
                break
    return best


def _plain(x: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """``x`` as a C-contiguous, writable array of ``dtype``: the one layout the kernels are
    compiled for (a read-only view, such as a broadcast row, would make numba compile another)."""
    x = np.ascontiguousarray(x, dtype=dtype)
    return x if x.flags.writeable else x.copy()


@njit(cache=True, inline="always")
def _box_beyond(boxes: np.ndarray, i: int, x0: float, x1: float, y0: float, y1: float, cap: float) -> bool:
    """Whether entry i's box is farther than ``cap`` from the box [x0, x1] × [y0, y1]: the boxes'
    gap is a lower bound of the distance, so the entry is too."""
    gx = max(max(boxes[i, 0] - x1, x0 - boxes[i, 2]), 0.0)
    gy = max(max(boxes[i, 1] - y1, y0 - boxes[i, 3]), 0.0)
    return bool(gx > cap or gy > cap or gx * gx + gy * gy > cap * cap * (1.0 + 1e-12))


@njit(cache=True)
def _segment_distances(a: np.ndarray, b: np.ndarray, boxes: np.ndarray, starts: np.ndarray,
                       edges: np.ndarray, cap: float, out: np.ndarray) -> None:
    for k in range(a.shape[0]):
        ax, ay, bx, by = a[k, 0], a[k, 1], b[k, 0], b[k, 1]
        x0, x1 = min(ax, bx), max(ax, bx)
        y0, y1 = min(ay, by), max(ay, by)
        best = out[k]
        for i in range(boxes.shape[0]):
            if _box_beyond(boxes, i, x0, x1, y0, y1, cap):
                continue
            d = _entry_distance(ax, ay, bx, by, edges, starts[i], starts[i + 1])
            if d <= cap and d < best:
                best = d
        out[k] = best


def segment_distances(a: np.ndarray, b: np.ndarray, packed: Packed, cap: float, out: np.ndarray) -> None:
    """Lower ``out[k]`` to the distance from segment a[k]→b[k] to the nearest entry within
    ``cap`` of it (in place; entries farther than ``cap`` leave it as it is)."""
    boxes, starts, edges = packed
    if len(boxes) and len(a):
        _segment_distances(_plain(a), _plain(b),
                           boxes, starts, edges, float(cap), out)


@njit(cache=True)
def _owner_distances(ax: float, ay: float, bx: float, by: float, boxes: np.ndarray, starts: np.ndarray,
                     edges: np.ndarray, cap: float, dist: np.ndarray) -> None:
    x0, x1 = min(ax, bx), max(ax, bx)
    y0, y1 = min(ay, by), max(ay, by)
    for i in range(boxes.shape[0]):
        dist[i] = np.inf
        if _box_beyond(boxes, i, x0, x1, y0, y1, cap):
            continue
        dist[i] = _entry_distance(ax, ay, bx, by, edges, starts[i], starts[i + 1])


def owner_distances(a: np.ndarray, b: np.ndarray, packed: Packed, cap: float) -> np.ndarray:
    """The distance from the segment a→b to every entry (``inf`` for those whose box is
    farther than ``cap``: they are farther than ``cap`` too)."""
    boxes, starts, edges = packed
    dist = np.full(len(boxes), np.inf)
    if len(boxes):
        _owner_distances(float(a[0]), float(a[1]), float(b[0]), float(b[1]), boxes, starts, edges, float(cap), dist)
    return dist


@njit(cache=True)
def _owner_minima(ax: float, ay: float, bx: float, by: float, boxes: np.ndarray, starts: np.ndarray,
                  edges: np.ndarray, owners: np.ndarray, cap: float, ids: np.ndarray, dists: np.ndarray) -> int:
    near = np.empty(boxes.shape[0], dtype=np.int64)
    d_near = np.empty(boxes.shape[0])
    m = 0
    x0, x1 = min(ax, bx), max(ax, bx)
    y0, y1 = min(ay, by), max(ay, by)
    for i in range(boxes.shape[0]):
        if _box_beyond(boxes, i, x0, x1, y0, y1, cap):
            continue
        d = _entry_distance(ax, ay, bx, by, edges, starts[i], starts[i + 1])
        if d <= cap:
            near[m] = owners[i]
            d_near[m] = d
            m += 1
    order = np.argsort(near[:m], kind="mergesort")
    n = 0
    for t in range(m):
        o = near[order[t]]
        d = d_near[order[t]]
        if n and ids[n - 1] == o:
            if d < dists[n - 1]:
                dists[n - 1] = d
        else:
            ids[n] = o
            dists[n] = d
            n += 1
    return n


def owner_minima(a: np.ndarray, b: np.ndarray, packed: Packed, owners: np.ndarray, cap: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The owners (ascending, each once) of the entries within ``cap`` of the segment a→b, and
    each one's least distance: :func:`owner_distances` reduced per owner, in one pass."""
    boxes, starts, edges = packed
    ids = np.empty(len(boxes), dtype=np.int64)
    dists = np.empty(len(boxes))
    n = 0
    if len(boxes):
        n = _owner_minima(float(a[0]), float(a[1]), float(b[0]), float(b[1]), boxes, starts, edges,
                          _plain(owners, np.int64), float(cap), ids, dists)
    return ids[:n], dists[:n]


@njit(cache=True)
def _pair_distances(a: np.ndarray, b: np.ndarray, which: np.ndarray, starts: np.ndarray, edges: np.ndarray,
                    out: np.ndarray) -> None:
    for k in range(a.shape[0]):
        i = which[k]
        out[k] = _entry_distance(a[k, 0], a[k, 1], b[k, 0], b[k, 1], edges, starts[i], starts[i + 1])


def pair_distances(a: np.ndarray, b: np.ndarray, packed: Packed, which: np.ndarray) -> np.ndarray:
    """The distance from each segment a[k]→b[k] to entry ``which[k]``."""
    _, starts, edges = packed
    out = np.empty(len(a))
    if len(a):
        _pair_distances(_plain(a), _plain(b),
                        _plain(which, np.int64), starts, edges, out)
    return out


@njit(cache=True)
def _translated_distances(a: np.ndarray, b: np.ndarray, off: np.ndarray, bounds: np.ndarray, which: np.ndarray,
                          starts: np.ndarray, edges: np.ndarray, cap: float, out: np.ndarray) -> None:
    for q in range(a.shape[0]):
        ax, ay, bx, by = a[q, 0], a[q, 1], b[q, 0], b[q, 1]
        x0, x1 = min(ax, bx), max(ax, bx)
        y0, y1 = min(ay, by), max(ay, by)
        for t in range(which.shape[0]):
            j = which[t]
            ox, oy = off[j, 0], off[j, 1]
            # the boxes' gap: a lower bound of the distance
            gx = max(max((bounds[j, 0] + ox) - x1, x0 - (bounds[j, 2] + ox)), 0.0)
            gy = max(max((bounds[j, 1] + oy) - y1, y0 - (bounds[j, 3] + oy)), 0.0)
            if math.hypot(gx, gy) < cap:
                d = _entry_distance(ax - ox, ay - oy, bx - ox, by - oy, edges, starts[j], starts[j + 1])
                if d < out[q]:
                    out[q] = d


def translated_distances(a: np.ndarray, b: np.ndarray, off: np.ndarray, bounds: np.ndarray, which: np.ndarray,
                         packed: Packed, cap: float, out: np.ndarray) -> None:
    """Lower ``out[q]`` to the distance from segment a[q]→b[q] to each entry j of ``which``
    moved by ``off[j]`` (entries with bounds ``bounds[j]`` at offset 0) whose moved box is
    nearer than ``cap`` (in place)."""
    _, starts, edges = packed
    if len(a) and len(which):
        _translated_distances(_plain(a), _plain(b), _plain(off), _plain(bounds), _plain(which, np.int64),
                              starts, edges, float(cap), out)


@njit(cache=True)
def _clear_over(pts: np.ndarray, offs: np.ndarray, bounds: np.ndarray, which: np.ndarray, starts: np.ndarray,
                edges: np.ndarray, cap: float, ok: np.ndarray) -> None:
    for h in range(offs.shape[1]):
        for q in range(pts.shape[0]):
            if not ok[q]:
                continue
            x, y = pts[q, 0], pts[q, 1]
            for t in range(which.shape[0]):
                j = which[t]
                ox, oy = offs[j, h, 0], offs[j, h, 1]
                # the box filter and distance of _translated_distances, for a point
                gx = max(max((bounds[j, 0] + ox) - x, x - (bounds[j, 2] + ox)), 0.0)
                gy = max(max((bounds[j, 1] + oy) - y, y - (bounds[j, 3] + oy)), 0.0)
                if math.hypot(gx, gy) < cap:
                    if _entry_distance(x - ox, y - oy, x - ox, y - oy, edges, starts[j], starts[j + 1]) < cap:
                        ok[q] = False
                        break


def clear_over(pts: np.ndarray, offsets: np.ndarray, bounds: np.ndarray, which: np.ndarray, packed: Packed,
               cap: float) -> np.ndarray:
    """Whether each point keeps ``cap`` from every entry j of ``which`` moved by each of its
    offsets ``offsets[j, h]`` (entries with bounds ``bounds[j]`` at offset 0): the answer of
    :func:`translated_distances` (``>= cap``) at every h, in one pass."""
    _, starts, edges = packed
    ok = np.ones(len(pts), dtype=np.bool_)
    if len(pts) and len(which):
        _clear_over(_plain(pts), _plain(offsets), _plain(bounds), _plain(which, np.int64), starts, edges,
                    float(cap), ok)
    return ok


@njit(cache=True)
def _within(px: float, py: float, boxes: np.ndarray, off: np.ndarray, moved: bool, starts: np.ndarray,
            edges: np.ndarray, radius: float, hit: np.ndarray, whole: np.ndarray) -> int:
    n = 0
    for i in range(boxes.shape[0]):
        ox = off[i, 0] if moved else 0.0
        oy = off[i, 1] if moved else 0.0
        x0 = boxes[i, 0] + ox if moved else boxes[i, 0]
        y0 = boxes[i, 1] + oy if moved else boxes[i, 1]
        x1 = boxes[i, 2] + ox if moved else boxes[i, 2]
        y1 = boxes[i, 3] + oy if moved else boxes[i, 3]
        # the box's gap: a lower bound of the distance
        gx = max(max(x0 - px, px - x1), 0.0)
        gy = max(max(y0 - py, py - y1), 0.0)
        if not math.hypot(gx, gy) <= radius:
            continue
        qx = px - ox if moved else px
        qy = py - oy if moved else py
        if _entry_distance(qx, qy, qx, qy, edges, starts[i], starts[i + 1]) <= radius:
            hit[n] = i
            # the box's farthest corner within the radius: the entry is wholly in range
            fx = max(abs(boxes[i, 0] - px), abs(boxes[i, 2] - px))
            fy = max(abs(boxes[i, 1] - py), abs(boxes[i, 3] - py))
            whole[n] = math.hypot(fx, fy) <= radius
            n += 1
    return n


def entries_within(p: np.ndarray, packed: Packed, radius: float, offsets: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The entries within ``radius`` of point p (sorted indices; each entry moved by
    ``offsets[i]`` when given), and, for unmoved entries, whether each one's bounding box lies
    within ``radius`` of p. ``shapely.distance``'s numbers, behind the same box filter
    (C ``hypot`` of the boxes' gap) as the numpy form."""
    boxes, starts, edges = packed
    n = len(boxes)
    hit = np.empty(n, dtype=np.int64)
    whole = np.empty(n, dtype=np.bool_)
    moved = offsets is not None
    off = _plain(offsets) if offsets is not None else _NO_OFFSETS
    m = _within(float(p[0]), float(p[1]), boxes, off, moved, starts, edges, float(radius), hit, whole) if n else 0
    return hit[:m], whole[:m]


_NO_OFFSETS = np.zeros((0, 2))


@njit(cache=True)
def _cells_within(corners: np.ndarray, side: float, px: float, py: float, radius: float, known: np.ndarray) -> bool:
    every = True
    for i in range(corners.shape[0]):
        fx = max(abs(corners[i, 0] - px), abs((corners[i, 0] + side) - px))
        fy = max(abs(corners[i, 1] - py), abs((corners[i, 1] + side) - py))
        if math.hypot(fx, fy) <= radius:
            known[i] = True
        every = every and known[i]
    return every


def cells_within(corners: np.ndarray, side: float, p: np.ndarray, radius: float, known: np.ndarray) -> bool:
    """Mark the square cells (lower-left ``corners``, ``side``) wholly within ``radius`` of p
    (their farthest corner is: C ``hypot``) in ``known`` (in place); whether every cell now is."""
    return bool(_cells_within(_plain(corners), float(side), float(p[0]), float(p[1]), float(radius), known))


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) the kernels with a tiny call (once per process)."""
    packed = pack_entries([shapely.box(0.0, 0.0, 1.0, 1.0)])
    out = np.full(2, 5.0)
    segment_distances(np.array([[2.0, 0.5], [3.0, 3.0]]), np.array([[3.0, 0.5], [3.0, 3.0]]), packed, 5.0, out)
    owner_distances(np.array([2.0, 0.5]), np.array([3.0, 0.5]), packed, 5.0)
    owner_minima(np.array([2.0, 0.5]), np.array([3.0, 0.5]), packed, np.zeros(1, dtype=np.int64), 5.0)
    pair_distances(np.array([[2.0, 0.5]]), np.array([[3.0, 0.5]]), packed, np.zeros(1, dtype=np.int64))
    translated_distances(np.array([[2.0, 0.5]]), np.array([[3.0, 0.5]]), np.zeros((1, 2)), packed[0],
                         np.zeros(1, dtype=np.int64), packed, 5.0, out[:1])
    entries_within(np.array([2.0, 0.5]), packed, 5.0)
    cells_within(np.zeros((1, 2)), 1.0, np.zeros(2), 2.0, np.zeros(1, dtype=np.bool_))
    clear_over(np.array([[2.0, 0.5]]), np.zeros((1, 2, 2)), packed[0], np.zeros(1, dtype=np.int64), packed, 5.0)
    entries_within(np.array([2.0, 0.5]), packed, 5.0, np.zeros((1, 2)))
