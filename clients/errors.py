"""The Python client's exceptions: one root, :class:`PathchaseClientError`, a subclass per failure.

=============================  ===================================================================
class                          raised when
=============================  ===================================================================
``UnauthorizedError``          401 / 403: no token, or the wrong one (``PATHCHASE_API_TOKEN``)
``NotFoundError``              404: no such job (or scenario)
``ConflictError``              409: e.g. the result of a job that has not succeeded, deleting a
                               queued or running job
``PayloadTooLargeError``       413: the scenario document is larger than the server accepts
``InvalidRequestError``        422 on anything but a submission (e.g. a bad page size), or 400
                               (e.g. a ``last_event_id`` the job's stream never sent)
``InvalidScenarioError``       422 on ``POST /v1/jobs``: ``errors`` lists the fields
``RateLimitedError``           429 after the retries: the queue is full; ``retry_after`` seconds
``ServiceUnavailableError``    503 after the retries, or the server cannot be reached at all
``ServerError``                any other 5xx
``ProtocolError``              an answer that is not what the API documents (wrong server?)
``JobFailedError``             :meth:`wait` on a job that ended ``failed``; ``job`` is its record
``JobCancelledError``          :meth:`wait` on a job that ended ``cancelled``
``WaitTimeoutError``           :meth:`wait` gave up after its ``timeout`` (the job goes on)
=============================  ===================================================================

Every HTTP error carries ``status_code``, ``errors`` (the server's ``detail`` items, each a
:class:`~clients.models.FieldError`), ``method`` and ``url``. ``str(exc)`` is one line, the
server's own message (for a 422: ``field: message; field: message``, like ``pathchase run``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from clients.models import FieldError, Job

__all__ = [
    "PathchaseClientError",
    "UnauthorizedError",
    "NotFoundError",
    "ConflictError",
    "PayloadTooLargeError",
    "InvalidRequestError",
    "InvalidScenarioError",
    "RateLimitedError",
    "ServiceUnavailableError",
    "ServerError",
    "ProtocolError",
    "JobError",
    "JobFailedError",
    "JobCancelledError",
    "WaitTimeoutError",
]


class PathchaseClientError(Exception):
    """Root of every error the client raises on purpose."""

    def __init__(
        self,
        message: str,
        *,
        status_code: int | None = None,
        errors: list[FieldError] | None = None,
        method: str | None = None,
        url: str | None = None,
        body: Any = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.status_code = status_code
        self.errors: list[FieldError] = list(errors or [])
        self.method = method
        self.url = url
        self.body = body  # the decoded error answer (JSON) or its text, for debugging

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        extra = f", status_code={self.status_code}" if self.status_code is not None else ""
        return f"{type(self).__name__}({self.message!r}{extra})"


class UnauthorizedError(PathchaseClientError):
    """401 or 403: the server wants a (different) bearer token."""


class NotFoundError(PathchaseClientError):
    """404: no such job, result or scenario."""


class ConflictError(PathchaseClientError):
    """409: the job is not in a state that allows this (the result before success, deleting a
    queued or running job). ``cancel`` of a job that already finished returns its record instead."""


class PayloadTooLargeError(PathchaseClientError):
    """413: the request body is over the server's limit (``PATHCHASE_MAX_BODY_BYTES``)."""


class InvalidRequestError(PathchaseClientError):
    """422 or 400: the server rejected the request's input; ``errors`` names the fields."""

    @property
    def field(self) -> str | None:
        """The first offending field's dotted path (``target.start``), if any."""
        return self.errors[0].field if self.errors else None


class InvalidScenarioError(InvalidRequestError):
    """422 on a submission: the scenario is invalid. ``errors`` is the list of
    :class:`~clients.models.FieldError` (``field``: dotted path such as
    ``static_obstacles[2].radius``, ``message``)."""


class RateLimitedError(PathchaseClientError):
    """429 (after the retries): the queue is full. ``retry_after`` is the server's
    ``Retry-After`` in seconds (``None`` if it sent none)."""

    def __init__(self, message: str, *, retry_after: float | None = None, **kw: Any) -> None:
        super().__init__(message, **kw)
        self.retry_after = retry_after


class ServiceUnavailableError(PathchaseClientError):
    """503 (after the retries), or no answer at all: connection refused, DNS failure, timeout.
    ``status_code`` is ``None`` when the server could not be reached."""

    def __init__(self, message: str, *, retry_after: float | None = None, **kw: Any) -> None:
        super().__init__(message, **kw)
        self.retry_after = retry_after


class ServerError(PathchaseClientError):
    """Any other 5xx answer (a bug or a proxy in the way)."""


class ProtocolError(PathchaseClientError):
    """The answer is not what the API documents (not JSON, missing fields): is ``base_url`` a
    pathchase server?"""


class JobError(PathchaseClientError):
    """A job ended without a result. ``job`` is its final record (``job.error`` says why)."""

    def __init__(self, message: str, *, job: Job | None = None, **kw: Any) -> None:
        super().__init__(message, **kw)
        self.job = job

    @property
    def job_id(self) -> str | None:
        return self.job.id if self.job is not None else None


class JobFailedError(JobError):
    """The job ended ``failed`` (its worker crashed on every attempt, or the run raised)."""


class JobCancelledError(JobError):
    """The job ended ``cancelled``."""


class WaitTimeoutError(PathchaseClientError, TimeoutError):
    """:meth:`~clients.PathchaseClient.wait` reached its ``timeout``; the job is still running.
    ``job`` is its last known record, when there is one."""

    def __init__(self, message: str, *, job: Job | None = None, **kw: Any) -> None:
        super().__init__(message, **kw)
        self.job = job
