"""``pathchase bench``: suites of scenarios run with several planners side by side.

docs/cli.md (the command), docs/benchmarks.md#metrics (the rows) and docs/knowledge.md#the-hindsight-lower-bound (the bound). One *case* is a
scenario document; one *run* is a case with ``planner.algorithm`` set to one planner (only the
chaser's planner changes; the target keeps the paper's method, so within a case every planner
chases the same target). Runs go to ``--jobs N`` local processes or, with ``--server URL``, to
the service's workers as ONE sweep (``POST /v1/sweeps``, docs/sweeps.md; the service scores the runs
with the same code): the chase is deterministic, so both give the same numbers apart from the times.

Every result is scored by :mod:`planner_core.suites.scoring` (the same code scores the service's sweeps),
independently of the planner's own metrics:

* **collisions** are recounted with this module's own geometry (:func:`recount`): circles
  exact, polygons and rectangles with shapely, dynamic obstacles placed by the result's
  offsets; touching counts (docs/scenario.md#words);
* **success**: captured, and neither robot collided;
* **capture ratio**: capture iteration / the hindsight lower bound
  (:func:`planner_core.geometry.geodesic.hindsight_lower_bound`, computed on the target's trajectory);
* **path ratio** (static targets only): (chaser path length + its final distance to the goal)
  / the reference optimum: the scen file's octile length (Moving AI), the BARN reference
  path's length, or else the geodesic itself. The final distance is added so that stopping
  ``capture_radius`` short is not scored as a shorter path;
* smoothness (the result's), minimum clearance (recounted), wall time (``elapsed_s``: the chase
  of both robots, without the one-off JIT compilation), time per iteration (wall / iterations),
  and, for local runs, the chase loop's own time per iteration (``loop_ms``: without building the
  world and computing the metrics, which ``elapsed_s`` includes).

Suites (:func:`build_suite`): ``paper`` (the paper's Figure 15 scenario, ``count`` seeds),
``random`` (``count`` generated cases, the four goal-driven families in turn), ``movingai``
(``count`` problems per map, see :func:`movingai_cases`), ``barn`` (the BARN worlds),
``scaling`` (obstacle count 6 → 1000 at constant density, 40 % of them moving or all static,
and run length 100 → 3000 iterations), ``patrol`` and ``track`` (``count`` cases of the
generated family of that name: targets patrolling a route for ever, or following a recorded
track that stops and starts).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


def planner_names() -> tuple[str, ...]:
    """Every planner that can run here, as registered (pathchase's own in its order, then
    plugins; ``pathchase planners`` lists them with the broken ones)."""
    from planner_core.planners.registry import usable

    return tuple(usable())


SUITES: tuple[str, ...] = ("paper", "random", "movingai", "barn", "scaling", "patrol", "track")
DEFAULT_COUNT = {"paper": 10, "random": 20, "movingai": 3, "barn": 5, "scaling": 3, "patrol": 20, "track": 20}
ROW_KEYS = ("suite", "planner", "knowledge", "aim", "runs", "success_rate", "collisions", "median_capture_ratio",
            "median_path_ratio", "median_wall_s", "median_iteration_ms")
KNOWLEDGE: tuple[str, ...] = ("sensors", "map")  # planner.knowledge (docs/knowledge.md); the first is the default
AIMS: tuple[str, ...] = ("target", "intercept")  # planner.aim (docs/knowledge.md); the first is the default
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
        from planner_core.suites.scoring import static_target

        return static_target(self.doc)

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
    from planner_core.planners.registry import fit_settings

    algorithm, knowledge, aim = parse_variant(planner)
    out = json.loads(json.dumps(doc))
    # A suite's settings for every planner (its scaled lengths) reduced to the chosen planner's.
    out["planner"] = fit_settings({**(out.get("planner") or {}), "algorithm": algorithm, "knowledge": knowledge, "aim": aim})
    if "target_planner" in out:
        out["target_planner"] = fit_settings(out["target_planner"])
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
    from planner_core.suites.generators import RANDOM_FAMILIES, generate

    per = -(-count // len(RANDOM_FAMILIES))
    docs = {f: generate(f, per, seed) for f in RANDOM_FAMILIES}
    out = []
    for i in range(count):
        fam = RANDOM_FAMILIES[i % len(RANDOM_FAMILIES)]
        doc = docs[fam][i // len(RANDOM_FAMILIES)]
        out.append(Case("random", doc["name"], doc, group=fam))
    return out


def family_cases(family: str, count: int, seed: int) -> list[Case]:
    """``count`` cases of one generated family (the ``patrol`` and ``track`` suites)."""
    from planner_core.suites.generators import generate

    return [Case(family, doc["name"], doc, group=family) for doc in generate(family, count, seed)]


def find_data(data: str | os.PathLike[str] | None) -> Path:
    """The benchmarks directory: ``data``, else ``$PATHCHASE_BENCH_DATA``, else the copy shipped
    in the package (:func:`planner_core.data.benchmarks_dir`)."""
    if data:
        if not Path(data).is_dir():
            raise BenchError(f"--data: no benchmark data directory {str(data)!r}")
        return Path(data).resolve()
    env = os.environ.get("PATHCHASE_BENCH_DATA")
    if env:
        if not Path(env).is_dir():
            raise BenchError(f"PATHCHASE_BENCH_DATA: no benchmark data directory {env!r}")
        return Path(env).resolve()
    from planner_core.data import benchmarks_dir

    try:
        return benchmarks_dir()
    except FileNotFoundError as exc:
        raise BenchError(f"{exc}: give --data DIR (the folder with movingai/ and barn/) or set PATHCHASE_BENCH_DATA") from None


def movingai_cases(count: int, seed: int, data: Path) -> list[Case]:
    """``count`` problems per map of ``data/movingai`` (see :func:`planner_core.suites.benchmarks.pick_lines`).

    Maps of at most 64 × 64 cells are used whole, with problems from their whole range of
    lengths; on the 512 × 512 maps only problems with an optimal length up to 128 are taken,
    and a window around start and goal (that keeps the optimal length) is the room.
    """
    from planner_core.suites import benchmarks as B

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
    from planner_core.suites import benchmarks as B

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
    from planner_core.suites.generators import shape_geo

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
    if suite in ("patrol", "track"):
        return family_cases(suite, n, seed)
    if suite == "scaling":
        return scaling_cases(n, seed)
    folder = find_data(data)
    return movingai_cases(n, seed, folder) if suite == "movingai" else barn_cases(n, seed, folder)


# ============================================================================ scoring one run
#
# The scoring itself (recount, the hindsight lower bound, the ratios, the aggregation) lives in
# planner_core.suites.scoring: the service's sweeps compute the same rows from the same code.


def recount(result: dict[str, Any], robot: str = "chaser") -> tuple[int, float | None]:
    """(iterations with a collision, minimum clearance) of ``robot``: :func:`planner_core.suites.scoring.recount`."""
    from planner_core.suites.scoring import recount as _recount

    return _recount(result, robot)


def case_fields(case: Case, planner: str) -> dict[str, Any]:
    """What a record says about its case (the rest comes from the result)."""
    return {"suite": case.suite, "case": case.name, "group": case.group, "planner": planner,
            **{f"x_{k}": v for k, v in case.extra.items() if isinstance(v, (int, float, str))}}


def score(case: Case, planner: str, result: dict[str, Any]) -> dict[str, Any]:
    """One run's record (the per-run JSON of ``--out``)."""
    from planner_core.suites.scoring import score_result

    rec = score_result(result, reference=case.reference, reference_kind=case.reference_kind)
    # planner, knowledge and aim come from the scenario as run (the label only chose them)
    return {**case_fields(case, planner), **rec, "obstacles": case.obstacles}


