"""Sweeps (docs/sweeps.md) on a real redis-server: the app in-process (TestClient) and a burst
``pathchase worker`` that drains the queue; every property is checked against an independent
computation (``planner_core.run`` of the expanded scenario, our own count of lines and indices)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import subprocess
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service import create_app
from service.settings import Settings
from svc_helpers import PATHCHASE, TINY, worker

# The acceptance sweep: 2 planners × 4 scenarios (one built-in, three generated) × 4 seeds.
ACCEPTANCE: dict[str, Any] = {
    "name": "acceptance",
    "scenarios": ["corridor", {"generate": "open", "count": 3, "seed": 5}],
    "seeds": {"start": 10, "count": 4},
    "planners": ["pso-ba", "apf"],
    "grid": {"max_iterations": [120]},
}


def client(redis_url: str, **kw: Any) -> TestClient:
    return TestClient(create_app(Settings(queue_url=redis_url, **kw)))


def drain(redis_url: str, env: dict[str, str] | None = None) -> None:
    """Run a worker until the queue is empty."""
    subprocess.run([PATHCHASE, "worker", "--queue", redis_url, "--burst"], check=True, timeout=600,
                   env=dict(os.environ, **(env or {})), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def expected_document(spec: dict[str, Any], scenario: dict[str, Any], seed: int, planner: str) -> dict[str, Any]:
    """The run's scenario, built here by hand (not by service.sweeps)."""
    doc = json.loads(json.dumps(scenario))
    doc["max_iterations"] = spec["grid"]["max_iterations"][0]
    doc["planner"] = {**(doc.get("planner") or {}), "algorithm": planner}
    doc["seed"] = seed
    return doc


def local(doc: dict[str, Any]) -> dict[str, Any]:
    from planner_core import run

    out = json.loads(json.dumps(run(doc).model_dump(mode="json")))
    out.pop("elapsed_s")
    return out


