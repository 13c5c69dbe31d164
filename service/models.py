"""Typed data of the service: the job record kept in Redis (as JSON) and the API's responses."""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
STATUSES: tuple[str, ...] = ("queued", "running", "succeeded", "failed", "cancelled")
TERMINAL: frozenset[str] = frozenset({"succeeded", "failed", "cancelled"})


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


class JobProgress(BaseModel):
    iteration: int = Field(0, ge=0, description="Iterations done so far.")
    max_iterations: int = Field(ge=1, description="The scenario's max_iterations.")


class JobRecord(BaseModel):
    """One job, as stored in Redis (``pathchase:job:{id}``) and as ``GET /v1/jobs/{id}`` answers."""

    model_config = ConfigDict(extra="ignore")

    id: str = Field(description="Job id (32 hex digits).")
    status: JobStatus = Field(description="queued, running, succeeded, failed or cancelled.")
    name: str = Field("unnamed", description="The scenario's name.")
    seed: int = Field(0, description="The scenario's seed.")
    progress: JobProgress
    created_at: datetime = Field(description="When the job was accepted (UTC).")
    started_at: datetime | None = Field(None, description="When the current (last) attempt started.")
    finished_at: datetime | None = Field(None, description="When the job reached a terminal state.")
    error: str | None = Field(None, description="Why the job failed (status failed), or what cancelled it.")
    attempts: int = Field(0, ge=0, description="Attempts started so far (a worker that dies costs one).")
    max_attempts: int = Field(3, ge=1, description="Attempts allowed before the job is failed.")
    outcome: Literal["captured", "timeout", "failed"] | None = Field(
        None, description="The result's outcome, once succeeded (a planner `failed` outcome is still a result)."
    )
    worker: str | None = Field(None, description="host:pid of the process running the current attempt.")
    last_error: str | None = Field(None, description="What ended the previous attempt, when one was retried.")

    @property
    def terminal(self) -> bool:
        return self.status in TERMINAL

    def dumps(self) -> str:
        return self.model_dump_json()


class JobList(BaseModel):
    jobs: list[JobRecord] = Field(description="Newest first.")
    total: int = Field(description="Jobs stored.")
    offset: int
    limit: int
    next_offset: int | None = Field(None, description="Offset of the next page, null on the last one.")


class ErrorItem(BaseModel):
    field: str | None = Field(None, description="Dotted path of the offending input field, when there is one.")
    message: str


class ErrorBody(BaseModel):
    """Every error answer of the API has this shape."""

    detail: list[ErrorItem]


class ScenarioInfo(BaseModel):
    name: str
    description: str


class Health(BaseModel):
    status: Literal["ok", "unavailable"]
    redis: bool | None = None
    detail: str | None = None


#: An error message is at most this long, and a value from the request quoted in it at most
#: ``SHOWN_CHARS``: an error answer never grows with what was sent (a 64 KB path, a long name).
MAX_MESSAGE_CHARS = 2000
SHOWN_CHARS = 80


def shown(value: str) -> str:
    """``value`` quoted for an error message, cut to :data:`SHOWN_CHARS` characters."""
    if len(value) <= SHOWN_CHARS:
        return repr(value)
    return repr(value[:SHOWN_CHARS]) + f"… ({len(value)} characters)"


def error_body(message: str, field: str | None = None) -> dict[str, Any]:
    if len(message) > MAX_MESSAGE_CHARS:
        message = message[:MAX_MESSAGE_CHARS] + f"… ({len(message)} characters)"
    if field is not None and len(field) > MAX_MESSAGE_CHARS:
        field = field[:MAX_MESSAGE_CHARS] + "…"
    return {"detail": [{"field": field, "message": message}]}
