"""A planner plugin unknown to this repository, installed beside the pathchase wheel, runs
everywhere a built-in planner does (docs/plugins.md): ``pathchase planners --json``, ``pathchase run``,
``pathchase bench --planners``, a live ``pathchase serve`` job and sweep, ``GET /v1/planners``;
a bad setting is exit 2 / 422 naming the field; a plugin that raises at iteration 5 or returns a
move twice its step gives a ``failed`` run naming it while the service keeps serving; one whose
``warm_up`` raises keeps no worker from starting.

The plugins: ``examples/planner-plugin`` (Bug-2) and one written here (``misbehave``, three broken
planners), both installed into the session's venv (tests/packaging/conftest.py)."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from installed import serving, user_env

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "planner-plugin"

pytestmark = pytest.mark.xdist_group("wheel")

MISBEHAVE = '''
import numpy as np


class _Base:
    def __init__(self, params, *, step, **more):
        self.step = step

    def straight(self, p, goal):
        d = goal - p
        n = float(np.hypot(*d))
        return p + d * min(1.0, self.step / n) if n > 0 else p.copy()


class RaisesAt5(_Base):
    """Straight at the goal until iteration 5, where it raises."""

    def plan(self, view, p, goal, k):
        if k == 5:
            raise ZeroDivisionError("iteration five")
        return self.straight(p, goal), "straight"


class TwiceTheStep(_Base):
    """Straight at the goal, twice its step at a time."""

    def plan(self, view, p, goal, k):
        return p + 2.0 * (self.straight(p, goal) - p), "straight"


class BrokenKernels(_Base):
    """Straight at the goal; its kernels do not compile here."""

    @staticmethod
    def warm_up():
        raise RuntimeError("no compiler")

    def plan(self, view, p, goal, k):
        return self.straight(p, goal), "straight"
'''

MISBEHAVE_TOML = '''
[build-system]
requires = ["setuptools>=68"]
build-backend = "setuptools.build_meta"

[project]
name = "misbehave"
version = "0.1"
requires-python = ">=3.11"

[project.entry-points."pathchase.planners"]
raises-at-5 = "misbehave:RaisesAt5"
twice-the-step = "misbehave:TwiceTheStep"
broken-kernels = "misbehave:BrokenKernels"

[tool.setuptools]
py-modules = ["misbehave"]
'''


@pytest.fixture(scope="module")
def plugged(venv: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session's venv with both plugins installed."""
    src = tmp_path_factory.mktemp("misbehave")
    (src / "pyproject.toml").write_text(MISBEHAVE_TOML, encoding="utf-8")
    (src / "misbehave.py").write_text(MISBEHAVE, encoding="utf-8")
    for plugin in (EXAMPLE, src):
        r = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(plugin)],
                           capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    tmp = tmp_path_factory.mktemp("show")
    shown = _pathchase(venv, tmp, "scenarios", "--show", "paper")
    assert shown.returncode == 0, shown.stderr
    PAPER.update(json.loads(shown.stdout))
    return venv


def _pathchase(venv: Path, tmp: Path, *args: str, stdin: str | None = None, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(venv / "bin" / "pathchase"), *args], capture_output=True, text=True, cwd=tmp,
                          env=user_env(tmp, venv), input=stdin, timeout=timeout)


PAPER: dict[str, Any] = {}


def _paper(planner: dict[str, Any]) -> dict[str, Any]:
    """The built-in paper scenario (as the installed CLI shows it) with this chaser planner."""
    doc = json.loads(json.dumps(PAPER))
    doc["planner"] = planner
    return doc


def test_the_plugin_is_listed_with_its_settings(plugged: Path, tmp_path: Path) -> None:
    r = _pathchase(plugged, tmp_path, "planners", "--json")
    assert r.returncode == 0, r.stderr
    listed = {p["name"]: p for p in json.loads(r.stdout)["planners"]}
    bug2 = listed["bug2"]
    assert (bug2["distribution"], bug2["version"], bug2["error"]) == ("pathchase-bug2", "1.0.0", None)
    assert bug2["settings"]["clearance"]["default"] == 0.5 and bug2["settings"]["clearance"]["description"]
    assert bug2["summary"].startswith("Bug-2")
    assert listed["pso-ba"]["distribution"] == "pathchase" and listed["raises-at-5"]["error"] is None


