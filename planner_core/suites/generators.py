"""Generated scenario families: ``open``, ``trap``, ``busy`` and ``maze``.

``generate(family, count, seed)`` returns ``count`` scenario documents
(``pathchase.scenario/1``, spec §2) as plain JSON-able dicts. They are used by the tests,
``scripts/sweep.py`` and the bench's ``random`` suite.

Every case is solvable *by construction*:

* static obstacles keep a gap of at least :data:`GAP` (6 length units) from the room's walls,
  from each other (:data:`OBSTACLE_GAP`, 8), and from the robots' starts and the target's goal
  (:data:`ROBOT_GAP`, 8);
* the robots' starts and the target's goal are in free space, at least :data:`GAP` from the
  walls, and dynamic obstacles start at least :data:`ROBOT_GAP` away from them and inside the
  room, clear of the static obstacles;
* dynamic obstacles are small and slower than the target (at most 0.8 × its step); the chaser
  is faster than the target (at least 1.3 × its step).

Each case is checked by :func:`validate_case` (pure geometry on the document) before it is
returned; a draw that fails the check is redrawn from the next sub-seed, so the output only
depends on ``(family, seed, index)`` — case ``i`` is the same whatever ``count`` is.

Families:

``open``  4–15 scattered convex obstacles (polygons, circles, rectangles) and 1–4 slow dynamic
          obstacles.
``trap``  a U-shaped trap (one simple non-convex polygon, walls ≥ 3 thick) around the chaser,
          opening away from the target, which starts behind the U's bottom; plus a few scattered
          obstacles and 0–2 slow dynamic ones.
``busy``  10–25 small moving obstacles (circles and rectangles) with speeds up to 0.8 × the
          target's step, 0–4 static ones.
``maze``  parallel walls made of long rectangles (corridors ≥ 12 wide) with openings; static.

Only numpy and shapely are used; all randomness comes from an explicit
``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

__all__ = [
    "FAMILIES",
    "GAP",
    "OBSTACLE_GAP",
    "ROBOT_GAP",
    "MAX_ROOM",
    "generate",
    "validate_case",
]

FAMILIES: tuple[str, ...] = ("open", "trap", "busy", "maze")

SCHEMA = "pathchase.scenario/1"
GAP = 6.0  #: minimum gap between a static obstacle and the room's walls
OBSTACLE_GAP = 8.0  #: minimum gap between two static obstacles (generation; validated ≥ GAP)
ROBOT_GAP = 8.0  #: minimum gap between a static obstacle and a start / the goal (validated ≥ GAP)
DYNAMIC_START_GAP = 3.0  #: validated clearance of the starts and goal from dynamic obstacles at k=0
MAX_ROOM = (300.0, 240.0)
TARGET_STEP = 1.0
CAPTURE_RADIUS = 2.0
MAX_ITERATIONS = {"open": 1500, "trap": 1500, "busy": 1500, "maze": 3000}
_ATTEMPTS = 200

Doc = dict[str, Any]  # a JSON-able document or part of one (a shape, a dynamic obstacle)
PointTest = Callable[[tuple[float, ...]], bool]
ShapeMaker = Callable[[tuple[float, float]], Doc]


class _Retry(Exception):
    """This draw did not fit; draw the case again."""


@dataclass(frozen=True)
class _Geo:
    """A shape for distance queries: a shapely geometry inflated by ``r`` (circles: a point)."""

    geom: BaseGeometry
    r: float = 0.0

    def distance(self, other: _Geo) -> float:
        """The gap between the two inflated shapes (negative where they overlap)."""
        return float(shapely.distance(self.geom, other.geom)) - self.r - other.r

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the inflated shape."""
        x0, y0, x1, y1 = self.geom.bounds
        return x0 - self.r, y0 - self.r, x1 + self.r, y1 + self.r


def _r2(v: float) -> float:
    return round(float(v), 2)


def _pt(p: Sequence[float] | np.ndarray) -> list[float]:
    return [_r2(p[0]), _r2(p[1])]


