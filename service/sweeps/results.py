"""The API side of ``GET /v1/sweeps/{id}/runs/{index}/result``: a run's full result document,
computed by a worker (:func:`service.sweeps.tasks.compute_result`), never on the API's threads.

A sweep keeps only its runs' rows; a full result is the run computed again (the chase is
deterministic: the same document as running its scenario alone). The first request for it
queues a computation like any job (counted against ``PATHCHASE_MAX_QUEUED``, 429 when the queue
is full); every request then waits for it without holding a thread (an asyncio poll of Redis),
and the result is kept for the retention time, so later requests are answered at once.

While requests wait they keep a key alive (``sweep:{id}:want:{i}``, :data:`WANT_TTL_S`): when
every client has gone, it expires and the worker abandons the computation. A request that has
waited :data:`WAIT_S` is answered 503 with ``Retry-After`` (the computation goes on; the retried
request finds it, or its result).
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

from starlette.concurrency import run_in_threadpool

from service.settings import Settings
from service.sweeps import store as sq

#: How long one request waits for a result before it is answered 503 (a client's timeout is
#: longer: clients.PathchaseClient waits 30 s).
WAIT_S = 20.0
#: The waiters' key lives this long after the last refresh: longer than a client's Retry-After
#: wait between two tries, so a retried request keeps the computation going.
WANT_TTL_S = 10
POLL_S = 0.25
_UNDER_WAY = (b"queued", b"started", b"scheduled", b"deferred")
_FAILED = (b"failed", b"canceled", b"stopped")
REFRESH_S = 2.0


class ResultPending(Exception):
    """Not computed within :data:`WAIT_S` (503, retry)."""


class ResultFailed(Exception):
    """The computation failed (503 with the reason: a retry computes it again)."""


class ClientGone(Exception):
    """The client disconnected while waiting."""


def _enqueue(conn: Any, queue: Any, settings: Settings, sid: str, index: int) -> None:
    """Queue the computation (within the queue limit: ``QueueFull``)."""
    from rq import Retry

    from service.queue import _conditional

    retries = settings.max_attempts - 1

    def build(pipe: Any) -> None:
        pipe.sadd(sq.k_results(sid), str(index))
        queue.enqueue_call(
            sq.RESULT_TASK, args=(sid, index, settings.retention_s), job_id=sq.result_job_id(sid, index), timeout=sq.batch_timeout(settings, 1),
            result_ttl=0, failure_ttl=max(60, min(settings.retention_s or 3600, 3600)),
            retry=Retry(max=retries) if retries > 0 else None, description=f"pathchase sweep {sid} result of run {index}",
            pipeline=pipe,
        )

    _conditional(conn, queue, settings.max_queued, build)


async def wait_result(svc: Any, request: Any, sid: str, index: int) -> bytes:
    """The run's result document (JSON text): cached, or computed by a worker. Raises
    ``QueueFull``, :class:`ResultPending`, :class:`ResultFailed` or :class:`ClientGone`."""
    aredis = svc.aredis
    want, job_key = sq.k_want(sid, index), f"rq:job:{sq.result_job_id(sid, index)}"
    started = time.monotonic()
    refreshed = 0.0
    enqueued = rounds = 0
    while True:
        async with aredis.pipeline(transaction=False) as pipe:
            pipe.get(sq.k_result(sid, index))
            pipe.get(sq.k_result_error(sid, index))
            raw, error = await pipe.execute()
        if raw is not None:
            return bytes(raw)
        if error is not None:
            raise ResultFailed(error.decode())
        now = time.monotonic()
        if now - refreshed >= REFRESH_S:
            if refreshed:
                rounds += 1
            refreshed = now
            # a computation queued by an earlier waiter that gave up sees this key and goes on
            first = await aredis.set(want, b"1", ex=WANT_TTL_S, nx=True)
            if not first:
                await aredis.expire(want, WANT_TTL_S)
            status = await aredis.hget(job_key, "status")
            # one waiter queues it: the first (concurrent ones see its key), or any waiter when
            # the computation it waited for failed or is gone without a result
            lost = status in _FAILED or (status is None and rounds > 0)
            if (first or lost) and status not in _UNDER_WAY and enqueued < 3:
                try:
                    await run_in_threadpool(_enqueue, svc.rq_conn, svc.rq_queue, svc.settings, sid, index)
                except Exception:
                    if first:
                        await aredis.delete(want)
                    raise
                enqueued += 1
        if time.monotonic() - started > WAIT_S:
            raise ResultPending
        if await request.is_disconnected():
            raise ClientGone
        await asyncio.sleep(POLL_S)
