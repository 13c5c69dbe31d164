"""The world: room, static obstacles, dynamic obstacles (7)–(8), and exact validity queries.

The paper works on obstacle *grid points* for feasibility (17)–(20), repair (21) and sensing
(23)–(24). Here every obstacle is an exact polygon (circles as circumscribed regular polygons,
so "outside the polygon" implies "outside the circle"), and every query is exact shapely 2
geometry, vectorised over many query segments at once. Static obstacles sit in an STRtree so
a query costs O(log n + hits) rather than O(n).

Dynamic obstacles are stored in their scenario shape; their position at iteration k is the
translation ``offset(k)``. Queries against them translate the *query* by ``-offset`` instead
of building translated shapes, which keeps every call a single vectorised shapely call.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import Polygon

_CHUNK = 256
_FOCUS_MIN = 16  # below this many moving obstacles, focusing costs more than it saves


def segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shapely segments a[i]→b[i]; a zero-length one is a point (GEOS spatial predicates
    silently miss degenerate two-point lines)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    out = shapely.linestrings(np.stack([a, b], axis=1))
    same = np.all(a == b, axis=1)
    if same.any():
        out[same] = shapely.points(a[same])
    return out


@dataclass(frozen=True)
class Room:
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
        return np.minimum.reduce(
            [pts[:, 0] - self.xmin, self.xmax - pts[:, 0], pts[:, 1] - self.ymin, self.ymax - pts[:, 1]]
        )


def reflect_step(
    offsets: np.ndarray, velocity: np.ndarray, lo: np.ndarray, hi: np.ndarray, room: Room
) -> tuple[np.ndarray, np.ndarray]:
    """One iteration of (7)–(8) for every dynamic obstacle, with reflection off the walls.

    ``offsets`` and ``velocity`` are (n, 2); ``lo``/``hi`` are the (n, 2) lower/upper corners
    of each shape's bounding box in the scenario. A translated box that would cross a wall is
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


