"""The Python client against the real service: one live ``pathchase serve`` per module (embedded
Redis in a tmp data dir, one worker, a bearer token in its environment, small limits so that 413
and 429 are cheap to provoke). Every method, every error class from a real answer, ``wait`` with
progress, and results identical to ``planner_core.run`` on the same scenario."""

from __future__ import annotations

import asyncio
import copy
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "service"))
from svc_helpers import LONG, TINY, UNTIL_CANCELLED, Server, free_port, local_result, wait_until  # noqa: E402

from clients import (  # noqa: E402
    AsyncPathchaseClient,
    ConflictError,
    InvalidScenarioError,
    JobCancelledError,
    JobFailedError,
    NotFoundError,
    PathchaseClient,
    PayloadTooLargeError,
    PathchaseClientError,
    RateLimitedError,
    ServiceUnavailableError,
    UnauthorizedError,
)
from clients.errors import InvalidRequestError  # noqa: E402
from clients.models import EndEvent, ProgressEvent  # noqa: E402

# one worker runs this module: its live server starts once (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("client-contract")

TOKEN = "contract-s3cret"
MAX_QUEUED = 3


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("client-live")
    env = {"PATHCHASE_API_TOKEN": TOKEN, "PATHCHASE_MAX_BODY_BYTES": "65536",
           "PATHCHASE_MAX_QUEUED": str(MAX_QUEUED), "PATHCHASE_RETRY_AFTER_S": "1"}
    srv = Server(tmp, "--workers", "1", "--data-dir", str(tmp / "data"), env=env)
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture
def pc(server: Server) -> Iterator[PathchaseClient]:
    with PathchaseClient(base_url=server.url, token=TOKEN, timeout=30) as client:
        yield client


def slow(seed: int) -> dict[str, Any]:
    """~250 iterations at 20 ms each (the service's __slow__ fault injection): ~5 s."""
    return dict(copy.deepcopy(LONG), seed=seed)


def test_health_and_scenarios(pc: PathchaseClient) -> None:
    assert pc.health().status == "ok"
    names = [s.name for s in pc.scenarios()]
    assert "paper" in names and all(s.description for s in pc.scenarios())
    paper = pc.scenario("paper")
    assert paper["name"] == "paper" and "room" in paper
    with pytest.raises(NotFoundError, match="nope"):
        pc.scenario("nope")
    assert "pathchase_queue_depth" in pc.metrics()


def test_submit_wait_with_progress_identical_to_planner_core_run(pc: PathchaseClient) -> None:
    job = pc.submit(TINY)
    assert job.status == "queued" and len(job.id) == 32 and job.name == "tiny" and job.seed == 3
    seen: list[ProgressEvent] = []
    result = pc.wait(job.id, on_progress=seen.append, timeout=60)
    n = result["iterations"]
    assert [e.iteration for e in seen] == list(range(1, n + 1))
    for e in seen:  # each event is that iteration of the result
        assert e.target == result["trajectories"]["target"][e.iteration]
        assert e.chaser == result["trajectories"]["chaser"][e.iteration]
        assert e.max_iterations == TINY["max_iterations"]
    rec = pc.get(job.id)
    assert rec.status == "succeeded" and rec.terminal and rec.outcome == result["outcome"] == "captured"
    assert rec.progress.iteration == n and rec.finished_at is not None
    assert pc.result(job) == result
    result.pop("elapsed_s")
    assert result == local_result(TINY)  # bit for bit


def test_submit_takes_the_scenario_model_and_json_text(pc: PathchaseClient) -> None:
    from planner_core.documents import parse_scenario

    doc = dict(TINY, seed=21)
    by_model = pc.submit(parse_scenario(doc))
    by_text = pc.submit(json.dumps(doc))
    results = [pc.wait(j, timeout=60) for j in (by_model, by_text)]  # polling
    for r in results:
        r.pop("elapsed_s")
    assert results[0] == results[1] == local_result(doc)


def test_events_replay_and_resume(pc: PathchaseClient) -> None:
    job = pc.submit(dict(TINY, seed=4))
    live = list(pc.events(job.id))  # connected while it runs
    late = list(pc.events(job.id))  # after the end: the same stream
    n = pc.result(job.id)["iterations"]
    for events in (live, late):
        assert [type(e) for e in events] == [ProgressEvent] * n + [EndEvent]
        assert [e.iteration for e in events[:-1]] == list(range(1, n + 1))  # type: ignore[union-attr]
        end = events[-1]
        assert isinstance(end, EndEvent) and end.status == "succeeded" and end.iterations == n and end.outcome == "captured"
    assert [e.id for e in live[:3]] == ["1", "2", "3"]  # type: ignore[union-attr]
    resumed = list(pc.events(job.id, last_event_id=n - 2))
    assert [getattr(e, "iteration", None) for e in resumed] == [n - 1, n, None]


