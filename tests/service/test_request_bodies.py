"""Request bodies that are JSON but not the object the endpoint takes (docs/service-limits.md):
a 422 naming ``document``, and nothing stored."""

from __future__ import annotations

import json

from fastapi.testclient import TestClient
from svc_helpers import TINY

from service import create_app
from service.settings import Settings

JSON = {"content-type": "application/json"}


def test_a_scenario_sent_as_a_json_string_is_not_a_scenario(redis_url) -> None:
    # the JSON text of a scenario, encoded once more: a string, not the object POST /v1/jobs takes
    with TestClient(create_app(Settings(queue_url=redis_url))) as c:
        for body in (json.dumps(json.dumps(TINY)), json.dumps("paper"), '"x"'):
            r = c.post("/v1/jobs", content=body, headers=JSON)
            assert r.status_code == 422, (body[:40], r.text)
            assert r.json() == {"detail": [{"field": "document", "message": "a scenario must be a JSON object, got a string"}]}
        # the other JSON values are named by their JSON names too
        for body, name in (("null", "null"), ("[]", "an array"), ("true", "a boolean"), ("1.5", "a number")):
            for path, what in (("/v1/jobs", "scenario"), ("/v1/sweeps", "sweep")):
                r = c.post(path, content=body, headers=JSON)
                assert r.status_code == 422 and r.json()["detail"] == [
                    {"field": "document", "message": f"a {what} must be a JSON object, got {name}"}], (path, body, r.text)
        assert c.get("/v1/jobs").json()["total"] == 0
        assert c.post("/v1/jobs", content=json.dumps(TINY), headers=JSON).status_code == 202
