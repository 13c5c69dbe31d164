"""Typed answers of the REST API (docs/rest-api.md) for the Python client.

Pydantic models that keep fields the server adds later (``extra="allow"``: they are attributes
too) and never fail on them; only the fields the client relies on are required. Statuses and
outcomes are plain strings, so a newer server's value does not break an older client.

The result document (``pathchase.result/1``) is returned as the plain ``dict`` the server sent,
exactly: it compares equal to ``planner_core.run(...).model_dump(mode="json")`` and is what
``clients.plot`` and ``pathchase render`` take.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Optional, Union

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "STATUSES",
    "TERMINAL_STATUSES",
    "FieldError",
    "JobProgress",
    "Job",
    "JobPage",
    "ScenarioInfo",
    "Health",
    "ProgressEvent",
    "EndEvent",
    "Event",
    "Sweep",
    "SweepPage",
    "SweepProgress",
    "SweepRow",
    "SweepRun",
]

STATUSES: tuple[str, ...] = ("queued", "running", "succeeded", "failed", "cancelled")
TERMINAL_STATUSES: frozenset[str] = frozenset({"succeeded", "failed", "cancelled"})


class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=False, populate_by_name=True)


class FieldError(_Model):
    """One item of an error answer's ``detail``: the dotted path of the field (``None`` when the
    error is not about one) and the message."""

    field: Optional[str] = None
    message: str = ""

    def __str__(self) -> str:
        return f"{self.field}: {self.message}" if self.field else self.message


class JobProgress(_Model):
    iteration: int = 0
    max_iterations: Optional[int] = None


class Job(_Model):
    """A job record (``GET /v1/jobs/{id}``): ``status`` is one of :data:`STATUSES`."""

    id: str
    status: str
    progress: JobProgress = Field(default_factory=JobProgress)
    name: Optional[str] = None
    seed: Optional[int] = None
    created_at: Optional[datetime] = None
    started_at: Optional[datetime] = None
    finished_at: Optional[datetime] = None
    error: Optional[str] = None
    outcome: Optional[str] = None  # once succeeded: captured, timeout or failed (the planner's)
    attempts: Optional[int] = None
    max_attempts: Optional[int] = None

    @property
    def terminal(self) -> bool:
        """Succeeded, failed or cancelled: the job will not change any more."""
        return self.status in TERMINAL_STATUSES


#: docs/client.md calls it "the job record".
JobRecord = Job


class JobPage(_Model):
    """One page of ``GET /v1/jobs`` (newest first)."""

    jobs: list[Job] = Field(default_factory=list)
    total: Optional[int] = None
    offset: int = 0
    limit: Optional[int] = None
    next_offset: Optional[int] = None


class ScenarioInfo(_Model):
    name: str
    description: str = ""


class Health(_Model):
    status: str
    redis: Optional[bool] = None
    detail: Optional[str] = None


class ProgressEvent(_Model):
    """One iteration of a running job (an SSE ``progress`` event): the positions at the end of
    ``iteration``, the modes that moved the robots and the dynamic obstacles' offsets.

    :meth:`~clients.PathchaseClient.wait` in polling mode passes progress events with only
    ``iteration`` and ``max_iterations`` set (the rest ``None``)."""

    iteration: int
    max_iterations: Optional[int] = None
    target: Optional[list[float]] = None
    chaser: Optional[list[float]] = None
    modes: Optional[dict[str, str]] = None
    offsets: Optional[list[Any]] = None
    id: Optional[str] = Field(None, description="The SSE event id (the iteration), for Last-Event-ID.")

    @property
    def fraction(self) -> Optional[float]:
        """``iteration / max_iterations`` (the run usually ends earlier, on capture)."""
        return self.iteration / self.max_iterations if self.max_iterations else None


class EndEvent(_Model):
    """The last SSE event of a job: its final ``status`` (or ``deleted``)."""

    status: str
    iterations: Optional[int] = None
    outcome: Optional[str] = None
    error: Optional[str] = None


Event = Union[ProgressEvent, EndEvent]


# --------------------------------------------------------------------------------------------
# Sweeps (docs/sweeps.md)


class SweepProgress(_Model):
    """Runs finished with a result (``done``), without one (``failed``), and in all (``total``)."""

    done: int = 0
    failed: int = 0
    total: int = 0

    @property
    def fraction(self) -> Optional[float]:
        return (self.done + self.failed) / self.total if self.total else None


class Sweep(_Model):
    """A sweep record (``GET /v1/sweeps/{id}``): ``status`` is one of :data:`STATUSES`."""

    id: str
    status: str
    runs: int = 0
    name: Optional[str] = None
    batches: Optional[int] = None
    progress: SweepProgress = Field(default_factory=SweepProgress)
    created_at: Optional[datetime] = None
    started_at: Optional[datetime] = None
    finished_at: Optional[datetime] = None
    error: Optional[str] = None
    group_keys: list[str] = Field(default_factory=list)

    @property
    def terminal(self) -> bool:
        return self.status in TERMINAL_STATUSES


class SweepPage(_Model):
    sweeps: list[Sweep] = Field(default_factory=list)
    total: Optional[int] = None
    offset: int = 0
    limit: Optional[int] = None
    next_offset: Optional[int] = None


class SweepRow(_Model):
    """A bench row (docs/benchmarks.md#metrics) of one group of a sweep, with ``group`` and the means and 95 %
    intervals of the ratios (``mean_capture_ratio``, ``capture_ratio_ci95``, …; extra fields
    are attributes too)."""

    suite: Optional[str] = None
    planner: Optional[str] = None
    group: dict[str, Any] = Field(default_factory=dict)
    runs: int = 0
    success_rate: Optional[float] = None
    collisions: Optional[int] = None
    median_capture_ratio: Optional[float] = None
    median_path_ratio: Optional[float] = None
    mean_capture_ratio: Optional[float] = None
    capture_ratio_ci95: Optional[list[float]] = None


class SweepRun(_Model):
    """One run of a sweep (``GET /v1/sweeps/{id}/runs``)."""

    index: int
    scenario: Optional[str] = None
    seed: Optional[int] = None
    group: dict[str, Any] = Field(default_factory=dict)
    outcome: Optional[str] = None
    capture_iteration: Optional[int] = None
    lower_bound: Optional[int] = None
    capture_ratio: Optional[float] = None
    path_length: Optional[float] = None
    collisions: Optional[int] = None
    elapsed_s: Optional[float] = None