def test_jobs_pages_newest_first_and_delete(pc: PathchaseClient) -> None:
    ids = [pc.submit(dict(TINY, seed=s)).id for s in (31, 32)]
    newest = [j.id for j in pc.jobs(page_size=1, limit=2)]
    assert newest == ids[::-1]
    every = [j.id for j in pc.jobs(page_size=2)]
    assert every[:2] == ids[::-1] and len(every) == len(set(every)) == pc.jobs_page(limit=1).total
    for i in ids:
        pc.wait(i, timeout=60)
    pc.delete(ids[0])
    with pytest.raises(NotFoundError):
        pc.get(ids[0])
    with pytest.raises(NotFoundError):
        pc.result(ids[0])
    with pytest.raises(NotFoundError):
        pc.delete(ids[0])
    assert ids[0] not in [j.id for j in pc.jobs()]


def test_conflicts_cancel_and_job_cancelled(pc: PathchaseClient) -> None:
    job = pc.submit(slow(41))
    with pytest.raises(ConflictError) as info:
        pc.result(job.id)  # 409 before it has succeeded
    assert info.value.status_code == 409 and "succeeded" in str(info.value)
    with pytest.raises(ConflictError, match="cancel it first"):
        pc.delete(job.id)
    rec = pc.cancel(job.id)
    assert rec.status == "cancelled" and rec.terminal
    assert pc.cancel(job.id).status == "cancelled"  # again: harmless
    with pytest.raises(JobCancelledError) as cancelled:
        pc.wait(job.id, timeout=30)
    assert cancelled.value.job is not None and cancelled.value.job.status == "cancelled"
    with pytest.raises(JobCancelledError):
        pc.wait(job.id, on_progress=lambda e: None, timeout=30)  # the same through SSE
    done = pc.submit(dict(TINY, seed=42))
    pc.wait(done, timeout=60)
    finished = pc.cancel(done.id)  # the server's 409 "already succeeded": the final record
    assert finished.status == "succeeded" and finished.outcome == "captured"
    pc.delete(job.id)


def test_the_spec_example(server: Server) -> None:
    """docs/client.md, as written."""
    from clients import PathchaseClient as Client

    scenario = dict(TINY, seed=8)
    seen: list[Any] = []
    with Client(base_url=server.url, token=TOKEN) as pc:
        job = pc.submit(scenario)
        result = pc.wait(job.id, on_progress=seen.append)
        pc.cancel(job.id)
    assert result["schema"] == "pathchase.result/1" and len(seen) == result["iterations"]


def test_job_failed(pc: PathchaseClient) -> None:
    job = pc.submit(dict(TINY, name="__crash__"))  # its work-horse is killed at every attempt
    with pytest.raises(JobFailedError) as info:
        pc.wait(job.id, on_progress=lambda e: None, timeout=60)
    exc = info.value
    assert exc.job is not None and exc.job.status == "failed" and exc.job.id == job.id
    assert "3 attempt" in str(exc) and exc.job.error and exc.job.error in str(exc)


def test_not_found_from_real_answers(pc: PathchaseClient) -> None:
    unknown = "0123456789abcdef0123456789abcdef"
    for call in (pc.get, pc.result, pc.cancel, pc.delete, lambda i: list(pc.events(i)), pc.wait):
        with pytest.raises(NotFoundError) as info:
            call(unknown)
        assert info.value.status_code == 404 and unknown in str(info.value)
    with pytest.raises(NotFoundError):
        pc.get("not-an-id")


@pytest.mark.parametrize("patch, field", [
    ({"target": {"start": [30, 20], "goal": [52, 30], "step": 1.0}}, "target.start"),
    ({"chaser": {"start": [8, 20], "step": -1}}, "chaser.step"),
    ({"static_obstacles": [{"type": "hexagon"}]}, "static_obstacles[0].type"),
    ({"capture_radius": float("nan")}, "capture_radius"),
])
def test_invalid_scenario_names_the_field(pc: PathchaseClient, patch: dict[str, Any], field: str) -> None:
    with pytest.raises(InvalidScenarioError) as info:
        pc.submit(dict(copy.deepcopy(TINY), **patch))
    exc = info.value
    assert exc.status_code == 422 and exc.field == field and field in [e.field for e in exc.errors]
    assert str(exc).startswith(f"{field}: ")


def test_other_refusals_from_real_answers(server: Server, pc: PathchaseClient) -> None:
    with pytest.raises(InvalidScenarioError) as info:
        pc.submit("{not json")
    assert info.value.field == "document"
    with pytest.raises(InvalidRequestError) as bad_page:
        pc.jobs_page(limit=0)
    assert bad_page.value.field == "limit" and not isinstance(bad_page.value, InvalidScenarioError)
    big = dict(TINY, name="x" * 100, static_obstacles=[{"type": "circle", "center": [5, 35], "radius": 0.01}] * 3000)
    with pytest.raises(PayloadTooLargeError) as too_big:
        pc.submit(big)
    assert too_big.value.status_code == 413 and "larger than 65536" in str(too_big.value)
    for token in ("wrong", None):
        with PathchaseClient(base_url=server.url, token=token) as bad:
            with pytest.raises(UnauthorizedError) as unauthorised:
                bad.submit(TINY)
            assert unauthorised.value.status_code == 401 and "bearer token" in str(unauthorised.value)
            with pytest.raises(UnauthorizedError):
                bad.get("0123456789abcdef0123456789abcdef")
            assert bad.health().status == "ok"  # /healthz needs no token
    with PathchaseClient(base_url=f"http://127.0.0.1:{free_port()}", max_retries=1) as nobody:
        with pytest.raises(ServiceUnavailableError) as unreachable:
            nobody.health()
    assert unreachable.value.status_code is None and "cannot reach" in str(unreachable.value)


