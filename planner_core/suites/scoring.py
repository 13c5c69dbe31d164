"""Scoring of finished runs and bench-row aggregation (docs/benchmarks.md#metrics and docs/knowledge.md#the-hindsight-lower-bound): pure functions of result
documents, shared by ``pathchase bench`` (``clients/bench.py``) and the service's sweeps
(``service/sweeps.py``), so a number means the same wherever it is computed.

Every result is scored independently of the planner's own metrics:

* **collisions** are recounted with this module's own geometry (:func:`recount`): circles
  exact, polygons and rectangles with shapely, dynamic obstacles placed by the result's
  offsets; touching counts (docs/scenario.md#words);
* **success**: captured, and neither robot collided;
* **capture ratio**: capture iteration / the hindsight lower bound
  (:func:`planner_core.geometry.geodesic.hindsight_lower_bound`, on the target's trajectory);
* **path ratio** (static targets only): (chaser path length + its final distance to the goal)
  / a reference optimum (given by the caller, else the geodesic). The final distance is added
  so that stopping ``capture_radius`` short is not scored as a shorter path.

Aggregation (:func:`summarise`) gives the docs/benchmarks.md#metrics fields of one group of run records;
:func:`bootstrap_mean_ci` a mean with its 95 % percentile-bootstrap interval from a fixed seed
(the same records always give the same interval).
"""

from __future__ import annotations

import functools
import json
import math
import statistics
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

if TYPE_CHECKING:
    from planner_core.geometry.geodesic import Geodesic

EPS = 1e-9
#: Bootstrap: resamples and the fixed seed (a row's interval must not change between requests).
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 20240607


# ============================================================================ independent recount


def _circle_dist(pts: np.ndarray, center: np.ndarray, r: float) -> np.ndarray:
    return cast("np.ndarray", np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]) - r)


