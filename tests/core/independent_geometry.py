"""An independent collision and consistency checker for result documents (docs/scenario.md#words, docs/result.md).

Written on purpose WITHOUT the planner's geometry (no ``planner_core.world.truth``, no
``planner_core.documents`` ``.polygon()``): obstacles are built straight from the document's
``scenario`` — polygons and rectangles as shapely geometries, circles analytically (a point at
distance ≤ radius from the centre is a collision; segment–circle distance in closed form).

Collision (docs/scenario.md#words), counted per iteration k = 0 … iterations:

* the robot's position at k lies inside or ON the boundary of an obstacle in its position at
  iteration k (static, or dynamic translated by ``dynamic_obstacle_offsets[j][k]``), or outside
  the room (strictly outside: the room's boundary is inside);
* or (k ≥ 1) the segment from the position at k−1 to the position at k passes through or touches
  a static obstacle, or a dynamic obstacle in its position at the end of iteration k.

"Touching" is judged with a tolerance :data:`EPS` (1e-9) in the planner's disfavour: a distance
≤ EPS counts.

Dynamic obstacles' offsets are also recomputed here from equations (7)–(8) with reflection off
the room's walls (:func:`recompute_offsets`) and compared with the document's.

Usable from the tests (``import independent_geometry``) and from ``scripts/sweep.py``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import shapely
from shapely.geometry import Polygon, box

EPS = 1e-9
OFFSET_TOL = 1e-6
ROBOTS = ("target", "chaser")
OUTCOMES = ("captured", "timeout", "failed")
METHOD_MODES = ("pso-ba", "oda")

__all__ = [
    "EPS",
    "recompute_offsets",
    "document_offsets",
    "collision_details",
    "collision_iterations",
    "count_collisions",
    "max_step",
    "path_length",
    "smoothness_deg",
    "point_clearance",
    "check_document",
]


# --------------------------------------------------------------------------- shapes


class _Shape:
    """One obstacle shape at its scenario position; queries take per-row translations."""

    def __init__(self, shape: Mapping):
        t = shape["type"]
        self.kind = t
        if t == "circle":
            self.center = np.asarray(shape["center"], dtype=float)
            self.radius = float(shape["radius"])
            self.bbox = (self.center[0] - self.radius, self.center[1] - self.radius,
                         self.center[0] + self.radius, self.center[1] + self.radius)
            self.geom = None
        elif t == "rectangle":
            (x0, y0), (x1, y1) = shape["min"], shape["max"]
            self.geom = box(float(x0), float(y0), float(x1), float(y1))
            self.bbox = (float(x0), float(y0), float(x1), float(y1))
        elif t == "polygon":
            pts = np.asarray(shape["points"], dtype=float)
            self.geom = Polygon(pts)
            self.bbox = (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())
        else:
            raise AssertionError(f"unknown shape type {t!r}")
        if self.geom is not None:
            shapely.prepare(self.geom)

    def point_distance(self, pts: np.ndarray, offs: np.ndarray | None = None) -> np.ndarray:
        """Distance from each point to the shape translated by the matching offset (≤ 0 inside
        for circles; 0 inside for polygons)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if offs is not None:
            pts = pts - np.asarray(offs, dtype=float).reshape(-1, 2)  # move the point, not the shape
        if self.kind == "circle":
            return np.hypot(pts[:, 0] - self.center[0], pts[:, 1] - self.center[1]) - self.radius
        return shapely.distance(shapely.points(pts), self.geom)

    def segment_distance(self, a: np.ndarray, b: np.ndarray,
                         offs: np.ndarray | None = None) -> np.ndarray:
        """Distance from each segment a[i]–b[i] to the shape translated by offs[i]."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        if offs is not None:
            o = np.asarray(offs, dtype=float).reshape(-1, 2)
            a, b = a - o, b - o
        if self.kind == "circle":
            d = b - a
            dd = np.einsum("ij,ij->i", d, d)
            with np.errstate(invalid="ignore", divide="ignore"):
                t = np.where(dd > 0.0, np.einsum("ij,ij->i", self.center - a, d) / dd, 0.0)
            t = np.clip(t, 0.0, 1.0)
            q = a + t[:, None] * d
            return np.hypot(q[:, 0] - self.center[0], q[:, 1] - self.center[1]) - self.radius
        out = np.empty(len(a))
        zero = np.all(a == b, axis=1)
        if zero.any():
            out[zero] = shapely.distance(shapely.points(a[zero]), self.geom)
        if (~zero).any():
            lines = shapely.linestrings(np.stack([a[~zero], b[~zero]], axis=1))
            out[~zero] = shapely.distance(lines, self.geom)
        return out


def _scenario(doc: Mapping) -> Mapping:
    return doc["scenario"] if "scenario" in doc else doc


def _statics(scn: Mapping) -> list[_Shape]:
    return [_Shape(s) for s in scn.get("static_obstacles") or []]


def _dynamics(scn: Mapping) -> list[_Shape]:
    return [_Shape(d["shape"]) for d in scn.get("dynamic_obstacles") or []]


# --------------------------------------------------------------------------- offsets (7)-(8)


def recompute_offsets(scenario: Mapping, iterations: int) -> np.ndarray:
    """Offsets of every dynamic obstacle, shape (n_dyn, iterations + 1, 2), by (7)–(8).

    Each iteration the shape is translated by speed·(cos φ, sin φ); when the translated shape's
    bounding box would leave the room on an axis, the overshoot is mirrored back inside and the
    heading is mirrored on that axis.
    """
    scn = _scenario(scenario)
    room = scn["room"]
    lo = np.array([room["xmin"], room["ymin"]], dtype=float)
    hi = np.array([room["xmax"], room["ymax"]], dtype=float)
    dyn = scn.get("dynamic_obstacles") or []
    out = np.zeros((len(dyn), iterations + 1, 2))
    for j, d in enumerate(dyn):
        sh = _Shape(d["shape"])
        bmin = np.array(sh.bbox[:2])
        bmax = np.array(sh.bbox[2:])
        phi = math.radians(float(d["heading_deg"]))
        speed = float(d["speed"])
        v = np.array([speed * math.cos(phi), speed * math.sin(phi)])
        off = np.zeros(2)
        for k in range(1, iterations + 1):
            off = off + v
            for ax in range(2):
                under = lo[ax] - (bmin[ax] + off[ax])
                over = (bmax[ax] + off[ax]) - hi[ax]
                if under > 0.0:
                    off[ax] += 2.0 * under
                    v[ax] = -v[ax]
                elif over > 0.0:
                    off[ax] -= 2.0 * over
                    v[ax] = -v[ax]
            out[j, k] = off
    return out


def document_offsets(doc: Mapping) -> np.ndarray:
    """The document's ``dynamic_obstacle_offsets`` as an array (n_dyn, iterations + 1, 2)."""
    n_dyn = len(_scenario(doc).get("dynamic_obstacles") or [])
    offs = np.asarray(doc.get("dynamic_obstacle_offsets") or [], dtype=float)
    if n_dyn == 0:
        return np.zeros((0, int(doc["iterations"]) + 1, 2))
    return offs