def test_queue_full_is_rate_limited_and_retried(server: Server, monkeypatch: pytest.MonkeyPatch) -> None:
    import clients.client as client_mod

    submitted: list[str] = []

    def cancel_all() -> None:
        with PathchaseClient(base_url=server.url, token=TOKEN) as other:
            for job_id in submitted:
                other.cancel(job_id)

    with PathchaseClient(base_url=server.url, token=TOKEN, max_retries=0) as pc:
        try:
            # the worker's one job never ends on its own, and it runs before the others are
            # queued: the queue stays full until the test makes room, however slow the machine
            submitted.append(pc.submit(dict(UNTIL_CANCELLED, seed=100)).id)
            wait_until(lambda: pc.get(submitted[0]).status == "running", 120, "the first job to run")
            with pytest.raises(RateLimitedError) as info:
                for seed in range(101, 101 + MAX_QUEUED + 1):  # MAX_QUEUED wait, then 429
                    submitted.append(pc.submit(dict(UNTIL_CANCELLED, seed=seed)).id)
            assert info.value.status_code == 429 and info.value.retry_after == 1 and "queue full" in str(info.value)
            assert len(submitted) == 1 + MAX_QUEUED
        except BaseException:
            cancel_all()
            raise
    # The default client waits the 429's Retry-After (1 s) and sends again. The room is made
    # while it waits (the jobs cancelled from inside its sleep), so the first try is refused and
    # the second goes through whatever the machine's speed.
    waits: list[float] = []
    real_sleep = client_mod._sleep

    def room_while_waiting(seconds: float) -> None:
        waits.append(seconds)
        if len(waits) == 1:
            cancel_all()
        real_sleep(seconds)

    monkeypatch.setattr(client_mod, "_sleep", room_while_waiting)
    try:
        with PathchaseClient(base_url=server.url, token=TOKEN) as pc:
            job = pc.submit(dict(TINY, seed=5))
    finally:
        monkeypatch.undo()
        if not waits:
            cancel_all()
    assert waits == [1.0]  # refused once, then waited the Retry-After, then accepted
    with PathchaseClient(base_url=server.url, token=TOKEN) as pc:
        assert pc.wait(job.id, timeout=60)["outcome"] == "captured"
        assert {pc.get(i).status for i in submitted} == {"cancelled"}


def test_async_client_against_the_server(server: Server) -> None:
    async def main() -> None:
        async with AsyncPathchaseClient(base_url=server.url, token=TOKEN) as pc:
            assert (await pc.health()).status == "ok"
            job = await pc.submit(dict(TINY, seed=6))
            iterations: list[int] = []

            async def on_progress(event: ProgressEvent) -> None:
                iterations.append(event.iteration)

            result = await pc.wait(job.id, on_progress=on_progress, timeout=60)
            assert iterations == list(range(1, result["iterations"] + 1))
            assert (await pc.get(job.id)).status == "succeeded"
            assert await pc.result(job.id) == result
            kinds = [type(e).__name__ async for e in pc.events(job.id)]
            assert kinds[-1] == "EndEvent" and len(kinds) == result["iterations"] + 1
            assert job.id in [j.id async for j in pc.jobs(page_size=2)]
            assert "paper" in [s.name for s in await pc.scenarios()]
            assert (await pc.scenario("paper"))["name"] == "paper"
            assert (await pc.cancel(job.id)).status == "succeeded"  # already finished: its record
            await pc.delete(job.id)
            with pytest.raises(NotFoundError):
                await pc.get(job.id)
            with pytest.raises(InvalidScenarioError):
                await pc.submit(dict(TINY, max_iterations=0))
            result.pop("elapsed_s")
            assert result == local_result(dict(TINY, seed=6))
        async with AsyncPathchaseClient(base_url=server.url) as anonymous:
            with pytest.raises(UnauthorizedError):
                await anonymous.jobs_page()

    asyncio.run(main())


def test_every_error_is_a_pathchase_client_error() -> None:
    for cls in (ConflictError, InvalidScenarioError, JobCancelledError, JobFailedError, NotFoundError,
                PayloadTooLargeError, RateLimitedError, ServiceUnavailableError, UnauthorizedError):
        assert issubclass(cls, PathchaseClientError)
