"""The CLI's remote commands (``pathchase submit/status/result/cancel/delete/jobs``) as
subprocesses against one live ``pathchase serve`` (with a bearer token): output, exit codes of
docs/cli.md (0 ok, 1 job failed/cancelled, 2 bad input, 3 unreachable/refused), one-line messages,
never a traceback."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "service"))
from svc_helpers import LONG, PATHCHASE, TINY, UNTIL_CANCELLED, Server, free_port, local_result, wait_until  # noqa: E402

# one worker runs this module: its live server starts once (tests/conftest.py)
pytestmark = pytest.mark.xdist_group("cli-remote")

TOKEN = "cli-s3cret"
MAX_QUEUED = 4
HEX32 = re.compile(r"^[0-9a-f]{32}$")
QUEUED = re.compile(r"^job [0-9a-f]{32} queued on ")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("cli-live")
    env = {"PATHCHASE_API_TOKEN": TOKEN, "PATHCHASE_MAX_QUEUED": str(MAX_QUEUED), "PATHCHASE_RETRY_AFTER_S": "1"}
    srv = Server(tmp, "--workers", "1", "--data-dir", str(tmp / "data"), env=env)
    srv.start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cli-files")
    docs: dict[str, Any] = {
        "tiny": TINY,
        "slow": LONG,
        # still running after a few CLI round trips, however fast the chase or slow the machine
        "slower": UNTIL_CANCELLED,
        "crash": dict(TINY, name="__crash__"),
        "bad": dict(TINY, target={"start": [30, 20], "goal": [52, 30], "step": 1.0}),  # inside the circle
        "list": [TINY],
    }
    out = {name: d / f"{name}.json" for name in docs}
    for name, doc in docs.items():
        out[name].write_text(json.dumps(doc))
    (d / "broken.json").write_text("{ not json")
    out["broken"] = d / "broken.json"
    return out


def base_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PATHCHASE_URL", "PATHCHASE_API_TOKEN", "PATHCHASE_DEBUG")}
    env.update(extra)
    return env


def cli(server: Server | None, *args: str, token: str | None = TOKEN, env: dict[str, str] | None = None,
        timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``pathchase ARGS --server URL --token T`` (each left out when None)."""
    argv = [PATHCHASE, *args]
    if server is not None:
        argv += ["--server", server.url]
    if token is not None:
        argv += ["--token", token]
    return subprocess.run(argv, capture_output=True, text=True, env=env or base_env(), timeout=timeout)


def one_line_error(r: subprocess.CompletedProcess[str]) -> str:
    """The failure's stderr: exactly one ``error: ...`` line (after ``submit --wait``'s "job ID
    queued" line, if any), no traceback."""
    assert "Traceback" not in r.stderr, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip() and not QUEUED.match(line)]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    return lines[0]


def test_submit_status_result(server: Server, files: dict[str, Path]) -> None:
    r = cli(server, "submit", str(files["tiny"]))
    assert r.returncode == 0, r.stderr
    job_id = r.stdout.strip()
    assert HEX32.match(job_id) and r.stderr == ""
    r = cli(server, "result", job_id, "--wait")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    result.pop("elapsed_s")
    assert result == local_result(TINY)
    r = cli(server, "status", job_id)
    assert r.returncode == 0, r.stderr
    lines = dict(line.split(None, 1) for line in r.stdout.splitlines())
    assert lines["job"] == job_id and lines["status"] == f"succeeded (outcome captured after {result['iterations']} iterations)"
    assert lines["name"] == "tiny (seed 3)" and lines["finished"].endswith("UTC")
    r = cli(server, "status", job_id, "--json")
    rec = json.loads(r.stdout)
    assert r.returncode == 0 and rec["id"] == job_id and rec["status"] == "succeeded" and rec["progress"]["iteration"] == result["iterations"]
    r = cli(server, "result", job_id)
    assert r.returncode == 0 and r.stdout.count("\n") == 1
    doc = json.loads(r.stdout)
    doc.pop("elapsed_s")
    assert doc == result


