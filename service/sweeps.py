"""Sweeps (spec §10): an experiment as one request. This module is the pure part: the request
model, its expansion into runs, the up-front validation, the batch plan, and the rows.

Expansion. The runs are the cartesian product, in this order (the last one varies fastest, so
run ``index`` decodes as a mixed-radix number):

    scenario (every scenario of every entry of ``scenarios``, in order)
    × seed × planner × knowledge × grid point × variant

A run's document is built from its scenario by, in order: merging the variant (dicts merge
recursively, anything else is replaced), setting each grid path, setting
``planner.algorithm`` and ``planner.knowledge``, and replacing ``seed``. So an axis named
explicitly wins over a variant that sets the same field.

Validation. Every combination except the seed is parsed with :func:`parse_scenario` before the
sweep is accepted (the seed cannot make a document invalid beyond its range, which the request
model checks), so a bad value is a 422 that names the request field (``scenarios[1]``,
``grid["planner.w9"]``, ``planners[0]``, ``variants[2]``) and, in the message, the first run it
breaks and why. At most :data:`MAX_RUNS` runs per sweep.

Batches (:func:`plan_batches`): consecutive runs, packed until their estimated cost
(:func:`estimate_run_s`) reaches the batch target, about a second; shorter for a small sweep,
so that every worker gets a share of its tail.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

#: Largest number of runs of one sweep (the product of the axes).
MAX_RUNS = 10_000
#: Largest ``count`` of one generator entry, and of scenarios in all.
MAX_GENERATED = 1_000
MAX_SCENARIOS = 1_000
#: A batch is planned to take about this long (seconds, by the estimate)...
BATCH_TARGET_S = 1.0
#: ...but a sweep shorter than ``TAIL_SHARES × workers`` batch targets gets smaller batches,
#: so that all workers share its end; never below this:
MIN_BATCH_S = 0.2
TAIL_SHARES = 8
MAX_BATCH_RUNS = 1_000
MAX_SEED = 2**63 - 1


class SeedRange(BaseModel):
    """``{"start", "count"}``: the seeds start, start + 1, …, start + count − 1."""

    model_config = ConfigDict(extra="forbid")
    start: StrictInt = Field(ge=0, le=MAX_SEED, description="First seed.")
    count: StrictInt = Field(ge=1, le=MAX_RUNS, description="How many consecutive seeds.")


class GeneratorSpec(BaseModel):
    """A generated family (``pathchase scenarios --generate``): ``count`` cases from ``seed``."""

    model_config = ConfigDict(extra="forbid")
    generate: StrictStr = Field(description="The family: open, trap, busy, maze, patrol or track.")
    count: StrictInt = Field(1, ge=1, le=MAX_GENERATED, description="How many cases.")
    seed: StrictInt = Field(0, ge=0, le=MAX_SEED, description="The generator's seed (case i depends only on family, seed and i).")


class SweepSpec(BaseModel):
    """The request body of ``POST /v1/sweeps`` (spec §10)."""

    model_config = ConfigDict(extra="forbid")
    name: StrictStr = Field("sweep", max_length=200, description="Free text.")
    scenarios: list[StrictStr | dict[str, Any]] = Field(
        min_length=1, max_length=MAX_SCENARIOS,
        description="Built-in scenario names, scenario documents, or generator specs {generate, count, seed}.",
    )
    seeds: list[StrictInt] | SeedRange | None = Field(
        None, description="Seeds replacing each scenario's own: a list of integers or {start, count}; absent: the scenario's seed.",
    )
    planners: list[StrictStr] | None = Field(None, min_length=1, description="Values of planner.algorithm; absent: the scenario's own.")
    knowledge: list[StrictStr] | None = Field(None, min_length=1, description="Values of planner.knowledge; absent: the scenario's own.")
    grid: dict[str, list[Any]] | None = Field(
        None, description="Dotted paths into the scenario document, each with a list of values (cartesian product).",
    )
    variants: list[dict[str, Any]] | None = Field(
        None, min_length=1, description="Partial documents merged into each scenario; absent: one variant, no change.",
    )


class SweepError(ValueError):
    """An invalid sweep request: ``field`` names the request field (the 422's ``field``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass
class Plan:
    """A validated sweep, expanded: enough to rebuild any run's document from its index."""

    name: str
    bases: list[dict[str, Any]]  # scenario documents as given (generated ones generated)
    base_set: list[int]  # index of the scenarios entry each base comes from
    set_labels: list[str]  # one label per scenarios entry (the group's "scenarios" value)
    seeds: list[int | None]
    planners: list[str | None]
    knowledge: list[str | None]
    grid_paths: list[str]
    grid_points: list[tuple[Any, ...]]
    variants: list[dict[str, Any] | None]
    dims: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        self.dims = (len(self.bases), len(self.seeds), len(self.planners), len(self.knowledge),
                     len(self.grid_points), len(self.variants))

    @property
    def total(self) -> int:
        return math.prod(self.dims)

    def decode(self, index: int) -> tuple[int, ...]:
        """Run ``index`` → (base, seed, planner, knowledge, grid point, variant) positions."""
        if not 0 <= index < self.total:
            raise IndexError(index)
        out = []
        for d in reversed(self.dims):
            index, r = divmod(index, d)
            out.append(r)
        return tuple(reversed(out))

    def group(self, index: int) -> dict[str, Any]:
        """The values that name the run's group (everything but the scenario within its set and the seed)."""
        b, _, p, k, g, v = self.decode(index)
        out: dict[str, Any] = {"scenarios": self.set_labels[self.base_set[b]]}
        if self.planners != [None]:
            out["planner"] = self.planners[p]
        if self.knowledge != [None]:
            out["knowledge"] = self.knowledge[k]
        for path, value in zip(self.grid_paths, self.grid_points[g]):
            out[path] = value
        if self.variants != [None]:
            out["variant"] = v
        return out

    def document(self, index: int) -> dict[str, Any]:
        """Run ``index``'s scenario document (not yet validated)."""
        b, s, p, k, g, v = self.decode(index)
        return build_document(self.bases[b], self.variants[v], self.grid_paths, self.grid_points[g],
                              self.planners[p], self.knowledge[k], self.seeds[s])

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "bases": self.bases, "base_set": self.base_set, "set_labels": self.set_labels,
                "seeds": self.seeds, "planners": self.planners, "knowledge": self.knowledge,
                "grid_paths": self.grid_paths, "grid_points": [list(p) for p in self.grid_points],
                "variants": self.variants}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Plan:
        return cls(name=data["name"], bases=data["bases"], base_set=data["base_set"], set_labels=data["set_labels"],
                   seeds=data["seeds"], planners=data["planners"], knowledge=data["knowledge"],
                   grid_paths=data["grid_paths"], grid_points=[tuple(p) for p in data["grid_points"]],
                   variants=data["variants"])