# ============================================================================ running


def _init_worker(algorithms: frozenset[str] | None = None) -> None:
    from planner_core.planners.registry import warm_up

    # the kernels of the planners run (every one: None) and the geodesics', before any run is
    # timed; one whose warm-up raises is logged, and its runs fail naming it
    warm_up(None if algorithms is None else set(algorithms), lenient=True)


def _algorithms(cases: Sequence[Case], planners: Sequence[str]) -> frozenset[str]:
    """The algorithms a bench runs: the chasers' of its planner labels, the targets' of its cases."""
    chasers = {parse_variant(p)[0] for p in planners}
    targets = {str((c.doc.get("target_planner") or {}).get("algorithm", "pso-ba")) for c in cases}
    return frozenset(chasers | targets)


def _run_one(case: Case, planner: str, repeat: int = 1) -> dict[str, Any]:
    """Run and score one (case, planner); with ``repeat`` > 1 the run is repeated and the
    fastest ``elapsed_s`` kept (the chase itself is deterministic: same result every time)."""
    from planner_core.simulation.loop import run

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

        cpu0 = time.process_time()
        res = run(doc, callback=tick)
        cpu[0] = min(cpu[0], time.process_time() - cpu0)
        k = int(mark["k"])
        return res, ((mark["last"] - mark["first"]) / (k - 1) if k > 1 else None)

    # CPU time of the run in this process (building the world and the metrics included): on a
    # shared, loaded machine it moves far less than wall time.
    cpu = [math.inf]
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
    rec["cpu_iteration_ms"] = 1000.0 * cpu[0] / max(int(result.iterations), 1)
    return rec


