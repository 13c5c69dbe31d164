"""The simulation's ground truth: room, static obstacles, dynamic obstacles moving by (7)–(8).

:class:`World` owns the truth. The chase loop (:mod:`planner_core.simulation.loop`) checks every
move against it and counts collisions on it; planners never see it: they get a
:class:`planner_core.world.view.View` that holds only what docs/knowledge.md lets a robot know, and the
loop fills it from :meth:`World.sense_static` / :meth:`World.sense_dynamic`. The queries
themselves are :class:`planner_core.geometry.obstacles.Obstacles`'s. Static obstacles sit in an STRtree
so a query costs O(log n + hits) rather than O(n).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely import Polygon

from planner_core.geometry import packed as packed_geometry
from planner_core.geometry.obstacles import Obstacles, Room, StaticIndex, reflect_step, reflect_steps, segments

if TYPE_CHECKING:
    from planner_core.documents import Scenario

__all__ = ["Room", "World", "reflect_step", "segments"]

_CHUNK = 256


#: Maps whose static index and packed shapes are kept (per process): the runs of a sweep batch,
#: or of a bench case's planners, repeat one map with other seeds and settings.
MAP_CACHE = 16


@functools.lru_cache(maxsize=MAP_CACHE)
def _map_pieces(static: tuple[Any, ...], dynamic: tuple[Any, ...]) -> tuple[StaticIndex, Any, packed_geometry.Packed]:
    """The static obstacles' index (its packed edges built) and the moving shapes' polygons and
    packed edges at offset 0, for shapes of a validated scenario (frozen, so equal shapes give
    equal pieces). None of them is changed by a run: a world keeps its motion and its
    focus to itself."""
    from planner_core.documents import shape_polygons

    index = StaticIndex(list(shape_polygons(static)))
    _ = index.packed
    shapes = shape_polygons(dynamic)
    return index, shapes, packed_geometry.pack_entries(shapes)


class World(Obstacles):
    """Static and dynamic obstacles in a room (the truth), with exact vectorised queries."""

    def __init__(
        self,
        room: Room,
        static: Sequence[Polygon] | StaticIndex,
        dynamic: Sequence[Polygon] = (),
        velocities: np.ndarray | None = None,
        dynamic_bounds: np.ndarray | None = None,
        dynamic_packed: packed_geometry.Packed | None = None,
    ) -> None:
        """``dynamic_bounds`` (n, 4) are the shapes' exact bounds used for reflection (a
        circle's, not its polygon's); by default the polygons' own. ``static`` may be an index
        already built (the world never adds to it, so worlds of one map can share it), and
        ``dynamic_packed`` the moving shapes already packed at offset 0 (by default packed at the
        first query that needs them)."""
        super().__init__(room, dynamic)
        self._dyn_packed = dynamic_packed
        self._index = static if isinstance(static, StaticIndex) else StaticIndex(list(static))
        self.static = self._index.geoms
        n_dyn = len(self.dynamic)
        self._reflect_bounds = (
            self._dyn_bounds if dynamic_bounds is None else np.asarray(dynamic_bounds, dtype=float).reshape(n_dyn, 4)
        )
        vel = np.zeros((n_dyn, 2)) if velocities is None else np.asarray(velocities, dtype=float)
        self._vel = vel.reshape(n_dyn, 2)
        self._offsets = np.zeros((n_dyn, 1, 2))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> World:
        """Build the world of a validated :class:`planner_core.documents.Scenario`."""
        r = scenario.room
        room = Room(float(r.xmin), float(r.ymin), float(r.xmax), float(r.ymax))
        dyn = scenario.dynamic_obstacles
        index, shapes, packed = _map_pieces(scenario.static_obstacles, tuple(d.shape for d in dyn))
        heading = np.radians([float(d.heading_deg) for d in dyn])
        speed = np.array([float(d.speed) for d in dyn])
        vel = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1) if dyn else None
        bounds = np.asarray([d.shape.bounds() for d in dyn], dtype=float) if dyn else None
        return cls(room, index, shapes, vel, bounds, packed)

    @property
    def tree(self) -> shapely.STRtree | None:
        """The STRtree over the static obstacles (``None`` without any)."""
        return self._index._tree

    def _static_indexes(self) -> Sequence[StaticIndex]:
        return (self._index,)

    def static_distances(self, a: np.ndarray, b: np.ndarray, which: np.ndarray) -> np.ndarray:
        """The distance from each segment a[i]→b[i] (a point when a[i] = b[i]) to static obstacle
        ``which[i]``: ``shapely.distance``'s numbers, from the packed edges."""
        return packed_geometry.pair_distances(a, b, self._index.packed, which)

    def has_static(self) -> bool:
        """Whether the world has any static obstacle."""
        return len(self._index) > 0

    @property
    def n_static(self) -> int:
        """Number of static obstacles."""
        return len(self._index)

    @property
    def reflect_bounds(self) -> np.ndarray:
        """(n_dynamic, 4) the exact bounds of each dynamic shape at offset 0 (a circle's own)."""
        return self._reflect_bounds

    # ------------------------------------------------------------------ true motion (7)–(8)
    def _extend(self, k: int) -> None:
        have = self._offsets.shape[1]
        if k < have:
            return
        n_new = max(k + 1 - have, _CHUNK)
        lo, hi = self._reflect_bounds[:, :2], self._reflect_bounds[:, 2:]
        out, self._vel = reflect_steps(self._offsets[:, -1, :], self._vel, lo, hi, self.room, n_new)
        self._offsets = np.concatenate([self._offsets, out], axis=1)

    def offset(self, k: int) -> np.ndarray:
        """(n_dynamic, 2) translations of the dynamic obstacles at iteration k (k ≥ 0)."""
        self._extend(k)
        return self._offsets[:, k, :]

    def offsets_until(self, k: int) -> np.ndarray:
        """(n_dynamic, k + 1, 2) translations for iterations 0..k."""
        self._extend(k)
        return self._offsets[:, : k + 1, :]

    def offset_range(self, k_from: int, k_to: int) -> np.ndarray:
        """(n_dynamic, k_to − k_from + 1, 2) translations for iterations k_from..k_to."""
        return self.offsets_until(k_to)[:, k_from : k_to + 1]

    # ------------------------------------------------------------------ what a robot senses
    def sense_static(self, p: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """The static obstacles within ``radius`` of p (sorted indices), and whether each one's
        bounding box lies within ``radius`` of p (a cheap test that it is wholly in range)."""
        return packed_geometry.entries_within(np.asarray(p, dtype=float), self._index.packed, radius)

    def sense_dynamic(self, p: np.ndarray, k: int, radius: float | None) -> np.ndarray:
        """Indices of the dynamic obstacles within ``radius`` of p at iteration k (all: None)."""
        if not self.n_dynamic:
            return np.zeros(0, dtype=np.int64)
        if radius is None:
            return np.arange(self.n_dynamic)
        hit, _ = packed_geometry.entries_within(np.asarray(p, dtype=float), self._dynamic_packed, radius, self.offset(k))
        return hit
