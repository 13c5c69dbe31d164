"""Every planner, built-in or a plugin, found the same way (docs/plugins.md): a class registered under
the ``pathchase.planners`` entry-point group, named by its ``algorithm``.

:func:`planners` discovers them once per process; a plugin that fails to import, or a name
provided twice, is kept as a broken entry with the reason, so the others work and using the
broken one is bad input saying why. :func:`validate_params` checks a document's ``planner``
against the chosen planner's ``Params``; :func:`check_scenario` does so for both robots (what
:func:`planner_core.parse_scenario` and :func:`planner_core.run` call); :func:`make_planner`
builds one robot's planner (the chaser's aimed by ``planner.aim``, :mod:`~planner_core.planners.aim`).
"""

from __future__ import annotations

import functools
import importlib.metadata as md
import inspect
import logging
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from planner_core.documents import PlannerSettings, Scenario
from planner_core.documents.loading import parse_scenario as documents_parse
from planner_core.documents.loading import scenario_error_from_validation
from planner_core.documents.planner_settings import ALGORITHM_ALIASES, ALGORITHM_PATTERN, COMMON_SETTINGS
from planner_core.errors import ScenarioError
from planner_core.geometry import geodesic, obstacles, packed, segment_visibility
from planner_core.planners.aim import Aimed
from planner_core.planners.protocol import Planner

__all__ = [
    "GROUP",
    "PlannerEntry",
    "catalogue",
    "check_scenario",
    "entry",
    "fit_settings",
    "make_planner",
    "parse_scenario",
    "planners",
    "settings_as_run",
    "usable",
    "validate_params",
    "warm_up",
]

#: The entry-point group planners are registered in.
GROUP = "pathchase.planners"

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlannerEntry:
    """One planner found in the entry-point group: its class, or why it cannot be used."""

    name: str
    target: str  # "module:attribute" of the entry point(s)
    distribution: str
    version: str
    cls: type[Any] | None
    error: str | None = None

    @property
    def params_model(self) -> type[BaseModel] | None:
        """The planner's ``Params`` model (``None``: it has no settings of its own)."""
        params = getattr(self.cls, "Params", None)
        return params if isinstance(params, type) and issubclass(params, BaseModel) else None

    @property
    def summary(self) -> str:
        """The first paragraph of the class's docstring, as one line."""
        doc = (self.cls.__doc__ or "") if self.cls is not None else ""
        return " ".join(doc.strip().split("\n\n")[0].split())

    def describe(self) -> dict[str, Any]:
        """The planner as ``pathchase planners --json`` and ``GET /v1/planners`` list it."""
        model = self.params_model
        schema = model.model_json_schema(mode="serialization") if model is not None else {}
        settings = {k: _setting(v, schema.get("$defs", {})) for k, v in schema.get("properties", {}).items()}
        if model is not None:
            for k, f in model.model_fields.items():
                if k in settings and "default" not in settings[k] and f.default_factory is not None:
                    settings[k]["default"] = _factory_default(model, k)
        out: dict[str, Any] = {
            "name": self.name,
            "distribution": self.distribution,
            "version": self.version,
            "summary": self.summary,
            "settings": settings,
            "error": self.error if self.error is not None else self.unavailable,
        }
        return out

    @property
    def unavailable(self) -> str | None:
        """Why this planner cannot run in this process (its ``unavailable()``), or None."""
        why = getattr(self.cls, "unavailable", None)
        try:
            reason = why() if callable(why) else None
        except Exception as exc:  # a plugin's code: its answer is that it cannot run
            return f"its unavailable() raised {type(exc).__name__}: {_one_line(str(exc))}"
        return f"unavailable here: {reason}" if reason else None


def _factory_default(model: type[BaseModel], name: str) -> Any:
    """The JSON value of a ``default_factory`` field's default (the JSON schema leaves it out)."""
    try:
        return model.model_construct().model_dump(mode="json", include={name})[name]
    except Exception:  # a factory that needs validated data, or a value JSON cannot hold: no default shown
        return None


