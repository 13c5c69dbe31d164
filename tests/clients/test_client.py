"""The Python client (clients.client) against a fake transport (httpx.MockTransport): every error
class from an answer, retries on 429/503 honouring Retry-After, no retry of an accepted POST,
pagination, SSE parsing and resumption, ``wait`` with progress callbacks, the async twin, and
``import clients`` staying light."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from collections.abc import Callable, Iterable
from email.utils import format_datetime
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any

import httpx
import pytest

import clients
from clients import client as client_mod
from clients import errors as E
from clients.client import AsyncPathchaseClient, PathchaseClient
from clients.models import EndEvent, Job, ProgressEvent

BASE = "http://pc.test"
ID = "0123456789abcdef0123456789abcdef"
SCENARIO = {"name": "tiny", "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
            "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0}, "chaser": {"start": [8, 20], "step": 1.5}}
RESULT = {"schema": "pathchase.result/1", "outcome": "captured", "iterations": 3, "capture_iteration": 3}


def job(status: str = "queued", iteration: int = 0, ident: str = ID, **extra: Any) -> dict[str, Any]:
    return {"id": ident, "status": status, "name": "tiny", "seed": 3,
            "progress": {"iteration": iteration, "max_iterations": 400},
            "created_at": "2026-12-14T18:16:10.123810Z", "started_at": None, "finished_at": None,
            "error": None, "attempts": 0, "max_attempts": 3, "outcome": None, **extra}


def err(status: int, message: str = "nope", field: str | None = None, headers: dict[str, str] | None = None) -> httpx.Response:
    return httpx.Response(status, json={"detail": [{"field": field, "message": message}]}, headers=headers)


class Fake:
    """A transport handler: records the requests, answers from ``handler`` or from a script."""

    def __init__(self, handler: Callable[[httpx.Request], Any] | Iterable[Any]) -> None:
        self.requests: list[httpx.Request] = []
        if callable(handler):
            self.handler = handler
        else:
            script = list(handler)

            def scripted(request: httpx.Request) -> Any:
                return script.pop(0)

            self.handler = scripted

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        out = self.handler(request)
        if isinstance(out, BaseException):
            raise out
        return out

    @property
    def paths(self) -> list[str]:
        return [f"{r.method} {r.url.path}" for r in self.requests]


def make(handler: Any, **kw: Any) -> tuple[PathchaseClient, Fake]:
    fake = Fake(handler)
    http = httpx.Client(transport=httpx.MockTransport(fake))
    return PathchaseClient(base_url=BASE, http_client=http, **kw), fake


def amake(handler: Any, **kw: Any) -> tuple[AsyncPathchaseClient, Fake]:
    fake = Fake(handler)
    http = httpx.AsyncClient(transport=httpx.MockTransport(fake))
    return AsyncPathchaseClient(base_url=BASE, http_client=http, **kw), fake


@pytest.fixture(autouse=True)
def sleeps(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """Every wait of the client (retries, polling), recorded instead of slept."""
    slept: list[float] = []

    async def asleep(seconds: float) -> None:
        slept.append(seconds)

    monkeypatch.setattr(client_mod, "_sleep", slept.append)
    monkeypatch.setattr(client_mod, "_async_sleep", asleep)
    monkeypatch.delenv("PATHCHASE_URL", raising=False)
    monkeypatch.delenv("PATHCHASE_API_TOKEN", raising=False)
    return slept


def sse(*events: tuple[str, Any] | str, eol: str = "\n") -> bytes:
    """A text/event-stream body; a str item is sent as is (comments, odd fields)."""
    out = []
    for i, ev in enumerate(events, start=1):
        if isinstance(ev, str):
            out.append(ev)
            continue
        name, data = ev
        ident = f"id: {data['iteration']}{eol}" if name == "progress" else ""
        out.append(f"{ident}event: {name}{eol}data: {json.dumps(data)}{eol}{eol}")
    return "".join(out).encode()


def progress(k: int) -> dict[str, Any]:
    return {"iteration": k, "max_iterations": 400, "target": [50.0 + k, 20.0], "chaser": [8.0 + k, 20.0],
            "modes": {"target": "pso-ba", "chaser": "oda"}, "offsets": [[0.5 * k, 0.0]]}


def stream(body: bytes) -> httpx.Response:
    return httpx.Response(200, content=body, headers={"content-type": "text/event-stream"})


# ---------------------------------------------------------------------------------------------
# errors


ERROR_CASES = [
    (401, {}, E.UnauthorizedError),
    (403, {}, E.UnauthorizedError),
    (404, {}, E.NotFoundError),
    (409, {}, E.ConflictError),
    (413, {}, E.PayloadTooLargeError),
    (422, {}, E.InvalidRequestError),
    (400, {}, E.InvalidRequestError),  # e.g. a Last-Event-ID the stream never sent
    (429, {"Retry-After": "7"}, E.RateLimitedError),
    (503, {"Retry-After": "3"}, E.ServiceUnavailableError),
    (500, {}, E.ServerError),
    (502, {}, E.ServerError),
    (418, {}, E.PathchaseClientError),
]


@pytest.mark.parametrize("status, headers, cls", ERROR_CASES)
def test_every_error_answer_maps_to_its_class(status: int, headers: dict[str, str], cls: type) -> None:
    pc, fake = make(lambda r: err(status, f"message {status}", headers=headers), max_retries=0)
    with pc, pytest.raises(cls) as info:
        pc.get(ID)
    exc = info.value
    assert isinstance(exc, E.PathchaseClientError) and type(exc) is cls
    assert exc.status_code == status and str(exc) == f"message {status}"
    assert exc.method == "GET" and exc.url == f"{BASE}/v1/jobs/{ID}"
    assert [e.message for e in exc.errors] == [f"message {status}"]
    if status == 429:
        assert exc.retry_after == 7
    if status == 503:
        assert exc.retry_after == 3


def test_422_on_submit_is_an_invalid_scenario_with_the_fields() -> None:
    body = {"detail": [{"field": "target.start", "message": "inside static_obstacles[0]"},
                       {"field": "chaser.step", "message": "Input should be greater than 0"}]}
    pc, fake = make(lambda r: httpx.Response(422, json=body))
    with pytest.raises(E.InvalidScenarioError) as info:
        pc.submit(SCENARIO)
    exc = info.value
    assert isinstance(exc, E.InvalidRequestError) and exc.field == "target.start"
    assert [(e.field, e.message) for e in exc.errors] == [(d["field"], d["message"]) for d in body["detail"]]
    assert str(exc) == "target.start: inside static_obstacles[0]; chaser.step: Input should be greater than 0"
    assert len(fake.requests) == 1  # a 422 is not retried
    # a 422 elsewhere (a query parameter) is not about a scenario
    pc, _ = make(lambda r: err(422, "Input should be greater than or equal to 1", field="limit"))
    with pytest.raises(E.InvalidRequestError) as info2:
        pc.jobs_page(limit=0)
    assert not isinstance(info2.value, E.InvalidScenarioError) and info2.value.field == "limit"


def test_error_bodies_of_other_shapes() -> None:
    pc, _ = make(lambda r: httpx.Response(404, json={"detail": "Not Found"}))
    with pytest.raises(E.NotFoundError, match="^Not Found$"):
        pc.get(ID)
    pc, _ = make(lambda r: httpx.Response(500, text="<html>Internal Server Error</html>"), max_retries=0)
    with pytest.raises(E.ServerError, match="HTTP 500 Internal Server Error: <html>"):
        pc.get(ID)


def test_unreachable_server_is_service_unavailable(sleeps: list[float]) -> None:
    pc, fake = make(lambda r: httpx.ConnectError("[Errno 111] Connection refused", request=r), max_retries=2)
    with pytest.raises(E.ServiceUnavailableError) as info:
        pc.health()
    assert info.value.status_code is None and "cannot reach the pathchase server at http://pc.test" in str(info.value)
    assert "Connection refused" in str(info.value)
    assert len(fake.requests) == 3 and len(sleeps) == 2  # retried with backoff
    pc, _ = make(lambda r: httpx.ReadTimeout("timed out", request=r), max_retries=0)
    with pytest.raises(E.ServiceUnavailableError, match="no answer from the pathchase server"):
        pc.get(ID)


def test_answers_that_are_not_the_api_are_protocol_errors() -> None:
    pc, _ = make(lambda r: httpx.Response(200, text="<html>a router's login page</html>"))
    with pytest.raises(E.ProtocolError, match="not JSON"):
        pc.get(ID)
    pc, _ = make(lambda r: httpx.Response(200, json={"hello": "world"}))
    with pytest.raises(E.ProtocolError, match="unexpected answer"):
        pc.get(ID)
    pc, _ = make(lambda r: httpx.Response(200, json=[1, 2]))
    with pytest.raises(E.ProtocolError):
        pc.result(ID)


def test_exceptions_are_exported_from_clients() -> None:
    for name in ("PathchaseClientError", "NotFoundError", "ConflictError", "InvalidScenarioError", "UnauthorizedError",
                 "RateLimitedError", "PayloadTooLargeError", "ServiceUnavailableError", "JobFailedError",
                 "JobCancelledError", "ServerError"):
        cls = getattr(clients, name)
        assert cls is getattr(E, name) and issubclass(cls, clients.PathchaseClientError)
    assert clients.PathchaseClient is PathchaseClient and clients.AsyncPathchaseClient is AsyncPathchaseClient
    with pytest.raises(AttributeError):
        clients.NoSuchThing  # noqa: B018


# ---------------------------------------------------------------------------------------------
# retries


def test_503_retried_honouring_retry_after(sleeps: list[float]) -> None:
    pc, fake = make([err(503, headers={"Retry-After": "2"}), err(503, headers={"Retry-After": "2"}),
                     httpx.Response(200, json=job("running", 5))])
    assert pc.get(ID).progress.iteration == 5
    assert sleeps == [2.0, 2.0] and len(fake.requests) == 3


def test_429_on_submit_is_retried_it_was_not_accepted(sleeps: list[float]) -> None:
    pc, fake = make([err(429, "queue full", headers={"Retry-After": "7"}), httpx.Response(202, json=job())])
    assert pc.submit(SCENARIO).status == "queued"
    assert sleeps == [7.0] and fake.paths == ["POST /v1/jobs"] * 2
    assert json.loads(fake.requests[1].content) == SCENARIO  # the same body again


def test_retries_exhausted_raise_the_last_answer(sleeps: list[float]) -> None:
    pc, fake = make(lambda r: err(429, "queue full (3 jobs waiting, limit 3); retry later", headers={"Retry-After": "1"}),
                    max_retries=3)
    with pytest.raises(E.RateLimitedError) as info:
        pc.submit(SCENARIO)
    assert info.value.retry_after == 1 and "queue full" in str(info.value)
    assert len(fake.requests) == 4 and sleeps == [1.0, 1.0, 1.0]


def test_backoff_is_exponential_with_jitter_without_retry_after(sleeps: list[float]) -> None:
    pc, fake = make(lambda r: err(503), max_retries=5)
    with pytest.raises(E.ServiceUnavailableError):
        pc.get(ID)
    assert len(sleeps) == 5
    for attempt, delay in enumerate(sleeps):
        full = min(client_mod.BACKOFF_MAX_S, client_mod.BACKOFF_BASE_S * 2**attempt)
        assert 0.5 * full <= delay <= full, (attempt, delay)
    assert sleeps[-1] > sleeps[0]


def test_retry_after_as_http_date_and_too_long(sleeps: list[float]) -> None:
    when = format_datetime(datetime.now(timezone.utc) + timedelta(seconds=30), usegmt=True)
    pc, _ = make([err(503, headers={"Retry-After": when}), httpx.Response(200, json={"status": "ok"})])
    assert pc.health().status == "ok"
    assert 25 <= sleeps[0] <= 31
    sleeps.clear()
    pc, fake = make(lambda r: err(429, headers={"Retry-After": "3600"}))  # an hour: not waited for
    with pytest.raises(E.RateLimitedError) as info:
        pc.submit(SCENARIO)
    assert info.value.retry_after == 3600 and sleeps == [] and len(fake.requests) == 1


@pytest.mark.parametrize("answer", [
    lambda r: httpx.ReadTimeout("timed out", request=r),
    lambda r: httpx.RemoteProtocolError("peer closed connection", request=r),
    lambda r: err(500),
    lambda r: err(502),
    lambda r: err(504),
], ids=["read-timeout", "dropped", "500", "502", "504"])
def test_a_submission_that_may_have_been_accepted_is_not_retried(answer: Callable, sleeps: list[float]) -> None:
    pc, fake = make(answer, max_retries=3)
    with pytest.raises((E.ServiceUnavailableError, E.ServerError)):
        pc.submit(SCENARIO)
    assert fake.paths == ["POST /v1/jobs"] and sleeps == []


def test_a_submission_whose_connection_failed_is_retried(sleeps: list[float]) -> None:
    pc, fake = make([httpx.ConnectError("refused"), httpx.Response(202, json=job())])
    assert pc.submit(SCENARIO).id == ID
    assert len(fake.requests) == 2 and len(sleeps) == 1


def test_idempotent_calls_are_retried_on_network_errors_and_gateways(sleeps: list[float]) -> None:
    pc, fake = make([httpx.ReadError("reset"), err(502), err(504), httpx.Response(200, json=RESULT)])
    assert pc.result(ID) == RESULT
    assert len(fake.requests) == 4 and len(sleeps) == 3
    pc, fake = make([httpx.ReadTimeout("slow"), httpx.Response(200, json=job("cancelled"))])
    assert pc.cancel(ID).status == "cancelled"  # cancelling twice is harmless
    assert fake.paths == [f"POST /v1/jobs/{ID}/cancel"] * 2
    pc, fake = make([err(500)])
    with pytest.raises(E.ServerError):
        pc.get(ID)  # a 500 is a bug, not a passing state: not retried
    assert len(fake.requests) == 1


def test_cancel_of_a_finished_job_returns_its_record() -> None:
    final = job("succeeded", 30, outcome="captured")
    pc, fake = make([err(409, f"job {ID} already succeeded"), httpx.Response(200, json=final)])
    rec = pc.cancel(ID)
    assert rec.status == "succeeded" and rec.outcome == "captured"
    assert fake.paths == [f"POST /v1/jobs/{ID}/cancel", f"GET /v1/jobs/{ID}"]
    # a 409 for any other reason stays an error
    pc, _ = make([err(409, "busy"), httpx.Response(200, json=job("running", 3))])
    with pytest.raises(E.ConflictError, match="busy"):
        pc.cancel(ID)


def test_delete_whose_answer_was_lost_succeeds_on_the_retry(sleeps: list[float]) -> None:
    pc, fake = make([httpx.ReadTimeout("slow"), err(404, f"no job {ID!r}")])
    pc.delete(ID)
    assert fake.paths == [f"DELETE /v1/jobs/{ID}"] * 2
    pc, _ = make([err(404, f"no job {ID!r}")])
    with pytest.raises(E.NotFoundError):
        pc.delete(ID)


def test_max_retries_zero_means_one_request() -> None:
    pc, fake = make(lambda r: err(503), max_retries=0)
    with pytest.raises(E.ServiceUnavailableError):
        pc.get(ID)
    assert len(fake.requests) == 1


# ---------------------------------------------------------------------------------------------
# requests, options, models


def test_every_endpoint_method_and_path() -> None:
    routes = {
        ("POST", "/v1/jobs"): httpx.Response(202, json=job(), headers={"Location": f"/v1/jobs/{ID}"}),
        ("GET", f"/v1/jobs/{ID}"): httpx.Response(200, json=job("running", 7)),
        ("GET", f"/v1/jobs/{ID}/result"): httpx.Response(200, json=RESULT),
        ("POST", f"/v1/jobs/{ID}/cancel"): httpx.Response(200, json=job("cancelled", error="cancelled by request")),
        ("DELETE", f"/v1/jobs/{ID}"): httpx.Response(204),
        ("GET", "/v1/jobs"): httpx.Response(200, json={"jobs": [job()], "total": 1, "offset": 0, "limit": 100, "next_offset": None}),
        ("GET", "/v1/scenarios"): httpx.Response(200, json=[{"name": "paper", "description": "Figure 15"}]),
        ("GET", "/v1/scenarios/paper"): httpx.Response(200, json={"name": "paper"}),
        ("GET", "/healthz"): httpx.Response(200, json={"status": "ok"}),
        ("GET", "/metrics"): httpx.Response(200, text="pathchase_queue_depth 0.0\n"),
    }
    pc, fake = make(lambda r: routes[(r.method, r.url.path)])
    with pc:
        submitted = pc.submit(SCENARIO)
        assert isinstance(submitted, Job) and submitted.status == "queued" and not submitted.terminal
        assert pc.get(submitted).progress.iteration == 7  # a Job works as an id
        assert pc.result(ID) == RESULT
        cancelled = pc.cancel(ID)
        assert cancelled.status == "cancelled" and cancelled.terminal and cancelled.error == "cancelled by request"
        assert pc.delete(ID) is None
        assert [j.id for j in pc.jobs()] == [ID]
        assert [(s.name, s.description) for s in pc.scenarios()] == [("paper", "Figure 15")]
        assert pc.scenario("paper") == {"name": "paper"}
        assert pc.health().status == "ok"
        assert "pathchase_queue_depth" in pc.metrics()
    assert len(fake.requests) == len(routes)
    post = fake.requests[0]
    assert post.headers["content-type"] == "application/json" and json.loads(post.content) == SCENARIO
    assert all(r.headers["user-agent"].startswith("pathchase-client") for r in fake.requests)
    assert all("authorization" not in r.headers for r in fake.requests)


def test_submit_takes_dicts_json_text_paths_and_models(tmp_path: Path) -> None:
    pc, fake = make(lambda r: httpx.Response(202, json=job()))

    class Model:  # what a pydantic model looks like to the client (planner_core is not imported)
        def model_dump(self, mode: str = "python", by_alias: bool = False) -> dict[str, Any]:
            assert mode == "json" and by_alias
            return SCENARIO

    text = json.dumps(SCENARIO, indent=1)
    path = tmp_path / "s.json"
    path.write_text(text)
    for scenario in (SCENARIO, text, text.encode(), path, Model()):
        pc.submit(scenario)
    assert [json.loads(r.content) for r in fake.requests] == [SCENARIO] * 5
    assert fake.requests[1].content == text.encode()  # JSON text is sent as written
    pc.submit(dict(SCENARIO, capture_radius=float("nan")))  # the server, not the client, names the field
    assert b'"capture_radius": NaN' in fake.requests[-1].content
    with pytest.raises(TypeError):
        pc.submit(42)


def test_token_and_url_from_arguments_or_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[httpx.Request] = []

    def handler(r: httpx.Request) -> httpx.Response:
        seen.append(r)
        return httpx.Response(200, json={"status": "ok"})

    transport = httpx.MockTransport(handler)
    monkeypatch.setenv("PATHCHASE_URL", "http://from-env:9000/")
    monkeypatch.setenv("PATHCHASE_API_TOKEN", "env-token")
    with PathchaseClient(http_client=httpx.Client(transport=transport)) as pc:
        assert pc.base_url == "http://from-env:9000"
        pc.health()
    with PathchaseClient(base_url="http://explicit:1", token="arg-token", http_client=httpx.Client(transport=transport)) as pc:
        pc.health()
    monkeypatch.delenv("PATHCHASE_URL")
    monkeypatch.setenv("PATHCHASE_API_TOKEN", "")
    with PathchaseClient(http_client=httpx.Client(transport=transport)) as pc:
        assert pc.base_url == client_mod.DEFAULT_URL and pc.token is None
        pc.health()
    assert [str(r.url) for r in seen] == ["http://from-env:9000/healthz", "http://explicit:1/healthz", "http://127.0.0.1:8000/healthz"]
    assert [r.headers.get("authorization") for r in seen] == ["Bearer env-token", "Bearer arg-token", None]
    with pytest.raises(ValueError, match="http"):
        PathchaseClient(base_url="localhost:8000")
    with pytest.raises(TypeError):
        PathchaseClient("http://x")  # type: ignore[misc]  # keyword-only


def test_an_injected_http_client_is_not_closed_ours_is() -> None:
    http = httpx.Client(transport=httpx.MockTransport(lambda r: httpx.Response(200, json={"status": "ok"})),
                        base_url="http://injected:5")
    with PathchaseClient(http_client=http) as pc:
        assert pc.base_url == "http://injected:5"  # its base_url is used when none is given
        pc.health()
    assert not http.is_closed
    http.close()
    own = PathchaseClient(base_url=BASE, timeout=3)
    with own:
        pass
    assert own._http.is_closed and own.timeout == 3


def test_models_tolerate_added_fields_and_statuses() -> None:
    rec = job("paused", 2, priority=7, progress={"iteration": 2, "max_iterations": 9, "eta_s": 1.5})
    pc, _ = make(lambda r: httpx.Response(200, json=rec))
    got = pc.get(ID)
    assert got.status == "paused" and not got.terminal
    assert got.priority == 7 and got.progress.eta_s == 1.5  # type: ignore[attr-defined]
    assert got.created_at == datetime(2026, 12, 14, 18, 16, 10, 123810, tzinfo=timezone.utc)
    minimal = Job.model_validate({"id": ID, "status": "succeeded"})
    assert minimal.terminal and minimal.progress.iteration == 0


def test_ids_are_quoted_into_the_path() -> None:
    pc, fake = make(lambda r: err(404))
    with pytest.raises(E.NotFoundError):
        pc.get("../../healthz")
    assert fake.requests[0].url.raw_path == b"/v1/jobs/..%2F..%2Fhealthz"


# ---------------------------------------------------------------------------------------------
# pagination


def paged(records: list[dict[str, Any]]) -> Callable[[httpx.Request], httpx.Response]:
    def handler(r: httpx.Request) -> httpx.Response:
        offset, limit = int(r.url.params["offset"]), int(r.url.params["limit"])
        page = records[offset: offset + limit]
        nxt = offset + limit if offset + limit < len(records) else None
        return httpx.Response(200, json={"jobs": page, "total": len(records), "offset": offset, "limit": limit, "next_offset": nxt})

    return handler


def test_jobs_iterates_every_page_newest_first() -> None:
    records = [job(ident=f"{i:032x}") for i in range(7, 0, -1)]
    pc, fake = make(paged(records))
    assert [j.id for j in pc.jobs(page_size=3)] == [r["id"] for r in records]
    assert [r.url.params["offset"] for r in fake.requests] == ["0", "3", "6"]
    assert {r.url.params["limit"] for r in fake.requests} == {"3"}
    fake.requests.clear()
    assert len(list(pc.jobs(page_size=3, limit=4))) == 4 and len(fake.requests) == 2
    page = pc.jobs_page(offset=6, limit=3)
    assert page.total == 7 and page.next_offset is None and len(page.jobs) == 1


def test_jobs_skips_a_job_shifted_onto_the_next_page() -> None:
    records = [job(ident=f"{i:032x}") for i in range(4, 0, -1)]

    def handler(r: httpx.Request) -> httpx.Response:
        if r.url.params["offset"] == "2":  # a new job arrived between the pages
            records.insert(0, job(ident="f" * 32))
        return paged(records)(r)

    pc, _ = make(handler)
    ids = [j.id for j in pc.jobs(page_size=2)]
    assert ids == [f"{i:032x}" for i in range(4, 0, -1)]  # nothing twice, nothing lost


# ---------------------------------------------------------------------------------------------
# SSE


def test_events_parses_the_stream_into_typed_events() -> None:
    body = sse(
        ": keep-alive\n\n",
        ("progress", progress(1)),
        "retry: 1000\nevent: hint\ndata: {\"ignored\": true}\n\n",  # an event this client does not know
        ("progress", progress(2)),
        ("end", {"status": "succeeded", "iterations": 2, "outcome": "captured", "error": None}),
        eol="\r\n",
    )
    pc, fake = make(lambda r: stream(body))
    events = list(pc.events(ID))
    assert [type(e) for e in events] == [ProgressEvent, ProgressEvent, EndEvent]
    first = events[0]
    assert isinstance(first, ProgressEvent)
    assert (first.iteration, first.max_iterations, first.id) == (1, 400, "1")
    assert first.target == [51.0, 20.0] and first.chaser == [9.0, 20.0]
    assert first.modes == {"target": "pso-ba", "chaser": "oda"} and first.offsets == [[0.5, 0.0]]
    assert events[-1] == EndEvent(status="succeeded", iterations=2, outcome="captured", error=None)
    request = fake.requests[0]
    assert request.url.path == f"/v1/jobs/{ID}/events" and request.headers["accept"] == "text/event-stream"
    assert "last-event-id" not in request.headers


def test_sse_multiline_data_and_comment_lines() -> None:
    dec = client_mod._SSEDecoder()
    lines = ["event: end", "data: {\"status\":", ": a comment in between", "data:\"failed\"}", "id: 9", ""]
    out = [dec.feed(line) for line in lines]
    assert out[:-1] == [None] * 5 and out[-1] == ("end", '{"status":\n"failed"}', "9")
    assert dec.feed("") is None  # a blank line with nothing pending dispatches nothing


def test_events_resumes_after_a_dropped_stream_with_last_event_id(sleeps: list[float]) -> None:
    answers = [stream(sse(("progress", progress(1)), ("progress", progress(2)))),  # closed early
               err(503, headers={"Retry-After": "1"}),
               stream(sse(("progress", progress(3)), ("end", {"status": "succeeded", "iterations": 3})))]
    pc, fake = make(answers)
    events = list(pc.events(ID, last_event_id=0))
    assert [getattr(e, "iteration", "end") for e in events] == [1, 2, 3, "end"]
    assert [r.headers.get("last-event-id") for r in fake.requests] == ["0", "2", "2"]
    assert len(sleeps) == 2 and sleeps[1] == 1.0


def test_events_of_an_unknown_job_raise_not_found() -> None:
    pc, _ = make(lambda r: err(404, f"no job {ID!r}"))
    with pytest.raises(E.NotFoundError):
        list(pc.events(ID))


# ---------------------------------------------------------------------------------------------
# wait


def sse_job(n: int, status: str = "succeeded", error: str | None = None) -> Callable[[httpx.Request], httpx.Response]:
    final = job(status, n, error=error, outcome="captured" if status == "succeeded" else None)

    def handler(r: httpx.Request) -> httpx.Response:
        if r.url.path.endswith("/events"):
            events: list[Any] = [("progress", progress(k)) for k in range(1, n + 1)]
            return stream(sse(*events, ("end", {"status": status, "iterations": n, "error": error})))
        if r.url.path.endswith("/result"):
            return httpx.Response(200, json=RESULT) if status == "succeeded" else err(409)
        return httpx.Response(200, json=final)

    return handler


def test_wait_streams_progress_to_the_callback_and_returns_the_result() -> None:
    pc, fake = make(sse_job(3))
    seen: list[ProgressEvent] = []
    assert pc.wait(ID, on_progress=seen.append) == RESULT
    assert [e.iteration for e in seen] == [1, 2, 3] and all(isinstance(e, ProgressEvent) for e in seen)
    assert seen[1].chaser == [10.0, 20.0]
    assert fake.paths == [f"GET /v1/jobs/{ID}/events", f"GET /v1/jobs/{ID}/result"]


@pytest.mark.parametrize("status, cls", [("failed", E.JobFailedError), ("cancelled", E.JobCancelledError)])
@pytest.mark.parametrize("stream_it", [True, False], ids=["sse", "poll"])
def test_wait_raises_for_a_failed_or_cancelled_job(status: str, cls: type, stream_it: bool) -> None:
    reason = "failed after 3 attempt(s) of 3: signal 9" if status == "failed" else "cancelled by request"
    pc, _ = make(sse_job(2, status, reason))
    with pytest.raises(cls) as info:
        pc.wait(ID, on_progress=lambda e: None, stream=stream_it)
    exc = info.value
    assert isinstance(exc, E.JobError) and isinstance(exc, E.PathchaseClientError)
    assert exc.job is not None and exc.job.status == status and exc.job_id == ID
    assert reason in str(exc) and ID in str(exc)
    assert not isinstance(exc, E.JobFailedError if status == "cancelled" else E.JobCancelledError)


def test_wait_polls_without_a_callback(sleeps: list[float]) -> None:
    answers = [job("queued"), job("running", 3), job("running", 3), job("running", 9), job("succeeded", 12, outcome="captured")]
    records = iter(answers)

    def handler(r: httpx.Request) -> httpx.Response:
        if r.url.path.endswith("/result"):
            return httpx.Response(200, json=RESULT)
        return httpx.Response(200, json=next(records))

    pc, fake = make(handler)
    assert pc.wait(ID, poll_interval=0.2) == RESULT
    assert sleeps == [0.2] * 4 and fake.paths.count(f"GET /v1/jobs/{ID}") == 5
    # the same with a callback in polling mode: one call per change of iteration
    records = iter(answers)
    seen: list[ProgressEvent] = []
    pc.wait(ID, on_progress=seen.append, stream=False, poll_interval=0.2)
    assert [(e.iteration, e.max_iterations, e.target) for e in seen] == [(0, 400, None), (3, 400, None), (9, 400, None), (12, 400, None)]


def test_wait_times_out(sleeps: list[float], monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [1000.0]
    monkeypatch.setattr(client_mod.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(client_mod, "_sleep", lambda s: (sleeps.append(s), clock.__setitem__(0, clock[0] + s)))
    pc, _ = make(lambda r: httpx.Response(200, json=job("running", 4)))
    with pytest.raises(E.WaitTimeoutError) as info:
        pc.wait(ID, timeout=1.0, poll_interval=0.3)
    assert isinstance(info.value, TimeoutError) and info.value.job is not None and info.value.job.progress.iteration == 4
    assert sum(sleeps) == pytest.approx(1.0) and max(sleeps) <= 0.3


def test_a_wait_through_a_slow_outage_ends_near_its_timeout(sleeps: list[float], monkeypatch: pytest.MonkeyPatch) -> None:
    # a server whose every answer takes 10 s and is a 503 with Retry-After 5 (its Redis
    # paused): each request's own retries and its timeout stay inside the wait's deadline
    clock = [1000.0]
    monkeypatch.setattr(client_mod.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(client_mod, "_sleep", lambda s: (sleeps.append(s), clock.__setitem__(0, clock[0] + s)))

    def slow(r: httpx.Request) -> httpx.Response:
        clock[0] += 10.0
        return outage(1)[0]

    pc, fake = make(slow, max_retries=2)
    with pytest.raises(E.WaitTimeoutError):
        pc.wait(ID, timeout=14, stream=False, poll_interval=0.5)
    assert clock[0] - 1000.0 <= 14 + 10  # past the timeout by one slow answer at most (it was 40)
    reads = [r.extensions["timeout"]["read"] for r in fake.requests]
    assert reads[0] == pytest.approx(14) and reads[-1] <= 4 + 1e-9  # no request outlasts what is left


def test_star_import_gives_the_client_and_its_errors() -> None:
    import subprocess
    import sys

    code = ("from clients import *; import sys; "
            "assert PathchaseClient and AsyncPathchaseClient and WaitTimeoutError and PathchaseClientError; "
            "assert 'numpy' not in sys.modules and 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_closed_client_says_so_in_its_own_error() -> None:
    pc = PathchaseClient(base_url=BASE)
    pc.close()
    with pytest.raises(E.PathchaseClientError, match="this client is closed"):
        pc.health()

    async def go() -> None:
        apc = AsyncPathchaseClient(base_url=BASE)
        await apc.close()  # close, as the sync client's; aclose is the same
        await apc.aclose()
        with pytest.raises(E.PathchaseClientError, match="this client is closed"):
            await apc.health()

    asyncio.run(go())


def test_wait_on_a_job_deleted_meanwhile() -> None:
    def handler(r: httpx.Request) -> httpx.Response:
        return stream(sse(("progress", progress(1)), ("end", {"status": "deleted", "iterations": 1})))

    pc, _ = make(handler)
    with pytest.raises(E.NotFoundError, match="deleted"):
        pc.wait(ID, stream=True)


# ---------------------------------------------------------------------------------------------
# the async client


def test_async_client_endpoints_errors_and_retries(sleeps: list[float]) -> None:
    records = [job(ident=f"{i:032x}") for i in range(5, 0, -1)]
    page = paged(records)
    state = {"health": 0}

    def handler(r: httpx.Request) -> httpx.Response:
        path = r.url.path
        if path == "/healthz":
            state["health"] += 1
            return err(503, headers={"Retry-After": "4"}) if state["health"] == 1 else httpx.Response(200, json={"status": "ok"})
        if path == "/v1/jobs" and r.method == "GET":
            return page(r)
        if path == "/v1/jobs":
            return httpx.Response(422, json={"detail": [{"field": "room.xmax", "message": "must be > xmin"}]})
        if path.endswith("/cancel"):
            return err(409, f"job {ID} already succeeded")
        if path == "/v1/scenarios":
            return httpx.Response(200, json=[{"name": "paper", "description": "x", "new_field": 1}])
        return err(404, "no job")

    async def main() -> None:
        pc, fake = amake(handler)
        async with pc:
            assert (await pc.health()).status == "ok"
            assert sleeps == [4.0]
            assert [j.id async for j in pc.jobs(page_size=2)] == [r["id"] for r in records]
            with pytest.raises(E.InvalidScenarioError) as info:
                await pc.submit(SCENARIO)
            assert info.value.field == "room.xmax"
            with pytest.raises(E.ConflictError):
                await pc.cancel(ID)
            with pytest.raises(E.NotFoundError):
                await pc.result(ID)
            assert [s.name for s in await pc.scenarios()] == ["paper"]

    asyncio.run(main())


def test_async_wait_with_an_async_callback_and_events() -> None:
    async def main() -> None:
        pc, _ = amake(sse_job(4))
        seen: list[int] = []

        async def on_progress(event: ProgressEvent) -> None:
            await asyncio.sleep(0)
            seen.append(event.iteration)

        async with pc:
            assert await pc.wait(ID, on_progress=on_progress) == RESULT
            assert seen == [1, 2, 3, 4]
            kinds = [type(e).__name__ async for e in pc.events(ID)]
            assert kinds == ["ProgressEvent"] * 4 + ["EndEvent"]
        pc, _ = amake(sse_job(1, "failed", "boom"))
        async with pc:
            with pytest.raises(E.JobFailedError, match="boom"):
                await pc.wait(ID, on_progress=seen.append)
            with pytest.raises(E.JobFailedError, match="boom"):
                await pc.wait(ID)  # polling

    asyncio.run(main())


def test_async_submission_not_retried_once_sent(sleeps: list[float]) -> None:
    async def main() -> None:
        pc, fake = amake(lambda r: httpx.ReadTimeout("slow", request=r), max_retries=3)
        async with pc:
            with pytest.raises(E.ServiceUnavailableError):
                await pc.submit(SCENARIO)
        assert len(fake.requests) == 1 and sleeps == []

    asyncio.run(main())


# ---------------------------------------------------------------------------------------------


def test_importing_the_client_stays_light() -> None:
    code = (
        "import sys\n"
        "import clients\n"
        "assert 'httpx' not in sys.modules and 'pydantic' not in sys.modules, 'import clients is not lazy'\n"
        "from clients import PathchaseClient, AsyncPathchaseClient, JobFailedError, InvalidScenarioError\n"
        "import clients.cli, clients.cli_remote\n"
        "PathchaseClient(base_url='http://127.0.0.1:1').close()\n"
        "heavy = [m for m in ('numpy', 'shapely', 'numba', 'matplotlib', 'PIL', 'planner_core', 'service', 'fastapi', 'redis') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


# ---------------------------------------------------------------------------------------------
# waiting through an outage of the server's queue (503: the server is up, its Redis away)

SWEEP_ID = "fedcba9876543210fedcba9876543210"


def sweep_rec(status: str, done: int) -> dict[str, Any]:
    return {"id": SWEEP_ID, "name": "s", "status": status, "runs": 4, "batches": 1, "batches_released": 1,
            "progress": {"done": done, "failed": 0, "total": 4}, "created_at": "2026-12-14T18:16:10.123810Z",
            "started_at": None, "finished_at": None, "error": None, "group_keys": ["scenarios"]}


def outage(n: int) -> list[httpx.Response]:
    """``n`` answers of a server whose Redis is away (more than the client's retries)."""
    return [err(503, "the queue (Redis) is unavailable (ConnectionError); retry", headers={"Retry-After": "5"})
            for _ in range(n)]


def test_wait_outlasts_a_queue_outage_polling_and_streaming(sleeps: list[float]) -> None:
    # polling: running, ten 503s (max_retries is 1), then succeeded
    answers = iter([httpx.Response(200, json=job("running", 3)), *outage(10),
                    httpx.Response(200, json=job("succeeded", 9, outcome="captured"))])
    pc, fake = make(lambda r: httpx.Response(200, json=RESULT) if r.url.path.endswith("/result") else next(answers),
                    max_retries=1)
    assert pc.wait(ID, poll_interval=0.2) == RESULT
    assert fake.paths.count(f"GET /v1/jobs/{ID}") == 12 and all(s <= 60 for s in sleeps) and 5 in sleeps
    # streaming: the stream cannot be opened for ten answers, then it gives the job's events
    body = sse(("progress", progress(1)), ("end", {"status": "succeeded", "iterations": 1, "outcome": "captured", "error": None}))
    opens = iter([*outage(10), stream(body)])
    seen: list[Any] = []
    pc, fake = make(lambda r: httpx.Response(200, json=RESULT) if r.url.path.endswith("/result") else next(opens),
                    max_retries=1)
    assert pc.wait(ID, on_progress=seen.append) == RESULT
    assert [e.iteration for e in seen] == [1] and fake.paths.count(f"GET /v1/jobs/{ID}/events") == 11
    # the same for a sweep
    records = iter([httpx.Response(200, json=sweep_rec("running", 1)), *outage(10),
                    httpx.Response(200, json=sweep_rec("succeeded", 4))])
    pc, _ = make(lambda r: next(records), max_retries=1)
    assert pc.wait_sweep(SWEEP_ID, poll_interval=0.2).status == "succeeded"


def test_wait_through_an_outage_still_ends_at_its_timeout_or_when_nothing_answers(
        sleeps: list[float], monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [1000.0]
    monkeypatch.setattr(client_mod.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(client_mod, "_sleep", lambda s: (sleeps.append(s), clock.__setitem__(0, clock[0] + s)))
    pc, _ = make(lambda r: outage(1)[0], max_retries=1)
    with pytest.raises(E.WaitTimeoutError):
        pc.wait(ID, timeout=30, poll_interval=0.5)
    assert clock[0] - 1000.0 == pytest.approx(30)  # a request's own retry does not go past it either
    with pytest.raises(E.WaitTimeoutError):
        pc.wait_sweep(SWEEP_ID, timeout=30, poll_interval=0.5)
    # a server that cannot be reached is not waited for beyond the retries
    pc, fake = make(lambda r: httpx.ConnectError("refused"), max_retries=2)
    with pytest.raises(E.ServiceUnavailableError) as info:
        pc.wait(ID)
    assert info.value.status_code is None and len(fake.requests) == 3


def test_async_wait_outlasts_a_queue_outage(sleeps: list[float]) -> None:
    answers = iter([httpx.Response(200, json=job("running", 3)), *outage(10),
                    httpx.Response(200, json=job("succeeded", 9, outcome="captured"))])
    records = iter([*outage(10), httpx.Response(200, json=sweep_rec("succeeded", 4))])

    def handler(r: httpx.Request) -> httpx.Response:
        if r.url.path.endswith("/result"):
            return httpx.Response(200, json=RESULT)
        return next(records) if "/sweeps/" in r.url.path else next(answers)

    async def main() -> None:
        pc, _ = amake(handler, max_retries=1)
        async with pc:
            assert await pc.wait(ID, poll_interval=0.2) == RESULT
            assert (await pc.wait_sweep(SWEEP_ID, poll_interval=0.2)).status == "succeeded"

    asyncio.run(main())
