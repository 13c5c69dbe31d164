"""Typed answers of the sweeps API (spec §10)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from service.models import JobStatus


class SweepProgress(BaseModel):
    done: int = Field(0, ge=0, description="Runs finished with a result (a row).")
    failed: int = Field(0, ge=0, description="Runs that ended without a result (an error in the run, or its batch failed for good).")
    total: int = Field(ge=0, description="Runs of the sweep.")


class SweepRecord(BaseModel):
    """A sweep, as ``GET /v1/sweeps/{id}`` answers it."""

    model_config = ConfigDict(extra="ignore")

    id: str = Field(description="Sweep id (32 hex digits).")
    name: str = Field("sweep", description="The sweep's name.")
    status: JobStatus = Field(description="queued, running, succeeded, failed (some run ended without a result) or cancelled.")
    runs: int = Field(ge=0, description="Number of runs (the product of the axes).")
    batches: int = Field(ge=0, description="Queue jobs the runs are packed into (about a second of work each).")
    batches_released: int = Field(0, ge=0, description=(
        "Batches handed to the queue so far: a sweep keeps a few in the queue at once and queues the next as they end "
        "(they count against PATHCHASE_MAX_QUEUED like jobs)."))
    progress: SweepProgress
    created_at: datetime
    started_at: datetime | None = Field(None, description="When the first batch started.")
    finished_at: datetime | None = Field(None, description="When the last run ended, or the sweep was cancelled.")
    error: str | None = Field(None, description="Why the sweep is failed or cancelled.")
    group_keys: list[str] = Field(default_factory=list, description="The names in each row's group, in order.")


class SweepList(BaseModel):
    sweeps: list[SweepRecord] = Field(description="Newest first.")
    total: int
    offset: int
    limit: int
    next_offset: int | None = None


class SweepRow(BaseModel):
    """``GET /v1/sweeps/{id}/rows``: spec §7 bench fields for one group, with ``group`` and the
    means and 95 % bootstrap intervals of the ratios."""

    model_config = ConfigDict(extra="allow")

    suite: str = Field(description="The sweep's name.")
    planner: str | None
    group: dict[str, Any] = Field(description="The values naming the group: scenarios (the set), planner, knowledge, grid paths, variant.")
    runs: int
    success_rate: float | None
    collisions: int
    median_capture_ratio: float | None
    median_path_ratio: float | None
    median_wall_s: float | None
    median_iteration_ms: float | None
    knowledge: str | None
    aim: str | None
    mean_capture_ratio: float | None
    capture_ratio_ci95: list[float] | None = Field(description="95 % percentile-bootstrap interval of the mean (fixed seed).")
    mean_path_ratio: float | None
    path_ratio_ci95: list[float] | None
    success_rate_ci95: list[float] | None


class SweepRun(BaseModel):
    """``GET /v1/sweeps/{id}/runs``: one run."""

    model_config = ConfigDict(extra="allow")

    index: int
    scenario: str
    seed: int
    group: dict[str, Any]
    outcome: str
    capture_iteration: int | None
    lower_bound: int | None
    capture_ratio: float | None
    path_length: float | None
    collisions: int | None
    elapsed_s: float | None