def shape_geo(shape: Doc, offset: Sequence[float] = (0.0, 0.0)) -> _Geo:
    """The distance geometry of a shape dict of spec §2 (translated by ``offset``)."""
    dx, dy = float(offset[0]), float(offset[1])
    t = shape["type"]
    if t == "circle":
        c = shape["center"]
        return _Geo(Point(c[0] + dx, c[1] + dy), float(shape["radius"]))
    if t == "rectangle":
        (x0, y0), (x1, y1) = shape["min"], shape["max"]
        return _Geo(box(x0 + dx, y0 + dy, x1 + dx, y1 + dy))
    if t == "polygon":
        return _Geo(Polygon([(x + dx, y + dy) for x, y in shape["points"]]))
    raise ValueError(f"unknown shape type {t!r}")


# --------------------------------------------------------------------------- shapes


def _circle(rng: np.random.Generator, c: Sequence[float], rmin: float, rmax: float) -> Doc:
    return {"type": "circle", "center": _pt(c), "radius": _r2(rng.uniform(rmin, rmax))}


def _rectangle(rng: np.random.Generator, c: Sequence[float], smin: float, smax: float) -> Doc:
    w, h = rng.uniform(smin, smax, size=2)
    return {"type": "rectangle", "min": _pt((c[0] - w / 2, c[1] - h / 2)),
            "max": _pt((c[0] + w / 2, c[1] + h / 2))}


def _convex_polygon(rng: np.random.Generator, c: Sequence[float], rmin: float, rmax: float) -> Doc:
    """A convex polygon (3–7 vertices): the hull of points on a jittered circle."""
    n = int(rng.integers(3, 8))
    radius = rng.uniform(rmin, rmax)
    ang = np.sort(rng.uniform(0.0, 2 * math.pi, size=n))
    # keep vertices spread out so the polygon is not a sliver
    ang = np.sort((np.arange(n) * 2 * math.pi / n + rng.uniform(-0.35, 0.35, size=n) * 2 * math.pi / n
                   + ang[0]) % (2 * math.pi))
    rad = radius * rng.uniform(0.75, 1.0, size=n)
    pts = np.column_stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)])
    hull = Polygon([tuple(_pt(p)) for p in pts]).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 0.2 * radius * radius:
        raise _Retry
    coords = list(hull.exterior.coords)[:-1]
    if len(coords) < 3:
        raise _Retry
    return {"type": "polygon", "points": [_pt(p) for p in coords]}


def _convex_shape(rng: np.random.Generator, c: Sequence[float], size: float) -> Doc:
    kind = rng.choice(3)
    if kind == 0:
        return _convex_polygon(rng, c, 0.5 * size, size)
    if kind == 1:
        return _circle(rng, c, 0.35 * size, 0.8 * size)
    return _rectangle(rng, c, 0.6 * size, 1.8 * size)


def _small_moving_shape(rng: np.random.Generator, c: Sequence[float]) -> Doc:
    if rng.random() < 0.6:
        return _circle(rng, c, 2.0, 4.5)
    return _rectangle(rng, c, 3.0, 8.0)


# --------------------------------------------------------------------------- placement