def _setting(schema: Mapping[str, Any], defs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    keep = ("type", "default", "description", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "enum")
    out = {k: schema[k] for k in keep if k in schema}
    ref = schema.get("$ref")
    if "type" not in out and isinstance(ref, str) and defs:  # a nested model (or an enum) of the plugin's
        target = defs.get(ref.rsplit("/", 1)[-1], {})
        out.update({k: target[k] for k in ("type", "enum") if k in target and k not in out})
    if "type" not in out and "anyOf" in schema:
        out["type"] = [s.get("type") for s in schema["anyOf"] if "type" in s]
    return out


def _dist(ep: md.EntryPoint) -> tuple[str, str]:
    dist = ep.dist
    if dist is None:
        return "unknown", "unknown"
    return str(dist.metadata["Name"] or dist.name), str(dist.version)


def _load(eps: Iterable[md.EntryPoint]) -> dict[str, PlannerEntry]:
    by_name: dict[str, list[md.EntryPoint]] = {}
    for ep in eps:
        same = by_name.setdefault(ep.name, [])
        if not any(e.value == ep.value and _dist(e) == _dist(ep) for e in same):
            same.append(ep)  # an install may list one distribution's entry point twice
    found: dict[str, PlannerEntry] = {}
    for name, group in by_name.items():  # registration order: pathchase's own as its pyproject lists them
        dist, version = _dist(group[0])
        if len(group) > 1:
            who = "; ".join(f"{_dist(e)[0]} {_dist(e)[1]} ({e.value})" for e in group)
            found[name] = PlannerEntry(name, group[0].value, dist, version, None, f"the name is provided twice: by {who}")
            continue
        ep = group[0]
        try:
            cls = ep.load()
        except Exception as exc:  # a plugin's import may raise anything; it must not take the rest down
            found[name] = PlannerEntry(name, ep.value, dist, version, None,
                                       f"failed to import {ep.value}: {type(exc).__name__}: {_one_line(str(exc))}")
            continue
        error = _class_error(name, ep.value, cls)
        found[name] = PlannerEntry(name, ep.value, dist, version, cls if error is None else None, error)
    return found


def _class_error(name: str, value: str, cls: Any) -> str | None:
    """Why the class an entry point names cannot be a planner under that name, or None."""
    if not re.fullmatch(ALGORITHM_PATTERN, name):
        return f"{name!r} is not an algorithm name (one of [a-z][a-z0-9-]*, docs/plugins.md)"
    if not (callable(cls) and hasattr(cls, "plan")):
        return f"{value} is not a planner class (it has no plan method)"
    params = getattr(cls, "Params", None)
    if params is None:
        return None
    if not (isinstance(params, type) and issubclass(params, BaseModel)):
        return f"{value}.Params is not a pydantic model (got {params!r})"
    shadowed = sorted(set(params.model_fields) & set(COMMON_SETTINGS))
    if shadowed:
        return f"{value}.Params redefines the common setting(s) {', '.join(shadowed)}"
    try:
        params.model_json_schema(mode="serialization")
    except Exception as exc:  # its settings could not be listed (pathchase planners, the viewer's form)
        return f"{value}.Params has no JSON schema: {type(exc).__name__}: {_one_line(str(exc))}"
    return None


def _one_line(text: str) -> str:
    return " ".join(text.split())


@functools.cache
def _discovered() -> dict[str, PlannerEntry]:
    return _load(md.entry_points(group=GROUP))


#: Planners added in this process only (:func:`planner_core.testing.temporary_planner`), by name.
_TEMPORARY: dict[str, PlannerEntry] = {}


def planners() -> dict[str, PlannerEntry]:
    """Every planner registered in the ``pathchase.planners`` group, by name (discovered once
    per process: install a plugin, then start the process)."""
    found = _discovered()
    return {**found, **_TEMPORARY} if _TEMPORARY else found


def usable() -> list[str]:
    """The names of the planners that can run in this process (not broken, not unavailable)."""
    out = []
    for name in planners():
        try:
            entry(name)
        except ScenarioError:
            continue
        out.append(name)
    return out


def entry(name: str, field: str = "algorithm") -> PlannerEntry:
    """The usable planner called ``name``; bad input (a ``ScenarioError`` on ``field``) when
    there is none, or it is broken, or cannot run here."""
    found = planners()
    e = found.get(name)
    if e is None:
        usable = ", ".join(n for n, x in found.items() if x.error is None and x.unavailable is None)
        raise ScenarioError(field, f'unknown algorithm "{name}" (expected one of {usable})')
    if e.error is not None or e.cls is None:
        raise ScenarioError(field, f'planner "{name}" cannot be used: {e.error}')
    why = e.unavailable  # asked once: a plugin's unavailable() may answer differently each time
    if why is not None:  # it said why, or raised
        raise ScenarioError(field, f'planner "{name}" cannot be used: {why}')
    return e


def validate_params(settings: PlannerSettings, who: str = "planner") -> BaseModel | None:
    """The chosen planner's validated ``Params`` from a document's ``planner`` (its fields
    other than the common settings). Raises ``ScenarioError`` naming ``who.field``: a field the
    planner does not have, or one its ``Params`` refuses."""
    e = entry(settings.algorithm, f"{who}.algorithm")
    if not _frozen(e.params_model):
        return _validate_params(e, settings, who)
    try:
        return _validated_frozen(e, settings, who)
    except TypeError:  # a setting that cannot be hashed: validated each time
        return _validate_params(e, settings, who)


def _frozen(model: type[BaseModel] | None) -> bool:
    return model is None or bool(model.model_config.get("frozen"))


@functools.lru_cache(maxsize=256)
def _validated_frozen(e: PlannerEntry, settings: PlannerSettings, who: str) -> BaseModel | None:
    """:func:`_validate_params` of frozen ``Params`` (an immutable answer may serve every run with
    these settings: a sweep's, a bench case's)."""
    return _validate_params(e, settings, who)


def _validate_params(e: PlannerEntry, settings: PlannerSettings, who: str) -> BaseModel | None:
    given = settings.planner_fields
    model = e.params_model
    known = set(model.model_fields) if model is not None else set()
    unknown = [(f"{who}.{k}", f'not a setting of algorithm "{settings.algorithm}"') for k in given if k not in known]
    if unknown:
        raise ScenarioError(unknown)
    # The document's numbers are finite (docs/scenario.md), whatever a plugin's Params would accept.
    infinite = [(f, "NaN or infinite numbers are not allowed") for k, v in given.items() for f in _not_finite(v, f"{who}.{k}")]
    if infinite:
        raise ScenarioError(infinite)
    if model is None:
        return None
    try:
        params = model.model_validate(given, context={"common": settings})
    except ValidationError as exc:
        inner = scenario_error_from_validation(exc)
        raise ScenarioError([(f"{who}.{x['field']}" if x["field"] != "document" else who, x["message"])
                             for x in inner.errors]) from None
    # and so are the values they became: pydantic reads the strings "NaN" and "inf" as floats
    dumped = params.model_dump(include=set(given))
    infinite = [(f, "NaN or infinite numbers are not allowed") for k in given for f in _not_finite(dumped.get(k), f"{who}.{k}")]
    if infinite:
        raise ScenarioError(infinite)
    return params


def _not_finite(value: Any, path: str) -> list[str]:
    """The paths of the NaN or infinite numbers in ``value`` (a setting: a number, or lists and
    objects of them), named as the document's fields are (``planner.weights[1]``, ``planner.inner.goal``)."""
    if isinstance(value, (float, np.floating)):
        return [] if math.isfinite(value) else [path]
    if isinstance(value, (list, tuple)):
        return [f for i, v in enumerate(value) for f in _not_finite(v, f"{path}[{i}]")]
    if isinstance(value, dict):
        return [f for k, v in value.items() for f in _not_finite(v, f"{path}.{k}")]
    return []


def check_scenario(sc: Scenario) -> tuple[BaseModel | None, BaseModel | None]:
    """Both robots' ``Params`` (chaser's, target's), or a ``ScenarioError`` naming every bad field."""
    errors: list[tuple[str, str]] = []
    out: list[BaseModel | None] = []
    for who, settings in (("planner", sc.planner), ("target_planner", sc.target_planner)):
        try:
            out.append(validate_params(settings, who))
        except ScenarioError as exc:
            errors.extend((x["field"], x["message"]) for x in exc.errors)
            out.append(None)
    if errors:
        raise ScenarioError(errors)
    return out[0], out[1]


def settings_as_run(settings: PlannerSettings, params: BaseModel | None) -> PlannerSettings:
    """``settings`` with every setting of the planner filled in (defaults included): the
    result document's echo of what ran."""
    if params is None or _frozen(type(params)):
        try:
            return _settings_as_run_frozen(settings, params)
        except TypeError:  # a setting that cannot be hashed
            pass
    return _settings_as_run(settings, params)


@functools.lru_cache(maxsize=256)
def _settings_as_run_frozen(settings: PlannerSettings, params: BaseModel | None) -> PlannerSettings:
    return _settings_as_run(settings, params)


def _settings_as_run(settings: PlannerSettings, params: BaseModel | None) -> PlannerSettings:
    common = settings.model_dump(include=set(PlannerSettings.model_fields))
    extra = params.model_dump(mode="json") if params is not None else {}
    return PlannerSettings.model_validate({**common, **extra})


_WARM: set[type[Any]] = set()  # the planner classes whose kernels this process has compiled or loaded


def warm_up(algorithms: set[str] | None = None, *, lenient: bool = False) -> None:
    """Compile (or load from numba's on-disk cache) the kernels of these planners (all usable
    ones: None), and the geodesics' and the packed queries' (several planners use them, and every
    run's hindsight bound, docs/knowledge.md#the-hindsight-lower-bound). A planner's kernels are
    its class's static ``warm_up()``, if any; once per planner per process (every run calls this).

    A planner's own ``warm_up`` that raises propagates when ``algorithms`` names it (a run then
    ends failed naming the planner); warming every planner (None: a worker's start) or
    ``lenient`` (the bench's start, for the planners it runs) logs it and goes on, so one
    plugin's broken kernels leave the other planners working."""
    segment_visibility.warm_up()
    geodesic.warm_up()
    obstacles.warm_up()
    packed.warm_up()
    found = planners()
    for name in sorted(found if algorithms is None else algorithms):
        e = found.get(name)
        if e is None or e.cls is None or e.cls in _WARM:
            continue
        kernel = getattr(e.cls, "warm_up", None)
        if callable(kernel):
            if algorithms is not None and not lenient:
                kernel()
            else:
                try:
                    kernel()
                except (Exception, SystemExit) as exc:  # a plugin's code: not warm, so its own runs retry and fail naming it
                    _log.warning('planner "%s": warm_up raised %s: %s (its runs will fail; the other planners work)',
                                 name, type(exc).__name__, _one_line(str(exc)))
                    continue
        _WARM.add(e.cls)


def make_planner(settings: PlannerSettings, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator, *, chaser: bool = False, capture_radius: float = 0.0,
                 params: BaseModel | None = None) -> Planner:
    """One robot's planner, built as docs/plugins.md says (``params``: its validated ``Params``,
    validated from ``settings`` when not given), the chaser's aimed by ``settings.aim`` (the
    target ignores ``aim``)."""
    e = entry(settings.algorithm)
    assert e.cls is not None  # entry() refuses broken ones
    if params is None:
        params = validate_params(settings)
    radius = float(capture_radius) if chaser else 0.0
    more = _accepted(e.cls, {"chaser": chaser, "capture_radius": radius, "knowledge": settings.knowledge,
                             "aim": settings.aim, "sensing_range": float(settings.sensing_range),
                             "hard_margin": float(settings.hard_margin)})
    planner: Planner = e.cls(params, step=float(step), start=start, goal=first_goal, rng=rng, **more)
    if chaser and settings.aim == "intercept" and not getattr(planner, "aims_itself", False):
        return Aimed(planner, float(step), radius)
    return planner


@functools.lru_cache(maxsize=256)  # per class: read once, not at every run's two constructions
def _keywords(cls: Any) -> frozenset[str] | None:
    """The keywords ``cls``'s constructor names, or None when it takes ``**more`` (or cannot be read)."""
    try:
        sig = inspect.signature(cls)
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()):
        return None
    return frozenset(n for n, p in sig.parameters.items()
                     if p.kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD))