def test_acceptance_sweep_rows_runs_csv_and_results(redis_url) -> None:
    from planner_core import scenarios
    from planner_core.suites.generators import generate

    with client(redis_url) as c:
        r = c.post("/v1/sweeps", json=ACCEPTANCE)
        assert r.status_code == 202, r.text
        sweep = r.json()
        assert sweep["status"] == "queued" and sweep["runs"] == 32 and r.headers["location"] == f"/v1/sweeps/{sweep['id']}"
        assert c.get(f"/v1/sweeps/{sweep['id']}/runs").json() == []  # nothing run yet
        drain(redis_url)
        rec = c.get(f"/v1/sweeps/{sweep['id']}").json()
        assert rec["status"] == "succeeded" and rec["progress"] == {"done": 32, "failed": 0, "total": 32}
        assert rec["started_at"] and rec["finished_at"]

        runs = c.get(f"/v1/sweeps/{sweep['id']}/runs").json()
        assert [r["index"] for r in runs] == list(range(32))
        bases = [scenarios.get("corridor")] + generate("open", 3, 5)
        order = [(b, s, p) for b in range(4) for s in range(10, 14) for p in ("pso-ba", "apf")]
        for row, (b, s, p) in zip(runs, order):
            assert (row["scenario"], row["seed"], row["group"]["planner"]) == (bases[b]["name"], s, p)
        for key in ("index", "scenario", "seed", "group", "outcome", "capture_iteration", "lower_bound", "capture_ratio",
                    "path_length", "collisions", "elapsed_s"):
            assert all(key in r for r in runs), key

        # three runs' full results: identical to running the scenario alone (pathchase run)
        results = contextlib.ExitStack()
        results.enter_context(worker(redis_url))
        for index in (0, 13, 31):
            b, s, p = order[index]
            got = c.get(f"/v1/sweeps/{sweep['id']}/runs/{index}/result").json()
            got.pop("elapsed_s")
            want = local(expected_document(ACCEPTANCE, bases[b], s, p))
            assert got == want
            row = runs[index]
            assert (row["outcome"], row["capture_iteration"]) == (want["outcome"], want["capture_iteration"])
        cli = subprocess.run([PATHCHASE, "run", "-", "--json"], input=json.dumps(expected_document(ACCEPTANCE, bases[1], 10, "apf")),
                             capture_output=True, text=True, timeout=120)
        from_cli = json.loads(cli.stdout)
        from_cli.pop("elapsed_s")
        got = c.get(f"/v1/sweeps/{sweep['id']}/runs/9/result").json()  # scenario 1, seed 10, apf
        got.pop("elapsed_s")
        assert got == from_cli
        results.close()

        # CSV: a header and 32 lines, the same indices
        text = c.get(f"/v1/sweeps/{sweep['id']}/runs", headers={"Accept": "text/csv"})
        assert text.headers["content-type"].startswith("text/csv")
        lines = text.text.strip("\n").split("\n")
        assert len(lines) == 33
        table = list(csv.DictReader(io.StringIO(text.text)))
        assert [int(t["index"]) for t in table] == list(range(32))
        assert {t["group.planner"] for t in table} == {"pso-ba", "apf"}

        # rows: one per scenario set × planner, each over its runs, with intervals
        rows = c.get(f"/v1/sweeps/{sweep['id']}/rows").json()
        groups = [(r["group"]["scenarios"], r["group"]["planner"]) for r in rows]
        assert groups == [("corridor", "pso-ba"), ("corridor", "apf"), ("open×3 (seed 5)", "pso-ba"), ("open×3 (seed 5)", "apf")]
        assert [r["runs"] for r in rows] == [4, 4, 12, 12]
        for row in rows:
            mine = [r for r in runs if r["group"] == row["group"]]
            assert row["planner"] == row["group"]["planner"] and row["knowledge"] == "sensors" and row["aim"] == "target"
            assert row["success_rate"] == sum(r["success"] for r in mine) / len(mine)
            ratios = [r["capture_ratio"] for r in mine if r["capture_ratio"] is not None]
            if ratios:
                assert row["mean_capture_ratio"] == pytest.approx(sum(ratios) / len(ratios))
                lo, hi = row["capture_ratio_ci95"]
                assert min(ratios) <= lo <= row["mean_capture_ratio"] <= hi <= max(ratios)
            else:
                assert row["mean_capture_ratio"] is None and row["capture_ratio_ci95"] is None
        assert c.get(f"/v1/sweeps/{sweep['id']}/rows").json() == rows  # fixed bootstrap seed

        # SSE of a finished sweep: its progress, then end
        events = c.get(f"/v1/sweeps/{sweep['id']}/events").text
        assert '"done": 32' in events and "event: end" in events and '"status": "succeeded"' in events

        listed = c.get("/v1/sweeps").json()
        assert listed["total"] == 1 and listed["sweeps"][0]["id"] == sweep["id"]
        assert c.get(f"/v1/sweeps/{sweep['id']}/runs/32/result").status_code == 404
        assert c.delete(f"/v1/sweeps/{sweep['id']}").status_code == 204
        assert c.get(f"/v1/sweeps/{sweep['id']}").status_code == 404
        assert c.get("/v1/sweeps").json()["total"] == 0


