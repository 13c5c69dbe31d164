"""Server-Sent Events of ``GET /v1/jobs/{id}/events``: the stream and the poller it shares.

Each stream used to poll Redis on its own (two commands every ``sse_poll_s``): 150 streams were
3000 round trips a second and took the request pool from the API. Now one :class:`EventHub`
per process polls, in one pipeline per tick, the record and the number of stored events of
every job that has a stream open, and wakes a job's streams only when either changed. A
stream reads its new events itself (a short ``LRANGE`` on the request pool, no connection held
while it waits). A Redis error in a tick is logged and retried; streams stay open (keep-alive
comments) until Redis is back.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass, field
from typing import Any

from service import store
from service.models import TERMINAL

log = logging.getLogger("pathchase.api")

KEEP_ALIVE_S = 15.0
BATCH = 1000  # events sent per LRANGE


@dataclass
class JobState:
    """What the last tick saw of one job: its status (``None``: no such job) and its events."""

    status: str | None
    events: int

    @property
    def over(self) -> bool:
        return self.status is None or self.status in TERMINAL


@dataclass
class _Watch:
    streams: int = 0
    state: JobState | None = None
    changed: asyncio.Event = field(default_factory=asyncio.Event)


class EventHub:
    def __init__(self, conn: Any, poll_s: float) -> None:
        self.conn = conn  # redis.asyncio.Redis
        self.poll_s = poll_s
        self._watches: dict[str, _Watch] = {}
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name="pathchase-sse-hub")

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task

    @contextlib.contextmanager
    def watch(self, job_id: str) -> Iterator[_Watch]:
        w = self._watches.setdefault(job_id, _Watch())
        w.streams += 1
        try:
            yield w
        finally:
            w.streams -= 1
            if w.streams == 0:
                self._watches.pop(job_id, None)

    async def _tick(self) -> None:
        ids = list(self._watches)
        if not ids:
            return
        async with self.conn.pipeline(transaction=False) as pipe:
            for job_id in ids:
                # the record first: events are written in the same transaction as a terminal
                # state, so a terminal record read first means every event is counted after it
                pipe.get(store.k_job(job_id))
                pipe.llen(store.k_events(job_id))
            answers = await pipe.execute()
        for n, job_id in enumerate(ids):
            raw, count = answers[2 * n], int(answers[2 * n + 1])
            status = None if raw is None else json.loads(raw)["status"]
            state = JobState(status, count)
            w = self._watches.get(job_id)
            if w is not None and w.state != state:
                w.state = state
                w.changed.set()

    async def _run(self) -> None:
        failures = 0
        while True:
            try:
                await self._tick()
                failures = 0
                await asyncio.sleep(self.poll_s)
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # Redis away: the streams wait (keep-alives), we retry
                failures += 1
                if failures == 1 or failures % 50 == 0:
                    log.warning("SSE poll failed (%s: %s); retrying", type(exc).__name__, exc)
                await asyncio.sleep(min(2.0, self.poll_s * 2 ** min(failures, 5)))


def _progress(first: int, batch: list[bytes]) -> bytes:
    return b"".join(b"id: %d\nevent: progress\ndata: %s\n\n" % (first + n + 1, raw) for n, raw in enumerate(batch))


async def stream(hub: EventHub, conn: Any, job_id: str, start: int) -> AsyncIterator[bytes]:
    """The event stream of one job from iteration ``start + 1``: every stored event, then those
    to come, then one ``end`` event. The client going away cancels it (Starlette)."""
    sent = start
    with hub.watch(job_id) as w:
        while True:
            state = w.state
            if state is not None and state.events > sent:
                try:
                    batch = await store.events_async(conn, job_id, sent, BATCH)
                except Exception as exc:  # Redis away: wait for the hub to see it back
                    log.debug("SSE read failed: %s", exc)
                    batch = []
                    await asyncio.sleep(hub.poll_s)
                if batch:
                    yield _progress(sent, batch)
                    sent += len(batch)
                continue
            if state is not None and state.over:
                end = {"status": state.status or "deleted", "iterations": state.events, "outcome": None, "error": None}
                if state.status is not None:
                    with contextlib.suppress(Exception):  # the details; the status is known already
                        rec = await store.get_async(conn, job_id)
                        if rec is not None:
                            end["outcome"], end["error"] = rec.outcome, rec.error
                yield b"event: end\ndata: %s\n\n" % json.dumps(end).encode()
                return
            w.changed.clear()
            try:
                await asyncio.wait_for(w.changed.wait(), timeout=KEEP_ALIVE_S)
            except TimeoutError:
                yield b": keep-alive\n\n"