def _circle_seg_dist(a: np.ndarray, b: np.ndarray, center: np.ndarray, r: float) -> np.ndarray:
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, np.einsum("ij,ij->i", center - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * d
    return cast("np.ndarray", np.hypot(q[:, 0] - center[0], q[:, 1] - center[1]) - r)


def _poly_of(shape: Mapping[str, Any]) -> Any:
    import shapely

    if shape["type"] == "rectangle":
        return shapely.box(*shape["min"], *shape["max"])
    return shapely.Polygon(shape["points"])


def _segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shapely segments a[i] → b[i]; a point where the robot did not move."""
    import shapely

    moving = np.any(a != b, axis=1)
    segs = np.empty(len(a), dtype=object)
    if moving.any():
        segs[moving] = shapely.linestrings(np.stack([a[moving], b[moving]], axis=1))
    if (~moving).any():
        segs[~moving] = shapely.points(b[~moving])
    return segs


@dataclass(frozen=True)
class _RecountMap:
    """A scenario's obstacles as :func:`recount` measures them, built by this module's own
    geometry: the static circles' centres and radii, the other static shapes in an STRtree, and
    each moving shape (a circle's centre and radius, or its prepared polygon)."""

    centers: np.ndarray
    radii: np.ndarray
    tree: Any
    dynamic: tuple[tuple[np.ndarray, float] | Any, ...]


@functools.lru_cache(maxsize=16)
def _recount_map(key: str) -> _RecountMap:
    """The :class:`_RecountMap` of ``key`` (the JSON of the static shapes and the moving shapes):
    the runs of one map (a sweep's seeds, a bench case's planners) measure against one."""
    import shapely

    statics, moving = json.loads(key)
    circles = [s for s in statics if s["type"] == "circle"]
    polys = [_poly_of(s) for s in statics if s["type"] != "circle"]
    dynamic: list[tuple[np.ndarray, float] | Any] = []
    for shape in moving:
        if shape["type"] == "circle":
            dynamic.append((np.asarray(shape["center"], dtype=float), float(shape["radius"])))
        else:
            g = _poly_of(shape)
            shapely.prepare(g)
            dynamic.append(g)
    return _RecountMap(centers=np.array([c["center"] for c in circles], dtype=float).reshape(-1, 2),
                       radii=np.array([c["radius"] for c in circles], dtype=float),
                       tree=shapely.STRtree(np.asarray(polys, dtype=object)) if polys else None,
                       dynamic=tuple(dynamic))


def recount(result: Mapping[str, Any], robot: str = "chaser") -> tuple[int, float | None]:
    """(iterations with a collision, minimum clearance) of ``robot``, by this module's geometry.

    A collision at iteration k (docs/scenario.md#words): the position outside the room, or inside or on an
    obstacle (dynamic ones translated by the result's offsets at k), or (k ≥ 1) the segment of
    iteration k meeting a static obstacle or a dynamic one where it is at the end of k. Circles
    are exact discs; distances within 1e-9 count as touching.
    """
    return recount_robots(result, (robot,))[robot]


def recount_robots(result: Mapping[str, Any], robots: Sequence[str] = ("chaser", "target")
                   ) -> dict[str, tuple[int, float | None]]:
    """:func:`recount` of each of ``robots``, measured together: their positions and segments
    go through each obstacle's test in one array (a segment never joins two robots' paths)."""
    import shapely

    sc = result["scenario"]
    paths = [np.asarray(result["trajectories"][r], dtype=float).reshape(-1, 2) for r in robots]
    sizes = [len(p) for p in paths]
    path = np.concatenate(paths) if paths else np.zeros((0, 2))
    n = len(path)
    # segment k of a robot ends at its position k (k >= 1): ``ends`` indexes those positions in ``path``
    first = np.cumsum([0, *sizes])[:-1]
    ends = np.concatenate([f + np.arange(1, m) for f, m in zip(first, sizes, strict=True)]).astype(int) if n else np.zeros(0, int)
    a, b = path[ends - 1], path[ends]
    room = sc["room"]
    hit = ~((path[:, 0] >= room["xmin"]) & (path[:, 0] <= room["xmax"])
            & (path[:, 1] >= room["ymin"]) & (path[:, 1] <= room["ymax"]))
    clear = np.full(n, np.inf)
    dyns = sc.get("dynamic_obstacles") or []
    world = _recount_map(json.dumps([sc.get("static_obstacles") or [], [d["shape"] for d in dyns]]))
    segs = len(ends) > 0
    for j in range(len(world.radii)):
        clear = np.minimum(clear, _circle_dist(path, world.centers[j], world.radii[j]))
        if segs:
            hit[ends] |= _circle_seg_dist(a, b, world.centers[j], world.radii[j]) <= EPS
    if world.tree is not None and n:
        _, dist = world.tree.query_nearest(shapely.points(path), return_distance=True, all_matches=False)
        clear = np.minimum(clear, dist)
        if segs:
            qi, _ = world.tree.query(_segments(a, b), predicate="dwithin", distance=EPS)
            hit[ends[np.unique(qi)]] = True
    hit |= clear <= EPS
    offsets = result.get("dynamic_obstacle_offsets") or []
    for j, shape in enumerate(world.dynamic):
        off_j = np.asarray(offsets[j], dtype=float).reshape(-1, 2)
        off = np.concatenate([off_j[:m] for m in sizes]) if n else np.zeros((0, 2))
        local = path - off
        if isinstance(shape, tuple):
            cen, r = shape
            dp = _circle_dist(local, cen, r)
            ds = _circle_seg_dist(a - off[ends], local[ends], cen, r) if segs else np.zeros(0)
        else:
            dp = shapely.distance(shapely.points(local), shape) if n else np.zeros(0)
            ds = shapely.distance(_segments(a - off[ends], local[ends]), shape) if segs else np.zeros(0)
        clear = np.minimum(clear, dp)
        hit |= dp <= EPS
        if segs:
            hit[ends] |= ds <= EPS
    out: dict[str, tuple[int, float | None]] = {}
    for robot, f, m in zip(robots, first, sizes, strict=True):
        c = clear[f:f + m]
        low = float(c.min()) if m and np.isfinite(c).any() else None
        out[robot] = (int(hit[f:f + m].sum()), None if low is None else max(low, 0.0))
    return out


# ============================================================================ geodesics


class GeodesicCache:
    """Geodesics of the static worlds seen so far, keyed by room and static obstacles: every
    planner and seed of one scenario asks about the same world (a visibility graph each)."""

    def __init__(self, size: int = 8) -> None:
        """A cache of at most ``size`` worlds (emptied when full)."""
        self.size = size
        self._worlds: dict[str, tuple[Geodesic, dict[tuple[float, ...], float]]] = {}

    @staticmethod
    def key(scenario: Mapping[str, Any]) -> str:
        """The cache key of a scenario document: its room and static obstacles as JSON."""
        return json.dumps([scenario["room"], scenario.get("static_obstacles") or []], sort_keys=True)

    def geodesic(self, scenario: Mapping[str, Any]) -> Geodesic:
        """The geodesic graph of the scenario document's static world."""
        return self._entry(scenario)[0]

    def _entry(self, scenario: Mapping[str, Any]) -> tuple[Geodesic, dict[tuple[float, ...], float]]:
        key = self.key(scenario)
        if key not in self._worlds:
            from planner_core.documents import parse_scenario
            from planner_core.geometry.geodesic import Geodesic

            if len(self._worlds) >= self.size:
                self._worlds.clear()
            sc = parse_scenario(scenario)
            r = sc.room
            self._worlds[key] = (Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax)), {})
        return self._worlds[key]

    def distance(self, scenario: Mapping[str, Any], a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray
                 ) -> float:
        """The geodesic distance a → b in the scenario document's static world (memoised)."""
        geo, memo = self._entry(scenario)
        k = (float(a[0]), float(a[1]), float(b[0]), float(b[1]))
        if k not in memo:
            memo[k] = geo.distance(a, b)
        return memo[k]


