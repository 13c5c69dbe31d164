"""The image as a user runs it: embedded (``podman run`` with a /data volume) and distributed
(compose.yaml: Redis, an API without workers and two workers).

Checked from outside the image: the HEALTHCHECK passes, the service runs as the non-root user,
the paper chase POSTed to the container gives the result ``pathchase run`` gives here (less its
``elapsed_s``, the only timing field of a result), no numba kernel is compiled when the first
job runs (the image carries the cache), a running job survives ``podman kill`` + ``podman start``
on the same volume, and 20 jobs on the compose stack all finish once each while one of its two
worker containers is killed mid-run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from podman_helpers import MEASURED, PATHCHASE, REPO, ROOTLESS, free_port, local_result, local_run, podman, unavailable, wait_healthy, wait_status, wait_until

pytestmark = pytest.mark.container

NUMBA_CACHE = "/home/pathchase/.cache/numba"

# The containers under test run with PATHCHASE_FAULT_INJECTION=1 (the embedded one by `-e`, the
# compose workers by compose.faults.yaml): a chase named __slow__ sleeps 20 ms an iteration
# there (nothing else changes, its result is the one `pathchase run` gives here), so a job
# killed mid-run is still running when `podman kill` lands, however fast the machine. As plain
# CPU work these chases took about a second here, and a machine a few times faster ended them
# before podman's kill.
FAULTS = "PATHCHASE_FAULT_INJECTION=1"

# About 520 iterations, >= 10 s under __slow__: killed 20 iterations in, it runs on for >= 9 s.
LONG: dict[str, Any] = {
    "name": "__slow__",
    "room": {"xmin": 0, "ymin": 0, "xmax": 800, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [400, 20], "radius": 4}],
    "target": {"start": [700, 20], "goal": [790, 30], "step": 1.0},
    "chaser": {"start": [10, 20], "step": 1.5},
    "max_iterations": 3000,
    "seed": 7,
}


def corridor(seed: int) -> dict[str, Any]:
    """A __slow__ chase of about 390 iterations (>= 7.7 s of sleeps), different for each seed:
    a job caught in its first 100 iterations runs on for >= 5.7 s after its worker is chosen."""
    return {
        "name": "__slow__",
        "room": {"xmin": 0, "ymin": 0, "xmax": 600, "ymax": 40},
        "static_obstacles": [{"type": "circle", "center": [240 + 6 * seed, 20], "radius": 4}],
        "target": {"start": [520, 20], "goal": [590, 10 + seed], "step": 1.0},
        "chaser": {"start": [10, 20], "step": 1.5},
        "max_iterations": 2000,
        "seed": seed,
    }


def numba_cache(name: str) -> list[str]:
    """The numba cache files in a running container, with their sizes and modification times."""
    out = podman("exec", name, "find", NUMBA_CACHE, "-type", "f", "-printf", "%P %s %T@\n").stdout
    return sorted(out.splitlines())


def result_of(client: httpx.Client, job_id: str) -> dict[str, Any]:
    r = client.get(f"/v1/jobs/{job_id}/result")
    assert r.status_code == 200, r.text
    res: dict[str, Any] = r.json()
    res.pop("elapsed_s")
    return res


class Embedded:
    def __init__(self, image: str, name: str, volume: str, port: int) -> None:
        self.image, self.name, self.volume, self.port = image, name, volume, port
        self.url = f"http://127.0.0.1:{port}"

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30)


@pytest.fixture(scope="module")
def embedded(images: tuple[str, str]) -> Iterator[Embedded]:
    tag = f"{os.getpid()}"
    box = Embedded(images[0], f"pathchase-test-{tag}", f"pathchase-test-data-{tag}", free_port())
    podman("run", "-d", "--name", box.name, "-e", FAULTS, "-p", f"127.0.0.1:{box.port}:8000", "-v", f"{box.volume}:/data",
           box.image)
    try:
        MEASURED["embedded: healthy after run"] = f"{wait_healthy(box.name):.1f} s"
        yield box
    finally:
        podman("rm", "-f", "-t", "0", box.name, check=False)
        podman("volume", "rm", "-f", box.volume, check=False)


def test_healthy_non_root_and_the_paper_chase_as_here(embedded: Embedded, tmp_path: Path) -> None:
    assert podman("inspect", "--format", "{{.State.Health.Status}}", embedded.name).stdout.strip() == "healthy"
    # every process of the container (the service, its workers, the embedded redis-server) as uid 10001
    uids = podman("exec", embedded.name, "sh", "-c", "grep -h '^Uid:' /proc/[0-9]*/status").stdout.split("\n")
    real = {line.split()[1] for line in uids if line.strip()}
    assert real == {"10001"}, uids

    before = numba_cache(embedded.name)
    assert any(f.split()[0].endswith(".nbi") for f in before), f"no numba cache in the image: {before}"
    paper = json.loads(subprocess.run([PATHCHASE, "scenarios", "--show", "paper"], capture_output=True, text=True,
                                      check=True, timeout=120).stdout)
    with embedded.client() as c:
        start = time.monotonic()
        r = c.post("/v1/jobs", json=paper)
        assert r.status_code == 202, r.text
        rec = wait_status(c, r.json()["id"])
        latency = time.monotonic() - start
        assert rec["status"] == "succeeded", rec
        got = result_of(c, rec["id"])
        elapsed = c.get(f"/v1/jobs/{rec['id']}/result").json()["elapsed_s"]
    MEASURED["embedded: first job (the paper chase), POST to succeeded"] = f"{latency:.2f} s (the chase itself {elapsed:.2f} s)"
    # the first job compiled nothing: the kernels came from the image's cache
    assert numba_cache(embedded.name) == before
    assert got == local_run(paper, tmp_path)


def test_a_job_survives_kill_and_start_on_its_volume(embedded: Embedded, tmp_path: Path) -> None:
    with embedded.client() as c:
        r = c.post("/v1/jobs", json=LONG)
        assert r.status_code == 202, r.text
        job = r.json()["id"]
        wait_until("the long job to run", lambda: c.get(f"/v1/jobs/{job}").json()["progress"]["iteration"] > 20, 120, 0.1)
    podman("kill", embedded.name)
    assert podman("inspect", "--format", "{{.State.Status}}", embedded.name).stdout.strip() != "running"
    podman("start", embedded.name)
    MEASURED["embedded: healthy after kill + start"] = f"{wait_healthy(embedded.name):.1f} s"
    with embedded.client() as c:
        listed = {j["id"] for j in c.get("/v1/jobs", params={"limit": 100}).json()["jobs"]}
        assert job in listed and len(listed) == 2, listed  # the paper chase's record is still there too
        rec = wait_status(c, job, timeout=300)
        assert rec["status"] == "succeeded" and rec["attempts"] == 2, rec
        got = result_of(c, job)
    assert got == local_run(LONG, tmp_path)


@pytest.fixture(scope="module")
def compose(images: tuple[str, str], tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[list[str], str]]:
    """compose.yaml up (podman-compose, podman as the rootless user): the command prefix and the API's URL."""
    tmp = tmp_path_factory.mktemp("compose")
    shim = tmp / "podman"  # podman-compose runs here; every podman it calls runs as the rootless user
    shim.write_text(f'#!/bin/sh\nexec bash "{ROOTLESS}" podman "$@"\n')
    shim.chmod(0o755)
    exe = Path(sys.executable).parent / "podman-compose"
    assert exe.exists(), "podman-compose is missing: the test extra installs it"
    project = f"pathchase-test-{os.getpid()}"
    cmd = [str(exe), "--podman-path", str(shim), "-p", project, "-f", str(REPO / "compose.yaml"),
           "-f", str(REPO / "tests" / "container" / "compose.faults.yaml")]
    port = free_port()
    env = dict(os.environ, PATHCHASE_IMAGE=images[0], PATHCHASE_REDIS_IMAGE=images[1], PATHCHASE_PORT=str(port))
    run = lambda *a, t=600: subprocess.run([*cmd, *a], capture_output=True, text=True, timeout=t, env=env,  # noqa: E731
                                           stdin=subprocess.DEVNULL)
    # A container on a network of its own, as compose's are, before compose: where it cannot
    # start, compose's up waits on the dependencies until its timeout instead of saying why.
    probe_net = f"{project}-probe"
    podman("network", "create", probe_net)
    try:
        probe = podman("run", "--rm", "--network", probe_net, images[1], "redis-server", "--version",
                       timeout=120, check=False)
    finally:
        podman("network", "rm", "-f", probe_net, check=False)
    if probe.returncode != 0:
        unavailable("a container on a podman network does not start here (netavark's firewall driver needs "
                    f"iptables: scripts/system-deps.sh installs it): {probe.stderr.strip()[-800:]}")
    start = time.monotonic()
    try:
        up = run("up", "-d", "--no-build")
        assert up.returncode == 0, up.stdout[-3000:] + up.stderr[-3000:]
        url = f"http://127.0.0.1:{port}"

        def ready() -> bool:
            try:
                return httpx.get(url + "/readyz", timeout=2).status_code == 200
            except httpx.HTTPError:
                return False

        wait_until("the compose API to be ready", ready, 180)
        MEASURED["compose: up to ready"] = f"{time.monotonic() - start:.1f} s"
        yield cmd, url
    finally:
        down = run("down", "-v", "-t", "0", t=300)
        assert down.returncode == 0, down.stdout[-2000:] + down.stderr[-2000:]