# --------------------------------------------------------------------------- collisions


def _trajectory(doc: Mapping, robot: str) -> np.ndarray:
    if robot not in ROBOTS:
        raise ValueError(f"robot must be one of {ROBOTS}, not {robot!r}")
    return np.asarray(doc["trajectories"][robot], dtype=float).reshape(-1, 2)


def collision_details(doc: Mapping, robot: str, *, recomputed_offsets: bool = False
                      ) -> dict[int, list[str]]:
    """``{iteration: [reasons]}`` for every iteration with a collision of ``robot`` (docs/scenario.md#words)."""
    scn = _scenario(doc)
    pts = _trajectory(doc, robot)
    n = len(pts)
    room = scn["room"]
    offs = (recompute_offsets(scn, n - 1) if recomputed_offsets else document_offsets(doc))
    found: dict[int, list[str]] = {}

    def mark(mask: np.ndarray, why: str, first_k: int = 0) -> None:
        for k in np.flatnonzero(mask):
            found.setdefault(int(k) + first_k, []).append(why)

    outside = ((pts[:, 0] < room["xmin"]) | (pts[:, 0] > room["xmax"])
               | (pts[:, 1] < room["ymin"]) | (pts[:, 1] > room["ymax"]))
    mark(outside, "outside the room")
    a, b = pts[:-1], pts[1:]
    for i, s in enumerate(_statics(scn)):
        mark(s.point_distance(pts) <= EPS, f"position in static_obstacles[{i}]")
        if n > 1:
            mark(s.segment_distance(a, b) <= EPS, f"segment through static_obstacles[{i}]", 1)
    for j, s in enumerate(_dynamics(scn)):
        o = offs[j, :n]
        mark(s.point_distance(pts, o) <= EPS, f"position in dynamic_obstacles[{j}]")
        if n > 1:
            mark(s.segment_distance(a, b, o[1:]) <= EPS,
                 f"segment through dynamic_obstacles[{j}]", 1)
    return dict(sorted(found.items()))


