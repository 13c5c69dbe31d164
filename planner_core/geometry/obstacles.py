"""Exact obstacle geometry and the validity queries every planner asks (one query engine).

The paper works on obstacle *grid points* for feasibility (17)–(20), repair (21) and sensing
(23)–(24). Here every obstacle is an exact polygon (circles as circumscribed regular polygons,
so "outside the polygon" implies "outside the circle"), and every query is exact shapely 2
geometry, vectorised over many query segments at once.

:class:`Obstacles` is the query engine. It is abstract over *where the obstacles come from*:

* :class:`planner_core.world.truth.World` is the simulation's ground truth (every static obstacle,
  the moving obstacles' true motion (7)–(8));
* :class:`planner_core.world.view.View` is what one robot's planner knows (docs/knowledge.md): the
  static obstacle parts it has sensed, the moving obstacles it observes, their motion only as
  it estimates it.

Planners are written against this interface and are handed a ``View``; they never see the
``World``. Static obstacles are held as *entries* (pieces of geometry) each owned by an
obstacle id, so a view can know an obstacle in several pieces: a distance to an obstacle is
the minimum over its pieces, which is exactly the distance to their union. Dynamic obstacles
are shapes with a translation ``offset(k)`` per iteration; queries translate the *query* by
``-offset`` instead of building translated shapes, which keeps every call one vectorised
shapely call.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal, TypeVar, cast

import numpy as np
import shapely
from numba import njit
from numpy.typing import NDArray
from shapely import Geometry, Polygon

from planner_core.geometry import packed as packed_geometry

__all__ = ["Obstacles", "Room", "StaticIndex", "reflect_one", "reflect_step", "reflect_steps", "repeated", "segments", "translated"]

_FOCUS_MIN = 16  # below this many moving obstacles, focusing costs more than it saves

#: the spatial predicates the static index answers (STRtree's names)
Predicate = Literal["dwithin", "intersects"]
_G = TypeVar("_G", bound=Geometry)


def translated(geom: _G, offset: NDArray[np.float64]) -> _G:
    """``geom`` moved by ``offset``."""
    return shapely.transform(geom, lambda c: c + offset)


def repeated(p: np.ndarray, n: int) -> NDArray[np.float64]:
    """The point ``p`` n times, (n, 2): the start of n segments from one position (a copy, which
    numpy makes several times faster than it makes a broadcast view)."""
    out = np.empty((n, 2))
    out[:] = p
    return out


def segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shapely segments a[i]→b[i]; a zero-length one is a point (GEOS spatial predicates
    silently miss degenerate two-point lines)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    coords = np.empty((max(len(a), len(b)), 2, 2))
    coords[:, 0] = a
    coords[:, 1] = b
    # an (n, 2, 2) array gives an array of n lines (the stubs cannot tell it from one line)
    out = cast("NDArray[np.object_]", shapely.linestrings(coords))
    same = (coords[:, 0, 0] == coords[:, 1, 0]) & (coords[:, 0, 1] == coords[:, 1, 1])
    if same.any():
        out[same] = shapely.points(coords[same, 0])
    return out


@dataclass(frozen=True)
class Room:
    """The room's walls (known to every planner)."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def inside(self, pts: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether each point (n, 2) lies inside the room at least ``margin`` from every wall."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        return (
            (pts[:, 0] >= self.xmin + margin)
            & (pts[:, 0] <= self.xmax - margin)
            & (pts[:, 1] >= self.ymin + margin)
            & (pts[:, 1] <= self.ymax - margin)
        )

    def wall_distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance from each point to the nearest room wall (negative outside)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        return cast("NDArray[np.float64]", np.minimum.reduce(
            [pts[:, 0] - self.xmin, self.xmax - pts[:, 0], pts[:, 1] - self.ymin, self.ymax - pts[:, 1]]
        ))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax), shapely's order."""
        return (self.xmin, self.ymin, self.xmax, self.ymax)


