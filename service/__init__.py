"""pathchase's REST service (docs/rest-api.md) and its job queue (RQ on Redis).

``create_app(settings=None)`` builds the FastAPI app (:mod:`service.app`); ``pathchase serve``
runs it with an embedded Redis and workers (:mod:`service.embedded`), ``pathchase worker`` runs
a worker only (:mod:`service.worker`). Importing ``service`` does no work: submodules load on use.
"""

from __future__ import annotations

from typing import Any

__all__ = ["create_app"]


def __getattr__(name: str) -> Any:
    if name == "create_app":
        from service.app import create_app

        return create_app
    raise AttributeError(name)