def test_knowledge_axis_and_variants_set_the_documents(redis_url) -> None:
    spec = {"scenarios": [TINY], "knowledge": ["sensors", "map"], "variants": [{}, {"chaser": {"step": 1.2}}]}
    with client(redis_url) as c:
        sweep = c.post("/v1/sweeps", json=spec).json()
        assert sweep["runs"] == 4
        drain(redis_url)
        runs = c.get(f"/v1/sweeps/{sweep['id']}/runs").json()
        assert [(r["knowledge"], r["group"]["knowledge"], r["group"]["variant"]) for r in runs] == [
            ("sensors", "sensors", 0), ("sensors", "sensors", 1), ("map", "map", 0), ("map", "map", 1)]
        with worker(redis_url):
            result = c.get(f"/v1/sweeps/{sweep['id']}/runs/3/result").json()
        assert result["scenario"]["planner"]["knowledge"] == "map" and result["scenario"]["chaser"]["step"] == 1.2
        result.pop("elapsed_s")
        doc = json.loads(json.dumps(TINY))
        doc["chaser"]["step"] = 1.2
        doc["planner"] = {"knowledge": "map"}
        assert result == local(doc)
        rows = c.get(f"/v1/sweeps/{sweep['id']}/rows").json()
        assert [(r["group"]["knowledge"], r["knowledge"], r["runs"]) for r in rows] == [
            ("sensors", "sensors", 1), ("sensors", "sensors", 1), ("map", "map", 1), ("map", "map", 1)]


@pytest.mark.parametrize("spec,field,needle", [
    ({"scenarios": ["paper"], "grid": {"planner.w9": [0.1]}}, 'grid["planner.w9"]', 'not a setting of algorithm "pso-ba"'),
    # a setting only some of the sweep's planners have is refused up front, naming the pair
    ({"scenarios": ["paper"], "planners": ["pso-ba", "visibility"], "grid": {"planner.w1": [0.5]}}, 'grid["planner.w1"]',
     'planner.w1: not a setting of algorithm "visibility"'),
    ({"scenarios": ["paper"], "planners": ["apf", "pso-ba"], "variants": [{"planner": {"apf_gain": 0.3}}]}, "variants[0]",
     'planner.apf_gain: not a setting of algorithm "pso-ba"'),
    ({"scenarios": ["paper"], "grid": {"chaser.step": [1.0, -2.0]}}, 'grid["chaser.step"]', "run 1 (scenario paper, chaser.step=-2.0)"),
    # a grid on one weight sets the other to the rest (w1 + w2 = 1); a grid on both may break (5)
    ({"scenarios": ["paper"], "grid": {"planner.w1": [0.3], "planner.w2": [0.3]}}, 'grid["planner.w2"]', "w1 + w2"),
    ({"scenarios": ["paper", "nowhere"]}, "scenarios[1]", "unknown scenario"),
    ({"scenarios": [{"generate": "labyrinth"}]}, "scenarios[0].generate", "unknown family"),
    ({"scenarios": ["paper"], "planners": ["pso-ba", "dijkstra"]}, "planners[1]", "planner.algorithm"),
    ({"scenarios": ["paper"], "knowledge": ["psychic"]}, "knowledge[0]", "planner.knowledge"),
    ({"scenarios": ["paper"], "variants": [{"capture_radius": 0}]}, "variants[0]", "capture_radius"),
    ({"scenarios": ["paper"], "seeds": [1, -1]}, "seeds[1]", ""),
    ({"scenarios": ["paper"], "seeds": {"start": 0, "count": 10001}}, "seeds.count", ""),
    ({"scenarios": ["paper"], "seeds": {"start": 0, "count": 5001}, "planners": ["pso-ba", "apf"]}, "document", "at most 10000"),
    ({"scenarios": [dict(TINY, room={"xmin": 0, "ymin": 0, "xmax": 10, "ymax": 10})]}, "scenarios[0]", "outside"),
    ({"scenarios": ["paper"], "grid": {"target.start.7": [1]}}, 'grid["target.start.7"]', "not a position"),
    ({"scenarios": ["paper"], "colour": "red"}, "colour", "Extra inputs"),
    ({"scenarios": []}, "scenarios", "at least 1"),
])
def test_invalid_sweeps_get_422_naming_the_field(redis_url, spec, field, needle) -> None:
    with client(redis_url) as c:
        r = c.post("/v1/sweeps", json=spec)
        assert r.status_code == 422, r.text
        (item,) = r.json()["detail"]
        assert item["field"] == field and needle in item["message"], item
        assert c.get("/v1/sweeps").json()["total"] == 0  # nothing stored


