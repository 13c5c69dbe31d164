"""One error root for the whole library (shapely-style), with a subclass for bad input."""

from __future__ import annotations

from collections.abc import Iterable


class PathchaseError(Exception):
    """Root of every error raised on purpose by pathchase."""


class ScenarioError(PathchaseError, ValueError):
    """A scenario (or planner setting) is invalid.

    ``errors`` is a list of ``{"field": "target.start", "message": "..."}``; ``field`` is a
    dotted path with list indices (``static_obstacles[2].radius``) so that the CLI, the REST
    API (HTTP 422) and the viewer can point at the offending input.
    """

    def __init__(self, field: str | Iterable[tuple[str, str]], message: str | None = None) -> None:
        """One bad ``field`` with its ``message``, or many (field, message) pairs."""
        if isinstance(field, str):
            pairs = [(field, message or "invalid value")]
        else:
            pairs = list(field)
        self.errors: list[dict[str, str]] = [{"field": f, "message": m} for f, m in pairs]
        super().__init__(str(self))

    @property
    def field(self) -> str:
        """The first bad field's path ("" without errors)."""
        return self.errors[0]["field"] if self.errors else ""

    def __str__(self) -> str:
        """Every error as ``field: message``, joined by "; "."""
        return "; ".join(f"{e['field']}: {e['message']}" for e in self.errors)


class Cancelled(PathchaseError):
    """A run was stopped by its ``should_stop`` predicate (job cancellation)."""
