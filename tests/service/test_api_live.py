"""The REST API of docs/rest-api.md against a live ``pathchase serve`` (embedded Redis, 2 workers)."""

from __future__ import annotations

import copy
import json
import subprocess
from typing import Any

import httpx
import pytest

from svc_helpers import LONG, PATHCHASE, TINY, local_result, wait_status

# one worker runs this module: its live server (two workers) starts once (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("api-live")


def sse(text: str) -> list[tuple[str, str | None, Any]]:
    """(event, id, data) of each event of a text/event-stream body."""
    out = []
    for block in text.split("\n\n"):
        event, ident, data = None, None, None
        for line in block.splitlines():
            if line.startswith("event: "):
                event = line[7:]
            elif line.startswith("id: "):
                ident = line[4:]
            elif line.startswith("data: "):
                data = json.loads(line[6:])
        if event:
            out.append((event, ident, data))
    return out


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from svc_helpers import Server

    srv = Server(tmp_path_factory.mktemp("live"), "--workers", "2", "--data-dir", str(tmp_path_factory.mktemp("data")))
    srv.start()
    yield srv
    srv.stop()


def test_submit_progress_result_identical_to_local_run(server) -> None:
    with server.client() as c:
        r = c.post("/v1/jobs", json=TINY)
        assert r.status_code == 202, r.text
        job = r.json()
        assert job["status"] == "queued" and r.headers["location"] == f"/v1/jobs/{job['id']}"
        rec = wait_status(c, job["id"], {"succeeded", "failed"})
        assert rec["status"] == "succeeded", rec
        assert rec["attempts"] == 1 and rec["started_at"] and rec["finished_at"] and rec["error"] is None
        assert rec["progress"] == {"iteration": 30, "max_iterations": 400}
        result = c.get(f"/v1/jobs/{job['id']}/result").json()
    assert result["elapsed_s"] >= 0
    result.pop("elapsed_s")
    assert result == local_result(TINY)  # bit for bit: JSON floats round-trip exactly


def test_paper_scenario_identical_to_pathchase_run(server) -> None:
    doc = json.loads(subprocess.run([PATHCHASE, "scenarios", "--show", "paper"], capture_output=True, text=True, check=True).stdout)
    cli = json.loads(subprocess.run([PATHCHASE, "run", "--scenario", "paper", "--json"], capture_output=True, text=True).stdout)
    with server.client() as c:
        job = c.post("/v1/jobs", json=doc).json()
        assert wait_status(c, job["id"], {"succeeded", "failed"})["status"] == "succeeded"
        result = c.get(f"/v1/jobs/{job['id']}/result").json()
    result.pop("elapsed_s"), cli.pop("elapsed_s")
    assert result == cli


def test_events_one_progress_per_iteration_then_end(server) -> None:
    with server.client() as c:
        job = c.post("/v1/jobs", json=LONG).json()
        # a client connected while the job runs ...
        with c.stream("GET", f"/v1/jobs/{job['id']}/events") as resp:
            assert resp.status_code == 200 and resp.headers["content-type"].startswith("text/event-stream")
            live = sse("".join(resp.iter_text()))
        # ... and one connecting after the end get the same stream
        late = sse(c.get(f"/v1/jobs/{job['id']}/events").text)
        result = c.get(f"/v1/jobs/{job['id']}/result").json()
        resumed = sse(c.get(f"/v1/jobs/{job['id']}/events", headers={"Last-Event-ID": "100"}).text)
    n = result["iterations"]
    for events in (live, late):
        assert [e for e, _, _ in events] == ["progress"] * n + ["end"]
        assert [int(i) for _, i, _ in events[:-1]] == list(range(1, n + 1))
        assert events[-1][2]["status"] == "succeeded"
        for k, (_, _, data) in enumerate(events[:-1], start=1):
            assert data["iteration"] == k
            assert data["target"] == result["trajectories"]["target"][k]
            assert data["chaser"] == result["trajectories"]["chaser"][k]
            assert data["modes"] == {"target": result["modes"]["target"][k - 1], "chaser": result["modes"]["chaser"][k - 1]}
            assert data["offsets"] == [offs[k] for offs in result["dynamic_obstacle_offsets"]]
    assert [int(i) for _, i, _ in resumed[:-1]] == list(range(101, n + 1))


def test_result_409_before_success_and_404_unknown(server) -> None:
    with server.client() as c:
        job = c.post("/v1/jobs", json=LONG).json()
        r = c.get(f"/v1/jobs/{job['id']}/result")
        assert r.status_code == 409 and r.json()["detail"][0]["message"]
        assert c.delete(f"/v1/jobs/{job['id']}").status_code == 409  # not finished
        assert c.post(f"/v1/jobs/{job['id']}/cancel").json()["status"] == "cancelled"
        for path in ("/v1/jobs/0123456789abcdef0123456789abcdef", "/v1/jobs/nope", "/v1/jobs/nope/result",
                     "/v1/jobs/0123456789abcdef0123456789abcdef/events"):
            r = c.get(path)
            assert r.status_code == 404 and r.json()["detail"][0]["field"] is None, path
        assert c.post("/v1/jobs/0123456789abcdef0123456789abcdef/cancel").status_code == 404


