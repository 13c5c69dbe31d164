"""What the routers share, as FastAPI dependencies ("Bigger Applications"): the per-app
resources (:class:`Services`, opened by :mod:`service.app`'s lifespan) and the settings.

Routers import this module, never :mod:`service.app`: the app includes the routers, so an
import the other way round would be a circle.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Depends, Request

from service.settings import Settings, get_settings

if TYPE_CHECKING:  # only for the annotations: importing redis and rq here would load them early
    import redis as redis_lib  # the field `redis` below would shadow the module name
    from rq import Queue

    from service.events import EventHub
    from service.probe import Probe


@dataclass
class Services:
    """Per-app resources, opened by the lifespan (``app.state.services``)."""

    settings: Settings
    aredis: Any = None  # redis.asyncio.Redis: the request path (bounded, blocking pool)
    redis: redis_lib.Redis | None = None  # blocking client of the RQ calls (thread pool)
    queue: Queue | None = None
    hub: EventHub | None = None  # one poller for every SSE stream of this process
    probe: Probe | None = None  # /readyz: Redis reachable, on a connection of its own
    stop: threading.Event = field(default_factory=threading.Event)
    threads: list[threading.Thread] = field(default_factory=list)

    # The accessors below are for the routes: the lifespan has opened everything before the
    # first request, so a None here is a bug, not a state to handle.
    @property
    def rq_conn(self) -> redis_lib.Redis:
        assert self.redis is not None
        return self.redis

    @property
    def rq_queue(self) -> Queue:
        assert self.queue is not None
        return self.queue


async def get_services(request: Request) -> Services:
    """The app's :class:`Services` (async: no thread-pool hop per request)."""
    services: Services = request.app.state.services
    return services


ServicesDep = Annotated[Services, Depends(get_services)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
