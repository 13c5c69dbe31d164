"""A sweep's event stream while Redis is away (restarting): it stays open and ends with its
``end`` event once Redis is back, as a job's stream does (docs/rest-api.md)."""

from __future__ import annotations

import asyncio
import json
from datetime import UTC, datetime
from types import SimpleNamespace
from typing import Any

import pytest
import redis

from service.routers import sweeps as router
from service.sweeps.models import SweepProgress, SweepRecord

SID = "ab" * 16


def _record(status: str, done: int) -> SweepRecord:
    return SweepRecord(id=SID, status=status, runs=3, batches=1, progress=SweepProgress(done=done, total=3),
                       created_at=datetime(2026, 1, 1, tzinfo=UTC))


class _Request:
    async def is_disconnected(self) -> bool:
        return False


def _events(text: str) -> list[tuple[str, dict[str, Any]]]:
    out = []
    for block in text.split("\n\n"):
        lines = block.strip().splitlines()
        kind = next((ln[7:] for ln in lines if ln.startswith("event: ")), None)
        data = next((ln[6:] for ln in lines if ln.startswith("data: ")), None)
        if kind is not None and data is not None:
            out.append((kind, json.loads(data)))
    return out


@pytest.mark.parametrize("error", [redis.ConnectionError("Connection refused"), redis.TimeoutError("Timeout reading")])
def test_sweep_stream_survives_redis_going_away(monkeypatch: pytest.MonkeyPatch, error: Exception) -> None:
    # what Redis answers, read after read: running, away three times, then finished
    answers: list[Any] = [_record("running", 1), error, error, error, _record("succeeded", 3)]

    async def get_async(aconn: Any, sid: str) -> SweepRecord | None:
        answer = answers.pop(0) if len(answers) > 1 else answers[0]
        if isinstance(answer, Exception):
            raise answer
        return answer

    monkeypatch.setattr(router.sq, "get_async", get_async)
    svc = SimpleNamespace(aredis=None, settings=SimpleNamespace(sse_poll_s=0.01))

    async def collect() -> str:
        chunks = [c async for c in router._stream(_Request(), svc, SID)]  # type: ignore[arg-type]
        return b"".join(chunks).decode()

    events = _events(asyncio.run(asyncio.wait_for(collect(), timeout=60)))
    assert [kind for kind, _ in events] == ["progress", "progress", "end"]
    assert events[0][1]["done"] == 1 and events[1][1]["done"] == 3
    assert events[-1][1]["status"] == "succeeded" and events[-1][1]["done"] == 3