class World:
    """Static and dynamic obstacles in a room, with exact vectorised validity queries."""

    def __init__(
        self,
        room: Room,
        static: Sequence[Polygon],
        dynamic: Sequence[Polygon] = (),
        velocities: np.ndarray | None = None,
        dynamic_bounds: np.ndarray | None = None,
    ) -> None:
        """``dynamic_bounds`` (n, 4) are the shapes' exact bounds used for reflection (a
        circle's, not its polygon's); by default the polygons' own."""
        self.room = room
        self.static = np.asarray(list(static), dtype=object)
        self.dynamic = np.asarray(list(dynamic), dtype=object)
        if self.static.size:
            shapely.prepare(self.static)
        if self.dynamic.size:
            shapely.prepare(self.dynamic)
        self.tree = shapely.STRtree(self.static) if self.static.size else None
        n_dyn = len(self.dynamic)
        self._dyn_bounds = shapely.bounds(self.dynamic).reshape(n_dyn, 4) if n_dyn else np.zeros((0, 4))
        self._reflect_bounds = (
            self._dyn_bounds if dynamic_bounds is None else np.asarray(dynamic_bounds, dtype=float).reshape(n_dyn, 4)
        )
        vel = np.zeros((n_dyn, 2)) if velocities is None else np.asarray(velocities, dtype=float)
        self._vel = vel.reshape(n_dyn, 2)
        self._offsets = np.zeros((n_dyn, 1, 2))
        self._focus: tuple[np.ndarray, np.ndarray, int, int, np.ndarray] | None = None

    @classmethod
    def from_scenario(cls, scenario: object) -> World:
        """Build the world of a validated :class:`planner_core.schema.Scenario`."""
        r = scenario.room  # type: ignore[attr-defined]
        room = Room(float(r.xmin), float(r.ymin), float(r.xmax), float(r.ymax))
        from planner_core.schema import shape_polygons

        static = shape_polygons(scenario.static_obstacles)  # type: ignore[attr-defined]
        dyn = scenario.dynamic_obstacles  # type: ignore[attr-defined]
        shapes = shape_polygons([d.shape for d in dyn])
        heading = np.radians([float(d.heading_deg) for d in dyn])
        speed = np.array([float(d.speed) for d in dyn])
        vel = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1) if dyn else None
        bounds = np.asarray([d.shape.bounds() for d in dyn], dtype=float) if dyn else None
        return cls(room, static, shapes, vel, bounds)

    # ------------------------------------------------------------------ dynamic obstacles
    @property
    def n_dynamic(self) -> int:
        return len(self.dynamic)

    @property
    def dynamic_bounds(self) -> np.ndarray:
        """(n_dynamic, 4) bounds (minx, miny, maxx, maxy) of the dynamic polygons at offset 0."""
        return self._dyn_bounds

    def _extend(self, k: int) -> None:
        have = self._offsets.shape[1]
        if k < have:
            return
        n_new = max(k + 1 - have, _CHUNK)
        lo, hi = self._reflect_bounds[:, :2], self._reflect_bounds[:, 2:]
        cur = self._offsets[:, -1, :]
        out = np.empty((self.n_dynamic, n_new, 2))
        vel = self._vel
        for i in range(n_new):
            cur, vel = reflect_step(cur, vel, lo, hi, self.room)
            out[:, i, :] = cur
        self._vel = vel
        self._offsets = np.concatenate([self._offsets, out], axis=1)

    def offset(self, k: int) -> np.ndarray:
        """(n_dynamic, 2) translations of the dynamic obstacles at iteration k (k ≥ 0)."""
        self._extend(k)
        return self._offsets[:, k, :]

    def offsets_until(self, k: int) -> np.ndarray:
        """(n_dynamic, k + 1, 2) translations for iterations 0..k."""
        self._extend(k)
        return self._offsets[:, : k + 1, :]

    def dynamic_at(self, k: int) -> np.ndarray:
        """The dynamic obstacles' shapes at iteration k (new geometries; for drawing and metrics)."""
        off = self.offset(k)
        return np.asarray(
            [shapely.transform(g, lambda c, o=o: c + o) for g, o in zip(self.dynamic, off, strict=True)],
            dtype=object,
        )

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
        b = np.broadcast_to(np.asarray(b, dtype=float).reshape(-1, 2), a.shape) if len(a) else np.zeros((0, 2))
        out = np.full(len(a), float(cap))
        if not len(a):
            return out
        if static and self.tree is not None:
            segs = segments(a, b)
            qi, oi = self.tree.query(segs, predicate="dwithin", distance=cap)
            if qi.size:
                np.minimum.at(out, qi, shapely.distance(segs[qi], self.static[oi]))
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
        offs = self.offsets_until(k_to)[:, k_from : k_to + 1]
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
        off = self.offset(k)
        seg_lo = np.minimum(a, b)
        seg_hi = np.maximum(a, b)
        bounds, shapes = self._dyn_bounds, self.dynamic
        sub = self._dynamic_subset(seg_lo.min(axis=0) - cap, seg_hi.max(axis=0) + cap, k)
        if sub is not None:
            if not sub.size:
                return
            off, bounds, shapes = off[sub], bounds[sub], shapes[sub]
        ob_lo = bounds[:, :2] + off
        ob_hi = bounds[:, 2:] + off
        # Bounding-box gap per (segment, obstacle) pair: a cheap exact lower bound of distance.
        gap = np.maximum(
            np.maximum(ob_lo[None, :, :] - seg_hi[:, None, :], seg_lo[:, None, :] - ob_hi[None, :, :]), 0.0
        )
        near = np.hypot(gap[..., 0], gap[..., 1]) < cap
        qi, oi = np.nonzero(near)
        if not qi.size:
            return
        segs = segments(a[qi] - off[oi], b[qi] - off[oi])
        np.minimum.at(out, qi, shapely.distance(segs, shapes[oi]))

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

    def near_segment(
        self, a: np.ndarray, b: np.ndarray, k: int, cap: float, *, dynamic: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ids and distances of the obstacles within ``cap`` of the segment a→b at iteration k.

        An obstacle id is its static index, or ``n_static + j`` for dynamic obstacle j
        (left out when ``dynamic`` is false).
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        seg = segments(a, b)[0]
        ids: list[np.ndarray] = []
        dists: list[np.ndarray] = []
        if self.tree is not None:
            idx = self.tree.query(seg, predicate="dwithin", distance=cap)
            ids.append(idx)
            dists.append(shapely.distance(seg, self.static[idx]))
        if dynamic and self.n_dynamic:
            off = self.offset(k)
            d = shapely.distance(segments(a - off, b - off), self.dynamic)
            j = np.nonzero(d <= cap)[0]
            ids.append(len(self.static) + j)
            dists.append(d[j])
        if not ids:
            return np.zeros(0, dtype=int), np.zeros(0)
        return np.concatenate(ids).astype(int), np.concatenate(dists)

    def obstacle(self, oid: int, k: int) -> object:
        """Obstacle ``oid`` where it is at iteration k."""
        n = len(self.static)
        if oid < n:
            return self.static[oid]
        j = oid - n
        return shapely.transform(self.dynamic[j], lambda c, o=self.offset(k)[j]: c + o)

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

    def nearby(self, p: np.ndarray, k: int, radius: float) -> list[object]:
        """The obstacles (dynamic ones placed at iteration k) within ``radius`` of p."""
        pt = shapely.points(np.asarray(p, dtype=float))
        out: list[object] = []
        if self.tree is not None:
            out.extend(self.static[self.tree.query(pt, predicate="dwithin", distance=radius)])
        if self.n_dynamic:
            off = self.offset(k)
            d = shapely.distance(shapely.points(np.asarray(p) - off), self.dynamic)
            for j in np.nonzero(d <= radius)[0]:
                out.append(shapely.transform(self.dynamic[j], lambda c, o=off[j]: c + o))
        return out
