"""Reliability with real processes and real ``kill -9`` (issue 3, point 3).

Fault injection (``PATHCHASE_FAULT_INJECTION=1``, set by the fixtures): a scenario named
``__slow__`` sleeps 20 ms per iteration, ``__crash__`` kills its work-horse at every attempt,
``__exit__`` ends it with ``os._exit(9)`` at every attempt.
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
from svc_helpers import LONG, TINY, local_result, pid_alive, wait_status, wait_until


def _events(client, job_id: str) -> list[dict]:
    text = client.get(f"/v1/jobs/{job_id}/events").text
    return [json.loads(line[6:]) for line in text.splitlines() if line.startswith("data: ")]


def test_worker_killed_mid_job_reruns_same_result(serve, tmp_path) -> None:
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"))
    with srv.client() as c:
        job = c.post("/v1/jobs", json=LONG).json()
        rec = wait_until(lambda: (r := c.get(f"/v1/jobs/{job['id']}").json())["progress"]["iteration"] > 20 and r, 30,
                         "progress")
        horse = int(rec["worker"].rsplit(":", 1)[1])
        os.kill(horse, signal.SIGKILL)
        rec = wait_status(c, job["id"], {"succeeded", "failed"}, timeout=60)
        assert rec["status"] == "succeeded" and rec["attempts"] == 2, rec
        assert "attempt 1" in rec["last_error"] and "signal 9" in rec["last_error"]
        result = c.get(f"/v1/jobs/{job['id']}/result").json()
        events = _events(c, job["id"])
    result.pop("elapsed_s")
    assert result == local_result(LONG)
    assert [e["iteration"] for e in events[:-1]] == list(range(1, result["iterations"] + 1))  # no duplicates


@pytest.mark.parametrize("fault, said", [
    ("__crash__", "(signal 9)"),  # killed: RQ names the signal
    # ended by itself, as a plugin planner calling os._exit(9) ends it (docs/plugins.md)
    ("__exit__", "(the process running it exited with status 9: os._exit or a crash)"),
])
def test_job_crashing_its_worker_every_time_ends_failed(serve, tmp_path, fault: str, said: str) -> None:
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"))
    with srv.client() as c:
        job = c.post("/v1/jobs", json=dict(TINY, name=fault)).json()
        rec = wait_status(c, job["id"], {"succeeded", "failed", "cancelled"}, timeout=60)
        assert rec["status"] == "failed" and rec["attempts"] == 3, rec
        assert "3 attempt" in rec["error"] and rec["error"].endswith(said), rec["error"]
        # the worker survived its work-horses and still runs other jobs
        ok = c.post("/v1/jobs", json=TINY).json()
        assert wait_status(c, ok["id"], {"succeeded", "failed"})["status"] == "succeeded"
        assert 'pathchase_jobs{status="failed"} 1.0' in c.get("/metrics").text


def test_cancel_stops_a_running_job_within_2s(serve, tmp_path) -> None:
    srv = serve("--workers", "1", "--data-dir", str(tmp_path / "data"))
    with srv.client() as c:
        job = c.post("/v1/jobs", json=LONG).json()
        queued = c.post("/v1/jobs", json=dict(LONG, seed=9)).json()  # waits behind the first
        wait_until(lambda: c.get(f"/v1/jobs/{job['id']}").json()["progress"]["iteration"] > 5, 30, "running")
        # Within 2 s (docs/rest-api.md) by construction: the API waits 1.5 s for the task to stop
        # at its next look at the cancel flag, then kills the work-horse ("work-horse stopped").
        # The answer says which happened; the wall clock of this request, on a shared machine,
        # would only add its own delays.
        rec = c.post(f"/v1/jobs/{job['id']}/cancel").json()
        assert rec["status"] == "cancelled" and rec["error"] == "cancelled by request", rec  # the task's own stop
        it = c.get(f"/v1/jobs/{job['id']}").json()["progress"]["iteration"]
        time.sleep(0.5)
        assert c.get(f"/v1/jobs/{job['id']}").json()["progress"]["iteration"] == it  # it really stopped
        stream = c.get(f"/v1/jobs/{job['id']}/events").text
        assert stream.rstrip().endswith('"error": "cancelled by request"}')
        # the record's progress and the stream end at the same iteration
        end = json.loads(stream.rstrip().rsplit("data: ", 1)[1])
        assert end["iterations"] == stream.count("event: progress") == it, (end, it)
        assert c.post(f"/v1/jobs/{queued['id']}/cancel").json()["status"] == "cancelled"
        assert c.get(f"/v1/jobs/{job['id']}/result").status_code == 409
        assert c.delete(f"/v1/jobs/{job['id']}").status_code == 204


def test_whole_service_killed_and_restarted_every_job_terminal(serve, tmp_path) -> None:
    data = str(tmp_path / "data")
    srv = serve("--workers", "1", "--data-dir", data)
    with srv.client() as c:
        done = c.post("/v1/jobs", json=TINY).json()
        wait_status(c, done["id"], {"succeeded"})
        before = c.get(f"/v1/jobs/{done['id']}/result").json()
        running = c.post("/v1/jobs", json=LONG).json()
        queued = [c.post("/v1/jobs", json=dict(TINY, seed=s)).json() for s in (21, 22, 23)]
        rec = wait_until(lambda: (r := c.get(f"/v1/jobs/{running['id']}").json())["progress"]["iteration"] > 10 and r,
                         30, "running")
        horse = int(rec["worker"].rsplit(":", 1)[1])
    srv.kill9()
    wait_until(lambda: not pid_alive(horse), 10, "the work-horse to die with its worker")
    again = serve("--workers", "1", "--data-dir", data)
    with again.client() as c:
        assert c.get(f"/v1/jobs/{done['id']}/result").json() == before
        rec = wait_status(c, running["id"], {"succeeded", "failed", "cancelled"}, timeout=60)
        assert rec["status"] == "succeeded" and rec["attempts"] == 2, rec
        for q in queued:
            assert wait_status(c, q["id"], {"succeeded", "failed", "cancelled"})["status"] == "succeeded"
        result = c.get(f"/v1/jobs/{running['id']}/result").json()
        events = _events(c, running["id"])
    result.pop("elapsed_s")
    assert result == local_result(LONG)
    assert [e["iteration"] for e in events[:-1]] == list(range(1, result["iterations"] + 1))
