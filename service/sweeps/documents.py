"""A run's scenario document from its parts: JSON patching (merge a variant, set a dotted path)."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

from service.sweeps.spec import SweepError, grid_field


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
        raise SweepError(grid_field(path), "a dotted path into the scenario document, e.g. planner.w1")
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
                raise SweepError(grid_field(path),
                                 f"{'.'.join(parts[:i]) or 'document'} is a list of {len(node)}: {part!r} is not a position in it")
            if last:
                node[int(part)] = copy.deepcopy(value)
            else:
                node = node[int(part)]
        else:
            raise SweepError(grid_field(path), f"{'.'.join(parts[:i])} is a value, not an object: cannot set {part!r} in it")


#: Equation (5) of the paper, w1 + w2 = 1: a grid axis on one weight sets its partner to the rest.
_PAIRED = {"w1": "w2", "w2": "w1"}
_PLANNER_OBJECTS = ("planner", "target_planner")


def _partner(path: str, value: Any, grid_paths: Sequence[str]) -> tuple[str, float] | None:
    """``(planner.w2, 1 - value)`` for a grid path ``planner.w1`` (either weight, either planner
    object) when the grid does not set the partner itself and the value is a weight in [0, 1];
    else ``None`` (any other value is left for the scenario's validation to refuse)."""
    head, _, last = path.rpartition(".")
    if head not in _PLANNER_OBJECTS or last not in _PAIRED:
        return None
    partner = f"{head}.{_PAIRED[last]}"
    if partner in grid_paths or isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        return None
    return partner, round(1.0 - float(value), 12)  # 1 - 0.7 is 0.30000000000000004 in floating point


def build_document(base: Mapping[str, Any], variant: Mapping[str, Any] | None, grid_paths: Sequence[str],
                   point: Sequence[Any], planner: str | None, knowledge: str | None, seed: int | None) -> dict[str, Any]:
    doc: dict[str, Any] = copy.deepcopy(dict(base))
    if variant:
        doc = merge(doc, variant)
    for path, value in zip(grid_paths, point):
        set_path(doc, path, value)
        paired = _partner(path, value, grid_paths)
        if paired is not None:
            set_path(doc, *paired)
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
