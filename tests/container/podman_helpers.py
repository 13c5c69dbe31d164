"""Helpers of the container tests: podman as scripts/rootless-podman.sh's user, waiting for a
container's HEALTHCHECK and for jobs, and the local ``pathchase run`` to compare with.

Where podman, rootless podman or a base image cannot be had, the tests skip with the reason, and
fail instead under ``CI=true``: CI must prove the image.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
ROOTLESS = REPO / "scripts" / "rootless-podman.sh"
PATHCHASE = str(Path(sys.executable).parent / "pathchase")
IMAGE = "localhost/pathchase:test"
REDIS_IMAGE = "localhost/pathchase-redis:test"

# what the tests measured, in the order measured: printed by pytest_terminal_summary
MEASURED: dict[str, str] = {}


def unavailable(reason: str) -> NoReturn:
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI must run the container tests: {reason}", pytrace=False)
    pytest.skip(reason)


def podman(*args: str, timeout: float = 180, check: bool = True) -> subprocess.CompletedProcess[str]:
    """``podman ARGS`` as the rootless user; raises with podman's output when it fails and ``check``."""
    r = subprocess.run(["bash", str(ROOTLESS), "podman", *args], capture_output=True, text=True, timeout=timeout,
                       stdin=subprocess.DEVNULL)
    if check and r.returncode != 0:
        raise AssertionError(f"podman {' '.join(args)}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(what: str, predicate: Callable[[], Any], timeout: float, every: float = 0.5) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def wait_healthy(name: str, timeout: float = 180) -> float:
    """Runs the image's HEALTHCHECK (``podman healthcheck run``: no systemd timer runs it here)
    until it passes; the seconds it took."""
    start = time.monotonic()

    def healthy() -> bool:
        state = podman("inspect", "--format", "{{.State.Status}}", name).stdout.strip()
        assert state == "running", f"{name} is {state}:\n{podman('logs', '--tail', '40', name, check=False).stderr}"
        return podman("healthcheck", "run", name, check=False, timeout=30).returncode == 0

    wait_until(f"{name} to be healthy", healthy, timeout, every=1)
    return time.monotonic() - start


def wait_status(client: httpx.Client, job_id: str, timeout: float = 300) -> dict[str, Any]:
    """The job's record once it is succeeded, failed or cancelled (a 503 while the service restarts is waited out)."""
    def done() -> dict[str, Any] | None:
        try:
            r = client.get(f"/v1/jobs/{job_id}")
        except httpx.HTTPError:
            return None
        if r.status_code != 200:
            return None
        rec: dict[str, Any] = r.json()
        return rec if rec["status"] in ("succeeded", "failed", "cancelled") else None

    rec: dict[str, Any] = wait_until(f"job {job_id} to finish", done, timeout, every=0.2)
    return rec


def local_result(doc: dict[str, Any]) -> dict[str, Any]:
    """The same result document computed in this process (``planner_core.run``, what ``pathchase
    run --json`` prints), less ``elapsed_s``: for many scenarios, without a process each."""
    from planner_core import run

    res: dict[str, Any] = json.loads(json.dumps(run(doc).model_dump(mode="json"), allow_nan=False))
    res.pop("elapsed_s")
    return res


def local_run(doc: dict[str, Any], tmp_path: Path) -> dict[str, Any]:
    """The result document ``pathchase run FILE --json`` prints here, less its timing (``elapsed_s``)."""
    path = tmp_path / f"{doc.get('name', 'scenario')}-{doc.get('seed', 0)}.json"
    path.write_text(json.dumps(doc))
    r = subprocess.run([PATHCHASE, "run", str(path), "--json"], capture_output=True, text=True, timeout=600, check=True)
    res: dict[str, Any] = json.loads(r.stdout)
    res.pop("elapsed_s")
    return res


