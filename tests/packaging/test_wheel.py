"""What a user installs: the wheel built from this tree (``python -m build --wheel``), installed
into a fresh venv of the Python running the tests, used from outside the source tree: it holds
the viewer's files and the benchmark data, ``pathchase --help``, ``pathchase run --scenario paper``
and ``pathchase bench --suite movingai`` / ``barn`` work (with no benchmark folder anywhere but the
package), and ``pathchase serve`` serves the viewer (``GET /`` and every asset it names)."""

from __future__ import annotations

import json
import re
import subprocess
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from installed import serving, user_env

REPO = Path(__file__).resolve().parents[2]
STATIC = REPO / "service" / "static"
BENCH_DATA = REPO / "planner_core" / "data" / "benchmarks"
# the wheel a user downloads: 0.6 MB with the benchmark data (5 MB of text that compresses well)
WHEEL_MAX_BYTES = 2_000_000

# one worker builds the wheel and the venv once (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("wheel")


# the wheel and the venv: session fixtures of conftest.py (one venv per test session)


def test_the_wheel_holds_the_packages_and_the_viewer(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.startswith("pathchase-")}
    assert top == {"planner_core", "service", "clients"}, top
    shipped = {n.removeprefix("service/static/") for n in names if n.startswith("service/static/")}
    assert shipped == {p.name for p in STATIC.iterdir() if p.is_file()}
    assert {"index.html", "main.js", "viewer.css", "favicon.svg"} <= shipped


def test_the_wheel_holds_the_benchmark_data_and_stays_small(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    prefix = "planner_core/data/benchmarks/"
    shipped = {n.removeprefix(prefix) for n in names if n.startswith(prefix)}
    expected = {str(p.relative_to(BENCH_DATA)) for p in BENCH_DATA.rglob("*") if p.is_file()}
    assert shipped == expected, shipped ^ expected
    assert {"movingai/SOURCE.md", "barn/SOURCE.md"} <= shipped
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), sorted(n for n in names if "dist-info" in n)
    assert wheel.stat().st_size < WHEEL_MAX_BYTES, wheel.stat().st_size


@pytest.mark.parametrize("suite, runs", [("movingai", 9), ("barn", 1)])
def test_the_installed_bench_reads_the_packaged_data(venv: Path, tmp_path: Path, suite: str, runs: int) -> None:
    """From an empty directory, with no data folder named anywhere (user_env drops PATHCHASE_*)."""
    r = subprocess.run([str(venv / "bin" / "pathchase"), "bench", "--suite", suite, "--count", "1", "--planners", "pure-pursuit",
                        "--json", "--local", "--jobs", "1"], capture_output=True, text=True, cwd=tmp_path, env=user_env(tmp_path, venv),
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    (row,) = json.loads(r.stdout)
    assert row["suite"] == suite and row["planner"] == "pure-pursuit" and row["runs"] == runs, row
    assert row["median_path_ratio"] is not None and row["median_path_ratio"] > 0, row


def test_the_installed_cli_runs_from_the_venv(venv: Path, tmp_path: Path) -> None:
    env = user_env(tmp_path, venv)
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import clients, planner_core, service; "
                            "print(clients.__file__, planner_core.__file__, service.__file__)"],
                           capture_output=True, text=True, cwd=tmp_path, env=env, check=True)
    assert all(Path(p).is_relative_to(venv) for p in where.stdout.split()), where.stdout
    r = subprocess.run([str(venv / "bin" / "pathchase"), "--help"], capture_output=True, text=True, cwd=tmp_path, env=env,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert all(cmd in r.stdout for cmd in ("run", "scenarios", "serve", "submit")), r.stdout


def test_the_installed_cli_runs_the_paper_scenario(venv: Path, tmp_path: Path) -> None:
    r = subprocess.run([str(venv / "bin" / "pathchase"), "run", "--scenario", "paper", "--json"], capture_output=True,
                       text=True, cwd=tmp_path, env=user_env(tmp_path, venv), timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads(r.stdout)
    assert doc["schema"] == "pathchase.result/1" and doc["scenario"]["name"] == "paper"
    assert doc["outcome"] == "captured" and len(doc["trajectories"]["chaser"]) == doc["iterations"] + 1


@pytest.fixture
def served(venv: Path, tmp_path: Path) -> Iterator[str]:
    """``pathchase serve`` of the venv (embedded queue, no worker), as a user starts it."""
    with serving(venv, tmp_path, workers=0, ready_within=120) as url:
        yield url


def test_the_installed_service_serves_the_viewer(served: str) -> None:
    with httpx.Client(base_url=served, timeout=10) as client:
        assert client.get("/healthz").status_code == 200
        page = client.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assets = re.findall(r'(?:src|href)="(viewer/[^"]+)"', page.text)
        assert "viewer/main.js" in assets and "viewer/viewer.css" in assets, assets
        # every file the page names, and every module those import (transitively)
        seen: set[str] = set()
        todo = list(assets)
        while todo:
            path = todo.pop()
            if path in seen:
                continue
            seen.add(path)
            r = client.get("/" + path)
            assert r.status_code == 200 and r.content, path
            if path.endswith(".js"):
                todo += ["viewer/" + spec[2:] for spec in re.findall(r'^import .* from "(\./[^"]+)";', r.text, flags=re.M)]
        assert {f"viewer/{p.name}" for p in STATIC.glob("*.js")} <= seen
