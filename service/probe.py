"""``/readyz``'s question, "is Redis reachable?", answered without asking the request pool.

The probe has a connection of its own (a pool of one), so a busy request pool never makes the
service look unready, and it sends one PING at a time: concurrent probes share the PING in
flight and an answer is reused for ``ttl_s``, so a storm of probes costs Redis nothing.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any


class Probe:
    def __init__(self, conn: Any, *, ttl_s: float = 0.5, timeout_s: float = 2.0) -> None:
        self.conn = conn  # redis.asyncio.Redis on a pool of its own
        self.ttl_s, self.timeout_s = ttl_s, timeout_s
        self._last: tuple[bool, str | None] = (False, "not checked yet")
        self._at = -1e9
        self._inflight: asyncio.Future[tuple[bool, str | None]] | None = None

    async def _ping(self) -> tuple[bool, str | None]:
        try:
            ok = bool(await asyncio.wait_for(self.conn.ping(), timeout=self.timeout_s))
            answer: tuple[bool, str | None] = (ok, None if ok else "no PONG")
        except Exception as exc:  # any failure to reach Redis means not ready
            answer = (False, type(exc).__name__)
        self._last, self._at = answer, time.monotonic()
        return answer

    async def check(self) -> tuple[bool, str | None]:
        """``(reachable, why not)``."""
        if time.monotonic() - self._at < self.ttl_s:
            return self._last
        if self._inflight is None or self._inflight.done():
            self._inflight = asyncio.ensure_future(self._ping())
        # shield: a probe whose client went away must not cancel the PING the others wait for
        return await asyncio.shield(self._inflight)