def test_submit_wait_json_and_summary(server: Server, files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    r = cli(server, "submit", str(files["tiny"]), "--wait", "--json", "--seed", "7", "--out", str(out))
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)  # nothing else on stdout
    assert json.loads(out.read_text()) == result and result["scenario"]["seed"] == 7
    result.pop("elapsed_s")
    assert result == local_result(dict(TINY, seed=7))
    assert re.match(r"^job [0-9a-f]{32} queued on http://127\.0\.0\.1:\d+$", r.stderr.strip())
    r = cli(server, "submit", str(files["tiny"]), "--wait")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("tiny: captured after 30 iterations (capture at iteration 30)")
    assert "chaser" in r.stdout and "path length" in r.stdout
    # stdin and the server's own scenarios
    r = subprocess.run([PATHCHASE, "submit", "-", "--server", server.url, "--token", TOKEN], input=json.dumps(TINY),
                       capture_output=True, text=True, env=base_env(), timeout=60)
    assert r.returncode == 0 and HEX32.match(r.stdout.strip()), r.stderr
    r = cli(server, "submit", "--scenario", "paper", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["name"] == "paper", r.stderr


def test_env_fallbacks(server: Server, files: dict[str, Path]) -> None:
    env = base_env(PATHCHASE_URL=server.url, PATHCHASE_API_TOKEN=TOKEN)
    r = cli(None, "submit", str(files["tiny"]), "--wait", "--json", token=None, env=env)
    assert r.returncode == 0 and json.loads(r.stdout)["outcome"] == "captured", r.stderr
    r = cli(None, "jobs", "--json", token=None, env=env)
    assert r.returncode == 0 and isinstance(json.loads(r.stdout), list)
    # an option wins over the environment
    r = cli(None, "jobs", "--token", "wrong", token=None, env=env)
    assert r.returncode == 3 and "401" in one_line_error(r)


def test_progress_bar_on_a_terminal(server: Server, files: dict[str, Path]) -> None:
    import pty

    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    proc = subprocess.run([PATHCHASE, "submit", str(files["slow"]), "--wait", "--json", "--server", server.url, "--token", TOKEN],
                          stdout=subprocess.PIPE, stderr=slave, text=True, env=base_env(COLUMNS="100"), timeout=120)
    os.close(slave)
    reader.join(10)
    os.close(master)
    assert proc.returncode == 0
    result = json.loads(proc.stdout)  # stdout stays pure JSON
    bar = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", b"".join(chunks).decode(errors="replace"))
    assert "__slow__" in bar and f"/{LONG['max_iterations']}" in bar, bar[-2000:]
    counts = [int(m) for m in re.findall(r"(\d+)/400", bar)]
    assert counts and max(counts) == result["iterations"] and len(set(counts)) > 1  # it moved


def test_jobs_table_and_json(server: Server, files: dict[str, Path]) -> None:
    ids = [cli(server, "submit", str(files["tiny"]), "--seed", str(s)).stdout.strip() for s in (51, 52)]
    r = cli(server, "jobs")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["ID", "STATUS", "OUTCOME", "ITERATION", "NAME", "SEED", "CREATED"]
    listed = [line.split()[0] for line in lines[1:]]
    assert listed[:2] == ids[::-1]  # newest first
    row = lines[1].split()
    assert row[1] in ("queued", "running", "succeeded") and row[4] == "tiny" and row[5] == "52"
    r = cli(server, "jobs", "--json", "--limit", "1")
    assert r.returncode == 0 and [j["id"] for j in json.loads(r.stdout)] == [ids[1]]
    r = cli(server, "jobs", "--json")
    assert [j["id"] for j in json.loads(r.stdout)] == listed


def test_cancel_delete_and_job_failures(server: Server, files: dict[str, Path]) -> None:
    job_id = cli(server, "submit", str(files["slower"])).stdout.strip()
    r = cli(server, "result", job_id)  # not finished yet
    assert r.returncode == 2 and f"job {job_id} is " in one_line_error(r) and "--wait" in r.stderr
    r = cli(server, "delete", job_id)
    assert r.returncode == 2 and "cancel it first" in one_line_error(r)
    r = cli(server, "cancel", job_id)
    assert r.returncode == 0 and r.stdout == f"job {job_id} cancelled\n", r.stderr
    r = cli(server, "cancel", job_id, "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["status"] == "cancelled"
    r = cli(server, "result", job_id)
    assert r.returncode == 1 and f"job {job_id} cancelled: cancelled by request" in one_line_error(r)
    r = cli(server, "result", job_id, "--wait")
    assert r.returncode == 1 and "was cancelled" in one_line_error(r)
    r = cli(server, "delete", job_id)
    assert r.returncode == 0 and r.stdout == f"job {job_id} deleted\n"
    r = cli(server, "status", job_id)
    assert r.returncode == 2 and one_line_error(r) == f"error: no job '{job_id}'"
    # a job whose worker dies at every attempt: failed, exit 1
    r = cli(server, "submit", str(files["crash"]), "--wait")
    assert r.returncode == 1 and QUEUED.match(r.stderr) and "failed after 3 attempt" in one_line_error(r)
    # cancelling a finished job is refused
    done = cli(server, "submit", str(files["tiny"]), "--wait", "--json")
    done_id = re.search(r"job ([0-9a-f]{32})", done.stderr).group(1)  # type: ignore[union-attr]
    r = cli(server, "cancel", done_id)
    assert r.returncode == 2 and "already succeeded" in one_line_error(r)


def test_bad_input_exit_2(server: Server, files: dict[str, Path], tmp_path: Path) -> None:
    r = cli(server, "submit", str(files["bad"]))
    assert r.returncode == 2 and one_line_error(r) == "error: target.start: inside static_obstacles[0]"
    r = cli(server, "submit", str(files["bad"]), "--wait", "--json")
    assert r.returncode == 2 and r.stdout == "" and one_line_error(r).startswith("error: target.start:")
    r = cli(server, "submit", str(files["broken"]))
    assert r.returncode == 2 and "not valid JSON" in one_line_error(r)
    r = cli(server, "submit", str(files["list"]))
    assert r.returncode == 2 and "JSON object" in one_line_error(r)
    r = cli(server, "submit", str(tmp_path / "missing.json"))
    assert r.returncode == 2 and "cannot read" in one_line_error(r)
    r = cli(server, "submit", "--scenario", "nope")
    assert r.returncode == 2 and "nope" in one_line_error(r)
    r = cli(server, "submit")
    assert r.returncode == 2 and "FILE or --scenario" in one_line_error(r)
    r = cli(None, "status", "abc", "--server", "localhost:8000", token=None)
    assert r.returncode == 2 and "--server" in one_line_error(r)
    r = cli(server, "status")  # usage: typer's own message, still exit 2
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_unreachable_server_exit_3(files: dict[str, Path]) -> None:
    url = f"http://127.0.0.1:{free_port()}"
    for args in (["submit", str(files["tiny"])], ["status", "0" * 32], ["jobs"]):
        r = subprocess.run([PATHCHASE, *args, "--retries", "1"], capture_output=True, text=True, timeout=60,
                           env=base_env(PATHCHASE_URL=url))
        assert r.returncode == 3, (args, r.stderr)
        line = one_line_error(r)
        assert f"cannot reach the pathchase server at {url}" in line and "Connection refused" in line


def test_bad_token_exit_3(server: Server, files: dict[str, Path]) -> None:
    for token in ("wrong", None):
        r = cli(server, "submit", str(files["tiny"]), token=token)
        assert r.returncode == 3 and r.stdout == ""
        line = one_line_error(r)
        assert "refused the request (401: missing or wrong bearer token)" in line and "--token" in line
    r = cli(server, "jobs", token="wrong")
    assert r.returncode == 3 and "401" in one_line_error(r)


def test_queue_full_after_the_retries_exit_3(server: Server, files: dict[str, Path]) -> None:
    from clients import PathchaseClient, RateLimitedError

    submitted: list[str] = []
    with PathchaseClient(base_url=server.url, token=TOKEN, max_retries=0) as pc:
        try:
            # The queue must stay full through the CLI's start and its 1 s wait, however slow the
            # machine: the one job the worker runs never ends on its own, and it runs before the
            # others are queued (a job the worker took later would make room).
            submitted.append(pc.submit(dict(UNTIL_CANCELLED, seed=200)).id)
            wait_until(lambda: pc.get(submitted[0]).status == "running", 120, "the first job to run")
            with pytest.raises(RateLimitedError):
                for seed in range(201, 201 + MAX_QUEUED + 1):  # MAX_QUEUED wait: full
                    submitted.append(pc.submit(dict(UNTIL_CANCELLED, seed=seed)).id)
            assert len(submitted) == 1 + MAX_QUEUED
            r = cli(server, "submit", str(files["tiny"]), "--retries", "1")  # waits Retry-After (1 s) once
            assert r.returncode == 3 and r.stdout == ""
            line = one_line_error(r)
            assert "is busy (429: queue full" in line and "retry in 1 s" in line
        finally:
            for job_id in submitted:
                pc.cancel(job_id)


def test_python_dash_m_registers_the_remote_commands() -> None:
    r = subprocess.run([sys.executable, "-m", "clients.cli", "status", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--server" in r.stdout and "PATHCHASE_URL" in r.stdout


@pytest.mark.parametrize("args", [["serve", "--workers", "0"], ["worker", "--queue", "redis://127.0.0.1:9/0"]])
def test_serve_and_worker_refuse_a_bad_setting_naming_the_variable(args: list[str]) -> None:
    env = base_env(PATHCHASE_JOB_TIMEOUT_S="3")
    r = cli(None, *args, token=None, env=env, timeout=60)
    assert r.returncode == 2
    assert one_line_error(r) == "error: PATHCHASE_JOB_TIMEOUT_S: Input should be greater than or equal to 10 (got '3')"


def test_serve_with_a_data_dir_it_cannot_create_exits_2_naming_it(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    r = cli(None, "serve", "--workers", "0", "--data-dir", str(blocker / "data"), token=None, timeout=60)
    assert r.returncode == 2
    assert one_line_error(r) == f"error: --data-dir: cannot create {str(blocker / 'data')!r}: Not a directory"