def tasks_of(cases: Sequence[Case], planners: Sequence[str]) -> list[tuple[int, str]]:
    return [(i, p) for i in range(len(cases)) for p in planners]


def run_local(cases: Sequence[Case], planners: Sequence[str], jobs: int = 1,
              on_done: Callable[[dict[str, Any]], None] | None = None, repeat: int = 1) -> list[dict[str, Any]]:
    """Every (case, planner) here, in ``jobs`` processes; records in task order. ``repeat``:
    time each run that many times and keep the fastest (for timing on a busy machine)."""
    tasks = tasks_of(cases, planners)
    records: list[dict[str, Any] | None] = [None] * len(tasks)
    algorithms = _algorithms(cases, planners)
    if jobs <= 1:
        _init_worker(algorithms)
        for t, (i, p) in enumerate(tasks):
            records[t] = _run_one(cases[i], p, repeat)
            if on_done:
                on_done(records[t])
        return records  # type: ignore[return-value]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("forkserver" if sys.platform != "win32" else "spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                             initargs=(algorithms,)) as pool:
        futs = {pool.submit(_run_one, cases[i], p, repeat): t for t, (i, p) in enumerate(tasks)}
        for fut in as_completed(futs):
            t = futs[fut]
            records[t] = fut.result()
            if on_done:
                on_done(records[t])
    return records  # type: ignore[return-value]


def remote_record(case: Case, planner: str, row: dict[str, Any]) -> dict[str, Any]:
    """A sweep's run row (scored by the service with :mod:`planner_core.suites.scoring`) as a bench record.
    A case's own reference optimum (Moving AI, BARN) is known here only: its path ratio is
    computed here from the row's path length and final distance, as :func:`score` does."""
    from planner_core.suites.scoring import path_ratio

    algorithm, knowledge, aim = parse_variant(planner)
    rec = {**case_fields(case, planner), **row, "planner": algorithm, "knowledge": knowledge, "aim": aim,
           "obstacles": case.obstacles, "wall_s": row.get("elapsed_s"), "iteration_ms": row.get("iteration_ms")}
    for key in ("index", "scenario", "seed", "elapsed_s"):
        rec.pop(key, None)
    if case.reference is not None:
        rec["reference_length"], rec["reference_kind"] = case.reference, case.reference_kind
        rec["path_ratio"] = (path_ratio(row["path_length"], row["final_distance"], case.reference)
                             if row.get("static_target") and row.get("success") else None)
    return rec


def _failed_record(case: Case, planner: str, message: str) -> dict[str, Any]:
    algorithm, knowledge, aim = parse_variant(planner)
    return {**case_fields(case, planner), "planner": algorithm, "knowledge": knowledge, "aim": aim,
            "obstacles": case.obstacles, "outcome": "failed", "error": message,
            "iterations": 0, "capture_iteration": None, "lower_bound": None, "capture_ratio": None, "collisions": 0,
            "target_collisions": 0, "success": False, "path_ratio": None, "smoothness_deg": None, "min_clearance": None,
            "wall_s": None, "iteration_ms": None, "modes": {}}


