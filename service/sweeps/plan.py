"""A sweep expanded: the :class:`Plan` that rebuilds any run's document from its index, the
expansion of a request into it, and the up-front validation.

Expansion. The runs are the cartesian product, in this order (the last one varies fastest, so
run ``index`` decodes as a mixed-radix number):

    scenario (every scenario of every entry of ``scenarios``, in order)
    × seed × planner × knowledge × grid point × variant

The number of runs is known from the axes' lengths (:func:`service.sweeps.spec.check_size`)
and checked before anything is expanded or generated: an oversized request costs nothing.
The grid points are decoded from their index too (:meth:`Plan.point`), never listed.

A run's document is built from its scenario by, in order: merging the variant (dicts merge
recursively, anything else is replaced), setting each grid path, setting
``planner.algorithm`` and ``planner.knowledge``, and replacing ``seed``. So an axis named
explicitly wins over a variant that sets the same field; ``seed`` has one source (a grid or
variant that sets it next to ``seeds`` is refused, :func:`service.sweeps.spec.parse_spec`).

Validation. Every combination except the seed is parsed with :func:`parse_scenario` before the
sweep is accepted (the seed cannot make a document invalid beyond its range, which the request
model checks), so a bad value is a 422 that names the request field (``scenarios[1]``,
``grid["planner.w9"]``, ``planners[0]``, ``variants[2]``) and, in the message, the first run it
breaks and why.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from service.sweeps.documents import _segments, build_document
from service.sweeps.spec import (
    MAX_SEED,
    GeneratorSpec,
    SeedRange,
    SweepError,
    SweepSpec,
    check_size,
    grid_field,
    parse_spec,
)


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
    grid_values: list[list[Any]]  # one list per path; the points are their product
    variants: list[dict[str, Any] | None]
    # a plan stored by an earlier release lists its grid points instead (read back as they are)
    listed_points: list[tuple[Any, ...]] | None = None
    dims: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        points = len(self.listed_points) if self.listed_points is not None else math.prod(len(v) for v in self.grid_values)
        self.dims = (len(self.bases), len(self.seeds), len(self.planners), len(self.knowledge), points,
                     len(self.variants))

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

    def point(self, g: int) -> tuple[Any, ...]:
        """Grid point ``g``: one value per path (the last path varies fastest)."""
        if self.listed_points is not None:
            return self.listed_points[g]
        out = []
        for values in reversed(self.grid_values):
            g, r = divmod(g, len(values))
            out.append(values[r])
        return tuple(reversed(out))

    def group(self, index: int) -> dict[str, Any]:
        """The values that name the run's group (everything but the scenario within its set and the seed)."""
        b, _, p, k, g, v = self.decode(index)
        out: dict[str, Any] = {"scenarios": self.set_labels[self.base_set[b]]}
        if self.planners != [None]:
            out["planner"] = self.planners[p]
        if self.knowledge != [None]:
            out["knowledge"] = self.knowledge[k]
        for path, value in zip(self.grid_paths, self.point(g)):
            out[path] = value
        if self.variants != [None]:
            out["variant"] = v
        return out

    def document(self, index: int) -> dict[str, Any]:
        """Run ``index``'s scenario document (not yet validated)."""
        b, s, p, k, g, v = self.decode(index)
        return build_document(self.bases[b], self.variants[v], self.grid_paths, self.point(g),
                              self.planners[p], self.knowledge[k], self.seeds[s])

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "bases": self.bases, "base_set": self.base_set, "set_labels": self.set_labels,
                "seeds": self.seeds, "planners": self.planners, "knowledge": self.knowledge,
                "grid_paths": self.grid_paths, "grid_values": self.grid_values,
                "variants": self.variants}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Plan:
        return cls(name=data["name"], bases=data["bases"], base_set=data["base_set"], set_labels=data["set_labels"],
                   seeds=data["seeds"], planners=data["planners"], knowledge=data["knowledge"],
                   grid_paths=data["grid_paths"], grid_values=_grid_values(data),
                   listed_points=[tuple(p) for p in data["grid_points"]] if "grid_points" in data else None,
                   variants=data["variants"])


# ============================================================================ expansion


def _scenario_sets(spec: SweepSpec) -> tuple[list[dict[str, Any]], list[int], list[str]]:
    from planner_core import scenarios as builtins
    from planner_core.errors import ScenarioError
    from planner_core.suites.generators import FAMILIES, generate

    bases: list[dict[str, Any]] = []
    base_set: list[int] = []
    labels: list[str] = []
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
    """The sweep's runs (not yet validated: :func:`validate`). Raises :class:`SweepError`, an
    oversized sweep before anything is built."""
    check_size(spec)
    for path in spec.grid or {}:
        _segments(path)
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
    bases, base_set, labels = _scenario_sets(spec)
    return Plan(name=spec.name, bases=bases, base_set=base_set, set_labels=labels, seeds=seeds,
                planners=list(spec.planners or [None]), knowledge=list(spec.knowledge or [None]),
                grid_paths=list(grid), grid_values=[list(v) for v in grid.values()],
                variants=list(spec.variants or [None]))


def _describe(plan: Plan, index: int) -> str:
    b, s, p, k, g, v = plan.decode(index)
    name = plan.bases[b].get("name") if isinstance(plan.bases[b].get("name"), str) else None
    bits = [f"scenario {name or plan.set_labels[plan.base_set[b]]}"]
    if plan.planners[p] is not None:
        bits.append(f"planner {plan.planners[p]}")
    if plan.knowledge[k] is not None:
        bits.append(f"knowledge {plan.knowledge[k]}")
    bits += [f"{path}={json.dumps(val)}" for path, val in zip(plan.grid_paths, plan.point(g))]
    if plan.variants[v] is not None:
        bits.append(f"variant {v}")
    return f"run {index} ({', '.join(bits)})"


def _blame(plan: Plan, index: int, field_path: str) -> str:
    """The request field responsible for an invalid run document's ``field_path``."""
    b, s, p, k, g, v = plan.decode(index)
    for path in plan.grid_paths:
        if field_path == path or field_path.startswith(path + ".") or field_path.startswith(path + "["):
            return grid_field(path)
    if field_path == "planner.algorithm" and plan.planners[p] is not None:
        return f"planners[{p}]"
    if field_path == "planner.knowledge" and plan.knowledge[k] is not None:
        return f"knowledge[{k}]"
    if plan.variants[v] is not None:
        return f"variants[{v}]"
    if plan.grid_paths and field_path.split(".")[0].split("[")[0] in {gp.split(".")[0] for gp in plan.grid_paths}:
        return grid_field(plan.grid_paths[0])  # a cross-field check (e.g. w1 + w2 = 1) on a gridded object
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


def _grid_values(data: Mapping[str, Any]) -> list[list[Any]]:
    return [list(v) for v in data["grid_values"]] if "grid_values" in data else []