_DEFAULT_CACHE = GeodesicCache()


def lower_bound(result: Mapping[str, Any], cache: GeodesicCache | None = None) -> int | None:
    """docs/knowledge.md#the-hindsight-lower-bound on the run's target trajectory (a static target needs one geodesic only)."""
    from planner_core.geometry.geodesic import hindsight_lower_bound

    cache = cache or _DEFAULT_CACHE
    sc = result["scenario"]
    step, radius = float(sc["chaser"]["step"]), float(sc["capture_radius"])
    start = sc["chaser"]["start"]
    traj = np.asarray(result["trajectories"]["target"], dtype=float)
    if np.all(traj == traj[0]):
        d = cache.distance(sc, start, traj[0])
        if not math.isfinite(d):
            return None
        k = max(0, math.ceil((d - radius - 1e-9) / step))
        return k if k < len(traj) else None
    return hindsight_lower_bound(cache.geodesic(sc), start, traj, step, radius)


def static_target(scenario: Mapping[str, Any]) -> bool:
    """Whether the scenario document's target stays at its start (start = goal, no route or
    track) and no obstacle moves."""
    t = scenario["target"]
    if t.get("route") or t.get("track") or "goal" not in t:
        return False
    return list(t["start"]) == list(t["goal"]) and not scenario.get("dynamic_obstacles")


def path_ratio(path_length: float, final_distance: float, reference: float | None) -> float | None:
    """(path length + final distance to the goal) / reference, when the reference is usable."""
    if reference is None or not math.isfinite(reference) or reference <= 0:
        return None
    return (path_length + final_distance) / reference


def score_result(result: Mapping[str, Any], *, reference: float | None = None, reference_kind: str | None = None,
                 cache: GeodesicCache | None = None) -> dict[str, Any]:
    """One finished run's record: outcome, recounted collisions, the hindsight lower bound and ratios,
    path length and smoothness, timing. ``reference``: the static target's reference optimum
    path length (else the geodesic is used, ``reference_kind`` ``"geodesic"``)."""
    sc = result["scenario"]
    outcome = result["outcome"]
    iterations = int(result["iterations"])
    counts = recount_robots(result, ("chaser", "target"))
    collisions, clearance = counts["chaser"]
    t_collisions, _ = counts["target"]
    captured = outcome == "captured"
    success = captured and collisions == 0 and t_collisions == 0
    cap = result.get("capture_iteration")
    lb = lower_bound(result, cache) if captured else None
    ratio = None
    if captured and lb is not None:
        ratio = 1.0 if lb == 0 else cast(int, cap) / lb  # a captured result has its capture iteration
    path = np.asarray(result["trajectories"]["chaser"], dtype=float)
    length = float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0
    goal = np.asarray(sc["target"]["goal"], dtype=float)
    final_distance = float(np.hypot(*(path[-1] - goal)))
    ratio_p = None
    static = static_target(sc)
    if static and success:
        if reference is None:
            reference = (cache or _DEFAULT_CACHE).distance(sc, sc["chaser"]["start"], goal)
            reference_kind = "geodesic"
        ratio_p = path_ratio(length, final_distance, reference)
    wall = float(result.get("elapsed_s") or 0.0)
    planner = sc.get("planner") or {}
    statics, dynamics = len(sc.get("static_obstacles") or []), len(sc.get("dynamic_obstacles") or [])
    return {
        "planner": planner.get("algorithm", "pso-ba"),
        "knowledge": planner.get("knowledge", "sensors"),
        "aim": planner.get("aim", "target"),
        "obstacles": statics + dynamics,
        "static_obstacles": statics,
        "dynamic_obstacles": dynamics,
        "static_target": static,
        "outcome": outcome,
        "error": result.get("error"),
        "iterations": iterations,
        "capture_iteration": cap,
        "lower_bound": lb,
        "capture_ratio": ratio,
        "collisions": collisions,
        "target_collisions": t_collisions,
        "planner_collisions": int(result["metrics"]["chaser"]["collisions"]),
        "success": success,
        "path_length": length,
        "final_distance": final_distance,
        "reference_length": reference,
        "reference_kind": reference_kind,
        "path_ratio": ratio_p,
        "smoothness_deg": float(result["metrics"]["chaser"]["smoothness_deg"]),
        "min_clearance": clearance,
        "wall_s": wall,
        "iteration_ms": 1000.0 * wall / max(iterations, 1),
        "modes": dict(Counter(result.get("modes", {}).get("chaser", []))),
    }