def reflect_step(
    offsets: np.ndarray, velocity: np.ndarray, lo: np.ndarray, hi: np.ndarray, room: Room
) -> tuple[np.ndarray, np.ndarray]:
    """One iteration of (7)–(8) for every dynamic obstacle, with reflection off the walls.

    ``offsets`` and ``velocity`` are (n, 2); ``lo``/``hi`` are the (n, 2) lower/upper corners
    of each shape's bounding box at offset 0. A translated box that would cross a wall is
    mirrored back inside by its overshoot and its heading is mirrored on that axis.
    """
    new = offsets + velocity
    vel = velocity.copy()
    wall_lo = np.array([room.xmin, room.ymin])
    wall_hi = np.array([room.xmax, room.ymax])
    under = lo + new - wall_lo  # negative: overshoot below the low wall
    over = hi + new - wall_hi  # positive: overshoot above the high wall
    low_hit = under < 0
    high_hit = over > 0
    new = np.where(low_hit, new - 2 * under, new)
    new = np.where(high_hit, new - 2 * over, new)
    vel = np.where(low_hit | high_hit, -vel, vel)
    # A speed larger than the free span could overshoot twice; clamp to stay inside.
    new = np.clip(new, wall_lo - lo, wall_hi - hi)
    return new, vel


def reflect_one(offset: Sequence[float] | np.ndarray, velocity: Sequence[float] | np.ndarray,
                lo: Sequence[float] | np.ndarray, hi: Sequence[float] | np.ndarray,
                room: Room) -> tuple[tuple[float, float], tuple[float, float]]:
    """:func:`reflect_step` for one obstacle, in Python floats: the same operations in the same
    order per coordinate, so the same numbers, without numpy's cost on arrays of two (the
    view estimates a velocity for every moving obstacle it sees, every iteration)."""
    out: list[float] = []
    vel: list[float] = []
    for d, (wl, wh) in enumerate(((room.xmin, room.xmax), (room.ymin, room.ymax))):
        o, v, a, b = float(offset[d]), float(velocity[d]), float(lo[d]), float(hi[d])
        new = o + v
        under = a + new - wl
        over = b + new - wh
        x = new - 2 * under if under < 0 else new
        if over > 0:
            x = x - 2 * over
        out.append(min(max(x, wl - a), wh - b))
        vel.append(-v if (under < 0 or over > 0) else v)
    return (out[0], out[1]), (vel[0], vel[1])


@njit(cache=True)
def _reflect_steps(cur: np.ndarray, vel: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   wall_lo: np.ndarray, wall_hi: np.ndarray, out: np.ndarray) -> None:
    """:func:`reflect_step` ``out.shape[1]`` times, writing every offset to ``out`` and the
    last velocity to ``vel``: the same float operations in the same order, per scalar."""
    for j in range(cur.shape[0]):
        for d in range(2):
            o = cur[j, d]
            v = vel[j, d]
            wl = wall_lo[d]
            wh = wall_hi[d]
            low = wl - lo[j, d]
            high = wh - hi[j, d]
            for i in range(out.shape[1]):
                new = o + v
                under = lo[j, d] + new - wl
                over = hi[j, d] + new - wh
                if under < 0.0:
                    new = new - 2.0 * under
                if over > 0.0:
                    new = new - 2.0 * over
                if under < 0.0 or over > 0.0:
                    v = -v
                # np.clip(x, a, b) is min(max(x, a), b)
                if new < low:
                    new = low
                if new > high:
                    new = high
                out[j, i, d] = new
                o = new
            vel[j, d] = v


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) this module's kernel with a tiny call (once per process)."""
    reflect_steps(np.zeros((1, 2)), np.ones((1, 2)), np.zeros((1, 2)), np.ones((1, 2)), Room(0.0, 0.0, 4.0, 4.0), 1)


