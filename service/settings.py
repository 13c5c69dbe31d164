"""Service settings: ``PATHCHASE_*`` environment variables, read through a FastAPI dependency.

``get_settings()`` is the dependency; ``create_app(settings)`` overrides it, so tests and the
``pathchase serve`` command hand their own values in without touching the environment.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Annotated

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

DEFAULT_QUEUE_URL = "redis://127.0.0.1:6379/0"


class Settings(BaseSettings):
    """Every knob of the service; each is ``PATHCHASE_<NAME>`` in the environment."""

    model_config = SettingsConfigDict(env_prefix="PATHCHASE_", extra="ignore", frozen=True)

    queue_url: str = Field(DEFAULT_QUEUE_URL, description="Redis URL of the queue (redis://, rediss:// or unix://).")
    api_token: SecretStr | None = Field(None, description="When set, /v1 requires `Authorization: Bearer <token>`.")
    max_body_bytes: int = Field(16 * 1024 * 1024, ge=1024, description="Largest request body; larger gets 413.")
    max_queued: int = Field(1000, ge=1, description="Queue depth limit: a submission beyond it gets 429.")
    retry_after_s: int = Field(5, ge=1, description="Retry-After sent with a 429 or a 503.")
    redis_pool_size: int = Field(
        64, ge=2, le=10_000,
        description=(
            "Redis connections of one API process, per client (the asyncio one of the request path "
            "and the blocking one of the RQ calls): a bounded, blocking pool."
        ),
    )
    redis_pool_timeout_s: float = Field(
        10.0, gt=0, le=60,
        description=(
            "How long a request waits for a pooled Redis connection before it gets 503 (Retry-After). "
            "A burst the API serves slowly waits rather than being turned away; Redis down is 503 at once."
        ),
    )
    retention_s: int = Field(
        7 * 24 * 3600, ge=0,
        description=(
            "A finished job (record, scenario, events, result, RQ keys) is removed this long after it "
            "finished; 0 keeps every job until DELETE."
        ),
    )
    max_header_bytes: int = Field(
        16 * 1024, ge=1024, description="Largest total size of a request's headers; larger gets 431."
    )
    job_timeout_s: int = Field(
        24 * 3600, ge=10,
        description=("Hard limit of one attempt of a job (RQ job_timeout), and of each run of a sweep inside its batch "
                     "(that run fails, the batch goes on)."),
    )
    sweep_window: int = Field(
        0, ge=0, le=10_000,
        description=(
            "Batches of one sweep in the queue or running at once; its next batches are queued as these end. "
            "0: twice the workers on the queue (at least 2)."
        ),
    )
    header_timeout_s: float = Field(
        10.0, gt=0, le=600,
        description="A connection that has not sent a request's complete headers within this long is closed.",
    )
    max_attempts: int = Field(3, ge=1, le=10, description="Attempts of a job whose worker dies (RQ Retry(max=N-1)).")
    dead_worker_s: float = Field(
        20.0,
        ge=10.0,
        description=(
            "A running job whose worker has not sent a heartbeat for this long is re-queued. At least "
            "10: workers send one every 5 s, and a shorter time would expire jobs that are still running."
        ),
    )
    reaper_interval_s: float = Field(5.0, gt=0, description="How often the API checks for jobs of dead workers.")
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Comma-separated origins allowed by CORS; none when empty."
    )
    sse_poll_s: float = Field(0.1, gt=0, description="How often an SSE stream looks for new events.")
    log_level: str = Field("INFO", description="Logging level of the service and its workers.")
    fault_injection: bool = Field(
        False, description="Test only: workers honour the scenario names __crash__ / __crash_once__ / __slow__ / __hang__ (see service.tasks)."
    )

    @field_validator("api_token", mode="before")
    @classmethod
    def _empty_is_none(cls, value: object) -> object:
        return None if isinstance(value, str) and not value.strip() else value

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split(cls, value: object) -> object:
        if isinstance(value, str):
            return [v.strip() for v in value.split(",") if v.strip()]
        return value


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The FastAPI dependency: settings from the environment (overridden by ``create_app``)."""
    return Settings()
