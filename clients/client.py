"""The Python client of the pathchase REST service (docs/rest-api.md, docs/client.md): :class:`PathchaseClient` and
:class:`AsyncPathchaseClient`, on httpx.

.. code-block:: python

    from clients import PathchaseClient

    with PathchaseClient(base_url="http://127.0.0.1:8000") as pc:
        job = pc.submit(scenario)                       # dict, JSON text, Path or a pydantic model
        result = pc.wait(job.id, on_progress=print)     # streams SSE; the result document (dict)

Both clients have the same methods (the async ones are coroutines, ``events`` and ``jobs`` are
async iterators). Options are keyword-only: ``base_url`` (default ``PATHCHASE_URL``, else
``http://127.0.0.1:8000``), ``token`` (default ``PATHCHASE_API_TOKEN``), ``timeout`` (seconds per
request, default 30), ``http_client`` (your own ``httpx.Client`` / ``httpx.AsyncClient``; it is
not closed by the client) and ``max_retries`` (default 3).

Retries (exponential backoff from 0.5 s doubling up to 8 s, each delay scaled by a random factor
in [0.5, 1]):

* on a 429 or 503 answer to any request, waiting the answer's ``Retry-After`` when it has one
  (a ``Retry-After`` over 60 s is not waited for: the error is raised at once);
* on a 502 / 504 answer or a network error (reset, timeout) of an idempotent request: every
  ``GET``, ``DELETE`` and the cancel ``POST``;
* never on a ``POST /v1/jobs`` the server may have accepted: it is retried only after a 429 or
  503 answer or when the connection could not even be opened (then nothing was sent).

Failures raise the exceptions of :mod:`clients.errors`, all subclasses of
:class:`~clients.errors.PathchaseClientError`.
"""

from __future__ import annotations

import asyncio
import contextvars
import inspect
import json
import math
import os
import random
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator, Mapping
from dataclasses import dataclass
from datetime import datetime, timezone
from email.utils import parsedate_to_datetime
from pathlib import Path
from typing import Any, Optional, TypeVar, Union
from urllib.parse import quote, urlsplit

import httpx

from clients import errors as E
from clients.models import (EndEvent, Event, FieldError, Health, Job, JobPage, ProgressEvent, ScenarioInfo, Sweep,
                            SweepPage, SweepRow, SweepRun)

__all__ = ["PathchaseClient", "AsyncPathchaseClient", "DEFAULT_URL"]

DEFAULT_URL = "http://127.0.0.1:8000"
DEFAULT_TIMEOUT_S = 30.0
DEFAULT_MAX_RETRIES = 3
BACKOFF_BASE_S = 0.5
BACKOFF_MAX_S = 8.0
MAX_RETRY_AFTER_S = 60.0
# The server sends a keep-alive comment every 15 s on a quiet event stream.
STREAM_READ_TIMEOUT_S = 45.0
DEFAULT_POLL_INTERVAL_S = 0.5

try:
    from importlib.metadata import version as _version

    USER_AGENT = f"pathchase-client/{_version('pathchase')}"
except Exception:  # pragma: no cover - not installed as a distribution
    USER_AGENT = "pathchase-client"

_M = TypeVar("_M")
ScenarioLike = Union[Mapping[str, Any], str, bytes, bytearray, os.PathLike, Any]
ProgressCallback = Callable[[ProgressEvent], Any]


# Indirections so that tests can patch the waiting (and nothing else).
#: The deadline (``time.monotonic()``) of the ``wait`` a request is part of, if it has one: a
#: request's own retries and timeout stay inside it (:meth:`_Base._delay`, ``_timeout_arg``).
_DEADLINE: contextvars.ContextVar[Optional[float]] = contextvars.ContextVar("pathchase_wait_deadline", default=None)


def _sleep(seconds: float) -> None:
    time.sleep(seconds)


async def _async_sleep(seconds: float) -> None:
    await asyncio.sleep(seconds)


# --------------------------------------------------------------------------------------------
# Shared, I/O-free parts


@dataclass(frozen=True)
class _Call:
    method: str
    path: str
    params: Optional[dict[str, Any]] = None
    content: Optional[bytes] = None
    idempotent: bool = True  # safe to send again after a network error or a 502/504
    submit: bool = False  # POST /v1/jobs: a 422 is an InvalidScenarioError
    accept: str = "application/json"


def _scenario_body(scenario: ScenarioLike) -> bytes:
    """The request body of a submission: JSON text as given, or the document serialised."""
    if isinstance(scenario, (bytes, bytearray)):
        return bytes(scenario)
    if isinstance(scenario, str):
        return scenario.encode("utf-8")
    if isinstance(scenario, os.PathLike):
        return Path(scenario).read_bytes()
    if isinstance(scenario, Mapping):
        doc: Any = dict(scenario)
    elif callable(getattr(scenario, "model_dump", None)):  # a pydantic model (planner_core's Scenario)
        try:
            doc = scenario.model_dump(mode="json", by_alias=True)
        except TypeError:
            doc = scenario.model_dump()
    else:
        raise TypeError(
            f"submit() takes a scenario dict, JSON text, a path or a model with model_dump(), not {type(scenario).__name__}"
        )
    # NaN / Infinity are sent as such: the server answers 422 naming the field.
    return json.dumps(doc).encode("utf-8")


def _sweep_body(spec: Any) -> bytes:
    """A sweep spec (a dict, JSON text or a path to a JSON file) as the request body."""
    if isinstance(spec, (bytes, bytearray)):
        return bytes(spec)
    if isinstance(spec, str):
        return spec.encode("utf-8")
    if isinstance(spec, os.PathLike):
        return Path(spec).read_bytes()
    if isinstance(spec, Mapping):
        return json.dumps(dict(spec)).encode("utf-8")
    raise TypeError(f"submit_sweep() takes a sweep dict, JSON text or a path, not {type(spec).__name__}")


SweepProgressCallback = Callable[[Sweep], Any]


def _job_id(job: Union[str, Job, Any]) -> str:
    ident = getattr(job, "id", job)
    if not isinstance(ident, str) or not ident:
        raise TypeError(f"expected a job id (str) or a Job, not {job!r}")
    return quote(ident, safe="")


