"""``/v1/scenarios``: the built-in scenarios."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from service.errors import ApiError
from service.models import ErrorBody, ScenarioInfo, shown

router = APIRouter(tags=["scenarios"])


def _list() -> list[dict[str, str]]:
    from planner_core import scenarios

    return [{"name": n, "description": scenarios.describe(n)} for n in scenarios.names()]


def _get(name: str) -> dict[str, Any] | None:
    from planner_core import scenarios

    return scenarios.get(name) if name in scenarios.names() else None


@router.get("/scenarios", response_model=list[ScenarioInfo], summary="The built-in scenarios")
async def list_scenarios() -> Any:
    return await run_in_threadpool(_list)


@router.get("/scenarios/{name}", responses={404: {"model": ErrorBody},
            200: {"description": "A scenario document", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Scenario"}}}}},
            summary="One built-in scenario document")
async def get_scenario(name: str) -> Any:
    doc = await run_in_threadpool(_get, name)
    if doc is None:
        raise ApiError(404, f"no built-in scenario {shown(name)}")
    return doc