def hostname(container: str) -> str:
    return podman("inspect", "--format", "{{.Config.Hostname}}", container).stdout.strip()


def test_compose_runs_20_jobs_through_a_worker_killed_mid_run(compose: tuple[list[str], str]) -> None:
    cmd, url = compose
    project = cmd[cmd.index("-p") + 1]
    workers = sorted(podman("ps", "--filter", f"label=com.docker.compose.project={project}",
                            "--filter", "label=com.docker.compose.service=worker", "--format", "{{.Names}}").stdout.split())
    assert len(workers) == 2, workers
    hosts = {hostname(w): w for w in workers}
    docs = [corridor(seed) for seed in range(1, 21)]
    with httpx.Client(base_url=url, timeout=30) as c:
        ids = []
        for doc in docs:
            r = c.post("/v1/jobs", json=doc)
            assert r.status_code == 202, r.text
            ids.append(r.json()["id"])

        def running_on_a_worker() -> tuple[str, list[str]] | None:
            recs = [c.get(f"/v1/jobs/{i}").json() for i in ids]
            done = [r for r in recs if r["status"] == "succeeded"]
            # a job early in its run (at most 100 of its ~390 iterations): it will not end before the kill
            on = {r["worker"].rsplit(":", 1)[0] for r in recs
                  if r["status"] == "running" and 5 < r["progress"]["iteration"] <= 100}
            victims = sorted(h for h in on if h in hosts)
            # both workers have taken jobs, and one of them is in the middle of one
            if len(done) >= 2 and len({r["worker"].rsplit(":", 1)[0] for r in done} | on) == 2 and victims:
                return victims[0], [r["id"] for r in recs if r["status"] == "running" and r["worker"].startswith(victims[0] + ":")]
            return None

        victim, interrupted = wait_until("both workers to be busy", running_on_a_worker, 240, 0.2)
        podman("kill", hosts[victim])
        start = time.monotonic()
        recs = {i: wait_status(c, i, timeout=600) for i in ids}
        MEASURED["compose: 20 jobs finished, after the worker was killed"] = f"{time.monotonic() - start:.1f} s"
        page = c.get("/v1/jobs", params={"limit": 100}).json()
        results = {i: result_of(c, i) for i in ids}
        events = {i: c.get(f"/v1/jobs/{i}/events").text for i in ids}

    # nothing lost: every job succeeded, with the result it has here
    assert {i: r["status"] for i, r in recs.items()} == dict.fromkeys(ids, "succeeded")
    for doc, i in zip(docs, ids, strict=True):
        assert results[i] == local_result(doc), doc["seed"]
    # nothing duplicated: the service lists each job once; only the interrupted ones ran twice
    # (attempt 1 on the killed worker), every other exactly once; each progress event once
    assert sorted(j["id"] for j in page["jobs"]) == sorted(ids)
    assert {i for i, r in recs.items() if r["attempts"] != 1} == set(interrupted), recs
    assert all(recs[i]["attempts"] == 2 and "heartbeat" in (recs[i]["last_error"] or "") for i in interrupted)
    for i in ids:
        progress = [json.loads(line[5:])["iteration"] for block in events[i].split("\n\n")
                    if "event: progress" in block for line in block.splitlines() if line.startswith("data:")]
        assert progress == list(range(1, results[i]["iterations"] + 1)), (i, progress[:5], len(progress))