# ============================================================================ documents


def merge(base: Any, patch: Any) -> Any:
    """``patch`` merged into ``base``: dicts recursively, anything else replaced (a copy)."""
    if isinstance(base, dict) and isinstance(patch, dict):
        out = dict(base)
        for k, v in patch.items():
            out[k] = merge(base.get(k), v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(patch)


def _segments(path: str) -> list[str]:
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise SweepError(f"grid[{json.dumps(path)}]", "a dotted path into the scenario document, e.g. planner.w1")
    return parts


def set_path(doc: dict[str, Any], path: str, value: Any) -> None:
    """Set the dotted ``path`` (list positions as integers, e.g. ``target.start.0``) in ``doc``;
    missing objects on the way are created (``planner.w1`` in a scenario without ``planner``)."""
    parts = _segments(path)
    node: Any = doc
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, dict):
            if last:
                node[part] = copy.deepcopy(value)
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        elif isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise SweepError(f"grid[{json.dumps(path)}]",
                                 f"{'.'.join(parts[:i]) or 'document'} is a list of {len(node)}: {part!r} is not a position in it")
            if last:
                node[int(part)] = copy.deepcopy(value)
            else:
                node = node[int(part)]
        else:
            raise SweepError(f"grid[{json.dumps(path)}]", f"{'.'.join(parts[:i])} is a value, not an object: cannot set {part!r} in it")