def reflect_steps(offsets: np.ndarray, velocity: np.ndarray, lo: np.ndarray, hi: np.ndarray, room: Room,
                  n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` iterations of :func:`reflect_step` at once: the (m, n, 2) offsets after each of
    them and the (m, 2) velocity after the last, bit for bit what ``n`` calls give."""
    cur = np.ascontiguousarray(offsets, dtype=np.float64).reshape(-1, 2)
    vel = np.array(velocity, dtype=np.float64).reshape(-1, 2)
    out = np.empty((len(cur), int(n), 2))
    if len(cur) and n > 0:
        _reflect_steps(cur, vel, np.ascontiguousarray(lo, dtype=np.float64).reshape(-1, 2),
                       np.ascontiguousarray(hi, dtype=np.float64).reshape(-1, 2),
                       np.array([room.xmin, room.ymin]), np.array([room.xmax, room.ymax]), out)
    return out, vel


def _objects(geoms: Sequence[Geometry] | np.ndarray) -> NDArray[np.object_]:
    """``geoms`` as a flat object array (an object array as it is)."""
    if isinstance(geoms, np.ndarray) and geoms.dtype == object:
        return geoms.reshape(-1)
    out = np.empty(len(geoms), dtype=object)
    out[:] = list(geoms)
    return out


class StaticIndex:
    """Static geometry entries, each owned by an obstacle id, behind an STRtree.

    Entries can be appended (a view learning pieces); the tree covers a prefix and the few
    newest entries are tested directly, so appending costs nothing until the tail is long
    enough to be worth a rebuild.
    """

    _TAIL = 8  # entries tested directly before the tree is rebuilt

    def __init__(self, geoms: Sequence[Geometry] | NDArray[np.object_] = (),
                 owners: Sequence[int] | NDArray[np.int64] | None = None,
                 packed: packed_geometry.Packed | None = None) -> None:
        """Index ``geoms``, entry i owned by obstacle ``owners[i]`` (by default: i); ``packed``:
        the entries already packed (:func:`planner_core.geometry.packed.pack_entries`), if known."""
        self._arr = _objects(geoms)
        self._own = (np.arange(len(self._arr), dtype=np.int64) if owners is None
                     else np.asarray(owners, dtype=np.int64).reshape(-1))
        # The tree over the first _n_tree entries and the entries' preparation wait for the
        # first query that needs them: a view's scan index is rebuilt every iteration, and most
        # iterations ask it only the packed distance queries.
        self._tree_built: shapely.STRtree | None = None
        self._n_tree = len(self._arr)
        self._n_prepared = 0
        self._packed: packed_geometry.Packed | None = packed
        self._room: packed_geometry.Packed | None = None  # the arrays _packed views, with spare room

    @property
    def _tree(self) -> shapely.STRtree | None:
        """The STRtree over the first ``_n_tree`` entries (``None`` when that prefix is empty),
        its entries prepared: whoever asks for the tree asks it predicates."""
        if self._tree_built is None and self._n_tree:
            self._prepare()
            self._tree_built = shapely.STRtree(self._arr[: self._n_tree])
        return self._tree_built

    def _prepare(self) -> None:
        """Prepare every entry for the predicates (once each)."""
        if self._n_prepared < len(self._arr):
            shapely.prepare(self._arr[self._n_prepared :])
            self._n_prepared = len(self._arr)

    def __len__(self) -> int:
        """The number of entries."""
        return len(self._arr)

    @property
    def geoms(self) -> np.ndarray:
        """Every entry (object array)."""
        return self._arr

    @property
    def owners(self) -> np.ndarray:
        """The obstacle id of every entry."""
        return self._own

    @property
    def packed(self) -> packed_geometry.Packed:
        """Every entry's edges in flat arrays, for the compiled distance queries (built on
        first use, extended by :meth:`append`)."""
        if self._packed is None:
            self._packed = packed_geometry.pack_entries(self._arr)
        return self._packed

    def append(self, geoms: Sequence[Geometry], owners: Sequence[int]) -> None:
        """Add entries ``geoms``, entry i owned by obstacle ``owners[i]``."""
        if not len(geoms):
            return
        new = _objects(geoms)
        if self._packed is not None:
            self._grow_packed(packed_geometry.pack_entries(new))
        self._arr = np.concatenate([self._arr, new])
        self._own = np.concatenate([self._own, np.asarray([int(o) for o in owners], dtype=np.int64)])
        if len(self._arr) - self._n_tree > self._TAIL:
            self._tree_built = None
            self._n_tree = len(self._arr)

    def _grow_packed(self, more: packed_geometry.Packed) -> None:
        """Append packed entries in place: the arrays keep spare room (doubling), so a memory
        that grows by a few pieces per iteration copies its edges O(log n) times, not every time."""
        assert self._packed is not None
        boxes, starts, edges = self._packed
        b2, s2, e2 = more
        n, m = len(boxes), len(edges)
        n2, m2 = n + len(b2), m + len(e2)
        room = self._room
        if room is None or room[0].shape[0] < n2 or room[2].shape[0] < m2:
            cap_n, cap_m = max(2 * n2, 16), max(2 * m2, 256)
            grown = (np.empty((cap_n, 4)), np.empty(cap_n + 1, dtype=np.int64), np.empty((cap_m, 4)))
            grown[0][:n] = boxes
            grown[1][: n + 1] = starts
            grown[2][:m] = edges
            room = self._room = grown
        room[0][n:n2] = b2
        room[1][n + 1 : n2 + 1] = s2[1:] + starts[-1]
        room[2][m:m2] = e2
        self._packed = (room[0][:n2], room[1][: n2 + 1], room[2][:m2])

    def query(self, geoms: NDArray[np.object_] | Geometry, predicate: Predicate, distance: float | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(query indices, entry indices) of the pairs satisfying ``predicate`` (as STRtree.query)."""
        many = isinstance(geoms, np.ndarray)
        g = geoms if isinstance(geoms, np.ndarray) else np.asarray([geoms], dtype=object)
        parts_q: list[np.ndarray] = []
        parts_e: list[np.ndarray] = []
        self._prepare()
        tree = self._tree
        if tree is not None:
            if predicate == "intersects":
                qi, ei = tree.query(g, predicate=predicate)
            elif distance is None:
                raise ValueError("the dwithin predicate needs a distance")
            else:
                qi, ei = tree.query(g, predicate=predicate, distance=distance)
            parts_q.append(qi)
            parts_e.append(ei)
        tail = len(self._arr) - self._n_tree
        if tail > 0 and len(g):
            ti = np.arange(self._n_tree, len(self._arr))
            q_grid, t_grid = np.meshgrid(np.arange(len(g)), ti, indexing="ij")
            qq, tt = q_grid.ravel(), t_grid.ravel()
            if predicate == "dwithin":
                hit = shapely.dwithin(g[qq], self._arr[tt], float(distance or 0.0))
            elif predicate == "intersects":
                hit = shapely.intersects(g[qq], self._arr[tt])
            else:  # pragma: no cover - only the two predicates above are asked
                raise ValueError(predicate)
            parts_q.append(qq[hit])
            parts_e.append(tt[hit])
        if not parts_q:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        qi = np.concatenate(parts_q).astype(np.int64)
        ei = np.concatenate(parts_e).astype(np.int64)
        return (qi, ei) if many else (np.zeros(len(ei), dtype=np.int64), ei)

    def nearest_distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance from each point to the nearest entry (``inf`` without entries)."""
        out = np.full(len(pts), np.inf)
        if not len(self._arr):
            return out
        g = cast("NDArray[np.object_]", shapely.points(pts))  # (n, 2) points: an array
        self._prepare()
        tree = self._tree
        if tree is not None:
            _, dist = tree.query_nearest(g, return_distance=True, all_matches=False)
            out = np.minimum(out, dist)
        if len(self._arr) > self._n_tree:
            d = shapely.distance(g[:, None], self._arr[None, self._n_tree:])
            out = np.minimum(out, d.min(axis=1))
        return out


class Obstacles:
    """The query engine over a room, static entries and translated dynamic shapes.

    Subclasses provide the static entries (:meth:`_static_indexes`), the dynamic shapes and
    their translations :meth:`offset` / :meth:`offset_range`.
    """

    room: Room

    def __init__(self, room: Room, dynamic: Sequence[Polygon] = ()) -> None:
        """An engine over ``room`` and the ``dynamic`` shapes, as placed at offset 0."""
        self.room = room
        self._set_dynamic(dynamic)
        self._focus: tuple[np.ndarray, np.ndarray, int, int, np.ndarray] | None = None

    def _set_dynamic(self, dynamic: Sequence[Polygon] | np.ndarray) -> None:
        self.dynamic = np.asarray(list(dynamic), dtype=object).reshape(-1)
        if self.dynamic.size:
            shapely.prepare(self.dynamic)
        n = len(self.dynamic)
        self._dyn_bounds = shapely.bounds(self.dynamic).reshape(n, 4) if n else np.zeros((0, 4))
        self._dyn_all = np.arange(n, dtype=np.int64)
        self._dyn_packed: packed_geometry.Packed | None = None

    @property
    def _dynamic_packed(self) -> packed_geometry.Packed:
        """The dynamic shapes (at offset 0) packed for the compiled distance queries."""
        if self._dyn_packed is None:
            self._dyn_packed = packed_geometry.pack_entries(self.dynamic)
        return self._dyn_packed

    # ------------------------------------------------------------------ what subclasses give
    def _static_indexes(self) -> Sequence[StaticIndex]:
        raise NotImplementedError

    def offset(self, k: int) -> np.ndarray:
        """(n_dynamic, 2) translations of the dynamic obstacles at iteration k."""
        raise NotImplementedError

    def offset_range(self, k_from: int, k_to: int) -> np.ndarray:
        """(n_dynamic, k_to − k_from + 1, 2) translations for iterations k_from..k_to."""
        return np.stack([self.offset(k) for k in range(k_from, k_to + 1)], axis=1)

    @property
    def n_static(self) -> int:
        """Number of static obstacle ids (dynamic obstacle j has id ``n_static + j``)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ dynamic obstacles
    @property
    def n_dynamic(self) -> int:
        """Number of dynamic obstacles."""
        return len(self.dynamic)

    def dynamic_distances(self, a: np.ndarray, b: np.ndarray, which: np.ndarray) -> np.ndarray:
        """The distance from each segment a[i]→b[i] (a point when a[i] = b[i]) to dynamic shape
        ``which[i]`` at offset 0: ``shapely.distance``'s numbers, from the packed edges."""
        return packed_geometry.pair_distances(a, b, self._dynamic_packed, which)

    @property
    def dynamic_bounds(self) -> np.ndarray:
        """(n_dynamic, 4) bounds (minx, miny, maxx, maxy) of the dynamic polygons at offset 0."""
        return self._dyn_bounds

    # ------------------------------------------------------------------ static entries
    def static_query(self, geoms: NDArray[np.object_] | Geometry, predicate: Predicate, distance: float | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(query indices, entry geometries, owner ids) of the static pairs meeting ``predicate``."""
        qs: list[np.ndarray] = []
        gs: list[np.ndarray] = []
        os: list[np.ndarray] = []
        for index in self._static_indexes():
            if not len(index):
                continue
            qi, ei = index.query(geoms, predicate, distance)
            if ei.size:
                qs.append(qi)
                gs.append(index.geoms[ei])
                os.append(index.owners[ei])
        if not qs:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=object), np.zeros(0, dtype=np.int64)
        return np.concatenate(qs), np.concatenate(gs), np.concatenate(os)

    def has_static(self) -> bool:
        """Whether any static entry is known."""
        return any(len(i) for i in self._static_indexes())

    def static_nearest_distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance from each point to the nearest static obstacle (``inf`` without any)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        out = np.full(len(pts), np.inf)
        for index in self._static_indexes():
            out = np.minimum(out, index.nearest_distance(pts))
        return out

    # ------------------------------------------------------------------ clearance queries
    def segment_clearance(
        self, a: np.ndarray, b: np.ndarray, k: int | Sequence[int], cap: float, *,
        static: bool = True, dynamic: bool = True,
    ) -> np.ndarray:
        """Distance from each segment a[i]→b[i] to the obstacles, capped at ``cap``.

        Static obstacles are always where they are; dynamic obstacles are taken at iteration
        ``k`` (or at each iteration of a sequence, taking the minimum). A result equal to
        ``cap`` means "at least cap". Zero-length segments are points.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        if b.shape != a.shape:
            b = repeated(b, len(a))
        out = np.full(len(a), float(cap))
        if not len(a):
            return out
        if static and self.has_static():
            # GEOS's distances over the packed entries (bit for bit shapely.distance's)
            for index in self._static_indexes():
                if len(index):
                    packed_geometry.segment_distances(a, b, index.packed, cap, out)
        if dynamic and self.n_dynamic:
            for kk in [k] if isinstance(k, (int, np.integer)) else k:
                self._dynamic_clearance(a, b, int(kk), cap, out)
        return out

    @contextmanager
    def focus(self, center: np.ndarray, radius: float, k_from: int, k_to: int) -> Iterator[None]:
        """Within the block, dynamic-obstacle queries inside the square ``center ± radius`` at
        iterations ``k_from..k_to`` only look at the obstacles that come near that square.

        A robot's queries for one move all lie near it, so with many moving obstacles this
        makes a query cost O(nearby) instead of O(all). A query reaching outside the square or
        the iterations falls back to every obstacle, so the answer never changes.
        """
        if self.n_dynamic < _FOCUS_MIN:
            yield
            return
        offs = self.offset_range(k_from, k_to)
        lo = self._dyn_bounds[:, :2] + offs.min(axis=1)
        hi = self._dyn_bounds[:, 2:] + offs.max(axis=1)
        c = np.asarray(center, dtype=float)
        near = np.all(hi >= c - radius, axis=1) & np.all(lo <= c + radius, axis=1)
        saved = self._focus
        self._focus = (c - radius, c + radius, k_from, k_to, np.nonzero(near)[0])
        try:
            yield
        finally:
            self._focus = saved

    def _dynamic_subset(self, lo: np.ndarray, hi: np.ndarray, k: int) -> np.ndarray | None:
        """The focused obstacle indices if the query box lo..hi at iteration k is covered."""
        f = self._focus
        if f is None or not (f[2] <= k <= f[3]) or np.any(lo < f[0]) or np.any(hi > f[1]):
            return None
        return f[4]

    def _dynamic_clearance(self, a: np.ndarray, b: np.ndarray, k: int, cap: float, out: np.ndarray) -> None:
        which = self._dyn_all
        if self._focus is not None:
            sub = self._dynamic_subset(np.minimum(a, b).min(axis=0) - cap, np.maximum(a, b).max(axis=0) + cap, k)
            if sub is not None:
                which = sub
        packed_geometry.translated_distances(a, b, self.offset(k), self._dyn_bounds, which, self._dynamic_packed,
                                             cap, out)

    def point_clearance(self, pts: np.ndarray, k: int | Sequence[int], cap: float) -> np.ndarray:
        """Distance from each point to the obstacles (dynamic ones at iteration(s) k), capped."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        return self.segment_clearance(pts, pts, k, cap)

    def dynamic_point_clearance(self, pts: np.ndarray, k: int, cap: float) -> np.ndarray:
        """Distance from each point to the dynamic obstacles only, at iteration k, capped."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        out = np.full(len(pts), float(cap))
        if self.n_dynamic and len(pts):
            self._dynamic_clearance(pts, pts, k, cap, out)
        return out

    def dynamic_clear(self, pts: np.ndarray, k_from: int, k_to: int, cap: float) -> np.ndarray:
        """Whether each point keeps ``cap`` from the dynamic obstacles at every iteration
        k_from..k_to: ``dynamic_point_clearance(pts, k, cap) >= cap`` for each k, in one pass."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if not self.n_dynamic or not len(pts) or k_to < k_from:
            return np.ones(len(pts), dtype=bool)
        which = self._dyn_all
        if self._focus is not None:
            lo, hi = pts.min(axis=0) - cap, pts.max(axis=0) + cap
            f = self._focus
            if f[2] <= k_from and k_to <= f[3] and not (np.any(lo < f[0]) or np.any(hi > f[1])):
                which = f[4]
        return packed_geometry.clear_over(pts, self.offset_range(k_from, k_to), self._dyn_bounds, which,
                                          self._dynamic_packed, cap)

    def near_segment(
        self, a: np.ndarray, b: np.ndarray, k: int, cap: float, *, dynamic: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids and distances of the obstacles within ``cap`` of the segment a→b at iteration k.

        An obstacle id is its static id, or ``n_static + j`` for dynamic obstacle j (left out
        when ``dynamic`` is false). Ids come out in increasing order, each once.
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        ids: list[np.ndarray] = []
        dists: list[np.ndarray] = []
        if self.has_static():
            owner_parts: list[np.ndarray] = []
            dist_parts: list[np.ndarray] = []
            for index in self._static_indexes():
                if len(index):
                    o, d = packed_geometry.owner_minima(a, b, index.packed, index.owners, cap)
                    if o.size:
                        owner_parts.append(o)
                        dist_parts.append(d)
            if len(owner_parts) == 1:  # one index: already one least distance per owner
                ids.append(owner_parts[0])
                dists.append(dist_parts[0])
            elif owner_parts:
                owners = np.concatenate(owner_parts)
                uniq, inv = np.unique(owners, return_inverse=True)
                best = np.full(len(uniq), np.inf)
                np.minimum.at(best, inv, np.concatenate(dist_parts))
                ids.append(uniq)
                dists.append(best)
        if dynamic and self.n_dynamic:
            off = self.offset(k)
            d = packed_geometry.pair_distances(a - off, b - off,
                                               self._dynamic_packed, np.arange(self.n_dynamic))
            j = np.nonzero(d <= cap)[0]
            ids.append(self.n_static + j)
            dists.append(d[j])
        if not ids:
            return np.zeros(0, dtype=int), np.zeros(0)
        return np.concatenate(ids).astype(int), np.concatenate(dists)

    def static_obstacle(self, oid: int) -> Geometry:
        """Static obstacle ``oid`` as known (its pieces as one geometry)."""
        parts: list[Geometry] = []
        for index in self._static_indexes():
            sel = np.nonzero(index.owners == oid)[0]
            parts.extend(index.geoms[sel])
        if len(parts) == 1:
            return parts[0]
        return shapely.GeometryCollection(parts)

    def obstacle(self, oid: int, k: int) -> Geometry:
        """Obstacle ``oid`` where it is at iteration k."""
        n = self.n_static
        if oid < n:
            return self.static_obstacle(oid)
        j = oid - n
        shape: Geometry = self.dynamic[j]
        return translated(shape, self.offset(k)[j])

    def nearest_obstacle_point(
        self, p: np.ndarray, k: int, radius: float, among: set[int] | None = None, *, dynamic: bool = True
    ) -> tuple[float, np.ndarray, int] | None:
        """(23): D = min over obstacle points O of |p − O|, with the nearest O and its obstacle id.

        Only obstacles within ``radius`` count (and, when given, only those ``among`` ids).
        Returns ``None`` when there is none.
        """
        p = np.asarray(p, dtype=float)
        ids, _ = self.near_segment(p, p, k, radius, dynamic=dynamic)
        if among is not None:
            ids = np.asarray([i for i in ids if int(i) in among], dtype=int)
        if not ids.size:
            return None
        pt = shapely.points(p)
        geoms = np.asarray([self.obstacle(int(i), k) for i in ids], dtype=object)
        dists = shapely.distance(pt, geoms)
        j = int(np.argmin(dists))
        line = shapely.shortest_line(pt, geoms[j])
        return float(dists[j]), shapely.get_coordinates(line)[1].copy(), int(ids[j])

    def nearby(self, p: np.ndarray, k: int, radius: float) -> list[Geometry]:
        """The obstacles (pieces of them; dynamic ones placed at iteration k) within ``radius`` of p."""
        pt = shapely.points(np.asarray(p, dtype=float))
        out: list[Geometry] = []
        if self.has_static():
            _, geoms, _ = self.static_query(pt, "dwithin", radius)
            out.extend(geoms)
        if self.n_dynamic:
            off = self.offset(k)
            d = shapely.distance(shapely.points(np.asarray(p) - off), self.dynamic)
            for j in np.nonzero(d <= radius)[0]:
                out.append(translated(self.dynamic[j], off[j]))
        return out
