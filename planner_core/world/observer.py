"""From the truth to what one robot observes (docs/knowledge.md): the simulation's side of the view.

An :class:`Observer` reads the :class:`~planner_core.world.truth.World` and, every iteration, builds
the :class:`~planner_core.world.view.Observation` of one robot, which is all its
:class:`~planner_core.world.view.View` ever receives. The rules (see
:mod:`planner_core.world.view` for what they mean to a planner):

* ``"map"``: every static obstacle whole at the first observation; every moving obstacle,
  every iteration;
* ``"sensors"``: static obstacles within ``sensing_range`` of the robot's position: exactly
  (clipped to the range disc) in the current scan; remembered from then on as those clipped
  pieces (from positions at least ``sensing_range / 16`` apart, per obstacle), and whole once
  every cell of side ``sensing_range / 2`` it meets has been wholly within range; moving
  obstacles only while within ``sensing_range``.

Obstacles get view ids in the order the robot discovers them (ties in scenario order), so an
obstacle the robot never senses changes nothing it observes.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import shapely

from planner_core.geometry import packed as packed_geometry
from planner_core.geometry.obstacles import translated
from planner_core.world.truth import World
from planner_core.world.view import DynamicSighting, Observation, View

__all__ = ["Observer"]

_DISC_SEGMENTS = 16  # quarter-circle segments of the range disc (an inscribed 64-gon)
_MEMORY_SPACING = 1.0 / 16.0  # remembered scans of one obstacle: from positions this x range apart


def _polygons(g: shapely.Geometry) -> list[shapely.Polygon]:
    """The polygons of a clipped piece with area (clipping can leave points, lines, several parts)."""
    return [q for q in shapely.get_parts(g) if isinstance(q, shapely.Polygon) and q.area > 0.0]


@functools.lru_cache(maxsize=64)
def _disc_ring(radius: float) -> np.ndarray:
    """The ring of the range disc of ``radius`` round the origin (read-only: shared by every
    observer of that range, as a sweep's runs share their sensing range)."""
    ring = shapely.get_coordinates(shapely.buffer(shapely.Point(0.0, 0.0), radius, quad_segs=_DISC_SEGMENTS))
    ring.flags.writeable = False
    return ring


class Observer:
    """Turns the world into one robot's observations, iteration by iteration."""

    def __init__(self, world: World, knowledge: str, sensing_range: float, *, chaser: bool = False) -> None:
        """The observer of one robot (the chaser when ``chaser``) in ``world``: what it knows
        (``knowledge``: ``"sensors"`` or ``"map"``, docs/knowledge.md) within ``sensing_range``."""
        self.world = world
        self.knowledge = knowledge
        self.sr = float(sensing_range)
        self.chaser = chaser
        self.view = View(world.room, knowledge, self.sr)
        self._static_id: dict[int, int] = {}  # true index -> view id
        self._whole: set[int] = set()  # true indices known whole
        self._cells_of: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # cells meeting an obstacle, known
        self._centres: dict[int, list[tuple[float, float]]] = {}  # where its remembered scans were taken
        self._spacing = _MEMORY_SPACING * self.sr
        self._dyn_id: dict[int, int] = {}
        self._frame: dict[int, np.ndarray] = {}  # true offset at the first sighting
        self._cell = self.sr / 2.0
        # The inscribed disc polygon's smallest radius: a point this close is inside it.
        self._r_in = self.sr * math.cos(math.pi / (4 * _DISC_SEGMENTS))
        # The range disc's ring round the origin: GEOS builds a point's buffer vertex by vertex
        # as centre + r (cos, sin), so this ring plus p is the buffer of p, the same numbers in
        # the same order (tests/core/test_observation.py compares the two), for a polygon
        # construction instead of a buffer per scan.
        self._disc_ring = _disc_ring(self.sr)
        self._origin = np.array([world.room.xmin, world.room.ymin], dtype=float)

    # ------------------------------------------------------------------ static
    def _vid(self, i: int) -> int:
        v = self._static_id.get(i)
        if v is None:
            v = self._static_id[i] = len(self._static_id)
        return v

    def _cells(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The lower-left corners (n, 2) of the grid cells that meet static obstacle i, and
        which of them are known (computed once, updated in place)."""
        got = self._cells_of.get(i)
        if got is None:
            g = self.world.static[i]
            x0, y0, x1, y1 = shapely.bounds(g)
            c, o = self._cell, self._origin
            ix = np.arange(math.floor((x0 - o[0]) / c), math.floor((x1 - o[0]) / c) + 1)
            iy = np.arange(math.floor((y0 - o[1]) / c), math.floor((y1 - o[1]) / c) + 1)
            gx, gy = np.meshgrid(ix, iy, indexing="ij")
            corners = np.stack([o[0] + gx.ravel() * c, o[1] + gy.ravel() * c], axis=1)
            boxes = shapely.box(corners[:, 0], corners[:, 1], corners[:, 0] + c, corners[:, 1] + c)
            meet = shapely.intersects(g, boxes) & ~shapely.touches(g, boxes)
            got = self._cells_of[i] = (corners[meet], np.zeros(int(meet.sum()), dtype=bool))
        return got

    def _static(self, p: np.ndarray, first: bool) -> tuple[list[tuple[int, shapely.Geometry]], list[tuple[int, shapely.Geometry]], frozenset[int]]:
        w = self.world
        if self.knowledge == "map":
            if not first:
                return [], [], frozenset()
            return [(self._vid(i), w.static[i]) for i in range(w.n_static)], [], frozenset()
        remember: list[tuple[int, shapely.Geometry]] = []
        scan: list[tuple[int, shapely.Geometry]] = []
        done: set[int] = set()
        near, whole = w.sense_static(p, self.sr)
        disc = None
        c = self._cell
        for i, in_range in zip((int(x) for x in near), whole, strict=True):
            if i in self._whole:
                continue
            vid = self._vid(i)
            g = w.static[i]
            # Wholly within the inscribed disc (its bounding box's farthest corner is): known whole.
            if in_range and self._box_inside(shapely.bounds(g), p):
                self._whole.add(i)
                remember.append((vid, g))
                done.add(vid)
                continue
            if disc is None:
                disc = self.range_disc(p)
            piece = _polygons(shapely.intersection(g, disc))
            # Known whole once every grid cell it meets has been wholly within range.
            corners, known = self._cells(i)
            if packed_geometry.cells_within(corners, c, p, self._r_in, known):
                self._whole.add(i)
                remember.append((vid, g))
                done.add(vid)
                continue
            scan.extend((vid, part) for part in piece)
            # Remember what is in range now, unless a scan of this obstacle from (nearly) here
            # is remembered already: knowledge only grows, in pieces from positions at least
            # _MEMORY_SPACING x sensing_range apart.
            centres = self._centres.setdefault(i, [])
            if piece and all(math.hypot(p[0] - q[0], p[1] - q[1]) >= self._spacing for q in centres[-64:]):
                centres.append((float(p[0]), float(p[1])))
                remember.extend((vid, part) for part in piece)
        return remember, scan, frozenset(done)

    def range_disc(self, p: np.ndarray) -> shapely.Polygon:
        """The sensing range round p as the scans clip it: the inscribed 64-gon that
        ``shapely.buffer(Point(p), sensing_range, quad_segs=16)`` gives."""
        disc: shapely.Polygon = shapely.polygons(self._disc_ring + np.asarray(p, dtype=float))
        return disc

    def _box_inside(self, b: np.ndarray, p: np.ndarray) -> bool:
        dx = max(abs(b[0] - p[0]), abs(b[2] - p[0]))
        dy = max(abs(b[1] - p[1]), abs(b[3] - p[1]))
        return math.hypot(dx, dy) <= self._r_in

    # ------------------------------------------------------------------ dynamic
    def _dynamic(self, p: np.ndarray, k: int) -> list[DynamicSighting]:
        w = self.world
        if not w.n_dynamic:
            return []
        seen = w.sense_dynamic(p, k, None if self.knowledge == "map" else self.sr)
        if not seen.size:
            return []
        off = w.offset(k)
        out: list[DynamicSighting] = []
        for j in (int(x) for x in seen):
            vid = self._dyn_id.get(j)
            if vid is None:
                vid = self._dyn_id[j] = len(self._dyn_id)
                o = off[j].copy()
                self._frame[j] = o
                shape = translated(w.dynamic[j], o)
                bounds = w.reflect_bounds[j] + np.concatenate([o, o])
                out.append(DynamicSighting(oid=vid, offset=np.zeros(2), shape=shape, bounds=bounds))
            else:
                out.append(DynamicSighting(oid=vid, offset=off[j] - self._frame[j]))
        return out

    # ------------------------------------------------------------------ one iteration
    def observe(self, k: int, position: np.ndarray, target: np.ndarray | None = None) -> View:
        """Build and hand over the observation of iteration k; returns the robot's view."""
        p = np.asarray(position, dtype=float)
        remember, scan, whole = self._static(p, first=self.view.k < 0)
        self.view.observe(Observation(
            k=k, position=p, target=target if self.chaser else None,
            remember=remember, whole=whole, scan=scan, dynamic=self._dynamic(p, k),
        ))
        return self.view
