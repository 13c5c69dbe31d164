"""What a robot's planner may know (docs/knowledge.md): the observation view.

The simulation owns the truth (:class:`planner_core.world.truth.World`). Every iteration it hands
each robot's :class:`View` an :class:`Observation`: plain data, only what docs/knowledge.md allows. The view
answers the same exact queries as the world (:class:`planner_core.geometry.obstacles.Obstacles`) over
what it has observed, so a planner written against those queries cannot tell where its answers
come from, and cannot reach anything else: a view holds no reference to the world.

What a view knows:

* the room's walls; its own positions; for the chaser, the target's observed positions;
* static obstacles, by ``planner.knowledge``:

  - ``"map"``: every static obstacle, whole, from iteration 0;
  - ``"sensors"``: exactly the parts of static obstacles within ``sensing_range`` of where the
    robot is now (its current scan: each obstacle clipped to an inscribed 64-gon of the range
    disc, so nothing beyond the range), and, remembered from then on, those clipped pieces
    (per obstacle, from positions at least ``sensing_range / 16`` apart: the slivers between
    two such discs are not kept) and every obstacle once wholly within range, whole. So the
    memory is a subset of what docs/knowledge.md allows, never more, and it only grows. No line-of-sight
    occlusion is modelled: a sensor sees through obstacles within its range;
* dynamic obstacles: their shapes and positions at the current iteration, all of them under
  ``"map"``, those within ``sensing_range`` under ``"sensors"``. A shape is given as it was
  when the robot first saw it, with translations relative to that sighting, so nothing
  reveals where an obstacle was before the robot saw it. Later positions are the view's own
  estimate (:func:`estimate_velocity`, :meth:`View.offset`): constant velocity from its last
  two observations, reflected off the room walls (the walls are known), with a reflection
  recognised from three observations. An obstacle seen once is assumed still.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely import Geometry, Polygon

from planner_core.geometry import packed as packed_geometry
from planner_core.geometry.obstacles import Obstacles, Room, StaticIndex, reflect_one, reflect_steps
from planner_core.geometry.segment_visibility import tolerance

__all__ = ["DynamicSighting", "Observation", "View", "estimate_velocity"]

KNOWLEDGE = ("sensors", "map")
_MERGE_MAX = 256  # remembered pieces up to which memory and scan share one tree


@dataclass(frozen=True)
class DynamicSighting:
    """One moving obstacle seen at an iteration.

    ``shape`` and ``bounds`` (its exact extent, for reflections) are given at the first
    sighting only, in the frame of that sighting; ``offset`` is the translation since then.
    """

    oid: int
    offset: np.ndarray
    shape: Polygon | None = None
    bounds: np.ndarray | None = None


@dataclass(frozen=True)
class Observation:
    """What one robot observes at the start of iteration ``k`` (before it moves)."""

    k: int
    position: np.ndarray
    target: np.ndarray | None = None
    remember: Sequence[tuple[int, Geometry]] = ()  # static pieces (view id, geometry) to keep
    whole: frozenset[int] = frozenset()  # view ids now known whole: earlier pieces superseded
    scan: Sequence[tuple[int, Geometry]] = ()  # exact pieces in range now (replaces the last scan)
    dynamic: Sequence[DynamicSighting] = ()


@dataclass
class _Track:
    shape: Polygon
    bounds: np.ndarray  # (4,) exact extent at offset 0 of this track's frame
    seen: list[tuple[int, np.ndarray]] = field(default_factory=list)  # (k, offset), newest last
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))


def estimate_velocity(seen: Sequence[tuple[int, np.ndarray]], lo: np.ndarray, hi: np.ndarray, room: Room) -> np.ndarray:
    """Velocity of a moving obstacle from its last observations (newest last).

    Two observations give the displacement per iteration. When three consecutive ones exist
    and the previous velocity, reflected off the walls by (7)–(8), explains the newest
    position, the obstacle bounced: its velocity is the reflected one (the plain displacement
    across a bounce is neither the old nor the new velocity). One observation: still.
    """
    if len(seen) < 2:
        return np.zeros(2)
    # in Python floats: the same operations as on arrays of two, without numpy's cost per call
    (k2, o2), (k3, o3) = seen[-2], seen[-1]
    x2, y2, x3, y3 = float(o2[0]), float(o2[1]), float(o3[0]), float(o3[1])
    if len(seen) >= 3:
        k1, o1 = seen[-3]
        if k3 - k2 == 1 and k2 - k1 == 1:
            (nx, ny), vel = reflect_one((x2, y2), (x2 - float(o1[0]), y2 - float(o1[1])), lo, hi, room)
            if max(abs(nx - x3), abs(ny - y3)) <= 1e-9 * max(1.0, abs(x3), abs(y3)):
                return np.array(vel, dtype=float)
    dk = float(k3 - k2)
    return np.array(((x3 - x2) / dk, (y3 - y2) / dk))


class _Points:
    """A growing (n, 2) array of floats, one point appended at a time, read as a fresh copy
    (a copy of a contiguous block: cheap, where building it again from a list of points is not)."""

    def __init__(self) -> None:
        self._buf = np.empty((32, 2))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(self, point: np.ndarray) -> None:
        if self._n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        self._buf[self._n] = point
        self._n += 1

    def array(self) -> np.ndarray:
        return self._buf[: self._n].copy()


class View(Obstacles):
    """One robot's knowledge (docs/knowledge.md), with the world's query interface."""

    def __init__(self, room: Room, knowledge: str, sensing_range: float) -> None:
        """An empty view of ``room`` for a robot of ``knowledge`` (one of :data:`KNOWLEDGE`)
        sensing within ``sensing_range``; observations fill it (:meth:`observe`)."""
        super().__init__(room)
        if knowledge not in KNOWLEDGE:
            raise ValueError(f"knowledge: {knowledge!r} is not one of {KNOWLEDGE}")
        self.knowledge = knowledge
        self.sensing_range = float(sensing_range)
        self.k = -1
        self._memory = StaticIndex()
        self._scan = StaticIndex()
        self._merged: StaticIndex | None = None
        self._known: dict[int, list[Geometry]] = {}  # owner -> its remembered pieces united
        self._united: dict[int, Geometry] = {}  # owner -> that union, as one geometry
        self._fresh: dict[int, list[Geometry]] = {}  # owner -> pieces remembered since its union
        self._known_version = -1
        self._simplify_tol = tolerance(max(abs(v) for v in room.bounds))
        self._n_static = 0
        self.static_version = 0  # increments whenever the remembered static obstacles change
        self._positions: list[np.ndarray] = []
        self._target = _Points()
        self._tracks: dict[int, _Track] = {}
        self._visible: tuple[int, ...] = ()
        self._now = np.zeros((0, 2))
        self._vel = np.zeros((0, 2))
        self._lo = np.zeros((0, 2))
        self._hi = np.zeros((0, 2))
        self._pred = np.zeros((0, 1, 2))

    # ------------------------------------------------------------------ filled by the simulation
    def observe(self, obs: Observation) -> None:
        """Take in the observation of iteration ``obs.k`` (iterations only go forward)."""
        if obs.k <= self.k:
            raise ValueError(f"observation of iteration {obs.k} after iteration {self.k}")
        self.k = int(obs.k)
        self._positions.append(np.asarray(obs.position, dtype=float).copy())
        if obs.target is not None:
            self._target.append(np.asarray(obs.target, dtype=float).reshape(2))
        if obs.whole and len(self._memory):
            # Pieces of an obstacle now known whole add nothing but work: drop them.
            keep = ~np.isin(self._memory.owners, list(obs.whole))
            if not keep.all():
                self._memory = StaticIndex(list(self._memory.geoms[keep]), list(self._memory.owners[keep]))
        for oid in obs.whole:
            self._united.pop(oid, None)  # its union starts again from the whole obstacle
            self._fresh.pop(oid, None)
        if obs.remember:
            for i, g in obs.remember:
                self._fresh.setdefault(i, []).append(g)
            self._memory.append([g for _, g in obs.remember], [i for i, _ in obs.remember])
            self._n_static = max(self._n_static, 1 + max(i for i, _ in obs.remember))
            self.static_version += 1
        self._scan = StaticIndex([g for _, g in obs.scan], [i for i, _ in obs.scan])
        if obs.scan:
            self._n_static = max(self._n_static, 1 + max(i for i, _ in obs.scan))
        self._merged = None
        self._see_dynamic(obs.dynamic)

    def _see_dynamic(self, sightings: Sequence[DynamicSighting]) -> None:
        ids = []
        for s in sightings:
            t = self._tracks.get(s.oid)
            if t is None:
                if s.shape is None or s.bounds is None:
                    raise ValueError(f"dynamic obstacle {s.oid}: first sighting without its shape")
                t = self._tracks[s.oid] = _Track(shape=s.shape, bounds=np.asarray(s.bounds, dtype=float))
            t.seen.append((self.k, np.asarray(s.offset, dtype=float).copy()))
            del t.seen[:-3]
            t.velocity = estimate_velocity(t.seen, t.bounds[:2], t.bounds[2:], self.room)
            ids.append(s.oid)
        visible = tuple(ids)
        if visible != self._visible:
            self._visible = visible
            self._set_dynamic([self._tracks[i].shape for i in visible])
        tracks = [self._tracks[i] for i in visible]
        n = len(tracks)
        # one array for the four (n, 2) blocks (each block C-contiguous, as the kernels read them)
        rows = [(*t.seen[-1][1], *t.velocity, *t.bounds) for t in tracks]
        blocks = np.array(rows, dtype=float).reshape(n, 4, 2).transpose(1, 0, 2).copy()
        self._now, self._vel, self._lo, self._hi = blocks[0], blocks[1], blocks[2], blocks[3]
        self._pred = self._now[:, None, :].copy()
        self._pred_vel = self._vel.copy()

    # ------------------------------------------------------------------ what planners read
    @property
    def position(self) -> np.ndarray:
        """The robot's own latest position."""
        return self._positions[-1]

    @property
    def positions(self) -> np.ndarray:
        """The robot's own positions so far, (n, 2)."""
        return np.asarray(self._positions).reshape(-1, 2)

    @property
    def target_track(self) -> np.ndarray:
        """The target's observed positions so far, (n, 2) (the chaser's view; empty otherwise)."""
        return self._target.array()

    @property
    def n_static(self) -> int:
        """Number of static obstacle ids seen so far (one past the largest)."""
        return self._n_static

    def has_static(self) -> bool:
        """Whether any static piece is known (remembered or in the current scan)."""
        return bool(len(self._memory) or len(self._scan))

    def _static_indexes(self) -> Sequence[StaticIndex]:
        # One tree over memory and scan, built on the first query after an observation: a
        # move asks a few dozen queries, each then one tree query. A large memory keeps its
        # own tree (rebuilding it every iteration would cost more than a second query).
        if len(self._memory) > _MERGE_MAX or not len(self._scan):
            return (self._memory, self._scan)
        if self._merged is None:
            # packed from the memory's packing (kept as it grows) and the scan's: the same
            # arrays as packing every entry again
            self._merged = StaticIndex(np.concatenate([self._memory.geoms, self._scan.geoms]),
                                       np.concatenate([self._memory.owners, self._scan.owners]),
                                       packed_geometry.join(self._memory.packed, self._scan.packed))
        return (self._merged,)

    def static_geometries(self) -> list[Geometry]:
        """Every known static piece (remembered and in the current scan), for global planners."""
        return [*self._memory.geoms, *self._scan.geoms]

    def known_obstacles(self, *, scan: bool = True) -> list[Geometry]:
        """The known static obstacles as polygons (each obstacle's remembered pieces united,
        then, with ``scan``, the current scan's pieces), for planners that build a map. The
        remembered part changes only with ``static_version``."""
        if self._known_version != self.static_version:
            # Incremental: an obstacle's union so far, united with the pieces remembered since.
            # The same region as uniting all its pieces again (up to the overlay's rounding:
            # vertices may differ in the last bits), at the cost of one overlay of the union
            # with the new pieces instead of one of all pieces (a maze wall sensed along a
            # corridor has hundreds).
            for oid, fresh in self._fresh.items():
                prev = self._united.get(oid)
                parts = fresh if prev is None else [prev, *fresh]
                united: Geometry = parts[0]
                if len(parts) > 1:
                    # Without the vertices the overlay leaves on straight edges (where the
                    # range discs' rims cut them: three in four of a sensed maze wall's
                    # vertices), which every map built on it would carry; a billionth of the
                    # room's scale moves no boundary measurably.
                    united = shapely.simplify(shapely.union_all(np.asarray(parts, dtype=object)), self._simplify_tol)
                self._united[oid] = united
                self._known[oid] = [q for q in shapely.get_parts(np.asarray([united], dtype=object))
                                    if isinstance(q, Polygon) and q.area > 0.0]
            self._fresh = {}
            self._known_version = self.static_version
        out = [q for i in sorted(self._known) for q in self._known[i]]
        return out + list(self._scan.geoms) if scan else out

    def offset(self, k: int) -> np.ndarray:
        """Translations of the visible moving obstacles at iteration k: observed now, estimated
        for later iterations (constant velocity, reflected off the walls)."""
        h = int(k) - self.k
        if h <= 0:
            return self._now
        self._predict(h)
        return self._pred[:, h, :]

    def offset_range(self, k_from: int, k_to: int) -> np.ndarray:
        """(n_visible, k_to − k_from + 1, 2) translations for iterations k_from..k_to, as
        :meth:`offset` gives them."""
        h = max(0, int(k_to) - self.k)
        self._predict(h)
        idx = np.clip(np.arange(int(k_from), int(k_to) + 1) - self.k, 0, None)
        return self._pred[:, idx, :]

    def _predict(self, h: int) -> None:
        have = self._pred.shape[1] - 1
        if h <= have:
            return
        grow = max(h - have, 8)
        out, self._pred_vel = reflect_steps(self._pred[:, -1, :], self._pred_vel, self._lo, self._hi, self.room, grow)
        self._pred = np.concatenate([self._pred, out], axis=1)
