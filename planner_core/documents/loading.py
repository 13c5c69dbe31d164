"""JSON text or mappings to validated documents, every failure a ``ScenarioError`` whose fields
are dotted paths with list indices (``static_obstacles[2].radius``)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from planner_core.documents.result import Result
from planner_core.documents.scenario import Scenario
from planner_core.documents.shapes import SHAPE_TYPES
from planner_core.errors import ScenarioError


def load_document(data: str | bytes | bytearray) -> Any:
    """JSON text to Python values. ``NaN``/``Infinity`` literals become floats and are then
    rejected by the models with their field path; a syntax error names the field ``document``."""
    try:
        return json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError("document", f"invalid JSON: {exc}") from None
    except RecursionError:
        raise ScenarioError("document", "invalid JSON: nested too deeply") from None


def json_type(value: Any) -> str:
    """The JSON name of a parsed value's type (``null``, ``array``, ...), for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "an array"
    if isinstance(value, Mapping):
        return "an object"
    return type(value).__name__


def expect_object(data: Any, what: str) -> Mapping[str, Any]:
    """``data`` if it is a JSON object; else :class:`ScenarioError` on ``document``."""
    if not isinstance(data, Mapping):
        raise ScenarioError("document", f"a {what} must be a JSON object, got {json_type(data)}")
    return data


def _loc_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in SHAPE_TYPES:
            continue  # the discriminated union's tag, not a field of the document
        else:
            out += f".{part}" if out else str(part)
    return out


def _join(prefix: str, field: str) -> str:
    if not prefix:
        return field
    if not field:
        return prefix
    return f"{prefix}{field}" if field.startswith("[") else f"{prefix}.{field}"


def _one_line(message: str) -> str:
    return " ".join(message.split())


_BOUNDS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number")


def _non_finite_text(value: Any) -> bool:
    """Whether ``value`` is a string that reads as a NaN or infinite float ("NaN", "-inf", ...)."""
    if not isinstance(value, str):
        return False
    try:
        return not math.isfinite(float(value))
    except ValueError:
        return False


def scenario_error_from_validation(exc: ValidationError) -> ScenarioError:
    """A pydantic ``ValidationError`` as a ``ScenarioError`` with dotted field paths."""
    pairs: list[tuple[str, str]] = []
    for err in exc.errors(include_url=False):
        path = _loc_path(tuple(err["loc"]))
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, ScenarioError):
            # raised by a model validator: its fields are relative to the model at `path`
            pairs.extend((_join(path, e["field"]), _one_line(e["message"])) for e in inner.errors)
            continue
        msg = err["msg"]
        for prefix in ("Value error, ", "Assertion failed, "):
            msg = msg.removeprefix(prefix)
        ctx = err.get("ctx") or {}
        if err["type"] == "too_long":
            msg = f"at most {ctx.get('max_length')} items allowed (a documented limit), got {ctx.get('actual_length')}"
            if ctx.get("max_length") == 2:
                msg = "a point is [x, y]"
        elif err["type"] == "too_short" and ctx.get("min_length") == 2:
            msg = "a point is [x, y]"
        elif err["type"] == "tuple_type":  # pydantic's word for what a document writes as a JSON array
            msg = f"expected an array, got {json_type(err.get('input'))}"
        elif err["type"] in _BOUNDS and _non_finite_text(err.get("input")):
            # "NaN" or "inf" as a string, which pydantic reads as a float and then finds out of
            # bounds: the number is not finite, whatever its bounds
            msg = "NaN or infinite numbers are not allowed"
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            path = _join(path, "type")
            msg = f"unknown shape type (expected one of {', '.join(SHAPE_TYPES)})" if err["type"] == "union_tag_invalid" else "missing shape type"
        pairs.append((path or "document", _one_line(msg)))
    return ScenarioError(pairs)


_Model = TypeVar("_Model", bound=BaseModel)


def _validate(model: type[_Model], data: Any) -> _Model:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise scenario_error_from_validation(exc) from None


def parse_scenario(data: Mapping[str, Any] | str | bytes | Scenario) -> Scenario:
    """Validate a scenario document (a mapping, or JSON text) into an immutable ``Scenario``.

    Args:
        data: a ``pathchase.scenario/1`` document as a mapping or JSON text (``str`` or
            ``bytes``); a ``Scenario`` is returned as it is.

    Returns:
        The validated scenario, defaults filled in.

    Raises:
        ScenarioError: the text is not JSON, the document is not an object, or a field is
            invalid; its ``errors`` name every offending field as a dotted path with list
            indices (``static_obstacles[2].radius``).
    """
    if isinstance(data, Scenario):
        return data
    if isinstance(data, (str, bytes, bytearray)):
        data = load_document(data)
    return _validate(Scenario, dict(expect_object(data, "scenario")))


def parse_result(data: Mapping[str, Any] | str | bytes) -> Result:
    """Validate a result document (for clients reading ``pathchase.result/1``)."""
    if isinstance(data, (str, bytes, bytearray)):
        data = load_document(data)
    return _validate(Result, dict(expect_object(data, "result")))
