"""A sweep batch whose worker loses Redis mid-run (docs/sweeps.md, docs/operations.md): the
attempt ends with the Redis error, so RQ runs the batch again once Redis is back. The run is
not recorded as a failed run: Redis going away is no fault of the chase."""

from __future__ import annotations

import json
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient
from svc_helpers import TINY

from service import create_app
from service.settings import Settings
from service.sweeps import store as sq
from service.sweeps import tasks
from service.sweeps.tasks import _run_batch


class _LosesRedis:
    """A connection that works until the batch's ``calls``-th look at the cancel flag, and
    from then on answers that look as a Redis that went away does (its retries spent)."""

    def __init__(self, conn: redis.Redis, sweep_id: str, calls: int) -> None:
        self._conn, self._key, self._left = conn, sq.k_cancel(sweep_id), calls

    def exists(self, *keys: Any) -> int:
        if any(k in (self._key, self._key.encode()) for k in keys):
            self._left -= 1
            if self._left < 0:
                raise redis.ConnectionError("Error 111 connecting to 127.0.0.1:6379. Connection refused.")
        return int(self._conn.exists(*keys))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._conn, name)


def test_a_batch_that_loses_redis_mid_run_is_retried_not_failed(redis_url, monkeypatch) -> None:
    # every look goes to Redis: a run shorter than the poll interval would otherwise not look
    # again, and the loss would go unseen (a fast machine finishes this chase in under 50 ms)
    monkeypatch.setattr(tasks, "CANCEL_POLL_S", 0.0)
    settings = Settings(queue_url=redis_url)
    doc = json.loads(json.dumps(TINY))
    with TestClient(create_app(settings)) as c:  # no worker: the batch is run here
        sweep = c.post("/v1/sweeps", json={"scenarios": [doc], "seeds": [1]}).json()
    sid = sweep["id"]
    conn = redis.Redis.from_url(redis_url)
    # the first look (before the run) works; the next ones, during the run, find Redis gone
    with pytest.raises(redis.ConnectionError):
        _run_batch(_LosesRedis(conn, sid, calls=1), settings, sid, 0)
    assert conn.hlen(sq.k_rows(sid)) == 0 and conn.hlen(sq.k_failed(sid)) == 0  # nothing recorded for the run
    # the retried attempt, with Redis back, runs it
    _run_batch(conn, settings, sid, 0)
    (raw,) = conn.hvals(sq.k_rows(sid))
    row = json.loads(raw)
    assert row["error"] is None and row["outcome"] in ("captured", "timeout") and row["iterations"] is not None
