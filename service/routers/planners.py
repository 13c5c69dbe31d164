"""``/v1/planners``: every planner found (built-in and plugins, docs/plugins.md), with its settings."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from service.models import PlannerCatalogue

router = APIRouter(tags=["planners"])


def _catalogue() -> dict[str, Any]:
    from planner_core.planners.registry import catalogue

    return catalogue()


@router.get("/planners", response_model=PlannerCatalogue, summary="Every planner, its settings and why one cannot run")
async def list_planners() -> Any:
    """The same document as ``pathchase planners --json``: the service's workers run in the same
    environment, so a plugin installed there is listed here."""
    return await run_in_threadpool(_catalogue)
