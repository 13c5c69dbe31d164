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
