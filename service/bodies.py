"""Request bodies as JSON, with a field error for what Python's parser refuses on its own.

Python refuses to convert an integer literal of more than ``sys.get_int_max_str_digits()``
digits (4300 by default: a guard against quadratic conversion), with a message about
``sys.set_int_max_str_digits()`` that names no field. :func:`load_json` answers it as any
other invalid value: 422 naming the field that holds the integer. The common path is the plain
``json.loads``; only a body that trips the guard is parsed again, with a hook that marks such
integers so that they can be found.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from service.errors import ApiError


class _Huge:
    """An integer literal too long to convert (its digit count)."""

    def __init__(self, digits: int) -> None:
        self.digits = digits


def _find(node: Any, path: list[Any]) -> tuple[list[Any], _Huge] | None:
    if isinstance(node, _Huge):
        return path, node
    if isinstance(node, dict):
        items: Any = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return None
    for key, value in items:
        found = _find(value, [*path, key])
        if found is not None:
            return found
    return None


def dotted(loc: Sequence[Any]) -> str:
    """``["static_obstacles", 2, "radius"]`` → ``static_obstacles[2].radius``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "document"


def load_json(body: bytes | str, field_of: Callable[[Sequence[Any]], str] = dotted) -> Any:
    """The body as JSON values; :class:`ApiError` 422 for invalid JSON (field ``document``) or an
    integer too long to convert (the field holding it, as ``field_of(path)`` names it)."""
    try:
        return json.loads(body)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ApiError(422, f"invalid JSON: {exc}", field="document") from None
    except RecursionError:
        raise ApiError(422, "invalid JSON: nested too deeply", field="document") from None
    except ValueError:
        pass  # the integer guard: find the integer
    limit = sys.get_int_max_str_digits()

    def parse_int(text: str) -> int | _Huge:
        digits = len(text.lstrip("-"))
        return _Huge(digits) if limit and digits > limit else int(text)

    try:
        doc = json.loads(body, parse_int=parse_int)
    except (ValueError, RecursionError) as exc:  # pragma: no cover - refused the first time for this reason
        raise ApiError(422, f"invalid JSON: {exc}", field="document") from None
    found = _find(doc, [])
    if found is None:  # pragma: no cover - the guard fired, so a marker exists
        raise ApiError(422, "invalid JSON: an integer too large", field="document")
    path, huge = found
    raise ApiError(422, f"an integer of {huge.digits} digits: too large (at most {limit} digits)", field=field_of(path))
