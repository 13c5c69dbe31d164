"""uvicorn's settings for the API: :func:`uvicorn_config`, with a header-read timeout.

uvicorn closes an idle keep-alive connection (``timeout_keep_alive``) but has no limit on how
long a client may take to send a request's headers: a client that sends them a byte at a time,
or connects and sends nothing, holds its connection for ever. :class:`HeaderTimeoutProtocol`
(uvicorn's httptools protocol) closes a connection whose request headers are not complete
``header_timeout_s`` after the connection opened or the request's first byte arrived.
"""

from __future__ import annotations

import asyncio
from typing import Any

import uvicorn
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from service.settings import Settings


class HeaderTimeoutProtocol(HttpToolsProtocol):
    """httptools' protocol with a deadline on each request's headers (see the module doc)."""

    header_timeout_s: float = 10.0
    _header_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._arm()

    def on_headers_complete(self) -> None:
        self._disarm()
        super().on_headers_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def _arm(self) -> None:
        if self._header_timer is None:
            self._header_timer = self.loop.call_later(self.header_timeout_s, self._too_slow)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _too_slow(self) -> None:
        self._header_timer = None
        if not self.transport.is_closing():
            self.transport.close()


def uvicorn_config(app: Any, host: str, port: int, settings: Settings, **kwargs: Any) -> uvicorn.Config:
    """The API's uvicorn configuration: httptools with the header-read timeout of ``settings``."""
    protocol = type("HeaderTimeoutProtocol", (HeaderTimeoutProtocol,), {"header_timeout_s": settings.header_timeout_s})
    return uvicorn.Config(app, host=host, port=port, http=protocol, **kwargs)
