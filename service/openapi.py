"""The OpenAPI document: the request body of ``POST /v1/jobs`` is ``planner_core``'s
``Scenario`` model (one source of truth), and results are its ``Result`` model. The body is
validated by ``parse_scenario`` in the thread pool (not by FastAPI in the event loop), so the
schemas are added to the components here."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi


def install_openapi(app: FastAPI) -> None:
    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        from planner_core.documents import Result, Scenario
        from service.sweeps.spec import SweepSpec

        schema = get_openapi(title=app.title, version=app.version, summary=app.summary, routes=app.routes)
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for model, mode in ((Scenario, "validation"), (Result, "serialization"), (SweepSpec, "validation")):
            doc = model.model_json_schema(ref_template="#/components/schemas/{model}", mode=mode)
            for name, sub in doc.pop("$defs", {}).items():
                components.setdefault(name, sub)
            components[model.__name__] = doc
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
