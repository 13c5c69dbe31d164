"""From the truth to what one robot observes (spec §9): the simulation's side of the view.

An :class:`Observer` reads the :class:`~planner_core.world.World` and, every iteration, builds
the :class:`~planner_core.observation.Observation` of one robot, which is all its
:class:`~planner_core.observation.View` ever receives. The rules (see
:mod:`planner_core.observation` for what they mean to a planner):

* ``"map"``: every static obstacle whole at the first observation; every moving obstacle,
  every iteration;
* ``"sensors"``: static obstacles within ``sensing_range`` of the robot's position: exactly
  (clipped to the range disc) in the current scan, and remembered whole once wholly within
  range, or cell by cell (cells of side ``sensing_range / 2`` wholly within range); moving
  obstacles only while within ``sensing_range``.

Obstacles get view ids in the order the robot discovers them (ties in scenario order), so an
obstacle the robot never senses changes nothing it observes.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from planner_core.observation import DynamicSighting, Observation, View
from planner_core.world import World

__all__ = ["Observer"]

_DISC_SEGMENTS = 16  # quarter-circle segments of the range disc (an inscribed 64-gon)


def _polygons(g: object) -> list[object]:
    """The polygons of a clipped piece with area (clipping can leave points, lines, several parts)."""
    return [q for q in shapely.get_parts(g) if isinstance(q, shapely.Polygon) and q.area > 0.0]


class Observer:
    """Turns the world into one robot's observations, iteration by iteration."""

    def __init__(self, world: World, knowledge: str, sensing_range: float, *, chaser: bool = False) -> None:
        self.world = world
        self.knowledge = knowledge
        self.sr = float(sensing_range)
        self.chaser = chaser
        self.view = View(world.room, knowledge, self.sr)
        self._static_id: dict[int, int] = {}  # true index -> view id
        self._whole: set[int] = set()  # true indices known whole
        self._cells_known: dict[int, set[tuple[int, int]]] = {}
        self._cells_of: dict[int, set[tuple[int, int]]] = {}  # cells that meet the obstacle
        self._dyn_id: dict[int, int] = {}
        self._frame: dict[int, np.ndarray] = {}  # true offset at the first sighting
        self._cell = self.sr / 2.0
        # The inscribed disc polygon's smallest radius: a point this close is inside it.
        self._r_in = self.sr * math.cos(math.pi / (4 * _DISC_SEGMENTS))
        self._origin = np.array([world.room.xmin, world.room.ymin], dtype=float)

    # ------------------------------------------------------------------ static
    def _vid(self, i: int) -> int:
        v = self._static_id.get(i)
        if v is None:
            v = self._static_id[i] = len(self._static_id)
        return v

    def _cells(self, i: int) -> set[tuple[int, int]]:
        """The grid cells that meet static obstacle i (computed once)."""
        got = self._cells_of.get(i)
        if got is None:
            g = self.world.static[i]
            x0, y0, x1, y1 = shapely.bounds(g)
            c = self._cell
            ix = np.arange(math.floor((x0 - self._origin[0]) / c), math.floor((x1 - self._origin[0]) / c) + 1)
            iy = np.arange(math.floor((y0 - self._origin[1]) / c), math.floor((y1 - self._origin[1]) / c) + 1)
            gx, gy = np.meshgrid(ix, iy, indexing="ij")
            gx, gy = gx.ravel(), gy.ravel()
            boxes = shapely.box(self._origin[0] + gx * c, self._origin[1] + gy * c,
                                self._origin[0] + (gx + 1) * c, self._origin[1] + (gy + 1) * c)
            meet = shapely.intersects(g, boxes) & ~shapely.touches(g, boxes)
            got = self._cells_of[i] = {(int(a), int(b)) for a, b in zip(gx[meet], gy[meet], strict=True)}
        return got

    def _static(self, p: np.ndarray, first: bool) -> tuple[list[tuple[int, object]], list[tuple[int, object]]]:
        w = self.world
        if self.knowledge == "map":
            if not first:
                return [], []
            return [(self._vid(i), w.static[i]) for i in range(w.n_static)], []
        remember: list[tuple[int, object]] = []
        scan: list[tuple[int, object]] = []
        idx, whole = w.sense_static(p, self._r_in)
        near, _ = w.sense_static(p, self.sr)
        partial_near = [int(i) for i in near if int(i) not in self._whole]
        whole_of = {int(i): bool(h) for i, h in zip(idx, whole, strict=True)}
        disc = None
        c = self._cell
        for i in partial_near:
            vid = self._vid(i)
            g = w.static[i]
            if whole_of.get(i, False):
                self._whole.add(i)
                remember.append((vid, g))
                continue
            if disc is None:
                disc = shapely.buffer(shapely.points(p), self.sr, quad_segs=_DISC_SEGMENTS)
            scan.extend((vid, part) for part in _polygons(shapely.intersection(g, disc)))
            # Remember the cells of this obstacle wholly within range.
            cells = self._cells(i)
            known = self._cells_known.setdefault(i, set())
            todo = [cc for cc in cells - known if self._cell_inside(cc, p)]
            if todo:
                a = np.asarray(todo, dtype=float)
                boxes = shapely.box(self._origin[0] + a[:, 0] * c, self._origin[1] + a[:, 1] * c,
                                    self._origin[0] + (a[:, 0] + 1) * c, self._origin[1] + (a[:, 1] + 1) * c)
                known.update(todo)
                if known >= cells:
                    self._whole.add(i)
                    remember.append((vid, g))
                    scan = [s for s in scan if s[0] != vid]
                else:
                    for t in shapely.intersection(g, boxes):
                        remember.extend((vid, part) for part in _polygons(t))
        return remember, scan

    def _cell_inside(self, cell: tuple[int, int], p: np.ndarray) -> bool:
        c = self._cell
        x0 = self._origin[0] + cell[0] * c
        y0 = self._origin[1] + cell[1] * c
        dx = max(abs(x0 - p[0]), abs(x0 + c - p[0]))
        dy = max(abs(y0 - p[1]), abs(y0 + c - p[1]))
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
                shape = shapely.transform(w.dynamic[j], lambda xy, o=o: xy + o)
                bounds = w.reflect_bounds[j] + np.concatenate([o, o])
                out.append(DynamicSighting(oid=vid, offset=np.zeros(2), shape=shape, bounds=bounds))
            else:
                out.append(DynamicSighting(oid=vid, offset=off[j] - self._frame[j]))
        return out

    # ------------------------------------------------------------------ one iteration
    def observe(self, k: int, position: np.ndarray, target: np.ndarray | None = None) -> View:
        """Build and hand over the observation of iteration k; returns the robot's view."""
        p = np.asarray(position, dtype=float)
        remember, scan = self._static(p, first=self.view.k < 0)
        self.view.observe(Observation(
            k=k, position=p, target=target if self.chaser else None,
            remember=remember, scan=scan, dynamic=self._dynamic(p, k),
        ))
        return self.view