def _boxed_in() -> dict[str, Any]:
    """TINY with the chaser in a 0.6-wide box it cannot move in while keeping hard_margin 0.5."""
    doc = json.loads(json.dumps(TINY))
    x, y, h = 8.0, 20.0, 0.3
    doc["static_obstacles"] += [
        {"type": "rectangle", "min": [x - 1, y + h], "max": [x + 1, y + 1]},
        {"type": "rectangle", "min": [x - 1, y - 1], "max": [x + 1, y - h]},
        {"type": "rectangle", "min": [x - 1, y - h], "max": [x - h, y + h]},
        {"type": "rectangle", "min": [x + h, y - h], "max": [x + 1, y + h]},
    ]
    doc["planner"] = {"algorithm": "pure-pursuit", "hard_margin": 0.5}
    return doc


def test_a_chase_that_ended_failed_has_its_result_like_any_other(redis_url) -> None:
    doc = _boxed_in()
    alone = local(doc)
    assert alone["outcome"] == "failed" and "boxed in" in alone["error"]  # the premise
    with client(redis_url) as c:
        sweep = c.post("/v1/sweeps", json={"scenarios": [doc]}).json()
        drain(redis_url)
        (row,) = c.get(f"/v1/sweeps/{sweep['id']}/runs").json()
        assert row["outcome"] == "failed" and row["error"] == alone["error"] and row["iterations"] == 0
        assert c.get(f"/v1/sweeps/{sweep['id']}").json()["progress"] == {"done": 1, "failed": 0, "total": 1}
        with worker(redis_url):
            r = c.get(f"/v1/sweeps/{sweep['id']}/runs/0/result")
        assert r.status_code == 200, r.text
        result = r.json()
        result.pop("elapsed_s")
        assert result == alone


def test_cancel_drops_the_queued_batches(redis_url) -> None:
    spec = {"scenarios": ["paper"], "seeds": {"start": 0, "count": 200}}  # ~200 batches of work: never run here
    with client(redis_url) as c:
        sweep = c.post("/v1/sweeps", json=spec).json()
        assert sweep["batches"] > 1
        assert c.delete(f"/v1/sweeps/{sweep['id']}").status_code == 409  # not finished
        rec = c.post(f"/v1/sweeps/{sweep['id']}/cancel").json()
        assert rec["status"] == "cancelled" and rec["finished_at"]
        import redis as _r

        assert _r.Redis.from_url(redis_url).llen("rq:queue:pathchase") == 0
        drain(redis_url)  # nothing left to run
        rec = c.get(f"/v1/sweeps/{sweep['id']}").json()
        assert rec["status"] == "cancelled" and rec["progress"]["done"] == 0
        assert c.post(f"/v1/sweeps/{sweep['id']}/cancel").json()["status"] == "cancelled"
        assert c.delete(f"/v1/sweeps/{sweep['id']}").status_code == 204
        assert c.get(f"/v1/sweeps/{sweep['id']}/rows").status_code == 404


def test_batches_and_cost_estimate() -> None:
    from service import sweeps as S

    short = S.prepare({"scenarios": ["paper"], "seeds": {"start": 0, "count": 600}, "grid": {"max_iterations": [10]}})
    batches = S.plan_batches(short, workers=2)
    # consecutive, covering every run once
    assert batches[0][0] == 0 and batches[-1][1] == 600 and all(a[1] == b[0] for a, b in zip(batches, batches[1:]))
    assert 8 <= len(batches) <= 60  # many runs per batch, yet enough batches for both workers' tails
    long = S.prepare({"scenarios": ["paper"], "seeds": {"start": 0, "count": 30}})
    assert S.estimate_run_s(long.document(0)) > 10 * S.estimate_run_s(short.document(0))
    longest = max(b - a for a, b in S.plan_batches(long, workers=2))
    assert longest < min(b - a for a, b in batches[:-1])  # fewer runs per batch when each run is long