def test_list_newest_first_paginated_and_delete(server) -> None:
    with server.client() as c:
        ids = [c.post("/v1/jobs", json=dict(TINY, seed=s)).json()["id"] for s in (11, 12, 13)]
        page = c.get("/v1/jobs", params={"limit": 2}).json()
        assert [j["id"] for j in page["jobs"]] == ids[::-1][:2] and page["next_offset"] == 2
        assert c.get("/v1/jobs", params={"limit": 2, "offset": 2}).json()["jobs"][0]["id"] == ids[0]
        assert c.get("/v1/jobs", params={"limit": 0}).json()["detail"][0]["field"] == "limit"
        for i in ids:
            wait_status(c, i, {"succeeded"})
        assert c.delete(f"/v1/jobs/{ids[0]}").status_code == 204
        assert c.get(f"/v1/jobs/{ids[0]}").status_code == 404
        assert c.get(f"/v1/jobs/{ids[0]}/result").status_code == 404


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"target": {"start": [30, 20], "goal": [52, 30], "step": 1.0}}, "target.start"),
        ({"static_obstacles": [{"type": "hexagon"}]}, "static_obstacles[0].type"),
        ({"chaser": {"start": [8, 20], "step": -1}}, "chaser.step"),
        ({"max_iterations": 10**6}, "max_iterations"),
        ({"static_obstacles": [{"type": "polygon", "points": [[1, 1], [2, 2]]}]}, "static_obstacles[0].points"),
        ({"planner": {"algorithm": "magic"}}, "planner.algorithm"),
        ({"planner": {"knowledge": "oracle"}}, "planner.knowledge"),
        ({"planner": {"aim": "ahead"}}, "planner.aim"),
        ({"typo": 1}, "typo"),
        ({"room": {"xmin": 0, "ymin": 0, "xmax": 1e7, "ymax": 40}}, "room.xmax"),  # coordinate limit
        ({"chaser": {"start": [8, float("nan")], "step": 1.5}}, "chaser.start[1]"),
        # the target's motion (spec 2): the field and the index of the first bad point
        ({"target": {"start": [50, 20], "goal": [52, 30], "step": 1.0, "route": [[50, 35], [10, 35], [30, 20]]}},
         "target.route[2]"),
        ({"target": {"start": [50, 20], "step": 1.0, "track": [[50, 20 - 0.5 * i] for i in range(1, 18)] + [[50, 9]]}},
         "target.track[17]"),
        ({"target": {"start": [50, 20], "goal": [52, 30], "step": 1.0, "loop": True}}, "target.loop"),
        ({"target": {"start": [50, 20], "step": 1.0, "track": [[50, 20]] * 17 + ["x", [50, 20]]}}, "target.track[17]"),
    ],
)
def test_bad_input_422_names_the_field(server, patch: dict[str, Any], field: str) -> None:
    doc = copy.deepcopy(TINY)
    doc.update(patch)
    with server.client() as c:  # json.dumps writes NaN as the (non-standard) literal NaN
        r = c.post("/v1/jobs", content=json.dumps(doc), headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert field in [d["field"] for d in r.json()["detail"]], r.json()


def test_bad_documents_422(server) -> None:
    with server.client() as c:
        for body in (b"{", b"[]", b"", b'{"room": NaN}', b"1" * 5000, b"[" * 100000):
            r = c.post("/v1/jobs", content=body, headers={"content-type": "application/json"})
            assert r.status_code == 422, (body[:20], r.text)
            assert r.json()["detail"][0]["field"]
        big = copy.deepcopy(TINY)
        big["static_obstacles"] = [{"type": "circle", "center": [5 + (i % 50) * 0.01, 35], "radius": 0.001} for i in range(5001)]
        r = c.post("/v1/jobs", json=big)
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "static_obstacles"


def test_scenarios_health_metrics_openapi(server) -> None:
    with server.client() as c:
        names = [s["name"] for s in c.get("/v1/scenarios").json()]
        assert "paper" in names
        assert c.get("/v1/scenarios/paper").json()["name"] == "paper"
        assert c.get("/v1/scenarios/nope").status_code == 404
        assert c.get("/healthz").json()["status"] == "ok"
        assert c.get("/readyz").json() == {"status": "ok", "redis": True, "detail": None}
        text = c.get("/metrics").text
        for name in ('pathchase_jobs{status="succeeded"}', "pathchase_queue_depth", "pathchase_workers 2.0",
                     "pathchase_job_duration_seconds_bucket", "pathchase_queue_wait_seconds_count"):
            assert name in text, name
        spec = c.get("/openapi.json").json()
        body = spec["paths"]["/v1/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
        assert body == {"$ref": "#/components/schemas/Scenario"}
        assert "room" in spec["components"]["schemas"]["Scenario"]["properties"]


def test_second_instance_on_same_data_dir_refused(server, tmp_path) -> None:
    data = [a for a in server.args if a != "--workers" and a != "2" and a != "--data-dir"][0]
    r = subprocess.run([PATHCHASE, "serve", "--port", "0", "--data-dir", data], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "another `pathchase serve`" in r.stderr
    try:
        httpx.get(server.url + "/healthz")
    except httpx.HTTPError:  # pragma: no cover
        pytest.fail("the first instance went down")
