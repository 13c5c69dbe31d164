"""The sweep of the interface's own example (docs/sweeps.md, a "w1 study"): accepted, and each
run's weights obey equation (5), w1 + w2 = 1, with the gridded weight as given."""

from __future__ import annotations

import json
from typing import Any

from fastapi.testclient import TestClient
from svc_helpers import TINY

from planner_core import parse_scenario
from service import create_app
from service.settings import Settings
from service.sweeps import prepare

EXAMPLE: dict[str, Any] = {
    "name": "w1 study",
    "scenarios": ["paper", TINY, {"generate": "trap", "count": 20, "seed": 1}],
    "seeds": {"start": 0, "count": 10},
    "planners": ["pso-ba", "predictive"],
    "knowledge": ["sensors", "map"],
    "grid": {"planner.w1": [0.3, 0.5, 0.7]},
    "variants": [{"planner": {"w1": 0.3, "w2": 0.7}}],
}


def test_the_interface_example_sweep_is_accepted(redis_url) -> None:
    with TestClient(create_app(Settings(queue_url=redis_url))) as c:  # no worker: nothing runs
        r = c.post("/v1/sweeps", json=EXAMPLE)
        assert r.status_code == 202, r.text
        # 22 scenarios (paper, the document, 20 generated) × 10 seeds × 2 planners × 2 knowledge × 3 × 1
        assert r.json()["runs"] == 22 * 10 * 2 * 2 * 3
        assert c.post(f"/v1/sweeps/{r.json()['id']}/cancel").json()["status"] == "cancelled"


def test_a_grid_on_one_weight_sets_the_other_to_the_rest() -> None:
    for spec in (EXAMPLE, {"scenarios": [TINY], "grid": {"planner.w1": [0.3, 0.5, 0.7]}},
                 {"scenarios": [TINY], "grid": {"target_planner.w2": [0.0, 0.25, 1]}}):
        plan = prepare(json.loads(json.dumps(spec)))
        key = next(iter(spec["grid"]))
        obj, weight = key.split(".")
        other = {"w1": "w2", "w2": "w1"}[weight]
        seen = set()
        for index in range(plan.total):
            doc = plan.document(index)
            settings = doc[obj]
            value = plan.group(index)[key]
            assert settings[weight] == value and abs(settings[weight] + settings[other] - 1.0) < 1e-12
            sc = parse_scenario(doc)  # what a worker runs: valid, with the same weights
            assert getattr(sc, obj).model_dump()[other] == settings[other]
            seen.add(value)
        assert seen == set(spec["grid"][key])
