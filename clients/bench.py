"""``pathchase bench``: suites of scenarios run with several planners side by side.

Spec §4 (the command), §7 (the rows) and §8 (the hindsight lower bound). One *case* is a
scenario document; one *run* is a case with ``planner.algorithm`` set to one planner (only the
chaser's planner changes; the target keeps the paper's method, so within a case every planner
chases the same target). Runs go to ``--jobs N`` local processes or, with ``--server URL``, to
the service's workers (``POST /v1/jobs``, poll ``GET /v1/jobs/{id}``, ``GET …/result``): the
chase is deterministic, so both give the same numbers apart from the times.

Every result is scored here, independently of the planner's own metrics:

* **collisions** are recounted with this module's own geometry (:func:`recount`): circles
  exact, polygons and rectangles with shapely, dynamic obstacles placed by the result's
  offsets; touching counts (spec §1);
* **success**: captured, and neither robot collided;
* **capture ratio**: capture iteration / the §8 lower bound
  (:func:`planner_core.geodesic.hindsight_lower_bound`, computed on the target's trajectory);
* **path ratio** (static targets only): (chaser path length + its final distance to the goal)
  / the reference optimum: the scen file's octile length (Moving AI), the BARN reference
  path's length, or else the geodesic itself. The final distance is added so that stopping
  ``capture_radius`` short is not scored as a shorter path;
* smoothness (the result's), minimum clearance (recounted), wall time (``elapsed_s``: the chase
  of both robots, without the one-off JIT compilation), time per iteration (wall / iterations),
  and, for local runs, the chase loop's own time per iteration (``loop_ms``: without building the
  world and computing the metrics, which ``elapsed_s`` includes).

Suites (:func:`build_suite`): ``paper`` (the paper's Figure 15 scenario, ``count`` seeds),
``random`` (``count`` generated cases, the four families in turn), ``movingai`` (``count``
problems per map, see :func:`movingai_cases`), ``barn`` (the BARN worlds), ``scaling``
(obstacle count 6 → 1000 at constant density, 40 % of them moving or all static, and run
length 100 → 3000 iterations).
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

PLANNER_NAMES: tuple[str, ...] = ("pso-ba", "pso", "ba", "pure-pursuit", "apf", "visibility", "predictive", "predictive-step")
SUITES: tuple[str, ...] = ("paper", "random", "movingai", "barn", "scaling")
DEFAULT_COUNT = {"paper": 10, "random": 20, "movingai": 3, "barn": 5, "scaling": 3}
ROW_KEYS = ("suite", "planner", "knowledge", "aim", "runs", "success_rate", "collisions", "median_capture_ratio",
            "median_path_ratio", "median_wall_s", "median_iteration_ms")
KNOWLEDGE: tuple[str, ...] = ("sensors", "map")  # planner.knowledge (spec §9); the first is the default
AIMS: tuple[str, ...] = ("target", "intercept")  # planner.aim (spec §9); the first is the default
EPS = 1e-9

#: Moving AI: maps bigger than this many cells get problems with optimal length up to
#: BIG_MAP_MAX_OPTIMAL only (a window around start and goal is the room).
BIG_MAP_CELLS = 64 * 64
BIG_MAP_MAX_OPTIMAL = 128.0
MOVINGAI_STEP = 0.25
MOVINGAI_CAPTURE = 0.125
BARN_STEP = 0.05
BARN_CAPTURE = 0.1
SCALING_OBSTACLES = (6, 10, 30, 100, 300, 1000)
SCALING_ITERATIONS = (100, 300, 1000, 3000)


class BenchError(Exception):
    """Bad bench input (exit 2)."""


class ServerError(Exception):
    """The server could not be reached or refused (exit 3)."""


# ============================================================================ cases


@dataclass
class Case:
    suite: str
    name: str
    doc: dict[str, Any]
    group: str = ""
    reference: float | None = None  # reference optimum path length (static target)
    reference_kind: str | None = None  # "octile", "barn", "geodesic"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def static_target(self) -> bool:
        t = self.doc["target"]
        return list(t["start"]) == list(t["goal"]) and not self.doc.get("dynamic_obstacles")

    @property
    def obstacles(self) -> int:
        return len(self.doc.get("static_obstacles") or []) + len(self.doc.get("dynamic_obstacles") or [])


def variant(planner: str, knowledge: str = KNOWLEDGE[0], aim: str = AIMS[0]) -> str:
    """A run's planner label: the algorithm, qualified by knowledge and aim when not the defaults
    (``"visibility:map:intercept"``); tasks carry it as one string."""
    if knowledge == KNOWLEDGE[0] and aim == AIMS[0]:
        return planner
    return f"{planner}:{knowledge}:{aim}"


def parse_variant(label: str) -> tuple[str, str, str]:
    """(algorithm, knowledge, aim) of a planner label of :func:`variant`."""
    parts = label.split(":")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    return label, KNOWLEDGE[0], AIMS[0]


def with_planner(doc: dict[str, Any], planner: str) -> dict[str, Any]:
    """The case's document with the chaser's ``planner.algorithm`` (and, for a qualified label,
    ``planner.knowledge`` and ``planner.aim``) set. The target's planner is left as the case
    has it, so every planner and knowledge value chases the same target."""
    algorithm, knowledge, aim = parse_variant(planner)
    out = json.loads(json.dumps(doc))
    out["planner"] = {**(out.get("planner") or {}), "algorithm": algorithm, "knowledge": knowledge, "aim": aim}
    return out


def variants(planners: Sequence[str], knowledge: Sequence[str] = KNOWLEDGE[:1],
             aims: Sequence[str] = AIMS[:1]) -> list[str]:
    """Every planner under every knowledge value and aim, as planner labels."""
    return [variant(p, kn, a) for p in planners for kn in knowledge for a in aims]


def paper_cases(count: int, seed: int) -> list[Case]:
    from planner_core import scenarios

    out = []
    for i in range(count):
        doc = scenarios.get("paper")
        doc["seed"] = int(seed) + i
        doc["name"] = f"paper-s{seed + i}"
        out.append(Case("paper", doc["name"], doc, group="paper"))
    return out


def random_cases(count: int, seed: int) -> list[Case]:
    from planner_core.generators import FAMILIES, generate

    per = -(-count // len(FAMILIES))
    docs = {f: generate(f, per, seed) for f in FAMILIES}
    out = []
    for i in range(count):
        fam = FAMILIES[i % len(FAMILIES)]
        doc = docs[fam][i // len(FAMILIES)]
        out.append(Case("random", doc["name"], doc, group=fam))
    return out


def find_data(data: str | os.PathLike[str] | None) -> Path:
    """The benchmarks directory: ``data``, ``$PATHCHASE_BENCH_DATA``, or ``../shared/benchmarks``
    from the current directory or from the project."""
    if data:
        if not Path(data).is_dir():
            raise BenchError(f"--data: no benchmark data directory {str(data)!r}")
        return Path(data).resolve()
    cands = []
    if os.environ.get("PATHCHASE_BENCH_DATA"):
        cands.append(os.environ["PATHCHASE_BENCH_DATA"])
    cands += [Path.cwd() / ".." / "shared" / "benchmarks", Path(__file__).resolve().parents[2] / "shared" / "benchmarks"]
    for c in cands:
        p = Path(c)
        if p.is_dir():
            return p.resolve()
    raise BenchError("no benchmark data: give --data DIR (the folder with movingai/ and barn/) or set PATHCHASE_BENCH_DATA")


def movingai_cases(count: int, seed: int, data: Path) -> list[Case]:
    """``count`` problems per map of ``data/movingai`` (see :func:`planner_core.benchmarks.pick_lines`).

    Maps of at most 64 × 64 cells are used whole, with problems from their whole range of
    lengths; on the 512 × 512 maps only problems with an optimal length up to 128 are taken,
    and a window around start and goal (that keeps the optimal length) is the room.
    """
    from planner_core import benchmarks as B

    folder = data / "movingai"
    if not folder.is_dir():
        raise BenchError(f"{folder}: no such directory")
    maps = {p.name: p for p in sorted(folder.glob("*.map"))}
    out = []
    for scen in sorted(folder.glob("*.scen")):
        lines = B.parse_scen(scen)
        if not lines or lines[0].map_name not in maps:
            continue
        grid = B.parse_map(maps[lines[0].map_name])
        big = grid.width * grid.height > BIG_MAP_CELLS
        for ln in B.pick_lines(lines, count, BIG_MAP_MAX_OPTIMAL if big else None):
            doc, meta = B.movingai_scenario(grid, ln, step=MOVINGAI_STEP, capture_radius=MOVINGAI_CAPTURE,
                                            full_below=BIG_MAP_CELLS, seed=int(seed) + ln.index)
            out.append(Case("movingai", doc["name"], doc, group=os.path.splitext(grid.name)[0],
                            reference=meta["optimal"], reference_kind="octile",
                            extra={"window": meta["window"], "bucket": meta["bucket"]}))
    if not out:
        raise BenchError(f"{folder}: no .map/.scen pairs")
    return out


def barn_cases(count: int, seed: int, data: Path) -> list[Case]:
    from planner_core import benchmarks as B

    folder = data / "barn"
    worlds = sorted((folder / "worlds").glob("world_*.world"), key=lambda p: int(p.stem.split("_")[1]))
    if not worlds:
        raise BenchError(f"{folder}/worlds: no BARN worlds")
    out = []
    for w in worlds[: max(count, 0)]:
        n = w.stem.split("_")[1]
        path_file = folder / "path_files" / f"path_{n}.npy"
        path = B.parse_barn_path(path_file) if path_file.exists() else None
        doc, meta = B.barn_scenario(B.parse_barn_world(w), path, name=f"barn-{n}", step=BARN_STEP,
                                    capture_radius=BARN_CAPTURE, seed=int(seed))
        out.append(Case("barn", doc["name"], doc, group="barn", reference=meta["reference_length"],
                        reference_kind="barn" if path is not None else None,
                        extra={"cylinders": meta["cylinders"]}))
    return out


def scaling_world(n_obstacles: int, seed: int, *, max_iterations: int = 1000, slow_chaser: bool = False,
                  moving_share: float = 0.4) -> dict[str, Any]:
    """A paper-like chase with ``n_obstacles`` obstacles (by default 60 % static, 40 % moving,
    as in the paper) at the paper's density (10 obstacles per 200 × 200), so the room grows with
    the count while the robots' distances stay the paper's. Static obstacles keep 6 from each
    other and the walls and 8 from the robots."""
    from planner_core.generators import shape_geo

    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(n_obstacles), 7]))
    n_static = int(round((1.0 - moving_share) * n_obstacles))
    n_dyn = min(500, n_obstacles - n_static)
    side = max(200.0, 200.0 * math.sqrt(n_obstacles / 10.0))
    side = float(math.ceil(side))
    room = {"xmin": 0.0, "ymin": 0.0, "xmax": side, "ymax": side}
    c = side / 2.0
    # the paper's Figure 15 layout (room 200 x 200), about the room's centre
    ts, tg, cs = [c + 20.0, c + 20.0], [c - 80.0, c - 40.0], [c + 60.0, c - 95.0]
    if slow_chaser:  # the iteration axis: a long chase
        ts, tg, cs = [c - 0.4 * side, c - 0.4 * side], [c + 0.4 * side, c + 0.4 * side], [c - 0.35 * side, c - 0.45 * side]
    robots = [np.array(p) for p in (ts, tg, cs)]
    cell = 30.0
    grid: dict[tuple[int, int], list[Any]] = {}

    def neighbours(x: float, y: float) -> Iterator[Any]:
        i, j = int(x // cell), int(y // cell)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                yield from grid.get((i + di, j + dj), [])

    statics: list[dict[str, Any]] = []
    tries = 0
    while len(statics) < n_static and tries < 200 * max(n_static, 1):
        tries += 1
        size = float(rng.uniform(6.0, 16.0))
        x, y = (float(v) for v in rng.uniform(size + 6.0, side - size - 6.0, 2))
        kind = rng.integers(3)
        if kind == 0:
            shape = {"type": "circle", "center": [round(x, 2), round(y, 2)], "radius": round(size / 2, 2)}
        elif kind == 1:
            w, h = rng.uniform(0.4, 1.0, 2) * size
            shape = {"type": "rectangle", "min": [round(x - w / 2, 2), round(y - h / 2, 2)],
                     "max": [round(x + w / 2, 2), round(y + h / 2, 2)]}
        else:
            k = int(rng.integers(3, 7))
            ang = np.sort(rng.uniform(0, 2 * np.pi, k))
            ang = ang if np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi])).max() < np.pi else np.linspace(0, 2 * np.pi, k, endpoint=False)
            pts = [[round(x + size / 2 * math.cos(a), 2), round(y + size / 2 * math.sin(a), 2)] for a in ang]
            shape = {"type": "polygon", "points": pts}
        geo = shape_geo(shape)
        if any(geo.distance(o) < 6.0 for o in neighbours(x, y)):
            continue
        if any(geo.distance(shape_geo({"type": "circle", "center": list(p), "radius": 1e-6})) < 8.0 for p in robots):
            continue
        statics.append(shape)
        grid.setdefault((int(x // cell), int(y // cell)), []).append(geo)
    dynamics: list[dict[str, Any]] = []
    tries = 0
    while len(dynamics) < n_dyn and tries < 200 * max(n_dyn, 1):
        tries += 1
        r = float(rng.uniform(2.0, 4.0))
        x, y = (float(v) for v in rng.uniform(r + 1.0, side - r - 1.0, 2))
        shape = {"type": "circle", "center": [round(x, 2), round(y, 2)], "radius": round(r, 2)}
        geo = shape_geo(shape)
        if any(geo.distance(o) < 2.0 for o in neighbours(x, y)):
            continue
        if any(math.hypot(x - p[0], y - p[1]) < r + 8.0 for p in robots):
            continue
        dynamics.append({"shape": shape, "speed": round(float(rng.uniform(0.3, 0.8)), 2),
                         "heading_deg": round(float(rng.uniform(-180, 180)), 1)})
    return {
        "schema": "pathchase.scenario/1",
        "name": f"scaling-n{n_obstacles}" + ("-static" if moving_share == 0 else "") + (f"-k{max_iterations}" if slow_chaser else ""),
        "room": room,
        "static_obstacles": statics,
        "dynamic_obstacles": dynamics,
        "target": {"start": ts, "goal": tg, "step": 1.0},
        "chaser": {"start": cs, "step": 0.9 if slow_chaser else 1.5},
        "capture_radius": 2.0,
        "max_iterations": int(max_iterations),
        "seed": int(seed),
        "planner": {"algorithm": "pso-ba"},
        "target_planner": {"algorithm": "pso-ba"},
    }


def scaling_cases(count: int, seed: int) -> list[Case]:
    out = []
    for s in range(int(seed), int(seed) + max(count, 1)):
        for n in SCALING_OBSTACLES:
            doc = scaling_world(n, s)
            out.append(Case("scaling", f"{doc['name']}-s{s}", doc, group="obstacles",
                            extra={"axis": "obstacles", "value": n}))
        for n in SCALING_OBSTACLES:
            doc = scaling_world(n, s, moving_share=0.0)
            out.append(Case("scaling", f"{doc['name']}-s{s}", doc, group="static",
                            extra={"axis": "static", "value": n}))
        for k in SCALING_ITERATIONS:
            doc = scaling_world(100, s, max_iterations=k, slow_chaser=True)
            out.append(Case("scaling", f"{doc['name']}-s{s}", doc, group="iterations",
                            extra={"axis": "iterations", "value": k}))
    return out


def build_suite(suite: str, count: int | None = None, seed: int = 0, data: str | os.PathLike[str] | None = None) -> list[Case]:
    """The cases of ``suite`` (see the module docstring)."""
    if suite not in SUITES:
        raise BenchError(f"--suite: unknown suite {suite!r}; expected one of {', '.join(SUITES)}")
    n = DEFAULT_COUNT[suite] if count is None else int(count)
    if n < 1:
        raise BenchError("--count: must be at least 1")
    if suite == "paper":
        return paper_cases(n, seed)
    if suite == "random":
        return random_cases(n, seed)
    if suite == "scaling":
        return scaling_cases(n, seed)
    folder = find_data(data)
    return movingai_cases(n, seed, folder) if suite == "movingai" else barn_cases(n, seed, folder)


# ============================================================================ independent recount


def _circle_dist(pts: np.ndarray, center: np.ndarray, r: float) -> np.ndarray:
    return np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]) - r


def _circle_seg_dist(a: np.ndarray, b: np.ndarray, center: np.ndarray, r: float) -> np.ndarray:
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, np.einsum("ij,ij->i", center - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * d
    return np.hypot(q[:, 0] - center[0], q[:, 1] - center[1]) - r


def _poly_of(shape: dict[str, Any]) -> Any:
    import shapely

    if shape["type"] == "rectangle":
        return shapely.box(*shape["min"], *shape["max"])
    return shapely.Polygon(shape["points"])


def recount(result: dict[str, Any], robot: str = "chaser") -> tuple[int, float | None]:
    """(iterations with a collision, minimum clearance) of ``robot``, by this module's geometry.

    A collision at iteration k (spec §1): the position outside the room, or inside or on an
    obstacle (dynamic ones translated by the result's offsets at k), or (k ≥ 1) the segment of
    iteration k meeting a static obstacle or a dynamic one where it is at the end of k. Circles
    are exact discs; distances within 1e-9 count as touching.
    """
    import shapely

    sc = result["scenario"]
    path = np.asarray(result["trajectories"][robot], dtype=float).reshape(-1, 2)
    n = len(path)
    room = sc["room"]
    hit = ~((path[:, 0] >= room["xmin"]) & (path[:, 0] <= room["xmax"])
            & (path[:, 1] >= room["ymin"]) & (path[:, 1] <= room["ymax"]))
    clear = np.full(n, np.inf)
    a, b = path[:-1], path[1:]
    statics = sc.get("static_obstacles") or []
    circles = [s for s in statics if s["type"] == "circle"]
    polys = [_poly_of(s) for s in statics if s["type"] != "circle"]
    if circles:
        cen = np.array([c["center"] for c in circles], dtype=float)
        rad = np.array([c["radius"] for c in circles], dtype=float)
        for j in range(len(circles)):
            dp = _circle_dist(path, cen[j], rad[j])
            clear = np.minimum(clear, dp)
            if n > 1:
                hit[1:] |= _circle_seg_dist(a, b, cen[j], rad[j]) <= EPS
    if polys:
        geoms = np.asarray(polys, dtype=object)
        tree = shapely.STRtree(geoms)
        pts = shapely.points(path)
        _, dist = tree.query_nearest(pts, return_distance=True, all_matches=False)
        clear = np.minimum(clear, dist)
        if n > 1:
            moving = np.any(a != b, axis=1)
            segs = np.empty(len(a), dtype=object)
            if moving.any():
                segs[moving] = shapely.linestrings(np.stack([a[moving], b[moving]], axis=1))
            if (~moving).any():
                segs[~moving] = shapely.points(b[~moving])
            qi, _ = tree.query(segs, predicate="dwithin", distance=EPS)
            hit[1 + np.unique(qi)] = True
    hit |= clear <= EPS
    offsets = result.get("dynamic_obstacle_offsets") or []
    for j, dyn in enumerate(sc.get("dynamic_obstacles") or []):
        off = np.asarray(offsets[j], dtype=float).reshape(-1, 2)[:n]
        local = path - off
        shape = dyn["shape"]
        if shape["type"] == "circle":
            cen, r = np.asarray(shape["center"], dtype=float), float(shape["radius"])
            dp = _circle_dist(local, cen, r)
            ds = _circle_seg_dist(a - off[1:], local[1:], cen, r) if n > 1 else np.zeros(0)
        else:
            g = _poly_of(shape)
            shapely.prepare(g)
            dp = shapely.distance(shapely.points(local), g)
            if n > 1:
                aa, bb = a - off[1:], local[1:]
                moving = np.any(aa != bb, axis=1)
                segs = np.empty(len(aa), dtype=object)
                if moving.any():
                    segs[moving] = shapely.linestrings(np.stack([aa[moving], bb[moving]], axis=1))
                if (~moving).any():
                    segs[~moving] = shapely.points(bb[~moving])
                ds = shapely.distance(segs, g)
            else:
                ds = np.zeros(0)
        clear = np.minimum(clear, dp)
        hit |= dp <= EPS
        if n > 1:
            hit[1:] |= ds <= EPS
    m = float(clear.min()) if n and np.isfinite(clear).any() else None
    return int(hit.sum()), (None if m is None else max(m, 0.0))


# ============================================================================ scoring one run


def _geodesic_for(doc: dict[str, Any]) -> Any:
    from planner_core.geodesic import Geodesic
    from planner_core.schema import parse_scenario

    sc = parse_scenario(doc)
    r = sc.room
    return Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax))


_GEO_CACHE: dict[str, tuple[Any, dict[tuple[float, float], float]]] = {}


def _static_distance(case_key: str, doc: dict[str, Any], a: Sequence[float], b: Sequence[float]) -> float:
    """Geodesic a → b in the case's world, cached per process (every planner of a case asks)."""
    if case_key not in _GEO_CACHE:
        if len(_GEO_CACHE) > 8:
            _GEO_CACHE.clear()
        _GEO_CACHE[case_key] = (_geodesic_for(doc), {})
    geo, memo = _GEO_CACHE[case_key]
    key = (float(a[0]), float(a[1]), float(b[0]), float(b[1]))
    if key not in memo:
        memo[key] = geo.distance(a, b)
    return memo[key]


def lower_bound(case: Case, result: dict[str, Any]) -> int | None:
    """Spec §8 on the run's target trajectory (the static-target case reuses one geodesic)."""
    from planner_core.geodesic import hindsight_lower_bound

    sc = result["scenario"]
    step, radius = float(sc["chaser"]["step"]), float(sc["capture_radius"])
    start = sc["chaser"]["start"]
    traj = np.asarray(result["trajectories"]["target"], dtype=float)
    key = f"{case.suite}/{case.name}"
    if np.all(traj == traj[0]):
        d = _static_distance(key, case.doc, start, traj[0])
        if not math.isfinite(d):
            return None
        k = max(0, math.ceil((d - radius - 1e-9) / step))
        return k if k < len(traj) else None
    if key not in _GEO_CACHE:
        _static_distance(key, case.doc, start, start)
    return hindsight_lower_bound(_GEO_CACHE[key][0], start, traj, step, radius)


def score(case: Case, planner: str, result: dict[str, Any]) -> dict[str, Any]:
    """One run's record (the per-run JSON of ``--out``)."""
    sc = result["scenario"]
    outcome = result["outcome"]
    iterations = int(result["iterations"])
    collisions, clearance = recount(result, "chaser")
    t_collisions, _ = recount(result, "target")
    captured = outcome == "captured"
    success = captured and collisions == 0 and t_collisions == 0
    cap = result.get("capture_iteration")
    lb = lower_bound(case, result) if captured else None
    ratio = None
    if captured and lb is not None:
        ratio = 1.0 if lb == 0 else cap / lb
    path = np.asarray(result["trajectories"]["chaser"], dtype=float)
    length = float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0
    path_ratio = None
    reference, kind = case.reference, case.reference_kind
    if case.static_target and success:
        goal = np.asarray(sc["target"]["goal"], dtype=float)
        if reference is None:
            reference = _static_distance(f"{case.suite}/{case.name}", case.doc, sc["chaser"]["start"], goal)
            kind = "geodesic"
        if reference and math.isfinite(reference) and reference > 0:
            path_ratio = (length + float(np.hypot(*(path[-1] - goal)))) / reference
    wall = float(result.get("elapsed_s") or 0.0)
    algorithm, knowledge, aim = parse_variant(planner)
    used = sc.get("planner") or {}
    return {
        "suite": case.suite,
        "case": case.name,
        "group": case.group,
        "planner": algorithm,
        "knowledge": used.get("knowledge", knowledge),
        "aim": used.get("aim", aim),
        "obstacles": case.obstacles,
        "static_obstacles": len(sc.get("static_obstacles") or []),
        "dynamic_obstacles": len(sc.get("dynamic_obstacles") or []),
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
        "reference_length": reference,
        "reference_kind": kind,
        "path_ratio": path_ratio,
        "smoothness_deg": float(result["metrics"]["chaser"]["smoothness_deg"]),
        "min_clearance": clearance,
        "wall_s": wall,
        "iteration_ms": 1000.0 * wall / max(iterations, 1),
        "modes": dict(Counter(result.get("modes", {}).get("chaser", []))),
        **{f"x_{k}": v for k, v in case.extra.items() if isinstance(v, (int, float, str))},
    }


# ============================================================================ running


def _init_worker() -> None:
    from planner_core.baselines import warm_up as warm_baselines
    from planner_core.optimiser import warm_up

    warm_up()
    warm_baselines()


def _run_one(case: Case, planner: str, repeat: int = 1) -> dict[str, Any]:
    """Run and score one (case, planner); with ``repeat`` > 1 the run is repeated and the
    fastest ``elapsed_s`` kept (the chase itself is deterministic: same result every time)."""
    from planner_core.simulation import run

    doc = with_planner(case.doc, planner)

    def timed() -> tuple[Any, float | None]:
        """The result, and the chase loop's time per iteration: from the end of iteration 1
        to the end of the last one, over the iterations in between."""
        mark = {"first": 0.0, "last": 0.0, "k": 0}

        def tick(p: Any) -> None:
            now = time.perf_counter()
            if p.iteration == 1:
                mark["first"] = now
            mark["last"], mark["k"] = now, p.iteration

        res = run(doc, callback=tick)
        k = int(mark["k"])
        return res, ((mark["last"] - mark["first"]) / (k - 1) if k > 1 else None)

    result, loop = timed()
    best = result.elapsed_s
    for _ in range(max(repeat, 1) - 1):
        again, l2 = timed()
        best = min(best, again.elapsed_s)
        loop = l2 if loop is None else (loop if l2 is None else min(loop, l2))
    out = result.model_dump(mode="json")
    out["elapsed_s"] = best
    rec = score(case, planner, out)
    rec["loop_ms"] = None if loop is None else 1000.0 * loop
    return rec


def tasks_of(cases: Sequence[Case], planners: Sequence[str]) -> list[tuple[int, str]]:
    return [(i, p) for i in range(len(cases)) for p in planners]


def run_local(cases: Sequence[Case], planners: Sequence[str], jobs: int = 1,
              on_done: Callable[[dict[str, Any]], None] | None = None, repeat: int = 1) -> list[dict[str, Any]]:
    """Every (case, planner) here, in ``jobs`` processes; records in task order. ``repeat``:
    time each run that many times and keep the fastest (for timing on a busy machine)."""
    tasks = tasks_of(cases, planners)
    records: list[dict[str, Any] | None] = [None] * len(tasks)
    if jobs <= 1:
        _init_worker()
        for t, (i, p) in enumerate(tasks):
            records[t] = _run_one(cases[i], p, repeat)
            if on_done:
                on_done(records[t])
        return records  # type: ignore[return-value]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("forkserver" if sys.platform != "win32" else "spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker) as pool:
        futs = {pool.submit(_run_one, cases[i], p, repeat): t for t, (i, p) in enumerate(tasks)}
        for fut in as_completed(futs):
            t = futs[fut]
            records[t] = fut.result()
            if on_done:
                on_done(records[t])
    return records  # type: ignore[return-value]


def run_remote(cases: Sequence[Case], planners: Sequence[str], server: str, *, token: str | None = None,
               window: int = 16, poll_s: float = 0.25, transport: Any = None, timeout_s: float = 3600.0,
               on_done: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Every (case, planner) through the service (spec §5), at most ``window`` jobs in flight.

    Submits ``POST /v1/jobs``, polls ``GET /v1/jobs/{id}`` and fetches ``GET /v1/jobs/{id}/result``
    when it has ``succeeded``; a 429 (queue full) is retried later. A job that ends ``failed`` or
    ``cancelled`` is recorded as a failed run with the job's error. Scoring happens here.
    """
    import httpx

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    tasks = tasks_of(cases, planners)
    records: list[dict[str, Any] | None] = [None] * len(tasks)
    pending = list(range(len(tasks)))[::-1]
    flying: dict[str, int] = {}
    deadline = time.monotonic() + timeout_s
    try:
        client = httpx.Client(base_url=server.rstrip("/"), headers=headers, timeout=30.0, transport=transport)
    except (httpx.InvalidURL, ValueError) as exc:
        raise BenchError(f"--server: {exc}") from None

    def fail(t: int, message: str) -> None:
        i, p = tasks[t]
        algorithm, knowledge, aim = parse_variant(p)
        records[t] = {"suite": cases[i].suite, "case": cases[i].name, "group": cases[i].group, "planner": algorithm,
                      "knowledge": knowledge, "aim": aim,
                      "obstacles": cases[i].obstacles, "outcome": "failed", "error": message, "iterations": 0,
                      "capture_iteration": None, "lower_bound": None, "capture_ratio": None, "collisions": 0,
                      "target_collisions": 0, "success": False, "path_ratio": None, "smoothness_deg": None,
                      "min_clearance": None, "wall_s": None, "iteration_ms": None, "modes": {}}

    try:
        with client:
            while pending or flying:
                if time.monotonic() > deadline:
                    raise ServerError(f"{server}: jobs still unfinished after {timeout_s:.0f} s")
                while pending and len(flying) < window:
                    t = pending[-1]
                    i, p = tasks[t]
                    r = client.post("/v1/jobs", json=with_planner(cases[i].doc, p))
                    if r.status_code == 429:
                        break
                    if r.status_code in (401, 403):
                        raise ServerError(f"{server}: refused ({r.status_code}): {_message(r)}")
                    if r.status_code == 422:
                        raise BenchError(f"{cases[i].name}: the server rejected the scenario: {_message(r)}")
                    if r.status_code != 202:
                        raise ServerError(f"{server}: POST /v1/jobs answered {r.status_code}: {_message(r)}")
                    flying[r.json()["id"]] = t
                    pending.pop()
                done = []
                for job_id, t in list(flying.items()):
                    r = client.get(f"/v1/jobs/{job_id}")
                    if r.status_code != 200:
                        raise ServerError(f"{server}: GET /v1/jobs/{job_id} answered {r.status_code}: {_message(r)}")
                    status = r.json().get("status")
                    if status == "succeeded":
                        rr = client.get(f"/v1/jobs/{job_id}/result")
                        if rr.status_code != 200:
                            raise ServerError(f"{server}: GET /v1/jobs/{job_id}/result answered {rr.status_code}")
                        i, p = tasks[t]
                        records[t] = score(cases[i], p, rr.json())
                        done.append(job_id)
                    elif status in ("failed", "cancelled"):
                        fail(t, f"job {status}: {r.json().get('error')}")
                        done.append(job_id)
                for job_id in done:
                    t = flying.pop(job_id)
                    if on_done:
                        on_done(records[t])  # type: ignore[arg-type]
                if flying and not done:
                    time.sleep(poll_s)
    except httpx.HTTPError as exc:
        raise ServerError(f"{server}: {type(exc).__name__}: {exc}") from None
    return records  # type: ignore[return-value]


def _message(r: Any) -> str:
    try:
        body = r.json()
        return str(body.get("detail") or body.get("message") or body.get("error") or body)
    except Exception:
        return r.text[:200]


# ============================================================================ rows


def _median(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return statistics.median(v) if v else None


def _mean(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return statistics.fmean(v) if v else None


def _max(values: Iterable[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return max(v) if v else None


def aggregate(records: Sequence[dict[str, Any]], planners: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Spec §7 rows: one per (suite, planner, knowledge, aim); the scaling suite one per (axis,
    value, planner, knowledge, aim)."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in records:
        label = variant(r["planner"], r.get("knowledge", KNOWLEDGE[0]), r.get("aim", AIMS[0]))
        key: tuple[Any, ...] = (r["suite"], label)
        if r["suite"] == "scaling" and "x_axis" in r:
            key = (r["suite"], label, r["x_axis"], r["x_value"])
        groups.setdefault(key, []).append(r)
    order = {p: i for i, p in enumerate(planners or PLANNER_NAMES)}

    def rank(label: str) -> tuple[int, int, int, str]:
        algorithm, knowledge, aim = parse_variant(label)
        return (order.get(label, order.get(algorithm, 99)), KNOWLEDGE.index(knowledge) if knowledge in KNOWLEDGE else 9,
                AIMS.index(aim) if aim in AIMS else 9, label)

    rows = []
    for key in sorted(groups, key=lambda k: (k[0], str(k[2]) if len(k) > 2 else "", k[3] if len(k) > 2 else 0,
                                             rank(k[1]))):
        rs = groups[key]
        n = len(rs)
        algorithm, knowledge, aim = parse_variant(key[1])
        row: dict[str, Any] = {
            "suite": key[0],
            "planner": algorithm,
            "knowledge": knowledge,
            "aim": aim,
            "runs": n,
            "success_rate": sum(bool(r["success"]) for r in rs) / n,
            "collisions": int(sum(r["collisions"] for r in rs)),
            "median_capture_ratio": _median(r["capture_ratio"] for r in rs),
            "mean_capture_ratio": _mean(r["capture_ratio"] for r in rs),
            "max_capture_ratio": _max(r["capture_ratio"] for r in rs),
            "median_path_ratio": _median(r["path_ratio"] for r in rs),
            "median_wall_s": _median(r["wall_s"] for r in rs),
            "median_iteration_ms": _median(r["iteration_ms"] for r in rs),
            "median_loop_ms": _median(r.get("loop_ms") for r in rs),
            "captured": sum(r["outcome"] == "captured" for r in rs),
            "timeouts": sum(r["outcome"] == "timeout" for r in rs),
            "failed": sum(r["outcome"] == "failed" for r in rs),
            "target_collisions": int(sum(r.get("target_collisions") or 0 for r in rs)),
            "median_smoothness_deg": _median(r["smoothness_deg"] for r in rs),
            "min_clearance": min((r["min_clearance"] for r in rs if r["min_clearance"] is not None), default=None),
            "median_obstacles": _median(r["obstacles"] for r in rs),
        }
        if len(key) > 2:
            row["axis"], row["value"] = key[2], key[3]
            row["median_iterations"] = _median(r["iterations"] for r in rs)
        rows.append(row)
    return rows


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if digits > 0 and v != 0 and abs(v) < 10 ** -(digits - 1):
            return f"{v:.1e}"
        return f"{v:.{digits}f}"
    return str(v)


TABLE_COLUMNS = (
    ("planner", "planner", None),
    ("knowledge", "knowledge", None),
    ("aim", "aim", None),
    ("runs", "runs", None),
    ("success", "success_rate", 2),
    ("coll.", "collisions", None),
    ("capture ratio", "median_capture_ratio", 3),
    ("mean", "mean_capture_ratio", 3),
    ("worst", "max_capture_ratio", 3),
    ("path ratio", "median_path_ratio", 3),
    ("smooth. (deg)", "median_smoothness_deg", 0),
    ("min clear.", "min_clearance", 3),
    ("wall (s)", "median_wall_s", 3),
    ("ms / iter", "median_iteration_ms", 2),
    ("loop ms / iter", "median_loop_ms", 2),
)


def _columns(rows: Sequence[dict[str, Any]]) -> list[tuple[str, str, int | None]]:
    cols = list(TABLE_COLUMNS)
    if any("axis" in r for r in rows):
        cols[1:1] = [("axis", "axis", None), ("value", "value", None), ("obst.", "median_obstacles", 0),
                     ("iters", "median_iterations", 0)]
    return cols


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    cols = _columns(rows)
    out = ["| " + " | ".join(c[0] for c in cols) + " |", "|" + "|".join(" --- " for _ in cols) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_fmt(r.get(k), d) if d is not None else _fmt(r.get(k)) for _, k, d in cols) + " |")
    return "\n".join(out)


def print_table(rows: Sequence[dict[str, Any]], console: Any = None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = console or Console(width=None if sys.stdout.isatty() else 140)
    for suite in dict.fromkeys(r["suite"] for r in rows):
        sub = [r for r in rows if r["suite"] == suite]
        table = Table(title=f"suite {suite}", title_justify="left")
        cols = _columns(sub)
        for head, _, _ in cols:
            table.add_column(head, justify="left" if head in ("planner", "axis") else "right")
        for r in sub:
            table.add_row(*[_fmt(r.get(k), d) if d is not None else _fmt(r.get(k)) for _, k, d in cols])
        console.print(table)


# ============================================================================ report


def write_report(out: Path, rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]],
                 meta: dict[str, Any]) -> list[Path]:
    """``report.md``, ``rows.json``, ``runs.json`` and the plots (PNG) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "rows.json").write_text(json.dumps(list(rows), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    (out / "runs.json").write_text(json.dumps(list(records), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    written += [out / "rows.json", out / "runs.json"]
    try:
        plots = _plots(out, rows, records)
    except ImportError:  # matplotlib is the optional extra pathchase[bench]
        plots = []
    written += plots
    lines = [f"# pathchase bench: suite {meta.get('suite')}", "",
             f"Command: `{meta.get('command')}`", "",
             f"Machine: {meta.get('machine')}. Date: {meta.get('date')}. Runs: {len(records)} "
             f"({meta.get('mode')}). Bench wall time: {meta.get('bench_wall_s', 0):.1f} s.", ""]
    for suite in dict.fromkeys(r["suite"] for r in rows):
        lines += [f"## {suite}", "", markdown_table([r for r in rows if r["suite"] == suite]), ""]
    lines += [
        "Columns: success = captured with no collision of either robot (recounted independently) / runs; "
        "coll. = chaser iterations in collision (recount); capture ratio = median of capture iteration / "
        "the hindsight lower bound (spec §8) over captured runs; path ratio = median over successful "
        "static-target runs of (path length + final distance to the goal) / reference optimum; smooth. = "
        "median sum of heading changes; min clear. = smallest clearance over all runs; wall = median chase "
        "time (both robots); ms / iter = median wall / iterations; loop ms / iter = median time per iteration "
        "of the chase loop alone, without building the world and computing the metrics (local runs only).", ""]
    for p in plots:
        lines += [f"![{p.stem}]({p.name})", ""]
    if not plots:
        lines += ["(No plots: install matplotlib, `pip install 'pathchase[bench]'`.)", ""]
    failures = [r for r in records if r.get("error")]
    if failures:
        lines += ["## Runs that ended failed", ""]
        lines += [f"- {r['case']} / {r['planner']}: {r['error']}" for r in failures[:50]]
        lines.append("")
    (out / "report.md").write_text("\n".join(lines), encoding="utf-8")
    written.insert(0, out / "report.md")
    return written


def _plots(out: Path, rows: Sequence[dict[str, Any]], records: Sequence[dict[str, Any]]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    planners = list(dict.fromkeys(r["planner"] for r in records))
    written = []
    plain = [r for r in records if r["suite"] != "scaling"]
    if plain:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        rates = [sum(r["success"] for r in plain if r["planner"] == p) / max(1, sum(r["planner"] == p for r in plain))
                 for p in planners]
        axes[0].bar(planners, rates, color="tab:green")
        axes[0].set_ylim(0, 1.05)
        axes[0].set_ylabel("success rate")
        axes[0].set_title("success (captured, no collision)")
        axes[0].tick_params(axis="x", rotation=30)
        data = [[r["capture_ratio"] for r in plain if r["planner"] == p and r["capture_ratio"] is not None] for p in planners]
        axes[1].boxplot([d if d else [np.nan] for d in data], showfliers=True)
        axes[1].set_xticks(range(1, len(planners) + 1), planners, rotation=30)
        axes[1].axhline(1.0, color="grey", lw=0.8, ls="--")
        axes[1].set_ylabel("capture iteration / lower bound")
        axes[1].set_title("capture ratio (captured runs)")
        fig.tight_layout()
        p = out / "success_capture_ratio.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for pl in planners:
        xs = [r["obstacles"] for r in records if r["planner"] == pl and r.get("iteration_ms") is not None]
        ys = [r["iteration_ms"] for r in records if r["planner"] == pl and r.get("iteration_ms") is not None]
        ax.scatter(np.maximum(xs, 0.8), ys, s=10, alpha=0.6, label=pl)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("obstacles (static + dynamic)")
    ax.set_ylabel("time per iteration (ms, both robots)")
    ax.set_title("time per iteration vs number of obstacles")
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = out / "iteration_ms_vs_obstacles.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    written.append(p)
    scal = [r for r in rows if r.get("axis")]
    if scal:
        panels = (("obstacles", "obstacles (60 % static, 40 % moving)"), ("static", "static obstacles only"),
                  ("iterations", "max_iterations (100 obstacles)"))
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        colours = {pl: f"C{i}" for i, pl in enumerate(planners)}
        for ax, (axis, label) in zip(axes, panels):
            for pl in planners:
                rs = sorted((r for r in scal if r["axis"] == axis and r["planner"] == pl), key=lambda r: r["value"])
                if not rs:
                    continue
                xs = [r["value"] for r in rs]
                ax.plot(xs, [r["median_iteration_ms"] for r in rs], marker="o", color=colours[pl], label=f"{pl} (wall)")
                if all(r.get("median_loop_ms") is not None for r in rs):
                    ax.plot(xs, [r["median_loop_ms"] for r in rs], ls="--", marker=".", color=colours[pl],
                            label=f"{pl} (loop)")
            ax.set_xscale("log")
            ax.set_xlabel(label)
            ax.set_ylabel("median ms per iteration")
            ax.set_title(f"scaling: {axis}")
            ax.set_ylim(bottom=0)
            ax.legend(fontsize=6, ncol=2)
        fig.tight_layout()
        p = out / "scaling.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def machine() -> str:
    import platform

    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def records_json(records: Sequence[dict[str, Any]]) -> str:
    return json.dumps(list(records), allow_nan=False)


__all__ = [
    "BenchError",
    "Case",
    "PLANNER_NAMES",
    "ROW_KEYS",
    "SUITES",
    "ServerError",
    "aggregate",
    "build_suite",
    "markdown_table",
    "print_table",
    "recount",
    "run_local",
    "run_remote",
    "score",
    "write_report",
]
