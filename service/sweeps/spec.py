"""The request of ``POST /v1/sweeps`` (docs/sweeps.md): its model, its limits, and the run count
computed from the axes' lengths alone, before anything is expanded or generated."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

#: Largest number of runs of one sweep (the product of the axes).
MAX_RUNS = 10_000
#: Largest ``count`` of one generator entry, and of scenarios in all.
MAX_GENERATED = 1_000
MAX_SCENARIOS = 1_000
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
    """The request body of ``POST /v1/sweeps`` (docs/sweeps.md)."""

    model_config = ConfigDict(extra="forbid")
    name: StrictStr = Field("sweep", max_length=200, description="Free text.")
    scenarios: list[StrictStr | dict[str, Any]] = Field(
        min_length=1, max_length=MAX_SCENARIOS,
        description="Built-in scenario names, scenario documents, or generator specs {generate, count, seed}.",
    )
    seeds: list[StrictInt] | SeedRange | None = Field(
        None, description=("Seeds replacing each scenario's own: a list of integers or {start, count}; absent: the "
                           "scenario's seed. With seeds given, neither the grid nor a variant may set seed."),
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


def grid_field(path: str) -> str:
    """The request field of a grid axis, as a 422 names it: ``grid["planner.w1"]``."""
    return f"grid[{json.dumps(path)}]"


def field_name(loc: Sequence[Any]) -> str:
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
        from planner_core.documents.loading import json_type

        raise SweepError("document", f"a sweep must be a JSON object, got {json_type(data)}")
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        # of a union's alternatives, the one that got furthest into the input is the one meant
        err = max(exc.errors(), key=lambda e: len(e["loc"]))
        raise SweepError(field_name(err["loc"]), err["msg"]) from None
    _check_seed_sources(spec)
    return spec


def _check_seed_sources(spec: SweepSpec) -> None:
    """A run has one seed: with ``seeds`` given, a grid or variant that also sets ``seed`` would
    be overwritten by it while the run's group still named the grid's value. Refused."""
    if spec.seeds is None:
        return
    if spec.grid and "seed" in spec.grid:
        raise SweepError(grid_field("seed"), "seeds is given too: a run's seed comes from one place; "
                                             "put the values in seeds, or drop seeds and keep the grid axis")
    for i, variant in enumerate(spec.variants or []):
        if "seed" in variant:
            raise SweepError(f"variants[{i}].seed", "seeds is given too: a run's seed comes from one place; "
                                                    "put the values in seeds, or drop seeds")


def scenario_count(spec: SweepSpec) -> int:
    """Scenarios of the sweep, counted from the request (a generator entry counts ``count``)."""
    return sum(int(e.get("count", 1)) if isinstance(e, dict) and "generate" in e and isinstance(e.get("count", 1), int)
               else 1 for e in spec.scenarios)


def seed_count(spec: SweepSpec) -> int:
    if spec.seeds is None:
        return 1
    if isinstance(spec.seeds, SeedRange):
        return spec.seeds.count
    return len(spec.seeds)


def axes(spec: SweepSpec) -> list[int]:
    """The axes' lengths: scenarios, seeds, planners, knowledge, grid points, variants. Grid
    points are the product of the grid paths' lengths: nothing is expanded to know it."""
    grid = spec.grid or {}
    points = math.prod(len(v) for v in grid.values()) if grid else 1
    return [scenario_count(spec), seed_count(spec), len(spec.planners or ()) or 1, len(spec.knowledge or ()) or 1,
            points, len(spec.variants or ()) or 1]


def check_size(spec: SweepSpec) -> int:
    """The number of runs; :class:`SweepError` above :data:`MAX_RUNS` (before any expansion)."""
    for path, values in (spec.grid or {}).items():
        if not values:
            raise SweepError(grid_field(path), "give at least one value")
    sizes = axes(spec)
    planned = sizes[0]
    if planned > MAX_SCENARIOS:
        raise SweepError("scenarios", f"{planned} scenarios in all; at most {MAX_SCENARIOS}")
    total = math.prod(sizes)
    if total > MAX_RUNS:
        grid = spec.grid or {}
        shown = " × ".join(str(a) for a in sizes)
        if len(grid) > 1:
            shown += f"; grid points {' × '.join(str(len(v)) for v in grid.values())}"
        raise SweepError("document", f"{total} runs ({shown}: scenarios × seeds × planners × knowledge × grid points × "
                                     f"variants); at most {MAX_RUNS} per sweep")
    return total