# ============================================================================ aggregation


def _finite(values: Iterable[float | None]) -> list[float]:
    return [float(x) for x in values if x is not None and math.isfinite(float(x))]


def _mean(values: Iterable[float | None]) -> float | None:
    v = _finite(values)
    return sum(v) / len(v) if v else None


def median(values: Iterable[float | None]) -> float | None:
    """The median of the finite values (None without any)."""
    v = _finite(values)
    return statistics.median(v) if v else None


def _common(values: Iterable[Any]) -> Any:
    """The value all records share, else None (a group that mixes them)."""
    seen = set(values)
    return seen.pop() if len(seen) == 1 else None


def summarise(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The docs/benchmarks.md#metrics fields of one group of run records (as :func:`score_result` gives them;
    a run without a result has ``outcome`` ``"failed"`` and ``None`` ratios)."""
    n = len(records)
    return {
        "runs": n,
        "success_rate": sum(bool(r["success"]) for r in records) / n if n else None,
        "collisions": int(sum(r["collisions"] or 0 for r in records)),
        "median_capture_ratio": median(r["capture_ratio"] for r in records),
        "mean_capture_ratio": _mean(r["capture_ratio"] for r in records),
        "worst_capture_ratio": max(_finite(r["capture_ratio"] for r in records), default=None),
        "median_path_ratio": median(r["path_ratio"] for r in records),
        "median_wall_s": median(r["wall_s"] for r in records),
        "median_iteration_ms": median(r["iteration_ms"] for r in records),
        "median_loop_ms": median(r.get("loop_ms") for r in records),
        "median_cpu_iteration_ms": median(r.get("cpu_iteration_ms") for r in records),
        "captured": sum(r["outcome"] == "captured" for r in records),
        "timeouts": sum(r["outcome"] == "timeout" for r in records),
        "failed": sum(r["outcome"] == "failed" for r in records),
        "target_collisions": int(sum(r.get("target_collisions") or 0 for r in records)),
        "median_smoothness_deg": median(r["smoothness_deg"] for r in records),
        "min_clearance": min((r["min_clearance"] for r in records if r["min_clearance"] is not None), default=None),
        "median_obstacles": median(r["obstacles"] for r in records),
        "knowledge": _common(r.get("knowledge") for r in records),
        "aim": _common(r.get("aim") for r in records),
    }


def bootstrap_mean_ci(values: Iterable[float | None], *, level: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES,
                      seed: int = BOOTSTRAP_SEED) -> tuple[float | None, list[float] | None]:
    """(mean, [low, high]): the mean of the finite values and its percentile-bootstrap interval
    at ``level``, from a fixed seed (reproducible). One value gives a zero-width interval; none
    gives ``(None, None)``."""
    v = np.asarray(_finite(values), dtype=float)
    if v.size == 0:
        return None, None
    mean = float(v.mean())
    if v.size == 1:
        return mean, [mean, mean]
    rng = np.random.default_rng(seed)
    # chunks of resamples: at most ~1e6 indices in memory at once, whatever the group size
    chunk = max(1, min(resamples, 1_000_000 // v.size))
    means = np.empty(resamples)
    for start in range(0, resamples, chunk):
        k = min(chunk, resamples - start)
        means[start:start + k] = v[rng.integers(0, v.size, size=(k, v.size))].mean(axis=1)
    tail = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [tail, 1.0 - tail])
    return mean, [float(lo), float(hi)]


def with_intervals(row: dict[str, Any], records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``row`` plus the means and 95 % bootstrap intervals of the ratios (capture, path,
    success) over ``records``."""
    for name in ("capture_ratio", "path_ratio"):
        row[f"mean_{name}"], row[f"{name}_ci95"] = bootstrap_mean_ci(r[name] for r in records)
    _, row["success_rate_ci95"] = bootstrap_mean_ci(1.0 if r["success"] else 0.0 for r in records)
    return row


__all__ = [
    "GeodesicCache",
    "bootstrap_mean_ci",
    "lower_bound",
    "median",
    "path_ratio",
    "recount",
    "score_result",
    "static_target",
    "summarise",
    "with_intervals",
]