def collision_iterations(doc: Mapping, robot: str, **kw) -> list[int]:
    """The iterations at which ``robot`` collides (docs/scenario.md#words)."""
    return list(collision_details(doc, robot, **kw))


def count_collisions(doc: Mapping, robot: str, **kw) -> int:
    """Number of iterations with a collision of ``robot``, as docs/result.md's ``collisions``."""
    return len(collision_details(doc, robot, **kw))


def point_clearance(doc: Mapping, robot: str) -> float:
    """Smallest distance from the robot's positions to any obstacle in its position at that
    iteration (negative for circles it is inside; walls not counted); inf without obstacles."""
    scn = _scenario(doc)
    pts = _trajectory(doc, robot)
    offs = document_offsets(doc)
    best = math.inf
    for s in _statics(scn):
        best = min(best, float(s.point_distance(pts).min()))
    for j, s in enumerate(_dynamics(scn)):
        best = min(best, float(s.point_distance(pts, offs[j, :len(pts)]).min()))
    return best


# --------------------------------------------------------------------------- motion


def _steps(doc: Mapping, robot: str) -> np.ndarray:
    pts = _trajectory(doc, robot)
    return np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)


def max_step(doc: Mapping, robot: str) -> float:
    """The longest single move of ``robot`` (0 if it never moved)."""
    s = _steps(doc, robot)
    return float(s.max()) if len(s) else 0.0


def path_length(doc: Mapping, robot: str) -> float:
    """Equation (2): the sum of the segment lengths."""
    return float(_steps(doc, robot).sum())


def smoothness_deg(doc: Mapping, robot: str) -> float:
    """Sum of absolute heading changes between consecutive (non-zero) moves, in degrees."""
    d = np.diff(_trajectory(doc, robot), axis=0)
    d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-12]
    if len(d) < 2:
        return 0.0
    h = np.arctan2(d[:, 1], d[:, 0])
    dh = (np.diff(h) + math.pi) % (2 * math.pi) - math.pi
    return float(np.degrees(np.abs(dh)).sum())


# --------------------------------------------------------------------------- consistency


def _close(a: float, b: float, rel: float = 1e-6, abs_: float = 1e-6) -> bool:
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=abs_)