def build_document(base: Mapping[str, Any], variant: Mapping[str, Any] | None, grid_paths: Sequence[str],
                   point: Sequence[Any], planner: str | None, knowledge: str | None, seed: int | None) -> dict[str, Any]:
    doc: dict[str, Any] = copy.deepcopy(dict(base))
    if variant:
        doc = merge(doc, variant)
    for path, value in zip(grid_paths, point):
        set_path(doc, path, value)
    if planner is not None or knowledge is not None:
        settings = doc.get("planner")
        settings = dict(settings) if isinstance(settings, dict) else {}
        if planner is not None:
            settings["algorithm"] = planner
        if knowledge is not None:
            settings["knowledge"] = knowledge
        doc["planner"] = settings
    if seed is not None:
        doc["seed"] = seed
    return doc


# ============================================================================ expansion


def _pydantic_field(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("list[int]", "SeedRange", "str", "dict[str,any]", "list[str]"):
            continue  # the union member pydantic tried, not a field
        elif out.startswith("grid") and out.count("[") == 0:
            out += f"[{json.dumps(part)}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "document"


def parse_spec(data: Any) -> SweepSpec:
    if not isinstance(data, dict):
        raise SweepError("document", f"a sweep must be a JSON object, got {type(data).__name__}")
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        # of a union's alternatives, the one that got furthest into the input is the one meant
        err = max(exc.errors(), key=lambda e: len(e["loc"]))
        raise SweepError(_pydantic_field(err["loc"]), err["msg"]) from None


def _scenario_sets(spec: SweepSpec) -> tuple[list[dict[str, Any]], list[int], list[str]]:
    from planner_core import scenarios as builtins
    from planner_core.errors import ScenarioError
    from planner_core.suites.generators import FAMILIES, generate

    bases: list[dict[str, Any]] = []
    base_set: list[int] = []
    labels: list[str] = []
    # counted before anything is generated: a request cannot make the service generate a million cases
    planned = sum(int(e.get("count", 1)) if isinstance(e, dict) and "generate" in e and isinstance(e.get("count", 1), int)
                  else 1 for e in spec.scenarios)
    if planned > MAX_SCENARIOS:
        raise SweepError("scenarios", f"{planned} scenarios in all; at most {MAX_SCENARIOS}")
    for i, entry in enumerate(spec.scenarios):
        where = f"scenarios[{i}]"
        if isinstance(entry, str):
            try:
                docs = [builtins.get(entry)]
            except ScenarioError as exc:
                raise SweepError(where, exc.errors[0]["message"] if exc.errors else str(exc)) from None
            labels.append(entry)
        elif "generate" in entry:
            try:
                gen = GeneratorSpec.model_validate(entry)
            except ValidationError as exc:
                err = exc.errors()[0]
                raise SweepError(f"{where}." + ".".join(str(p) for p in err["loc"]), err["msg"]) from None
            if gen.generate not in FAMILIES:
                raise SweepError(f"{where}.generate", f"unknown family {gen.generate!r}; expected one of {', '.join(FAMILIES)}")
            docs = generate(gen.generate, gen.count, gen.seed)
            labels.append(f"{gen.generate}×{gen.count} (seed {gen.seed})")
        else:
            docs = [entry]
            name = entry.get("name")
            labels.append(name if isinstance(name, str) and name else where)
        for doc in docs:
            bases.append(doc)
            base_set.append(i)
    # two entries with the same label would merge into one group: tell them apart
    seen: dict[str, int] = {}
    for i, label in enumerate(labels):
        if label in seen:
            labels[i] = f"{label} [{i}]"
        seen.setdefault(label, i)
    return bases, base_set, labels


def expand(spec: SweepSpec) -> Plan:
    """The sweep's runs (not yet validated: :func:`validate`). Raises :class:`SweepError`."""
    if spec.seeds is None:
        seeds: list[int | None] = [None]
    elif isinstance(spec.seeds, SeedRange):
        if spec.seeds.start + spec.seeds.count - 1 > MAX_SEED:
            raise SweepError("seeds.count", f"the last seed would exceed {MAX_SEED}")
        seeds = list(range(spec.seeds.start, spec.seeds.start + spec.seeds.count))
    else:
        if not spec.seeds:
            raise SweepError("seeds", "give at least one seed (or leave seeds out)")
        for j, s in enumerate(spec.seeds):
            if not 0 <= s <= MAX_SEED:
                raise SweepError(f"seeds[{j}]", f"a seed is an integer 0 … {MAX_SEED}")
        seeds = list(spec.seeds)
    grid = spec.grid or {}
    for path, values in grid.items():
        _segments(path)
        if not values:
            raise SweepError(f"grid[{json.dumps(path)}]", "give at least one value")
    paths = list(grid)
    points = list(itertools.product(*(grid[p] for p in paths))) if paths else [()]
    # the size is known before any scenario is generated: refuse an oversized sweep cheaply
    n_scen = sum(int(e.get("count", 1)) if isinstance(e, dict) and "generate" in e and isinstance(e.get("count", 1), int)
                 else 1 for e in spec.scenarios)
    axes = [n_scen, len(seeds), len(spec.planners or [None]), len(spec.knowledge or [None]), len(points),
            len(spec.variants or [None])]
    total = math.prod(axes)
    if total > MAX_RUNS:
        sizes = " × ".join(str(a) for a in axes)
        raise SweepError("document", f"{total} runs ({sizes}: scenarios × seeds × planners × knowledge × grid points × "
                                     f"variants); at most {MAX_RUNS} per sweep")
    bases, base_set, labels = _scenario_sets(spec)
    return Plan(name=spec.name, bases=bases, base_set=base_set, set_labels=labels, seeds=seeds,
                planners=list(spec.planners or [None]), knowledge=list(spec.knowledge or [None]),
                grid_paths=paths, grid_points=points, variants=list(spec.variants or [None]))


def _describe(plan: Plan, index: int) -> str:
    b, s, p, k, g, v = plan.decode(index)
    name = plan.bases[b].get("name") if isinstance(plan.bases[b].get("name"), str) else None
    bits = [f"scenario {name or plan.set_labels[plan.base_set[b]]}"]
    if plan.planners[p] is not None:
        bits.append(f"planner {plan.planners[p]}")
    if plan.knowledge[k] is not None:
        bits.append(f"knowledge {plan.knowledge[k]}")
    bits += [f"{path}={json.dumps(val)}" for path, val in zip(plan.grid_paths, plan.grid_points[g])]
    if plan.variants[v] is not None:
        bits.append(f"variant {v}")
    return f"run {index} ({', '.join(bits)})"


def _blame(plan: Plan, index: int, field_path: str) -> str:
    """The request field responsible for an invalid run document's ``field_path``."""
    b, s, p, k, g, v = plan.decode(index)
    for path in plan.grid_paths:
        if field_path == path or field_path.startswith(path + ".") or field_path.startswith(path + "["):
            return f"grid[{json.dumps(path)}]"
    if field_path == "planner.algorithm" and plan.planners[p] is not None:
        return f"planners[{p}]"
    if field_path == "planner.knowledge" and plan.knowledge[k] is not None:
        return f"knowledge[{k}]"
    if plan.variants[v] is not None:
        return f"variants[{v}]"
    if plan.grid_paths and field_path.split(".")[0].split("[")[0] in {gp.split(".")[0] for gp in plan.grid_paths}:
        return f"grid[{json.dumps(plan.grid_paths[0])}]"  # a cross-field check (e.g. w1 + w2 = 1) on a gridded object
    return f"scenarios[{plan.base_set[b]}]"


def validate(plan: Plan) -> None:
    """Parse every distinct run document (all but the seed vary); raise :class:`SweepError`
    naming the request field and the first run it breaks."""
    from planner_core.documents import parse_scenario
    from planner_core.errors import ScenarioError

    nb, ns, np_, nk, ng, nv = plan.dims
    for b, p, k, g, v in itertools.product(range(nb), range(np_), range(nk), range(ng), range(nv)):
        index = ((((b * ns) * np_ + p) * nk + k) * ng + g) * nv + v
        try:
            parse_scenario(plan.document(index))
        except SweepError as exc:
            raise SweepError(exc.field, f"{_describe(plan, index)}: {exc.message}") from None
        except ScenarioError as exc:
            e = exc.errors[0]
            raise SweepError(_blame(plan, index, e["field"]), f"{_describe(plan, index)}: {e['field']}: {e['message']}") from None


def prepare(data: Any) -> Plan:
    """Request body (parsed JSON) → validated :class:`Plan`. CPU work: call it off the event loop."""
    plan = expand(parse_spec(data))
    validate(plan)
    return plan


# ============================================================================ batches


def _optimiser_budget(settings: Mapping[str, Any]) -> float:
    """The PSO–BA work per move relative to the defaults (5 × 5 particles × iterations, 10 × 10 bats × iterations)."""
    if settings.get("algorithm", "pso-ba") not in ("pso-ba", "pso", "ba"):
        return 0.0
    s = {"pso_particles": 5, "pso_iterations": 5, "ba_bats": 10, "ba_iterations": 10, **settings}
    return s["pso_particles"] * s["pso_iterations"] * s["ba_bats"] * s["ba_iterations"] / 2500.0


def estimate_run_s(doc: Mapping[str, Any]) -> float:
    """A run's expected wall time (s), from its document. Calibrated on this project's machine
    (2 cores, 2024, paper scenario ~1.1 ms per iteration of both robots with pso-ba): a fixed
    3 ms (world, metrics, scoring) plus iterations × (0.25 ms + the optimisers' share + 0.015 ms
    per moving and 0.01 ms per static obstacle). Iterations: the max_iterations, or fewer when
    the chaser should catch the target sooner (twice the straight-line distance over its step)."""
    chaser, target = doc.get("chaser") or {}, doc.get("target") or {}
    try:
        dist = math.dist(chaser["start"], target["start"])
        iters = min(float(doc.get("max_iterations", 1000)), 20.0 + 2.0 * dist / float(chaser["step"]))
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        iters = float(doc.get("max_iterations", 1000))
    per_iter_ms = (0.25 + 0.3 * _optimiser_budget(doc.get("planner") or {})
                   + 0.2 * _optimiser_budget(doc.get("target_planner") or {})
                   + 0.015 * len(doc.get("dynamic_obstacles") or []) + 0.01 * len(doc.get("static_obstacles") or []))
    return 0.003 + iters * per_iter_ms / 1000.0


def plan_batches(plan: Plan, workers: int = 1) -> list[tuple[int, int]]:
    """Consecutive run ranges ``[start, end)`` of about :data:`BATCH_TARGET_S` each by the estimate
    (smaller for a short sweep, so that ``workers`` share its tail)."""
    # one estimate per distinct document but the seed: the seed does not change the estimate
    cost: dict[tuple[int, ...], float] = {}

    def est(i: int) -> float:
        b, _, p, k, g, v = plan.decode(i)
        key = (b, p, k, g, v)
        if key not in cost:
            cost[key] = estimate_run_s(plan.document(i))
        return cost[key]

    costs = [est(i) for i in range(plan.total)]
    target = min(BATCH_TARGET_S, max(MIN_BATCH_S, sum(costs) / (TAIL_SHARES * max(1, workers))))
    batches: list[tuple[int, int]] = []
    start, acc = 0, 0.0
    for i, c in enumerate(costs):
        acc += c
        if acc >= target or i + 1 - start >= MAX_BATCH_RUNS:
            batches.append((start, i + 1))
            start, acc = i + 1, 0.0
    if start < plan.total:
        batches.append((start, plan.total))
    return batches


# ============================================================================ rows

#: The run row (``GET /v1/sweeps/{id}/runs``): spec §10's fields first, then the rest of the score.
RUN_FIELDS: tuple[str, ...] = (
    "index", "scenario", "seed", "outcome", "capture_iteration", "lower_bound", "capture_ratio", "path_length",
    "collisions", "elapsed_s",
)
SCORE_FIELDS: tuple[str, ...] = (
    "planner", "knowledge", "aim", "iterations", "success", "target_collisions", "planner_collisions", "path_ratio",
    "final_distance", "reference_length", "reference_kind", "static_target", "smoothness_deg", "min_clearance", "obstacles", "static_obstacles",
    "dynamic_obstacles", "iteration_ms", "modes", "error",
)


def run_row(plan: Plan, index: int, result: Mapping[str, Any], cache: Any = None) -> dict[str, Any]:
    """One run's compact row from its result document (the result itself is not kept).
    ``cache``: a :class:`planner_core.suites.scoring.GeodesicCache` shared by the runs of a batch."""
    from planner_core.suites.scoring import score_result

    rec = score_result(result, cache=cache)
    sc = result["scenario"]
    row: dict[str, Any] = {"index": index, "scenario": sc.get("name"), "seed": sc.get("seed"), "group": plan.group(index),
                           "outcome": rec["outcome"], "capture_iteration": rec["capture_iteration"],
                           "lower_bound": rec["lower_bound"], "capture_ratio": rec["capture_ratio"],
                           "path_length": rec["path_length"], "collisions": rec["collisions"],
                           "elapsed_s": float(result.get("elapsed_s") or 0.0)}
    row.update({k: rec[k] for k in SCORE_FIELDS})
    return row


def failed_row(plan: Plan, index: int, message: str) -> dict[str, Any]:
    """The row of a run that ended without a result (an error in the run, or its batch failed)."""
    doc = plan.document(index)
    settings = doc.get("planner") or {}
    row: dict[str, Any] = {"index": index, "scenario": doc.get("name", "unnamed"), "seed": doc.get("seed", 0),
                           "group": plan.group(index), **{k: None for k in RUN_FIELDS[3:]}}
    row.update({k: None for k in SCORE_FIELDS})
    row.update(outcome="failed", error=message, success=False, collisions=0, target_collisions=0,
               planner=settings.get("algorithm", "pso-ba"), knowledge=settings.get("knowledge", "sensors"),
               aim=settings.get("aim", "target"))
    return row


def _bench_record(row: Mapping[str, Any]) -> dict[str, Any]:
    """A run row as :func:`planner_core.suites.scoring.summarise` reads it."""
    return {**row, "wall_s": row.get("elapsed_s"), "obstacles": row.get("obstacles") or 0}


def group_rows(plan: Plan, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Spec §7 rows, one per group (scenario set × planner × knowledge × grid point × variant),
    in run order, with ``group``, and means and 95 % bootstrap intervals of the ratios."""
    from planner_core.suites.scoring import summarise, with_intervals

    groups: dict[str, tuple[dict[str, Any], list[dict[str, Any]]]] = {}
    for row in sorted(rows, key=lambda r: r["index"]):
        g = plan.group(int(row["index"]))
        key = json.dumps(g, sort_keys=True)
        groups.setdefault(key, (g, []))[1].append(_bench_record(row))
    out = []
    for g, recs in groups.values():
        planners = {r.get("planner") for r in recs}
        row = {"suite": plan.name, "planner": g.get("planner") or (planners.pop() if len(planners) == 1 else None),
               "group": g, **summarise(recs)}
        out.append(with_intervals(row, recs))
    return out


CSV_FIELDS: tuple[str, ...] = RUN_FIELDS[:3] + ("group",) + RUN_FIELDS[3:] + SCORE_FIELDS


def runs_csv(rows: Sequence[Mapping[str, Any]], group_keys: Sequence[str]) -> str:
    """The run rows as CSV: one line per run, the group values as ``group.<name>`` columns."""
    import csv
    import io

    buf = io.StringIO()
    head = list(RUN_FIELDS[:3]) + [f"group.{k}" for k in group_keys] + list(RUN_FIELDS[3:]) + list(SCORE_FIELDS)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for r in rows:
        g = r.get("group") or {}
        cells = [r.get(k) for k in RUN_FIELDS[:3]] + [g.get(k) for k in group_keys] + [r.get(k) for k in RUN_FIELDS[3:]]
        cells += [json.dumps(r.get(k), sort_keys=True) if isinstance(r.get(k), (dict, list)) else r.get(k) for k in SCORE_FIELDS]
        w.writerow(["" if c is None else c for c in cells])
    return buf.getvalue()


def group_keys(plan: Plan) -> list[str]:
    return list(plan.group(0)) if plan.total else []


def iter_chunks(seq: Sequence[Any], size: int) -> Iterator[Sequence[Any]]:
    for i in range(0, len(seq), size):
        yield seq[i:i + size]