def _retry_after(response: httpx.Response) -> Optional[float]:
    value = response.headers.get("retry-after")
    if not value:
        return None
    value = value.strip()
    try:
        seconds = float(value)
    except ValueError:
        try:
            when = parsedate_to_datetime(value)
        except (TypeError, ValueError, IndexError):
            return None
        if when.tzinfo is None:
            when = when.replace(tzinfo=timezone.utc)
        seconds = (when - datetime.now(timezone.utc)).total_seconds()
    if not math.isfinite(seconds):
        return None
    return max(0.0, seconds)


def _error_items(body: Any) -> list[FieldError]:
    detail = body.get("detail") if isinstance(body, dict) else None
    if isinstance(detail, str):
        return [FieldError(field=None, message=detail)]
    items: list[FieldError] = []
    if isinstance(detail, list):
        for d in detail:
            if isinstance(d, dict):
                field = d.get("field")
                items.append(FieldError(field=str(field) if field is not None else None, message=str(d.get("message", d.get("msg", "")))))
            else:
                items.append(FieldError(field=None, message=str(d)))
    return items


def _decode_body(response: httpx.Response) -> Any:
    try:
        return response.json()
    except (ValueError, UnicodeDecodeError):
        return response.text[:500]


class _Base:
    """Configuration, request building and answer mapping shared by both clients."""

    def __init__(
        self,
        *,
        base_url: Optional[str] = None,
        token: Optional[str] = None,
        timeout: Union[float, httpx.Timeout, None] = None,
        http_client: Any = None,
        max_retries: int = DEFAULT_MAX_RETRIES,
    ) -> None:
        if base_url is None and http_client is not None and str(getattr(http_client, "base_url", "") or ""):
            base_url = str(http_client.base_url)
        base_url = base_url or os.environ.get("PATHCHASE_URL") or DEFAULT_URL
        parts = urlsplit(base_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"base_url must be an http:// or https:// URL, not {base_url!r}")
        self.base_url: str = base_url.rstrip("/")
        self.token: Optional[str] = token if token is not None else (os.environ.get("PATHCHASE_API_TOKEN") or None)
        if not isinstance(max_retries, int) or max_retries < 0:
            raise ValueError("max_retries must be an integer >= 0")
        self.max_retries = max_retries
        if timeout is None and http_client is None:
            timeout = DEFAULT_TIMEOUT_S
        self.timeout: Union[float, httpx.Timeout, None] = timeout
        self._owns_http = http_client is None

    # -- requests ---------------------------------------------------------------------------

    def _url(self, path: str) -> str:
        return self.base_url + path

    def _headers(self, call: _Call, extra: Optional[dict[str, str]] = None) -> dict[str, str]:
        headers = {"Accept": call.accept, "User-Agent": USER_AGENT}
        if call.content is not None:
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        if extra:
            headers.update(extra)
        return headers

    def _timeout_arg(self) -> Any:
        base = httpx.USE_CLIENT_DEFAULT if self.timeout is None else self.timeout
        deadline = _DEADLINE.get()
        if deadline is None:
            return base
        # inside a wait with a timeout: no single request outlasts it
        read = self.timeout.read if isinstance(self.timeout, httpx.Timeout) else self.timeout
        left = max(0.05, deadline - time.monotonic())
        return httpx.Timeout(left) if read is None or left < read else base

    def _stream_timeout(self, deadline: Optional[float]) -> httpx.Timeout:
        base = self.timeout
        connect = base.connect if isinstance(base, httpx.Timeout) else base
        connect = DEFAULT_TIMEOUT_S if connect is None else connect
        read = STREAM_READ_TIMEOUT_S
        if deadline is not None:
            read = max(0.05, min(read, deadline - time.monotonic()))
        return httpx.Timeout(connect, read=read)

    # -- retries ----------------------------------------------------------------------------

    def _backoff(self, attempt: int) -> float:
        return min(BACKOFF_MAX_S, BACKOFF_BASE_S * (2**attempt)) * random.uniform(0.5, 1.0)

    def _delay(self, call: _Call, attempt: int, *, response: Optional[httpx.Response] = None,
               exc: Optional[BaseException] = None) -> Optional[float]:
        """Seconds to wait before sending ``call`` again, or ``None``: give up (also when the
        wait would pass the deadline of the ``wait`` it is part of)."""
        delay = self._retry_delay(call, attempt, response=response, exc=exc)
        deadline = _DEADLINE.get()
        if delay is not None and deadline is not None and time.monotonic() + delay >= deadline:
            return None
        return delay

    def _retry_delay(self, call: _Call, attempt: int, *, response: Optional[httpx.Response] = None,
                     exc: Optional[BaseException] = None) -> Optional[float]:
        if attempt >= self.max_retries:
            return None
        if response is not None:
            status = response.status_code
            if status in (429, 503):  # not accepted: safe to send again, even a submission
                after = _retry_after(response)
                if after is None:
                    return self._backoff(attempt)
                return after if after <= MAX_RETRY_AFTER_S else None
            if status in (502, 504) and call.idempotent:
                return self._backoff(attempt)
            return None
        if isinstance(exc, (httpx.ConnectError, httpx.ConnectTimeout)):  # nothing was sent
            return self._backoff(attempt)
        if call.idempotent and isinstance(exc, (httpx.TimeoutException, httpx.NetworkError, httpx.RemoteProtocolError)):
            return self._backoff(attempt)
        return None

    def _outage_pause(self, exc: E.ServiceUnavailableError, poll_interval: float, deadline: Optional[float],
                      what: str) -> Optional[float]:
        """Seconds a wait sleeps after a 503 that outlasted the retries (``None``: the wait ends
        with ``exc``). A 503 means the server is up and its queue away (Redis restarting): the
        job goes on, so the wait does too, until its ``timeout``. A server that cannot be
        reached at all (no status) still ends it."""
        if exc.status_code != 503:
            return None
        if deadline is not None and time.monotonic() >= deadline:
            raise E.WaitTimeoutError(f"{what} did not finish in time (the server answers 503: {exc})") from exc
        pause = min(max(exc.retry_after if exc.retry_after is not None else 0.0, poll_interval), MAX_RETRY_AFTER_S)
        return pause if deadline is None else min(pause, max(0.0, deadline - time.monotonic()))

    # -- answers ----------------------------------------------------------------------------

    def _check_open(self, call: _Call) -> None:
        """A closed client says so in the client's own error (httpx would raise a RuntimeError)."""
        if self._http.is_closed:
            raise E.PathchaseClientError("this client is closed: make a new one, or use it inside `with`",
                                         method=call.method, url=self._url(call.path))

    def _transport_error(self, call: _Call, exc: BaseException) -> E.PathchaseClientError:
        if isinstance(exc, httpx.TimeoutException) and not isinstance(exc, (httpx.ConnectTimeout, httpx.PoolTimeout)):
            message = f"no answer from the pathchase server at {self.base_url} in time ({type(exc).__name__})"
        else:
            reason = str(exc) or type(exc).__name__
            message = f"cannot reach the pathchase server at {self.base_url}: {reason}"
        return E.ServiceUnavailableError(message, method=call.method, url=self._url(call.path))

    def _error(self, call: _Call, response: httpx.Response) -> E.PathchaseClientError:
        status = response.status_code
        body = _decode_body(response)
        items = _error_items(body)
        if items:
            message = "; ".join(str(i) for i in items)
        else:
            message = f"HTTP {status} {response.reason_phrase}".strip()
            if isinstance(body, str) and body.strip():
                message += ": " + " ".join(body.split())[:200]
        kw: dict[str, Any] = dict(status_code=status, errors=items, method=call.method, url=str(response.request.url)
                                  if response.request is not None else self._url(call.path), body=body)
        if status in (401, 403):
            return E.UnauthorizedError(message, **kw)
        if status == 404:
            return E.NotFoundError(message, **kw)
        if status == 409:
            return E.ConflictError(message, **kw)
        if status == 413:
            return E.PayloadTooLargeError(message, **kw)
        if status == 422:
            return (E.InvalidScenarioError if call.submit else E.InvalidRequestError)(message, **kw)
        if status == 400:  # a header the server refuses (Last-Event-ID): the caller's input, like a 422
            return E.InvalidRequestError(message, **kw)
        if status == 429:
            return E.RateLimitedError(message, retry_after=_retry_after(response), **kw)
        if status == 503:
            return E.ServiceUnavailableError(message, retry_after=_retry_after(response), **kw)
        if status >= 500:
            return E.ServerError(message, **kw)
        return E.PathchaseClientError(message, **kw)

    def _json(self, call: _Call, response: httpx.Response) -> Any:
        try:
            return response.json()
        except (ValueError, UnicodeDecodeError):
            raise E.ProtocolError(
                f"{call.method} {call.path}: the answer is not JSON (is {self.base_url} a pathchase server?)",
                status_code=response.status_code, method=call.method, url=self._url(call.path),
                body=response.text[:500],
            ) from None

    def _model(self, cls: type[_M], call: _Call, response: httpx.Response) -> _M:
        from pydantic import ValidationError

        data = self._json(call, response)
        try:
            return cls.model_validate(data)  # type: ignore[attr-defined,no-any-return]
        except ValidationError as exc:
            raise E.ProtocolError(
                f"{call.method} {call.path}: unexpected answer ({exc.error_count()} problem(s), e.g. "
                f"{exc.errors()[0]['loc']}: {exc.errors()[0]['msg']})",
                status_code=response.status_code, method=call.method, url=self._url(call.path), body=data,
            ) from None

    def _models(self, cls: type[_M], call: _Call, response: httpx.Response) -> list[_M]:
        data = self._json(call, response)
        if not isinstance(data, list):
            raise E.ProtocolError(f"{call.method} {call.path}: expected a JSON list", body=data,
                                  status_code=response.status_code, method=call.method, url=self._url(call.path))
        from pydantic import ValidationError

        try:
            return [cls.model_validate(d) for d in data]  # type: ignore[attr-defined]
        except ValidationError as exc:
            raise E.ProtocolError(f"{call.method} {call.path}: unexpected answer: {exc.errors()[0]['msg']}", body=data,
                                  status_code=response.status_code, method=call.method, url=self._url(call.path)) from None

    def _end_error(self, job_id: str, status: str, job: Optional[Job]) -> E.PathchaseClientError:
        reason = (job.error if job is not None else None) or ""
        suffix = f": {reason}" if reason else ""
        if status == "failed":
            return E.JobFailedError(f"job {job_id} failed{suffix}", job=job)
        if status == "cancelled":
            return E.JobCancelledError(f"job {job_id} was cancelled{suffix}", job=job)
        if status == "deleted":
            return E.NotFoundError(f"job {job_id} was deleted while waiting for it", status_code=404)
        return E.ProtocolError(f"job {job_id} ended with an unknown status {status!r}")

    @staticmethod
    def _typed(event: str, data: str, ident: Optional[str]) -> Optional[Event]:
        if event not in ("progress", "end"):
            return None  # tolerant: a newer server's other events are skipped
        try:
            doc = json.loads(data)
        except ValueError:
            raise E.ProtocolError(f"malformed {event!r} event data: {data[:200]!r}") from None
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"malformed {event!r} event data: {data[:200]!r}")
        if event == "progress":
            return ProgressEvent.model_validate({**doc, "id": ident})
        return EndEvent.model_validate(doc)