def test_the_plugin_runs_and_is_benched_from_the_cli(plugged: Path, tmp_path: Path) -> None:
    scenario = tmp_path / "bug2.json"
    scenario.write_text(json.dumps(_paper({"algorithm": "bug2", "side": "right"})), encoding="utf-8")
    r = _pathchase(plugged, tmp_path, "run", str(scenario), "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["outcome"] == "captured" and set(result["modes"]["chaser"]) <= {"bug2-go", "bug2-follow", "bug2-wait"}
    assert result["scenario"]["planner"]["clearance"] == 0.5  # the settings as run
    r = _pathchase(plugged, tmp_path, "bench", "--suite", "paper", "--count", "1", "--planners", "bug2,pso-ba", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert {row["planner"] for row in rows} == {"bug2", "pso-ba"}, rows


def test_a_bad_plugin_setting_is_exit_2_naming_the_field(plugged: Path, tmp_path: Path) -> None:
    for planner, field in (({"algorithm": "bug2", "clearance": -1}, "planner.clearance"),
                           ({"algorithm": "bug2", "w1": 0.5}, "planner.w1")):
        r = _pathchase(plugged, tmp_path, "run", "-", stdin=json.dumps(_paper(planner)))
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith(f"error: {field}:") and "Traceback" not in r.stderr, r.stderr


def test_a_broken_plugin_fails_its_run_naming_it(plugged: Path, tmp_path: Path) -> None:
    for name, cause in (("raises-at-5", "at iteration 5: raised ZeroDivisionError: iteration five"),
                        ("twice-the-step", "at iteration 1: the move is 3 long, longer than the step 1.5")):
        r = _pathchase(plugged, tmp_path, "run", "-", "--json", stdin=json.dumps(_paper({"algorithm": name})))
        assert r.returncode == 1, r.stderr
        result = json.loads(r.stdout)
        assert result["outcome"] == "failed" and result["error"] == f'chaser planner "{name}" {cause}', result["error"]


@pytest.fixture(scope="module")
def served(plugged: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """``pathchase serve`` of the plugged venv with one worker (embedded queue)."""
    with serving(plugged, tmp_path_factory.mktemp("serve"), workers=1, ready_within=300) as url:
        yield url


def _finished(c: httpx.Client, path: str, timeout: float = 900) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        rec = c.get(path).json()
        if rec["status"] in {"succeeded", "failed", "cancelled"}:
            return rec
        assert time.monotonic() < deadline, rec
        time.sleep(0.5)


def test_the_service_lists_runs_and_sweeps_the_plugin(served: str) -> None:
    with httpx.Client(base_url=served, timeout=30) as c:
        listed = {p["name"]: p for p in c.get("/v1/planners").json()["planners"]}
        assert listed["bug2"]["settings"]["side"]["default"] == "left"
        bad = c.post("/v1/jobs", json=_paper({"algorithm": "bug2", "clearance": 0}))
        assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "planner.clearance", bad.text
        broken = [c.post("/v1/jobs", json=_paper({"algorithm": n})).json()["id"] for n in ("raises-at-5", "twice-the-step")]
        good = c.post("/v1/jobs", json=_paper({"algorithm": "bug2"})).json()["id"]
        for job, name in zip(broken, ("raises-at-5", "twice-the-step"), strict=True):
            assert _finished(c, f"/v1/jobs/{job}")["status"] == "succeeded"
            result = c.get(f"/v1/jobs/{job}/result").json()
            assert result["outcome"] == "failed" and result["error"].startswith(f'chaser planner "{name}" at iteration ')
        # the worker lived on: the job queued after the broken ones ran (and it started, though
        # one plugin's warm_up raises)
        assert _finished(c, f"/v1/jobs/{good}")["status"] == "succeeded"
        assert c.get(f"/v1/jobs/{good}/result").json()["outcome"] == "captured"
        kernels = c.post("/v1/jobs", json=_paper({"algorithm": "broken-kernels"})).json()["id"]
        assert _finished(c, f"/v1/jobs/{kernels}")["status"] == "succeeded"
        assert c.get(f"/v1/jobs/{kernels}/result").json()["error"] == (
            'chaser planner "broken-kernels" at iteration 0: raised RuntimeError: no compiler')
        sweep = c.post("/v1/sweeps", json={"scenarios": [_paper({"algorithm": "bug2"})], "planners": ["bug2"],
                                           "grid": {"planner.clearance": [0.3, 0.6]}})
        assert sweep.status_code in (200, 201, 202), sweep.text
        rec = _finished(c, f"/v1/sweeps/{sweep.json()['id']}")
        assert rec["status"] == "succeeded", rec
        rows = c.get(f"/v1/sweeps/{sweep.json()['id']}/rows").json()
        assert rows and all(r["planner"] == "bug2" for r in rows), rows
        refused = c.post("/v1/sweeps", json={"scenarios": ["paper"], "planners": ["bug2"], "grid": {"planner.w1": [0.5]}})
        assert refused.status_code == 422, refused.text
        (item,) = refused.json()["detail"]
        assert item["field"] == 'grid["planner.w1"]' and 'not a setting of algorithm "bug2"' in item["message"], item


def test_the_plugins_own_tests_pass_against_the_installed_wheel(plugged: Path, tmp_path: Path) -> None:
    """examples/planner-plugin/tests: check_planner on bug2, its settings, a chase round an obstacle."""
    r = subprocess.run([str(plugged / "bin" / "python"), "-m", "pip", "install", "--quiet", "pytest"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    r = subprocess.run([str(plugged / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLE / "tests")],
                       capture_output=True, text=True, cwd=tmp_path, env=user_env(tmp_path, plugged), timeout=1800)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