class _Layout:
    """The room, the robots' points and the shapes placed so far, for gap checks."""

    def __init__(self, room: dict[str, float]) -> None:
        """An empty layout in ``room`` (xmin, ymin, xmax, ymax)."""
        self.room = room
        self.points: list[_Geo] = []
        self.static: list[_Geo] = []
        self.dynamic: list[_Geo] = []
        self.keepout: list[_Geo] = []  # areas scattered obstacles must avoid (e.g. the trap)

    def inside(self, g: _Geo, margin: float) -> bool:
        """Whether ``g`` lies inside the room at least ``margin`` from every wall."""
        x0, y0, x1, y1 = g.bounds()
        r = self.room
        return (x0 >= r["xmin"] + margin and y0 >= r["ymin"] + margin
                and x1 <= r["xmax"] - margin and y1 <= r["ymax"] - margin)

    def random_point(self, rng: np.random.Generator, margin: float) -> tuple[float, float]:
        """A uniform point of the room at least ``margin`` from the walls."""
        r = self.room
        return (rng.uniform(r["xmin"] + margin, r["xmax"] - margin),
                rng.uniform(r["ymin"] + margin, r["ymax"] - margin))

    def free_point(self, rng: np.random.Generator, ok: PointTest | None = None,
                   tries: int = 400) -> list[float]:
        """A point ≥ GAP from the walls, ≥ ROBOT_GAP from static obstacles, ≥ ROBOT_GAP+2 from
        dynamic ones, satisfying ``ok``."""
        for _ in range(tries):
            p = tuple(_pt(self.random_point(rng, GAP)))
            g = _Geo(Point(p))
            if any(g.distance(s) < ROBOT_GAP for s in self.static):
                continue
            if any(g.distance(s) < ROBOT_GAP + 2.0 for s in self.dynamic):
                continue
            if ok is not None and not ok(p):
                continue
            self.points.append(g)
            return list(p)
        raise _Retry

    def place_static(self, rng: np.random.Generator, make: ShapeMaker, tries: int = 60) -> Doc | None:
        """A static shape ≥ GAP inside the walls, ≥ OBSTACLE_GAP from other static shapes and
        keep-out areas, ≥ ROBOT_GAP from the robots' points; None if none fits."""
        for _ in range(tries):
            c = self.random_point(rng, GAP)
            try:
                shape = make(c)
            except _Retry:
                continue
            g = shape_geo(shape)
            if not self.inside(g, GAP):
                continue
            if any(g.distance(s) < OBSTACLE_GAP for s in self.static + self.keepout):
                continue
            if any(g.distance(p) < ROBOT_GAP for p in self.points):
                continue
            if any(g.distance(d) < 2.0 for d in self.dynamic):
                continue
            self.static.append(g)
            return shape
        return None

    def place_dynamic(self, rng: np.random.Generator, make: ShapeMaker,
                      speed: float, tries: int = 60) -> Doc | None:
        """A moving shape inside the room (≥ 1 from the walls), clear of static shapes (≥ 2) and
        other moving ones (≥ 1), ≥ ROBOT_GAP from the robots' points; None if none fits."""
        for _ in range(tries):
            c = self.random_point(rng, 2.0)
            shape = make(c)
            g = shape_geo(shape)
            if not self.inside(g, 1.0):
                continue
            if any(g.distance(s) < 2.0 for s in self.static + self.keepout):
                continue
            if any(g.distance(d) < 1.0 for d in self.dynamic):
                continue
            if any(g.distance(p) < ROBOT_GAP for p in self.points):
                continue
            self.dynamic.append(g)
            return {"shape": shape, "speed": _r2(speed),
                    "heading_deg": _r2(rng.uniform(-180.0, 180.0))}
        return None


def _room(rng: np.random.Generator, wmin: float = 160.0, hmin: float = 140.0) -> dict[str, float]:
    w = float(rng.integers(int(wmin), int(MAX_ROOM[0]) + 1))
    h = float(rng.integers(int(hmin), int(MAX_ROOM[1]) + 1))
    x0 = y0 = 0.0
    if rng.random() < 0.25:  # sometimes a room not anchored at the origin
        x0, y0 = (float(v) for v in rng.integers(-60, 61, size=2))
    return {"xmin": x0, "ymin": y0, "xmax": x0 + w, "ymax": y0 + h}