def run_remote(cases: Sequence[Case], planners: Sequence[str], server: str, *, token: str | None = None,
               poll_s: float = 0.25, transport: Any = None, timeout_s: float = 3600.0,
               on_done: Callable[[dict[str, Any]], None] | None = None,
               on_progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Every (case, planner) through the service as ONE sweep (docs/sweeps.md): the cases as scenario
    documents, the planners as its ``planners`` axis, so run ``i * len(planners) + j`` is case
    ``i`` with planner ``j`` (the order of :func:`tasks_of`). Polls ``GET /v1/sweeps/{id}``
    (``on_progress(finished, total)``), then reads the run rows, which the service scored with
    the same code as :func:`score`. A run that ended without a result is a failed record."""
    import httpx

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    tasks = tasks_of(cases, planners)
    # Plain planners are the sweep's planners axis; planner labels that also set knowledge or
    # aim are one variant each. Either way run i * len(planners) + j is case i with label j,
    # as for the local bench.
    spec: dict[str, Any] = {"name": f"bench {cases[0].suite if cases else ''}".strip(),
                            "scenarios": [c.doc for c in cases]}
    if all(parse_variant(label)[0] == label for label in planners):
        spec["planners"] = list(planners)
    else:
        spec["variants"] = [
            {"planner": dict(zip(("algorithm", "knowledge", "aim"), parse_variant(label), strict=True))}
            for label in planners
        ]
    deadline = time.monotonic() + timeout_s
    try:
        client = httpx.Client(base_url=server.rstrip("/"), headers=headers, timeout=60.0, transport=transport)
    except (httpx.InvalidURL, ValueError) as exc:
        raise BenchError(f"--server (or PATHCHASE_URL): {exc}") from None
    try:
        with client:
            while True:
                r = client.post("/v1/sweeps", json=spec)
                if r.status_code != 429:
                    break
                if time.monotonic() > deadline:
                    raise ServerError(f"{server}: the queue stayed full")
                time.sleep(float(r.headers.get("retry-after") or 1))
            if r.status_code in (401, 403):
                raise ServerError(f"{server}: refused ({r.status_code}): {_message(r)}")
            if r.status_code == 422:
                raise BenchError(f"the server rejected the suite: {_message(r)}")
            if r.status_code != 202:
                raise ServerError(f"{server}: POST /v1/sweeps answered {r.status_code}: {_message(r)}")
            sid = r.json()["id"]
            seen = -1
            while True:
                r = client.get(f"/v1/sweeps/{sid}")
                if r.status_code != 200:
                    raise ServerError(f"{server}: GET /v1/sweeps/{sid} answered {r.status_code}: {_message(r)}")
                rec = r.json()
                finished = int(rec["progress"]["done"]) + int(rec["progress"]["failed"])
                if on_progress is not None and finished != seen:
                    on_progress(finished, len(tasks))
                seen = finished
                if rec["status"] in ("succeeded", "failed", "cancelled"):
                    break
                if time.monotonic() > deadline:
                    raise ServerError(f"{server}: sweep {sid} still unfinished after {timeout_s:.0f} s")
                time.sleep(poll_s)
            r = client.get(f"/v1/sweeps/{sid}/runs")
            if r.status_code != 200:
                raise ServerError(f"{server}: GET /v1/sweeps/{sid}/runs answered {r.status_code}: {_message(r)}")
            rows = {int(row["index"]): row for row in r.json()}
    except httpx.HTTPError as exc:
        raise ServerError(f"{server}: {type(exc).__name__}: {exc}") from None
    records: list[dict[str, Any]] = []
    for t, (i, p) in enumerate(tasks):
        row = rows.get(t)
        if row is None:
            rec_t = _failed_record(cases[i], p, f"sweep {sid} {rec['status']}: {rec.get('error') or 'run not done'}")
        elif row.get("iterations") is None:  # a run without a result (docs/sweeps.md); a failed chase has one
            rec_t = _failed_record(cases[i], p, str(row["error"]))
        else:
            rec_t = remote_record(cases[i], p, row)
        records.append(rec_t)
        if on_done:
            on_done(rec_t)
    return records


def _message(r: Any) -> str:
    """The server's reason, in words: its ``detail`` list (``[{"field", "message"}]``) as
    ``field: message; ...``, else its message, else the start of the body."""
    try:
        body = r.json()
    except Exception:
        return r.text[:200]
    detail = body.get("detail") if isinstance(body, dict) else None
    if isinstance(detail, list) and detail and all(isinstance(d, dict) for d in detail):
        return "; ".join(f"{d['field']}: {d.get('message', '')}" if d.get("field") else str(d.get("message", ""))
                         for d in detail)
    if isinstance(body, dict):
        return str(detail or body.get("message") or body.get("error") or body)
    return str(body)


# ============================================================================ rows


def aggregate(records: Sequence[dict[str, Any]], planners: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """docs/benchmarks.md#metrics rows: one per (suite, planner, knowledge, aim); the scaling suite one per (axis,
    value, planner, knowledge, aim)."""
    from planner_core.suites.scoring import median, summarise

    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in records:
        label = variant(r["planner"], r.get("knowledge", KNOWLEDGE[0]), r.get("aim", AIMS[0]))
        key: tuple[Any, ...] = (r["suite"], label)
        if r["suite"] == "scaling" and "x_axis" in r:
            key = (r["suite"], label, r["x_axis"], r["x_value"])
        groups.setdefault(key, []).append(r)
    order = {p: i for i, p in enumerate(planners or planner_names())}

    def rank(label: str) -> tuple[int, int, int, str]:
        algorithm, knowledge, aim = parse_variant(label)
        return (order.get(label, order.get(algorithm, 99)), KNOWLEDGE.index(knowledge) if knowledge in KNOWLEDGE else 9,
                AIMS.index(aim) if aim in AIMS else 9, label)

    rows = []
    for key in sorted(groups, key=lambda k: (k[0], str(k[2]) if len(k) > 2 else "", k[3] if len(k) > 2 else 0,
                                             rank(k[1]))):
        rs = groups[key]
        algorithm, knowledge, aim = parse_variant(key[1])
        row: dict[str, Any] = {"suite": key[0], **summarise(rs), "planner": algorithm, "knowledge": knowledge, "aim": aim}
        if len(key) > 2:
            row["axis"], row["value"] = key[2], key[3]
            row["median_iterations"] = median(r["iterations"] for r in rs)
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
    ("worst", "worst_capture_ratio", 2),
    ("path ratio", "median_path_ratio", 3),
    ("smooth. (deg)", "median_smoothness_deg", 0),
    ("min clear.", "min_clearance", 3),
    ("ms / iter", "median_iteration_ms", 2),
    ("cpu ms / iter", "median_cpu_iteration_ms", 2),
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


_KNOWS = {"map": "every static obstacle from the start", "sensors": "only what its sensors saw"}


def information_note(rows: Sequence[dict[str, Any]], scope: str = "Every row") -> str:
    """One line under a table: what its rows had to go on. The rows of ``scope`` chase the same
    cases and the same target, of which a chaser sees positions only; rows of one ``knowledge``
    had equal information, and the line names which rows those are."""
    groups: dict[str, list[str]] = {}
    for r in rows:
        if r.get("knowledge") is not None:
            groups.setdefault(str(r["knowledge"]), []).append(str(r.get("planner")))
    parts = [f"{k} ({_KNOWS.get(k, k)}): {', '.join(dict.fromkeys(ps))}" for k, ps in groups.items()]
    line = f"{scope}: the same cases and the same target, seen as positions only."
    if parts:
        line += " Equal information within each knowledge: " + "; ".join(parts) + "."
    else:
        line += " What each chaser knew: its scenario's planner.knowledge."
    return line + " Collisions recounted independently."


def print_table(rows: Sequence[dict[str, Any]], console: Any = None) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = console or Console(width=None if sys.stdout.isatty() else 140)
    for suite in dict.fromkeys(r["suite"] for r in rows):
        sub = [r for r in rows if r["suite"] == suite]
        table = Table(title=f"suite {suite}", title_justify="left", caption=information_note(sub),
                      caption_justify="left")
        cols = _columns(sub)
        for head, _, _ in cols:
            table.add_column(head, justify="left" if head in ("planner", "axis") else "right")
        for r in sub:
            # a planner's name, an axis value: the user's words, never terminal markup
            table.add_row(*[escape(_fmt(r.get(k), d) if d is not None else _fmt(r.get(k))) for _, k, d in cols])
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
        sub = [r for r in rows if r["suite"] == suite]
        lines += [f"## {suite}", "", markdown_table(sub), "", information_note(sub), ""]
    lines += [
        "Columns: success = captured with no collision of either robot (recounted independently) / runs; "
        "coll. = chaser iterations in collision (recount); capture ratio = median of capture iteration / "
        "the hindsight lower bound (docs/knowledge.md#the-hindsight-lower-bound) over captured runs, mean and worst the same ratio's mean and "
        "maximum; knowledge and aim = what the chaser's planner knew and where it headed (docs/knowledge.md: every "
        "row of a table chases the same target); path ratio = median over successful "
        "static-target runs of (path length + final distance to the goal) / reference optimum; smooth. = "
        "median sum of heading changes; min clear. = smallest clearance over all runs; ms / iter = median "
        "wall time (both robots, with building the world and the metrics) / iterations; cpu ms / iter = "
        "the same in CPU time of the running process (local runs only; far less disturbed by a loaded "
        "machine than wall time).", ""]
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
    "planner_names",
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
