"""The local commands of the ``pathchase`` CLI (docs/cli.md), run as a user runs them: a subprocess.

Exit codes: 0 captured, 1 timeout/failed, 2 bad input or usage (one line on stderr naming the
field, no traceback)."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
NAMES = ["paper", "static-target", "u-trap", "crowd", "corridor"]

GOOD: dict[str, Any] = {
    "name": "tiny",
    "room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
    "static_obstacles": [{"type": "circle", "center": [30, 20], "radius": 5}],
    "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0},
    "chaser": {"start": [8, 20], "step": 1.5},
    "max_iterations": 400,
    "seed": 3,
}


def pathchase(*args: str, stdin: str | None = None, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="200")
    env.pop("PATHCHASE_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        input=stdin, capture_output=True, text=True, cwd=REPO, env=env, timeout=timeout,
    )


def write(tmp_path: Path, data: Any, name: str = "scenario.json") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def assert_bad_input(proc: subprocess.CompletedProcess[str], field: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ")
    assert field in lines[0]
    assert proc.stdout == ""


# ------------------------------------------------------------------ scenarios


def test_import_clients_is_light() -> None:
    code = (
        "import sys, clients, clients.cli; "
        "print(sorted(m for m in ('numpy', 'shapely', 'numba', 'planner_core') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    assert out.stdout.strip() == "[]"


def test_scenarios_lists_the_builtins() -> None:
    proc = pathchase("scenarios")
    assert proc.returncode == 0, proc.stderr
    listed = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert listed == NAMES
    assert all(len(line.split(maxsplit=1)) == 2 for line in proc.stdout.splitlines())


@pytest.mark.parametrize("name", NAMES)
def test_scenarios_show_prints_valid_json(name: str) -> None:
    from planner_core.documents import parse_scenario

    proc = pathchase("scenarios", "--show", name)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert parse_scenario(doc).name == name


def test_scenarios_show_unknown() -> None:
    assert_bad_input(pathchase("scenarios", "--show", "nope"), "scenario")


@pytest.mark.parametrize("args, field", [
    (["--show", "paper", "--generate", "trap", "--out", "OUT"], "--show and --generate"),
    (["--count", "3"], "--count, --seed and --out go with --generate"),
    (["--show", "paper", "--seed", "4"], "--count, --seed and --out go with --generate"),
    (["--generate", "trap", "--seed", "-1", "--out", "OUT"], "--seed"),
])
def test_scenarios_options_that_would_be_lost_are_bad_usage(args: list[str], field: str, tmp_path: Path) -> None:
    # not silently dropped: each option says what it goes with
    proc = pathchase("scenarios", *[str(tmp_path / "g") if a == "OUT" else a for a in args])
    assert_bad_input(proc, field)
    assert not (tmp_path / "g").exists()


# ------------------------------------------------------------------ bad input: exit 2


def _bad(edit: Any) -> dict[str, Any]:
    d = copy.deepcopy(GOOD)
    edit(d)
    return d


BAD_FILES: list[tuple[str, Any, str]] = [
    ("start in obstacle", _bad(lambda d: d["target"].update(start=[30, 20])), "target.start"),
    ("chaser outside room", _bad(lambda d: d["chaser"].update(start=[70, 20])), "chaser.start"),
    ("self-intersecting polygon", _bad(lambda d: d["static_obstacles"].append(
        {"type": "polygon", "points": [[10, 5], [20, 15], [20, 5], [10, 15]]})), "static_obstacles[1].points"),
    ("two-point polygon", _bad(lambda d: d["static_obstacles"].append(
        {"type": "polygon", "points": [[10, 5], [20, 15]]})), "static_obstacles[1].points"),
    ("zero step", _bad(lambda d: d["chaser"].update(step=0)), "chaser.step"),
    ("negative radius", _bad(lambda d: d["static_obstacles"][0].update(radius=-1)), "static_obstacles[0].radius"),
    ("empty room", _bad(lambda d: d["room"].update(xmax=0)), "room.xmax"),
    ("unknown type", _bad(lambda d: d["static_obstacles"][0].update(type="blob")), "static_obstacles[0].type"),
    ("unknown algorithm", _bad(lambda d: d.update(planner={"algorithm": "dijkstra"})), "planner.algorithm"),
    ("unknown knowledge", _bad(lambda d: d.update(planner={"knowledge": "oracle"})), "planner.knowledge"),
    ("unknown aim", _bad(lambda d: d.update(planner={"aim": "ahead"})), "planner.aim"),
    ("target knowledge", _bad(lambda d: d.update(target_planner={"knowledge": 1})), "target_planner.knowledge"),
    ("over limit", _bad(lambda d: d.update(max_iterations=10**9)), "max_iterations"),
    ("NaN literal", json.dumps(GOOD).replace('"radius": 5', '"radius": NaN'), "static_obstacles[0].radius"),
    ("Infinity literal", json.dumps(GOOD).replace('"step": 1.0', '"step": Infinity'), "target.step"),
    ("invalid JSON", '{"room": ', "document"),
    ("not an object", "[1, 2, 3]", "document"),
]


@pytest.mark.parametrize(("case", "data", "field"), BAD_FILES, ids=[c for c, _, _ in BAD_FILES])
def test_bad_file_exit_2(tmp_path: Path, case: str, data: Any, field: str) -> None:
    assert_bad_input(pathchase("run", str(write(tmp_path, data)), "--json"), field)


def test_bad_stdin_exit_2() -> None:
    bad = _bad(lambda d: d["target"].update(goal=[30, 22]))
    assert_bad_input(pathchase("run", "-", stdin=json.dumps(bad)), "target.goal")


def test_missing_file_exit_2(tmp_path: Path) -> None:
    assert_bad_input(pathchase("run", str(tmp_path / "absent.json")), "absent.json")


def test_unknown_builtin_exit_2() -> None:
    assert_bad_input(pathchase("run", "--scenario", "nope"), "scenario")


def test_negative_seed_exit_2() -> None:
    assert_bad_input(pathchase("run", "--scenario", "paper", "--seed", "-1"), "seed")


@pytest.mark.parametrize(
    "args",
    [
        ["run"],  # neither FILE nor --scenario
        ["run", "x.json", "--scenario", "paper"],  # both
        ["run", "--no-such-option"],
        ["run", "--seed", "abc", "--scenario", "paper"],
        ["no-such-command"],
    ],
)
def test_usage_errors_exit_2(args: list[str]) -> None:
    proc = pathchase(*args)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""


# ------------------------------------------------------------------ runs


def test_run_json_paper(tmp_path: Path) -> None:
    out = tmp_path / "result.json"
    proc = pathchase("run", "--scenario", "paper", "--json", "--out", str(out))
    assert proc.returncode in (0, 1), proc.stderr
    doc = json.loads(proc.stdout)  # stdout is the result document and nothing else
    assert doc["schema"] == "pathchase.result/1"
    assert doc["scenario"]["name"] == "paper"
    assert doc["outcome"] in ("captured", "timeout", "failed")
    assert proc.returncode == (0 if doc["outcome"] == "captured" else 1)
    n = doc["iterations"]
    assert len(doc["trajectories"]["target"]) == n + 1 and len(doc["trajectories"]["chaser"]) == n + 1
    assert doc["trajectories"]["chaser"][0] == [160.0, 5.0]
    assert set(doc["metrics"]) == {"chaser", "target"}
    assert json.loads(out.read_text()) == doc
    from planner_core.documents import parse_result

    assert parse_result(proc.stdout).outcome == doc["outcome"]


def test_run_file_seed_override_and_summary(tmp_path: Path) -> None:
    path = write(tmp_path, GOOD)
    a = pathchase("run", str(path), "--json", "--seed", "11")
    b = pathchase("run", "-", "--json", "--seed", "11", stdin=json.dumps(GOOD))
    assert a.returncode in (0, 1) and b.returncode == a.returncode, a.stderr + b.stderr
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    assert da["scenario"]["seed"] == 11
    da.pop("elapsed_s"), db.pop("elapsed_s")
    assert da == db  # same scenario and seed: same result, whichever way it is read
    human = pathchase("run", str(path))
    assert human.returncode == a.returncode
    assert da["outcome"] in human.stdout and "chaser" in human.stdout


def test_run_timeout_exit_1(tmp_path: Path) -> None:
    short = dict(GOOD, max_iterations=2)
    proc = pathchase("run", str(write(tmp_path, short)), "--json")
    assert proc.returncode == 1, proc.stderr
    assert json.loads(proc.stdout)["outcome"] == "timeout"


def test_the_summary_prints_names_and_errors_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    # a scenario's name and a planner's error are shown verbatim: "[nan, 1.0]" or "[red]" in
    # them is text, not terminal markup (rich read such brackets as style tags and dropped them)
    from clients.cli import _summary
    from planner_core import run as simulate

    result = simulate(dict(GOOD, name="[red]lab[/] run", max_iterations=2))
    error = 'chaser planner "mine" at iteration 3: the move [nan, 1.0] is not finite'
    _summary(result.model_copy(update={"outcome": "failed", "error": error}))
    out = capsys.readouterr().out
    assert "[red]lab[/] run: " in out
    assert f"reason: {error}" in " ".join(out.split())