def _dist(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _robots(rng: np.random.Generator, lay: _Layout) -> tuple[list[float], list[float], list[float]]:
    """Target start, goal and chaser start, spread out over the room."""
    r = lay.room
    span = min(r["xmax"] - r["xmin"], r["ymax"] - r["ymin"])
    ts = lay.free_point(rng)
    tg = lay.free_point(rng, lambda p: _dist(p, ts) >= 0.45 * span)
    cs = lay.free_point(rng, lambda p: _dist(p, ts) >= 0.3 * span and _dist(p, tg) >= 0.2 * span)
    return ts, tg, cs


def _document(room: dict[str, float], statics: list[Doc], dynamics: list[Doc], ts: list[float], tg: list[float],
              cs: list[float], chaser_step: float, max_iterations: int) -> Doc:
    return {
        "schema": SCHEMA,
        "name": "",
        "room": room,
        "static_obstacles": statics,
        "dynamic_obstacles": dynamics,
        "target": {"start": ts, "goal": tg, "step": TARGET_STEP},
        "chaser": {"start": cs, "step": chaser_step},
        "capture_radius": CAPTURE_RADIUS,
        "max_iterations": max_iterations,
        "seed": 0,
        "planner": {"algorithm": "pso-ba"},
        "target_planner": {"algorithm": "pso-ba"},
    }


def _chaser_step(rng: np.random.Generator) -> float:
    return _r2(rng.uniform(1.4, 1.6) * TARGET_STEP)


# --------------------------------------------------------------------------- families


def _open(rng: np.random.Generator) -> Doc:
    lay = _Layout(_room(rng))
    ts, tg, cs = _robots(rng, lay)
    n_static = int(rng.integers(4, 16))
    statics = []
    for _ in range(n_static):
        size = rng.uniform(8.0, 22.0)
        s = lay.place_static(rng, partial(_convex_shape, rng, size=size))
        if s is not None:
            statics.append(s)
    if len(statics) < 4:
        raise _Retry
    dynamics = []
    for _ in range(int(rng.integers(1, 5))):
        d = lay.place_dynamic(rng, lambda c: _small_moving_shape(rng, c),
                              rng.uniform(0.1, 0.5) * TARGET_STEP)
        if d is not None:
            dynamics.append(d)
    return _document(lay.room, statics, dynamics, ts, tg, cs, _chaser_step(rng),
                     MAX_ITERATIONS["open"])


def _u_polygon(inner_half: float, thick: float, length: float) -> np.ndarray:
    """A U in local coordinates: bottom at x ∈ [0, thick], arms along +x, opening at x = length."""
    wi, wo = inner_half, inner_half + thick
    return np.array([(0.0, -wo), (length, -wo), (length, -wi), (thick, -wi),
                     (thick, wi), (length, wi), (length, wo), (0.0, wo)])


def _trap(rng: np.random.Generator) -> Doc:
    room = _room(rng, 180.0, 160.0)
    lay = _Layout(room)
    thick = rng.uniform(3.0, 6.0)
    inner_half = rng.uniform(8.0, 30.0)
    length = rng.uniform(30.0, 100.0)
    theta = rng.uniform(0.0, 2 * math.pi)
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    local_u = _u_polygon(inner_half, thick, length)
    # chaser deep inside the U, target behind its bottom (local x < 0)
    local_chaser = np.array([thick + rng.uniform(6.0, max(6.5, 0.5 * (length - thick))),
                             rng.uniform(-(inner_half - 6.0), inner_half - 6.0)])
    local_target = np.array([-rng.uniform(12.0, 45.0),
                             rng.uniform(-0.6, 0.6) * (inner_half + thick)])
    for _ in range(200):
        shift = np.array(lay.random_point(rng, GAP))
        u_pts = local_u @ rot.T + shift
        u = {"type": "polygon", "points": [_pt(p) for p in u_pts]}
        ug = shape_geo(u)
        if not ug.geom.is_valid or not lay.inside(ug, GAP):
            continue
        cs = _pt(local_chaser @ rot.T + shift)
        ts = _pt(local_target @ rot.T + shift)
        tsg = _Geo(Point(ts))
        if not lay.inside(tsg, GAP) or tsg.distance(ug) < ROBOT_GAP:
            continue
        if _Geo(Point(cs)).distance(ug) < GAP:
            continue
        break
    else:
        raise _Retry
    lay.static.append(ug)
    hull = _Geo(ug.geom.convex_hull)
    lay.keepout.append(hull)
    lay.points += [_Geo(Point(cs)), tsg]

    def goal_ok(p: tuple[float, ...]) -> bool:
        g = _Geo(Point(p))
        if g.distance(hull) < ROBOT_GAP or _dist(p, ts) < 40.0:
            return False
        if rng.random() < 0.7:  # mostly keep the goal on the far side of the U too
            local = (np.asarray(p) - shift) @ rot
            return bool(local[0] < thick)
        return True

    tg = lay.free_point(rng, goal_ok)
    statics = [u]
    for _ in range(int(rng.integers(2, 9))):
        size = rng.uniform(6.0, 18.0)
        s = lay.place_static(rng, partial(_convex_shape, rng, size=size))
        if s is not None:
            statics.append(s)
    dynamics = []
    for _ in range(int(rng.integers(0, 3))):
        d = lay.place_dynamic(rng, lambda c: _small_moving_shape(rng, c),
                              rng.uniform(0.1, 0.5) * TARGET_STEP)
        if d is not None:
            dynamics.append(d)
    return _document(room, statics, dynamics, ts, tg, cs, _chaser_step(rng),
                     MAX_ITERATIONS["trap"])


def _busy(rng: np.random.Generator) -> Doc:
    lay = _Layout(_room(rng))
    ts, tg, cs = _robots(rng, lay)
    statics = []
    for _ in range(int(rng.integers(0, 5))):
        size = rng.uniform(6.0, 16.0)
        s = lay.place_static(rng, partial(_convex_shape, rng, size=size))
        if s is not None:
            statics.append(s)
    n_dyn = int(rng.integers(10, 26))
    dynamics = []
    for _ in range(n_dyn):
        d = lay.place_dynamic(rng, lambda c: _small_moving_shape(rng, c),
                              rng.uniform(0.2, 0.8) * TARGET_STEP)
        if d is not None:
            dynamics.append(d)
    if len(dynamics) < 10:
        raise _Retry
    return _document(lay.room, statics, dynamics, ts, tg, cs, _chaser_step(rng),
                     MAX_ITERATIONS["busy"])


def _maze(rng: np.random.Generator) -> Doc:
    room = _room(rng, 180.0, 160.0)
    lay = _Layout(room)
    vertical = bool(rng.random() < 0.5)  # walls parallel to the y axis (across x) or to x
    if vertical:
        umin, umax, vmin, vmax = room["xmin"], room["xmax"], room["ymin"], room["ymax"]
    else:
        umin, umax, vmin, vmax = room["ymin"], room["ymax"], room["xmin"], room["xmax"]
    thick = rng.uniform(3.0, 6.0)
    spacing = rng.uniform(26.0, 45.0)  # wall to wall: corridors ≥ 20 wide
    walls_u: list[float] = []
    u = umin + spacing
    while u + thick <= umax - 20.0:
        walls_u.append(u)
        u += spacing
    if len(walls_u) < 2:
        raise _Retry

    def rect(u0: float, u1: float, v0: float, v1: float) -> Doc:
        if vertical:
            return {"type": "rectangle", "min": _pt((u0, v0)), "max": _pt((u1, v1))}
        return {"type": "rectangle", "min": _pt((v0, u0)), "max": _pt((v1, u1))}

    statics = []
    for i, u0 in enumerate(walls_u):
        # a wide opening at alternating ends (a serpentine), a narrow gap at the other end, and
        # sometimes an opening in the middle
        wide, narrow = rng.uniform(14.0, 26.0), rng.uniform(GAP + 0.5, 10.0)
        lo, hi = (narrow, wide) if i % 2 == 0 else (wide, narrow)
        cuts = [(vmin, vmin + lo), (vmax - hi, vmax)]
        if rng.random() < 0.5:
            w = rng.uniform(12.0, 22.0)
            c = rng.uniform(vmin + lo + 20.0 + w / 2, vmax - hi - 20.0 - w / 2) \
                if vmax - hi - vmin - lo > 40.0 + w else None
            if c is not None:
                cuts.insert(1, (c - w / 2, c + w / 2))
        for (_, a), (b, _) in zip(cuts[:-1], cuts[1:], strict=True):
            if b - a >= 10.0:
                s = rect(u0, u0 + thick, a, b)
                statics.append(s)
                lay.static.append(shape_geo(s))
    # robots in the corridors: the target and the chaser in different corridors
    corridors = [(umin, walls_u[0])] + [(a + thick, b) for a, b in zip(walls_u[:-1], walls_u[1:], strict=True)] \
        + [(walls_u[-1] + thick, umax)]
    n = len(corridors)

    def in_corridor(k: int) -> PointTest:
        a, b = corridors[k]

        def ok(p: tuple[float, ...]) -> bool:
            pu = p[0] if vertical else p[1]
            return a + GAP <= pu <= b - GAP
        return ok

    order = rng.permutation(n)
    ts = lay.free_point(rng, in_corridor(int(order[0])))
    tg = lay.free_point(rng, lambda p: in_corridor(int(order[1 % n]))(p) and _dist(p, ts) >= 40.0)
    cs = lay.free_point(rng, lambda p: in_corridor(int(order[2 % n]))(p) and _dist(p, ts) >= 30.0)
    return _document(room, statics, [], ts, tg, cs, _chaser_step(rng), MAX_ITERATIONS["maze"])


_BUILDERS: dict[str, Callable[[np.random.Generator], Doc]] = {
    "open": _open, "trap": _trap, "busy": _busy, "maze": _maze,
}


# --------------------------------------------------------------------------- validation


def validate_case(doc: Doc) -> None:
    """Check a generated case by geometry; raise ``ValueError`` naming the problem.

    The gaps of the module docstring (≥ GAP between static obstacles, from the walls, and from
    the starts and the goal), starts and goal inside the room and ≥ DYNAMIC_START_GAP from every
    dynamic obstacle at iteration 0, dynamic shapes inside the room, simple polygons, step and
    speed ratios.
    """
    room = doc["room"]
    lay = _Layout(room)
    statics = [shape_geo(s) for s in doc.get("static_obstacles", [])]
    dynamics = [shape_geo(d["shape"]) for d in doc.get("dynamic_obstacles", [])]
    for i, s in enumerate(doc.get("static_obstacles", [])):
        if s["type"] == "polygon":
            poly = statics[i].geom
            if len(s["points"]) < 3 or not isinstance(poly, Polygon) or not poly.is_valid or not poly.exterior.is_simple:
                raise ValueError(f"static_obstacles[{i}]: polygon not simple")
        if not lay.inside(statics[i], GAP - 1e-9):
            raise ValueError(f"static_obstacles[{i}]: closer than {GAP} to the walls")
        for j in range(i):
            if statics[i].distance(statics[j]) < GAP - 1e-9:
                raise ValueError(f"static_obstacles[{i}] and [{j}]: closer than {GAP}")
    for j, d in enumerate(doc.get("dynamic_obstacles", [])):
        if not lay.inside(dynamics[j], 0.0):
            raise ValueError(f"dynamic_obstacles[{j}]: outside the room")
        if not 0.0 < d["speed"] <= 0.8 * doc["target"]["step"] + 1e-9:
            raise ValueError(f"dynamic_obstacles[{j}].speed: not in (0, 0.8 x target step]")
    points = {"target.start": doc["target"]["start"], "target.goal": doc["target"]["goal"],
              "chaser.start": doc["chaser"]["start"]}
    for name, p in points.items():
        g = _Geo(Point(p))
        if not lay.inside(g, 0.0):
            raise ValueError(f"{name}: outside the room")
        for i, s in enumerate(statics):
            if g.distance(s) < GAP - 1e-9:
                raise ValueError(f"{name}: closer than {GAP} to static_obstacles[{i}]")
        for j, s in enumerate(dynamics):
            if g.distance(s) < DYNAMIC_START_GAP:
                raise ValueError(f"{name}: closer than {DYNAMIC_START_GAP} to dynamic_obstacles[{j}]")
    if doc["chaser"]["step"] < 1.3 * doc["target"]["step"] - 1e-9:
        raise ValueError("chaser.step: not at least 1.3 x target step")
    w, h = room["xmax"] - room["xmin"], room["ymax"] - room["ymin"]
    if not (0 < w <= MAX_ROOM[0] and 0 < h <= MAX_ROOM[1]):
        raise ValueError("room: size out of range")


# --------------------------------------------------------------------------- public


def _u64(v: int) -> int:
    return int(v) & 0xFFFFFFFFFFFFFFFF


def generate(family: str, count: int, seed: int) -> list[Doc]:
    """``count`` scenario documents of ``family`` (one of :data:`FAMILIES`) from ``seed``.

    Case ``i`` is named ``f"{family}-{i:04d}"`` and carries its own planner ``seed`` (distinct
    within the call); it depends only on ``(family, seed, i)``.
    """
    if family not in _BUILDERS:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(FAMILIES)}")
    if count < 0:
        raise ValueError("count must be >= 0")
    fam = FAMILIES.index(family)
    base = int(np.random.SeedSequence([_u64(seed), fam]).generate_state(1, np.uint32)[0]) >> 1
    out = []
    for i in range(count):
        for attempt in range(_ATTEMPTS):
            rng = np.random.default_rng(np.random.SeedSequence([_u64(seed), fam, i, attempt]))
            try:
                doc = _BUILDERS[family](rng)
                validate_case(doc)
            except (_Retry, ValueError):
                continue
            break
        else:  # pragma: no cover - the families are sized so this does not happen
            raise RuntimeError(f"could not generate {family} case {i} for seed {seed}")
        doc["name"] = f"{family}-{i:04d}"
        doc["seed"] = (base + i) % (2**31)
        out.append(doc)
    return out
