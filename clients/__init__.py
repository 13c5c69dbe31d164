"""pathchase clients: the ``pathchase`` command line (``clients.cli``), the Python client of the
REST service (``PathchaseClient``, ``AsyncPathchaseClient`` and their errors, from
``clients.client`` / ``clients.errors``) and pictures (``clients.plot``).

Kept light on purpose: importing ``clients`` must not import numpy, shapely or planner_core, so
that a machine that only talks to a server needs none of the numerics.
"""

from typing import Any as _Any


# Lazy exports of the REST client (httpx and pydantic are imported on first use).
_CLIENT_EXPORTS = {"PathchaseClient": "clients.client", "AsyncPathchaseClient": "clients.client"}
_ERROR_EXPORTS = (
    "PathchaseClientError", "UnauthorizedError", "NotFoundError", "ConflictError", "PayloadTooLargeError",
    "InvalidRequestError", "InvalidScenarioError", "RateLimitedError", "ServiceUnavailableError", "ServerError",
    "ProtocolError", "JobError", "JobFailedError", "JobCancelledError", "WaitTimeoutError",
)
_CLIENT_EXPORTS.update(dict.fromkeys(_ERROR_EXPORTS, "clients.errors"))
#: ``from clients import *``: the client and its errors (loaded then, through ``__getattr__``);
#: ``plot`` is left out, since it loads matplotlib
__all__ = list(_CLIENT_EXPORTS)


def __getattr__(name: str) -> _Any:
    # Lazy: `clients.plot` imports the drawing module (and matplotlib) only when first used.
    if name == "plot":
        from clients.render import plot

        return plot
    if name in _CLIENT_EXPORTS:
        import importlib

        return getattr(importlib.import_module(_CLIENT_EXPORTS[name]), name)
    raise AttributeError(f"module 'clients' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), "plot", *_CLIENT_EXPORTS])