class _SSEDecoder:
    """The text/event-stream format (WHATWG HTML §9.2), line by line."""

    def __init__(self, last_id: Optional[str] = None) -> None:
        self.last_id = last_id
        self.retry_ms: Optional[int] = None
        self._event = ""
        self._data: list[str] = []

    def feed(self, line: str) -> Optional[tuple[str, str, Optional[str]]]:
        """One line (without its end); returns ``(event, data, id)`` when an event is complete."""
        if line == "":
            if not self._data:
                self._event = ""
                return None
            out = (self._event or "message", "\n".join(self._data), self.last_id)
            self._event, self._data = "", []
            return out
        if line.startswith(":"):
            return None  # a comment (keep-alive)
        name, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if name == "event":
            self._event = value
        elif name == "data":
            self._data.append(value)
        elif name == "id":
            if "\0" not in value:
                self.last_id = value
        elif name == "retry" and value.isdigit():
            self.retry_ms = int(value)
        return None


def _check_deadline(deadline: Optional[float], job_id: str) -> None:
    if deadline is not None and time.monotonic() >= deadline:
        raise E.WaitTimeoutError(f"job {job_id} did not finish in time (it goes on on the server)")


# --------------------------------------------------------------------------------------------
# The blocking client


class PathchaseClient(_Base):
    """Blocking client of the pathchase REST service. Use it as a context manager (or call
    :meth:`close`): it closes the HTTP client it made, never one passed as ``http_client``."""

    def _through_outage(self, fetch: Callable[[], _M], poll_interval: float, deadline: Optional[float], what: str) -> _M:
        """``fetch()``, asked again at the ``Retry-After`` pace while the server answers 503
        (its queue away), until ``deadline`` (:meth:`_Base._outage_pause`)."""
        while True:
            token = _DEADLINE.set(deadline)
            try:
                return fetch()
            except E.ServiceUnavailableError as exc:
                pause = self._outage_pause(exc, poll_interval, deadline, what)
                if pause is None:
                    raise
                _sleep(pause)
            finally:
                _DEADLINE.reset(token)

    def __init__(
        self,
        *,
        base_url: Optional[str] = None,
        token: Optional[str] = None,
        timeout: Union[float, httpx.Timeout, None] = None,
        http_client: Optional[httpx.Client] = None,
        max_retries: int = DEFAULT_MAX_RETRIES,
    ) -> None:
        super().__init__(base_url=base_url, token=token, timeout=timeout, http_client=http_client, max_retries=max_retries)
        self._http: httpx.Client = http_client if http_client is not None else httpx.Client(timeout=self.timeout)

    def __enter__(self) -> "PathchaseClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Close the connections this client opened (an ``http_client`` given to it is left
        open); ``with`` does it on leaving."""
        if self._owns_http:
            self._http.close()

    def __repr__(self) -> str:
        return f"PathchaseClient(base_url={self.base_url!r})"

    # -- transport --------------------------------------------------------------------------

    def _request(self, call: _Call) -> httpx.Response:
        self._check_open(call)
        attempt = 0
        lost_answer = False  # a previous attempt may have reached the server
        while True:
            try:
                response = self._http.request(
                    call.method, self._url(call.path), params=call.params, content=call.content,
                    headers=self._headers(call), timeout=self._timeout_arg(),
                )
            except httpx.TransportError as exc:
                delay = self._delay(call, attempt, exc=exc)
                if delay is None:
                    raise self._transport_error(call, exc) from exc
                lost_answer = lost_answer or not isinstance(exc, (httpx.ConnectError, httpx.ConnectTimeout))
            else:
                if response.is_success:
                    return response
                if lost_answer and call.method == "DELETE" and response.status_code == 404:
                    return response  # the first DELETE did it; its answer was lost
                delay = self._delay(call, attempt, response=response)
                if delay is None:
                    raise self._error(call, response)
            _sleep(delay)
            attempt += 1

    # -- jobs -------------------------------------------------------------------------------

    def submit(self, scenario: ScenarioLike) -> Job:
        """``POST /v1/jobs``: queue a scenario.

        Args:
            scenario: a dict, JSON text, a ``Path`` to a JSON file, or a pydantic model such as
                ``planner_core.documents.Scenario``.

        Returns:
            The job record (status ``queued``).

        Raises:
            InvalidScenarioError: 422, with every offending field.
            PayloadTooLargeError: 413: the body is over the server's limit.
            RateLimitedError: 429 after the retries: the queue is full.
        """
        call = _Call("POST", "/v1/jobs", content=_scenario_body(scenario), idempotent=False, submit=True)
        return self._model(Job, call, self._request(call))

    def get(self, job_id: Union[str, Job]) -> Job:
        """``GET /v1/jobs/{id}``: the job record (status, progress, times, error)."""
        call = _Call("GET", f"/v1/jobs/{_job_id(job_id)}")
        return self._model(Job, call, self._request(call))

    def result(self, job_id: Union[str, Job]) -> dict[str, Any]:
        """``GET /v1/jobs/{id}/result``: the result document (``pathchase.result/1``, a dict).
        :class:`~clients.errors.ConflictError` before the job has succeeded."""
        call = _Call("GET", f"/v1/jobs/{_job_id(job_id)}/result")
        doc = self._json(call, self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a result document (a JSON object)", body=doc)
        return doc

    def cancel(self, job_id: Union[str, Job]) -> Job:
        """``POST /v1/jobs/{id}/cancel``: the job ends ``cancelled``; returns its record.

        A job that had already finished otherwise (the server's 409; a race no caller can avoid)
        is not an error here: its final record is returned, so check ``status``."""
        call = _Call("POST", f"/v1/jobs/{_job_id(job_id)}/cancel")
        try:
            return self._model(Job, call, self._request(call))
        except E.ConflictError as conflict:
            try:
                job = self.get(job_id)
            except E.PathchaseClientError:
                raise conflict from None
            if not job.terminal:
                raise
            return job

    def delete(self, job_id: Union[str, Job]) -> None:
        """``DELETE /v1/jobs/{id}``: remove a finished job and its result
        (:class:`~clients.errors.ConflictError` while it is queued or running)."""
        self._request(_Call("DELETE", f"/v1/jobs/{_job_id(job_id)}"))

    def jobs_page(self, *, offset: int = 0, limit: int = 50) -> JobPage:
        """One page of ``GET /v1/jobs`` (newest first); ``next_offset`` is ``None`` on the last."""
        call = _Call("GET", "/v1/jobs", params={"offset": offset, "limit": limit})
        return self._model(JobPage, call, self._request(call))

    def jobs(self, *, page_size: int = 100, limit: Optional[int] = None) -> Iterator[Job]:
        """Every job, newest first, fetching page after page (``page_size`` 1 … 500); at most
        ``limit`` jobs when given. A job seen on an earlier page (new submissions shift the
        pages) is not repeated. Lazy: requests are made as you iterate."""
        seen: set[str] = set()
        offset = 0
        while True:
            page = self.jobs_page(offset=offset, limit=page_size)
            for job in page.jobs:
                if job.id in seen:
                    continue
                if limit is not None and len(seen) >= limit:
                    return
                seen.add(job.id)
                yield job
            if limit is not None and len(seen) >= limit:
                return
            if page.next_offset is None or not page.jobs or page.next_offset <= offset:
                return
            offset = page.next_offset

    # -- events and waiting -----------------------------------------------------------------

    def events(self, job_id: Union[str, Job], *, last_event_id: Optional[Union[int, str]] = None) -> Iterator[Event]:
        """``GET /v1/jobs/{id}/events`` (Server-Sent Events): a :class:`~clients.models.ProgressEvent`
        per iteration (from the first, or after ``last_event_id``), then one
        :class:`~clients.models.EndEvent`; the iterator ends after it. A dropped stream is
        resumed where it stopped (``Last-Event-ID``), with the retry policy."""
        return self._event_stream(_job_id(job_id), None if last_event_id is None else str(last_event_id), None)

    def _event_stream(self, job_id: str, last_id: Optional[str], deadline: Optional[float],
                      patient: bool = False) -> Iterator[Event]:
        call = _Call("GET", f"/v1/jobs/{job_id}/events", accept="text/event-stream")
        attempt = 0
        while True:
            extra = {"Last-Event-ID": last_id} if last_id else None
            delay: Optional[float]
            try:
                with self._http.stream("GET", self._url(call.path), headers=self._headers(call, extra),
                                       timeout=self._stream_timeout(deadline)) as response:
                    if not response.is_success:
                        response.read()
                        delay = self._delay(call, attempt, response=response)
                        if delay is None and patient and response.status_code == 503:
                            # wait(): the server is up, its queue away; the job goes on
                            error = self._error(call, response)
                            assert isinstance(error, E.ServiceUnavailableError)
                            delay = self._outage_pause(error, DEFAULT_POLL_INTERVAL_S, deadline, f"job {job_id}")
                            attempt = -1
                        if delay is None:
                            raise self._error(call, response)
                    else:
                        decoder = _SSEDecoder(last_id)
                        for line in response.iter_lines():
                            raw = decoder.feed(line)
                            if raw is not None:
                                last_id = decoder.last_id
                                event = self._typed(*raw)
                                if event is not None:
                                    attempt = 0
                                    yield event
                                    if isinstance(event, EndEvent):
                                        return
                            _check_deadline(deadline, job_id)
                        # the stream ended before its end event (server restart): resume
                        delay = self._delay(call, attempt, exc=httpx.RemoteProtocolError("event stream closed early"))
                        if delay is None:
                            raise E.ServiceUnavailableError(f"the event stream of job {job_id} ended early", url=self._url(call.path))
            except httpx.TransportError as exc:
                _check_deadline(deadline, job_id)
                delay = self._delay(call, attempt, exc=exc)
                if delay is None:
                    raise self._transport_error(call, exc) from exc
            if deadline is not None:
                delay = min(delay, max(0.0, deadline - time.monotonic()))
            _sleep(delay)
            _check_deadline(deadline, job_id)
            attempt += 1

    def wait(
        self,
        job_id: Union[str, Job],
        *,
        on_progress: Optional[ProgressCallback] = None,
        timeout: Optional[float] = None,
        poll_interval: float = DEFAULT_POLL_INTERVAL_S,
        stream: Optional[bool] = None,
    ) -> dict[str, Any]:
        """Wait until the job is terminal; return its result document (a dict).

        Args:
            job_id: the job's id, or its record.
            on_progress: called with every iteration's :class:`~clients.models.ProgressEvent`.
                Given, the events are streamed; when polling, the events carry only
                ``iteration`` and ``max_iterations``.
            timeout: seconds to wait at most (``None``: no limit); the job goes on after it.
            poll_interval: seconds between two reads of the job record when polling.
            stream: ``True`` / ``False`` forces streaming or polling (default: stream when
                ``on_progress`` is given).

        Returns:
            The result document, exactly what ``pathchase run --json`` prints.

        Raises:
            JobFailedError: the job ended ``failed`` (``exc.job.error`` says why).
            JobCancelledError: the job ended ``cancelled``.
            WaitTimeoutError: ``timeout`` seconds passed first.
        """
        ident = _job_id(job_id)
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        use_stream = (on_progress is not None) if stream is None else stream
        job: Optional[Job] = None
        if use_stream:
            status = None
            stream_it = self._event_stream(ident, None, deadline, patient=True)
            try:
                for event in stream_it:
                    if isinstance(event, EndEvent):
                        status = event.status
                        break
                    if on_progress is not None:
                        on_progress(event)
            except E.WaitTimeoutError as exc:
                exc.job = self._last_known(ident)
                raise
            finally:
                stream_it.close()  # the HTTP stream, now rather than when collected
            if status is None:  # pragma: no cover - the stream always ends with an end event
                raise E.ProtocolError(f"the event stream of job {ident} ended without an end event")
        else:
            last = -1
            while True:
                job = self._through_outage(lambda: self.get(ident), poll_interval, deadline, f"job {ident}")
                if on_progress is not None and job.progress.iteration != last:
                    last = job.progress.iteration
                    on_progress(ProgressEvent(iteration=last, max_iterations=job.progress.max_iterations))
                if job.terminal:
                    status = job.status
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    raise E.WaitTimeoutError(f"job {ident} did not finish in time (it is {job.status})", job=job)
                pause = poll_interval if deadline is None else min(poll_interval, max(0.0, deadline - time.monotonic()))
                _sleep(pause)
        if status == "succeeded":
            return self.result(ident)
        if job is None and status in ("failed", "cancelled"):
            job = self._last_known(ident)
        raise self._end_error(ident, status, job)

    def _last_known(self, job_id: str) -> Optional[Job]:
        try:
            return self.get(job_id)
        except E.PathchaseClientError:
            return None

    # -- sweeps (docs/sweeps.md) -------------------------------------------------------------------

    def submit_sweep(self, spec: Any) -> Sweep:
        """``POST /v1/sweeps``: queue an experiment (a dict, JSON text or a path to a JSON file);
        returns the sweep record (status ``queued``, ``runs``). A 422 is an
        :class:`~clients.errors.InvalidRequestError` naming the field (e.g. ``grid["planner.w9"]``)."""
        call = _Call("POST", "/v1/sweeps", content=_sweep_body(spec), idempotent=False)
        return self._model(Sweep, call, self._request(call))

    def sweep(self, sweep_id: Union[str, Sweep]) -> Sweep:
        """``GET /v1/sweeps/{id}``: status and progress (done, failed, total)."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}")
        return self._model(Sweep, call, self._request(call))

    def sweeps_page(self, *, offset: int = 0, limit: int = 50) -> SweepPage:
        """One page of ``GET /v1/sweeps`` (newest first); ``next_offset`` is ``None`` on the last."""
        call = _Call("GET", "/v1/sweeps", params={"offset": offset, "limit": limit})
        return self._model(SweepPage, call, self._request(call))

    def wait_sweep(self, sweep_id: Union[str, Sweep], *, on_progress: Optional[SweepProgressCallback] = None,
                   timeout: Optional[float] = None, poll_interval: float = DEFAULT_POLL_INTERVAL_S) -> Sweep:
        """Poll until the sweep is terminal and return its final record (check ``status``:
        ``succeeded``, ``failed`` when some run ended without a result, ``cancelled``; the rows
        of what ran are there in every case). ``on_progress(sweep)`` is called whenever the
        progress changes. :class:`~clients.errors.WaitTimeoutError` after ``timeout`` seconds."""
        ident = _job_id(sweep_id)
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        last: Any = None
        while True:
            rec = self._through_outage(lambda: self.sweep(ident), poll_interval, deadline, f"sweep {ident}")
            state = (rec.progress.done, rec.progress.failed, rec.status)
            if on_progress is not None and state != last:
                on_progress(rec)
            last = state
            if rec.terminal:
                return rec
            if deadline is not None and time.monotonic() >= deadline:
                raise E.WaitTimeoutError(f"sweep {ident} did not finish in time (it is {rec.status})")
            _sleep(poll_interval if deadline is None else min(poll_interval, max(0.0, deadline - time.monotonic())))

    def sweep_rows(self, sweep_id: Union[str, Sweep]) -> list[SweepRow]:
        """``GET /v1/sweeps/{id}/rows``: the bench rows per group, with means and 95 % intervals."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/rows")
        return self._models(SweepRow, call, self._request(call))

    def sweep_runs(self, sweep_id: Union[str, Sweep]) -> list[SweepRun]:
        """``GET /v1/sweeps/{id}/runs``: one row per finished run, by index."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs")
        return self._models(SweepRun, call, self._request(call))

    def sweep_runs_csv(self, sweep_id: Union[str, Sweep]) -> str:
        """The run rows as CSV (``Accept: text/csv``): a header, then one line per run."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs", accept="text/csv")
        return self._request(call).text

    def sweep_result(self, sweep_id: Union[str, Sweep], index: int) -> dict[str, Any]:
        """``GET /v1/sweeps/{id}/runs/{index}/result``: that run's full result document
        (recomputed by the server: as long as the run took)."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs/{int(index)}/result")
        doc = self._json(call, self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a result document (a JSON object)", body=doc)
        return doc

    def cancel_sweep(self, sweep_id: Union[str, Sweep]) -> Sweep:
        """``POST /v1/sweeps/{id}/cancel``: queued batches are dropped, running ones stop."""
        call = _Call("POST", f"/v1/sweeps/{_job_id(sweep_id)}/cancel")
        return self._model(Sweep, call, self._request(call))

    def delete_sweep(self, sweep_id: Union[str, Sweep]) -> None:
        """``DELETE /v1/sweeps/{id}``: remove a finished sweep and its rows."""
        self._request(_Call("DELETE", f"/v1/sweeps/{_job_id(sweep_id)}"))

    # -- the rest ---------------------------------------------------------------------------

    def scenarios(self) -> list[ScenarioInfo]:
        """``GET /v1/scenarios``: the built-in scenarios (name, description)."""
        call = _Call("GET", "/v1/scenarios")
        return self._models(ScenarioInfo, call, self._request(call))

    def scenario(self, name: str) -> dict[str, Any]:
        """``GET /v1/scenarios/{name}``: one built-in scenario document (a dict, ready to submit)."""
        call = _Call("GET", f"/v1/scenarios/{quote(name, safe='')}")
        doc = self._json(call, self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a scenario document (a JSON object)", body=doc)
        return doc

    def health(self) -> Health:
        """``GET /healthz``: 200 while the service is up."""
        call = _Call("GET", "/healthz")
        return self._model(Health, call, self._request(call))

    def metrics(self) -> str:
        """``GET /metrics``: the Prometheus text."""
        return self._request(_Call("GET", "/metrics", accept="text/plain")).text


# --------------------------------------------------------------------------------------------
# The asyncio client


async def _call_back(fn: Optional[ProgressCallback], event: ProgressEvent) -> None:
    if fn is not None:
        out = fn(event)
        if inspect.isawaitable(out):
            await out


class AsyncPathchaseClient(_Base):
    """The asyncio twin of :class:`PathchaseClient`: ``async with``, ``await pc.submit(...)``,
    ``async for event in pc.events(id)``, ``async for job in pc.jobs()``. ``on_progress`` may be
    a plain function or a coroutine function."""

    async def _through_outage(self, fetch: Callable[[], Awaitable[_M]], poll_interval: float, deadline: Optional[float],
                              what: str) -> _M:
        """:meth:`PathchaseClient._through_outage`, awaiting ``fetch()``."""
        while True:
            token = _DEADLINE.set(deadline)
            try:
                return await fetch()
            except E.ServiceUnavailableError as exc:
                pause = self._outage_pause(exc, poll_interval, deadline, what)
                if pause is None:
                    raise
                await _async_sleep(pause)
            finally:
                _DEADLINE.reset(token)

    def __init__(
        self,
        *,
        base_url: Optional[str] = None,
        token: Optional[str] = None,
        timeout: Union[float, httpx.Timeout, None] = None,
        http_client: Optional[httpx.AsyncClient] = None,
        max_retries: int = DEFAULT_MAX_RETRIES,
    ) -> None:
        super().__init__(base_url=base_url, token=token, timeout=timeout, http_client=http_client, max_retries=max_retries)
        self._http: httpx.AsyncClient = http_client if http_client is not None else httpx.AsyncClient(timeout=self.timeout)

    async def __aenter__(self) -> "AsyncPathchaseClient":
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.aclose()

    async def close(self) -> None:
        """Close the connections this client opened (an ``http_client`` given to it is left
        open); ``async with`` does it on leaving. Awaited, as the sync client's ``close`` is called."""
        if self._owns_http:
            await self._http.aclose()

    async def aclose(self) -> None:
        """The same as :meth:`close` (httpx's name for it)."""
        await self.close()

    def __repr__(self) -> str:
        return f"AsyncPathchaseClient(base_url={self.base_url!r})"

    async def _request(self, call: _Call) -> httpx.Response:
        self._check_open(call)
        attempt = 0
        lost_answer = False
        while True:
            try:
                response = await self._http.request(
                    call.method, self._url(call.path), params=call.params, content=call.content,
                    headers=self._headers(call), timeout=self._timeout_arg(),
                )
            except httpx.TransportError as exc:
                delay = self._delay(call, attempt, exc=exc)
                if delay is None:
                    raise self._transport_error(call, exc) from exc
                lost_answer = lost_answer or not isinstance(exc, (httpx.ConnectError, httpx.ConnectTimeout))
            else:
                if response.is_success:
                    return response
                if lost_answer and call.method == "DELETE" and response.status_code == 404:
                    return response
                delay = self._delay(call, attempt, response=response)
                if delay is None:
                    raise self._error(call, response)
            await _async_sleep(delay)
            attempt += 1

    async def submit(self, scenario: ScenarioLike) -> Job:
        """See :meth:`PathchaseClient.submit`."""
        call = _Call("POST", "/v1/jobs", content=_scenario_body(scenario), idempotent=False, submit=True)
        return self._model(Job, call, await self._request(call))

    async def get(self, job_id: Union[str, Job]) -> Job:
        """As :meth:`PathchaseClient.get`, awaited."""
        call = _Call("GET", f"/v1/jobs/{_job_id(job_id)}")
        return self._model(Job, call, await self._request(call))

    async def result(self, job_id: Union[str, Job]) -> dict[str, Any]:
        """As :meth:`PathchaseClient.result`, awaited."""
        call = _Call("GET", f"/v1/jobs/{_job_id(job_id)}/result")
        doc = self._json(call, await self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a result document (a JSON object)", body=doc)
        return doc

    async def cancel(self, job_id: Union[str, Job]) -> Job:
        """See :meth:`PathchaseClient.cancel`."""
        call = _Call("POST", f"/v1/jobs/{_job_id(job_id)}/cancel")
        try:
            return self._model(Job, call, await self._request(call))
        except E.ConflictError as conflict:
            try:
                job = await self.get(job_id)
            except E.PathchaseClientError:
                raise conflict from None
            if not job.terminal:
                raise
            return job

    async def delete(self, job_id: Union[str, Job]) -> None:
        """As :meth:`PathchaseClient.delete`, awaited."""
        await self._request(_Call("DELETE", f"/v1/jobs/{_job_id(job_id)}"))

    async def jobs_page(self, *, offset: int = 0, limit: int = 50) -> JobPage:
        """As :meth:`PathchaseClient.jobs_page`, awaited."""
        call = _Call("GET", "/v1/jobs", params={"offset": offset, "limit": limit})
        return self._model(JobPage, call, await self._request(call))

    async def jobs(self, *, page_size: int = 100, limit: Optional[int] = None) -> AsyncIterator[Job]:
        """``async for job in pc.jobs()``: see :meth:`PathchaseClient.jobs`."""
        seen: set[str] = set()
        offset = 0
        while True:
            page = await self.jobs_page(offset=offset, limit=page_size)
            for job in page.jobs:
                if job.id in seen:
                    continue
                if limit is not None and len(seen) >= limit:
                    return
                seen.add(job.id)
                yield job
            if limit is not None and len(seen) >= limit:
                return
            if page.next_offset is None or not page.jobs or page.next_offset <= offset:
                return
            offset = page.next_offset

    def events(self, job_id: Union[str, Job], *, last_event_id: Optional[Union[int, str]] = None) -> AsyncIterator[Event]:
        """``async for event in pc.events(id)``: see :meth:`PathchaseClient.events`."""
        return self._event_stream(_job_id(job_id), None if last_event_id is None else str(last_event_id), None)

    async def _event_stream(self, job_id: str, last_id: Optional[str], deadline: Optional[float],
                            patient: bool = False) -> AsyncIterator[Event]:
        call = _Call("GET", f"/v1/jobs/{job_id}/events", accept="text/event-stream")
        attempt = 0
        while True:
            extra = {"Last-Event-ID": last_id} if last_id else None
            delay: Optional[float]
            try:
                async with self._http.stream("GET", self._url(call.path), headers=self._headers(call, extra),
                                             timeout=self._stream_timeout(deadline)) as response:
                    if not response.is_success:
                        await response.aread()
                        delay = self._delay(call, attempt, response=response)
                        if delay is None and patient and response.status_code == 503:
                            # wait(): the server is up, its queue away; the job goes on
                            error = self._error(call, response)
                            assert isinstance(error, E.ServiceUnavailableError)
                            delay = self._outage_pause(error, DEFAULT_POLL_INTERVAL_S, deadline, f"job {job_id}")
                            attempt = -1
                        if delay is None:
                            raise self._error(call, response)
                    else:
                        decoder = _SSEDecoder(last_id)
                        async for line in response.aiter_lines():
                            raw = decoder.feed(line)
                            if raw is not None:
                                last_id = decoder.last_id
                                event = self._typed(*raw)
                                if event is not None:
                                    attempt = 0
                                    yield event
                                    if isinstance(event, EndEvent):
                                        return
                            _check_deadline(deadline, job_id)
                        delay = self._delay(call, attempt, exc=httpx.RemoteProtocolError("event stream closed early"))
                        if delay is None:
                            raise E.ServiceUnavailableError(f"the event stream of job {job_id} ended early", url=self._url(call.path))
            except httpx.TransportError as exc:
                _check_deadline(deadline, job_id)
                delay = self._delay(call, attempt, exc=exc)
                if delay is None:
                    raise self._transport_error(call, exc) from exc
            if deadline is not None:
                delay = min(delay, max(0.0, deadline - time.monotonic()))
            await _async_sleep(delay)
            _check_deadline(deadline, job_id)
            attempt += 1

    async def wait(
        self,
        job_id: Union[str, Job],
        *,
        on_progress: Optional[ProgressCallback] = None,
        timeout: Optional[float] = None,
        poll_interval: float = DEFAULT_POLL_INTERVAL_S,
        stream: Optional[bool] = None,
    ) -> dict[str, Any]:
        """See :meth:`PathchaseClient.wait`; ``on_progress`` may be a coroutine function."""
        ident = _job_id(job_id)
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        use_stream = (on_progress is not None) if stream is None else stream
        job: Optional[Job] = None
        if use_stream:
            status = None
            stream_it = self._event_stream(ident, None, deadline, patient=True)
            try:
                async for event in stream_it:
                    if isinstance(event, EndEvent):
                        status = event.status
                        break
                    await _call_back(on_progress, event)
            except E.WaitTimeoutError as exc:
                exc.job = await self._last_known(ident)
                raise
            finally:
                await stream_it.aclose()
            if status is None:  # pragma: no cover
                raise E.ProtocolError(f"the event stream of job {ident} ended without an end event")
        else:
            last = -1
            while True:
                job = await self._through_outage(lambda: self.get(ident), poll_interval, deadline, f"job {ident}")
                if on_progress is not None and job.progress.iteration != last:
                    last = job.progress.iteration
                    await _call_back(on_progress, ProgressEvent(iteration=last, max_iterations=job.progress.max_iterations))
                if job.terminal:
                    status = job.status
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    raise E.WaitTimeoutError(f"job {ident} did not finish in time (it is {job.status})", job=job)
                pause = poll_interval if deadline is None else min(poll_interval, max(0.0, deadline - time.monotonic()))
                await _async_sleep(pause)
        if status == "succeeded":
            return await self.result(ident)
        if job is None and status in ("failed", "cancelled"):
            job = await self._last_known(ident)
        raise self._end_error(ident, status, job)

    async def _last_known(self, job_id: str) -> Optional[Job]:
        try:
            return await self.get(job_id)
        except E.PathchaseClientError:
            return None

    # -- sweeps (docs/sweeps.md) -------------------------------------------------------------------

    async def submit_sweep(self, spec: Any) -> Sweep:
        """See :meth:`PathchaseClient.submit_sweep`."""
        call = _Call("POST", "/v1/sweeps", content=_sweep_body(spec), idempotent=False)
        return self._model(Sweep, call, await self._request(call))

    async def sweep(self, sweep_id: Union[str, Sweep]) -> Sweep:
        """As :meth:`PathchaseClient.sweep`, awaited."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}")
        return self._model(Sweep, call, await self._request(call))

    async def sweeps_page(self, *, offset: int = 0, limit: int = 50) -> SweepPage:
        """As :meth:`PathchaseClient.sweeps_page`, awaited."""
        call = _Call("GET", "/v1/sweeps", params={"offset": offset, "limit": limit})
        return self._model(SweepPage, call, await self._request(call))

    async def wait_sweep(self, sweep_id: Union[str, Sweep], *, on_progress: Optional[SweepProgressCallback] = None,
                         timeout: Optional[float] = None, poll_interval: float = DEFAULT_POLL_INTERVAL_S) -> Sweep:
        """See :meth:`PathchaseClient.wait_sweep`; ``on_progress`` may be a coroutine function."""
        ident = _job_id(sweep_id)
        deadline = None if timeout is None else time.monotonic() + max(0.0, timeout)
        last: Any = None
        while True:
            rec = await self._through_outage(lambda: self.sweep(ident), poll_interval, deadline, f"sweep {ident}")
            state = (rec.progress.done, rec.progress.failed, rec.status)
            if on_progress is not None and state != last:
                out = on_progress(rec)
                if inspect.isawaitable(out):
                    await out
            last = state
            if rec.terminal:
                return rec
            if deadline is not None and time.monotonic() >= deadline:
                raise E.WaitTimeoutError(f"sweep {ident} did not finish in time (it is {rec.status})")
            await _async_sleep(poll_interval if deadline is None else min(poll_interval, max(0.0, deadline - time.monotonic())))

    async def sweep_rows(self, sweep_id: Union[str, Sweep]) -> list[SweepRow]:
        """As :meth:`PathchaseClient.sweep_rows`, awaited."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/rows")
        return self._models(SweepRow, call, await self._request(call))

    async def sweep_runs(self, sweep_id: Union[str, Sweep]) -> list[SweepRun]:
        """As :meth:`PathchaseClient.sweep_runs`, awaited."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs")
        return self._models(SweepRun, call, await self._request(call))

    async def sweep_runs_csv(self, sweep_id: Union[str, Sweep]) -> str:
        """As :meth:`PathchaseClient.sweep_runs_csv`, awaited."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs", accept="text/csv")
        return (await self._request(call)).text

    async def sweep_result(self, sweep_id: Union[str, Sweep], index: int) -> dict[str, Any]:
        """As :meth:`PathchaseClient.sweep_result`, awaited."""
        call = _Call("GET", f"/v1/sweeps/{_job_id(sweep_id)}/runs/{int(index)}/result")
        doc = self._json(call, await self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a result document (a JSON object)", body=doc)
        return doc

    async def cancel_sweep(self, sweep_id: Union[str, Sweep]) -> Sweep:
        """As :meth:`PathchaseClient.cancel_sweep`, awaited."""
        call = _Call("POST", f"/v1/sweeps/{_job_id(sweep_id)}/cancel")
        return self._model(Sweep, call, await self._request(call))

    async def delete_sweep(self, sweep_id: Union[str, Sweep]) -> None:
        """As :meth:`PathchaseClient.delete_sweep`, awaited."""
        await self._request(_Call("DELETE", f"/v1/sweeps/{_job_id(sweep_id)}"))

    async def scenarios(self) -> list[ScenarioInfo]:
        """As :meth:`PathchaseClient.scenarios`, awaited."""
        call = _Call("GET", "/v1/scenarios")
        return self._models(ScenarioInfo, call, await self._request(call))

    async def scenario(self, name: str) -> dict[str, Any]:
        """As :meth:`PathchaseClient.scenario`, awaited."""
        call = _Call("GET", f"/v1/scenarios/{quote(name, safe='')}")
        doc = self._json(call, await self._request(call))
        if not isinstance(doc, dict):
            raise E.ProtocolError(f"GET {call.path}: expected a scenario document (a JSON object)", body=doc)
        return doc

    async def health(self) -> Health:
        """As :meth:`PathchaseClient.health`, awaited."""
        call = _Call("GET", "/healthz")
        return self._model(Health, call, await self._request(call))

    async def metrics(self) -> str:
        """As :meth:`PathchaseClient.metrics`, awaited."""
        return (await self._request(_Call("GET", "/metrics", accept="text/plain"))).text