def check_document(doc: Mapping) -> None:
    """Assert that a result document is consistent with docs/result.md (raises AssertionError)."""
    assert doc.get("schema") == "pathchase.result/1", f"schema is {doc.get('schema')!r}"
    scn = doc["scenario"]
    for key in ("room", "target", "chaser", "capture_radius", "max_iterations"):
        assert key in scn, f"scenario.{key} missing (defaults must be filled in)"
    outcome = doc["outcome"]
    assert outcome in OUTCOMES, f"outcome {outcome!r} not in {OUTCOMES}"
    n = doc["iterations"]
    assert isinstance(n, int) and n >= 0, f"iterations {n!r}"
    assert n <= scn["max_iterations"], f"iterations {n} > max_iterations {scn['max_iterations']}"

    traj = {}
    for robot in ROBOTS:
        t = np.asarray(doc["trajectories"][robot], dtype=float)
        assert t.shape == (n + 1, 2), f"trajectories.{robot} has shape {t.shape}, not {(n + 1, 2)}"
        assert np.all(np.isfinite(t)), f"trajectories.{robot} has non-finite numbers"
        start = np.asarray(scn[robot]["start"], dtype=float)
        assert np.allclose(t[0], start, rtol=0, atol=1e-9), \
            f"trajectories.{robot}[0] = {t[0].tolist()} is not the start {start.tolist()}"
        traj[robot] = t

    n_dyn = len(scn.get("dynamic_obstacles") or [])
    raw = doc.get("dynamic_obstacle_offsets")
    assert raw is not None, "dynamic_obstacle_offsets missing"
    offs = np.asarray(raw, dtype=float)
    if n_dyn == 0:
        assert offs.size == 0, "dynamic_obstacle_offsets not empty without dynamic obstacles"
    else:
        assert offs.shape == (n_dyn, n + 1, 2), \
            f"dynamic_obstacle_offsets has shape {offs.shape}, not {(n_dyn, n + 1, 2)}"
        assert np.all(offs[:, 0] == 0.0), "dynamic_obstacle_offsets[j][0] is not [0, 0]"
        mine = recompute_offsets(scn, n)
        err = np.abs(mine - offs).max(axis=2)  # (n_dyn, n + 1)
        if err.max() > OFFSET_TOL:
            j, k = np.unravel_index(int(np.argmax(err > OFFSET_TOL)), err.shape)
            raise AssertionError(
                f"dynamic_obstacle_offsets[{j}][{k}] = {offs[j, k].tolist()} but (7)-(8) with "
                f"reflection give {mine[j, k].tolist()}")

    modes = doc.get("modes")
    assert isinstance(modes, Mapping), "modes missing"
    for robot, planner_key in (("target", "target_planner"), ("chaser", "planner")):
        m = modes[robot]
        assert len(m) == n, f"modes.{robot} has {len(m)} entries, not {n}"
        algorithm = (scn.get(planner_key) or {}).get("algorithm", "pso-ba")
        allowed = set(METHOD_MODES) | {algorithm}
        track = (scn["target"].get("track") or []) if robot == "target" else []
        if track:
            # a recorded track is followed exactly, one point per iteration (docs/scenario.md)
            allowed.add("track")
            upto = min(len(track), n)
            got = np.asarray(doc["trajectories"]["target"][1 : upto + 1], dtype=float)
            assert np.array_equal(got, np.asarray(track[:upto], dtype=float)), "the target left its track"
            assert all(x == "track" for x in m[:upto]), "a move along the track is not mode 'track'"
        bad = sorted(set(m) - allowed)
        assert not bad, f"modes.{robot} has values {bad} outside {sorted(allowed)}"

    radius = float(scn["capture_radius"])
    gap = np.hypot(*(traj["chaser"] - traj["target"]).T)
    within = np.flatnonzero(gap <= radius + EPS)
    if outcome == "captured":
        assert doc["capture_iteration"] == n, \
            f"capture_iteration {doc['capture_iteration']} != iterations {n}"
        assert gap[n] <= radius + EPS, f"captured but the robots are {gap[n]} apart at the end"
        early = within[within < n]
        early = early[gap[early] <= radius - EPS]
        assert len(early) == 0, f"within capture_radius already at iteration {int(early[0])}"
    else:
        assert doc.get("capture_iteration") is None, \
            f"{outcome} with capture_iteration {doc.get('capture_iteration')}"
        strict = within[gap[within] <= radius - EPS]
        assert len(strict) == 0, f"{outcome} but within capture_radius at iteration {int(strict[0])}"
        if outcome == "timeout":
            assert n == scn["max_iterations"], f"timeout after {n} < max_iterations iterations"
        else:
            assert doc.get("error"), "failed without an error reason"

    metrics = doc["metrics"]
    for robot in ROBOTS:
        m = metrics[robot]
        for key in ("path_length", "smoothness_deg", "min_clearance", "collisions"):
            assert key in m, f"metrics.{robot}.{key} missing"
        assert _close(m["path_length"], path_length(doc, robot)), \
            f"metrics.{robot}.path_length {m['path_length']} != sum of segments " \
            f"{path_length(doc, robot)}"
        mine = count_collisions(doc, robot)
        assert m["collisions"] == mine, \
            f"metrics.{robot}.collisions {m['collisions']} != independent count {mine} " \
            f"(iterations {collision_iterations(doc, robot)[:10]})"
        clear = point_clearance(doc, robot)
        if math.isfinite(clear) and m["min_clearance"] is not None:
            assert m["min_clearance"] <= clear + 1e-6, \
                f"metrics.{robot}.min_clearance {m['min_clearance']} > the clearance of its " \
                f"positions {clear}"
    assert isinstance(doc.get("elapsed_s"), (int, float)) and doc["elapsed_s"] >= 0, "elapsed_s"