def _accepted(cls: Any, more: dict[str, Any]) -> dict[str, Any]:
    """The further keywords of docs/plugins.md that ``cls`` takes: all of them with ``**more``, else
    the ones it names (a plugin that leaves ``**more`` out still gets step, start, goal and rng)."""
    names = _keywords(cls)
    return more if names is None else {k: v for k, v in more.items() if k in names}


def parse_scenario(data: Mapping[str, Any] | str | bytes | Scenario) -> Scenario:
    """Validate a scenario document (a mapping, or JSON text) into an immutable ``Scenario``,
    both robots' planner settings checked against their planners' ``Params`` (docs/plugins.md).

    Raises ``ScenarioError`` naming every offending field as a dotted path.
    """
    sc = documents_parse(data)
    check_scenario(sc)
    return sc


def fit_settings(settings: Mapping[str, Any]) -> dict[str, Any]:
    """A ``planner`` document reduced to what its algorithm has: the common settings and the
    fields of the chosen planner's ``Params`` (for documents built for many planners at once,
    such as the bench suites' scaled lengths; a document a user writes is refused instead)."""
    name = settings.get("algorithm", PlannerSettings.model_fields["algorithm"].default)
    e = entry(ALGORITHM_ALIASES.get(name, name), "planner.algorithm")
    model = e.params_model
    keep = set(COMMON_SETTINGS) | (set(model.model_fields) if model is not None else set())
    return {k: v for k, v in settings.items() if k in keep}


def catalogue() -> dict[str, Any]:
    """Every planner found, as ``pathchase planners --json`` and ``GET /v1/planners`` answer:
    each one's name, distribution and version, one-line summary, settings (defaults, bounds,
    descriptions) and error (``null``: usable), and the common settings every planner takes."""
    common = PlannerSettings.model_json_schema(mode="serialization").get("properties", {})
    return {
        "planners": [e.describe() for e in planners().values()],
        "common_settings": {k: _setting(v) for k, v in common.items()},
        "aliases": dict(ALGORITHM_ALIASES),
    }
