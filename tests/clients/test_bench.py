"""``pathchase bench``: rows (docs/benchmarks.md#metrics), the independent recount, local and server runs, the CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx
import pytest

from clients import bench as B

REPO = Path(__file__).resolve().parents[1].parent
ROW_TYPES = {"suite": str, "planner": str, "runs": int, "success_rate": float, "collisions": int}
NULLABLE = ("median_capture_ratio", "median_path_ratio", "median_wall_s", "median_iteration_ms")


def pathchase(*args: str, timeout: float = 300, extra_env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="200")
    for var in ("PATHCHASE_DEBUG", "PATHCHASE_URL", "PATHCHASE_API_TOKEN"):
        env.pop(var, None)
    env.update(extra_env or {})
    return subprocess.run([sys.executable, "-m", "clients.cli", *args], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=timeout)


def check_rows(rows: list[dict[str, Any]]) -> None:
    assert isinstance(rows, list) and rows
    for row in rows:
        for key in B.ROW_KEYS:
            assert key in row, key
        for key, typ in ROW_TYPES.items():
            assert isinstance(row[key], typ), (key, row[key])
        for key in NULLABLE:
            assert row[key] is None or (isinstance(row[key], float) and math.isfinite(row[key])), key
        assert 0.0 <= row["success_rate"] <= 1.0 and row["runs"] >= 1 and row["collisions"] >= 0
        if row["median_capture_ratio"] is not None:
            assert row["median_capture_ratio"] >= 1.0  # never better than the lower bound


# ----------------------------------------------------------------- recount


def _result(scenario: dict[str, Any], chaser: list[list[float]], offsets: list | None = None) -> dict[str, Any]:
    n = len(chaser) - 1
    return {"scenario": scenario, "trajectories": {"chaser": chaser, "target": [scenario["target"]["start"]] * (n + 1)},
            "dynamic_obstacle_offsets": offsets if offsets is not None else []}


ROOM = {"xmin": 0, "ymin": 0, "xmax": 100, "ymax": 100}


def test_recount_counts_every_kind_of_collision() -> None:
    sc = {"room": ROOM, "target": {"start": [90, 90]},
          "static_obstacles": [{"type": "circle", "center": [20, 20], "radius": 5},
                               {"type": "rectangle", "min": [40, 0], "max": [50, 10]},
                               {"type": "polygon", "points": [[60, 60], [70, 60], [65, 70]]}],
          "dynamic_obstacles": []}
    clean = [[10, 50], [11, 50], [12, 50]]
    assert B.recount(_result(sc, clean))[0] == 0
    assert B.recount(_result(sc, clean))[1] == pytest.approx(math.hypot(8, 30) - 5)
    through_circle = [[10, 20], [30, 20]]  # the segment crosses the disc, both ends outside
    assert B.recount(_result(sc, through_circle))[0] == 1
    touching_box = [[30, 12], [40, 10]]  # ends on the rectangle's corner: touching counts
    assert B.recount(_result(sc, touching_box))[0] == 1
    in_polygon = [[65, 55], [65, 64], [65, 55]]
    assert B.recount(_result(sc, in_polygon))[0] == 2  # ends inside at 1, drives out through it at 2
    outside = [[99, 50], [101, 50]]
    assert B.recount(_result(sc, outside))[0] == 1
    tangent_circle = [[10, 25.0000000001], [30, 25.0000000001]]  # within 1e-9 of the disc
    assert B.recount(_result(sc, tangent_circle))[0] == 1


def test_recount_dynamic_obstacles_use_the_result_offsets() -> None:
    sc = {"room": ROOM, "target": {"start": [90, 90]}, "static_obstacles": [],
          "dynamic_obstacles": [{"shape": {"type": "circle", "center": [50, 50], "radius": 2}, "speed": 1, "heading_deg": 0},
                                {"shape": {"type": "rectangle", "min": [10, 10], "max": [12, 12]}, "speed": 1, "heading_deg": 0}]}
    path = [[50, 45], [50, 46], [50, 47]]
    offs_far = [[[0, 0], [20, 0], [20, 0]], [[0, 0], [0, 0], [0, 0]]]
    assert B.recount(_result(sc, path, offs_far))[0] == 0
    offs_hit = [[[0, 0], [20, 0], [0, -3]], [[0, 0], [0, 0], [0, 0]]]  # back under the robot at k = 2
    assert B.recount(_result(sc, path, offs_hit))[0] == 1
    path2 = [[5, 11], [15, 11]]  # crosses the rectangle where it is at the end of iteration 1
    assert B.recount(_result(sc, path2, [[[0, 0], [0, 0]], [[0, 0], [0, 0]]]))[0] == 1
    assert B.recount(_result(sc, path2, [[[0, 0], [0, 0]], [[0, 0], [0, 30]]]))[0] == 0


def test_recount_of_both_robots_at_once_keeps_their_paths_apart() -> None:
    """The score measures both robots in one pass: each robot's counts are its own, and the gap
    from the chaser's last position to the target's first is no segment of either."""
    from planner_core.suites.scoring import recount_robots

    sc = {"room": ROOM, "target": {"start": [30, 50]},
          "static_obstacles": [{"type": "circle", "center": [20, 50], "radius": 3},
                               {"type": "rectangle", "min": [60, 40], "max": [64, 60]}],
          "dynamic_obstacles": [{"shape": {"type": "polygon", "points": [[80, 10], [84, 10], [82, 14]]},
                                 "speed": 1, "heading_deg": 0}]}
    # the chaser ends at (10, 50) and the target starts at (30, 50): the straight line between
    # them crosses the circle, which neither robot's own path does
    chaser = [[10, 80], [10, 65], [10, 50]]
    target = [[30, 50], [70, 50], [82, 12]]  # drives through the rectangle, then ends in the moving polygon
    offsets = [[[0, 0], [0, 0], [0, 0]]]
    result = {"scenario": sc, "trajectories": {"chaser": chaser, "target": target}, "dynamic_obstacle_offsets": offsets}
    both = recount_robots(result, ("chaser", "target"))
    assert both["chaser"] == B.recount(result, "chaser")
    assert both["target"] == B.recount(result, "target")
    assert both["chaser"][0] == 0 and both["chaser"][1] == pytest.approx(7.0)
    assert both["target"][0] == 2  # the segment through the rectangle at 1, inside the polygon at 2
    moved_away = [[[0, 0], [0, 0], [0, 30]]]  # the polygon elsewhere at the end of iteration 2
    both = recount_robots({**result, "dynamic_obstacle_offsets": moved_away}, ("chaser", "target"))
    assert both["target"][0] == 1


# ----------------------------------------------------------------- suites and rows


def test_scaling_worlds_are_valid_and_sized() -> None:
    from planner_core.documents import parse_scenario

    for n, share in ((6, 0.4), (30, 0.4), (100, 0.0)):
        doc = B.scaling_world(n, 1, moving_share=share)
        sc = parse_scenario(doc)
        assert len(sc.static_obstacles) + len(sc.dynamic_obstacles) == n
        assert len(sc.dynamic_obstacles) == round(share * n)
    assert B.scaling_world(1000, 0)["room"]["xmax"] == 2000.0


def test_random_suite_cycles_families() -> None:
    cases = B.build_suite("random", 6, 2)
    assert [c.group for c in cases] == ["open", "trap", "busy", "maze", "open", "trap"]
    with pytest.raises(B.BenchError):
        B.build_suite("nope")


def test_local_rows_and_records() -> None:
    cases = B.build_suite("paper", 1, 0) + B.build_suite("random", 1, 5)
    records = B.run_local(cases, ["pso-ba", "visibility"], jobs=1)
    assert len(records) == 4
    for r in records:
        assert r["collisions"] == 0 and r["outcome"] == "captured" and r["success"]
        assert r["lower_bound"] <= r["capture_iteration"]
        assert r["iteration_ms"] > 0 and r["wall_s"] > 0
    rows = B.aggregate(records, ["pso-ba", "visibility"])
    check_rows(rows)
    assert [(r["suite"], r["planner"]) for r in rows] == [("paper", "pso-ba"), ("paper", "visibility"),
                                                           ("random", "pso-ba"), ("random", "visibility")]
    assert all(r["median_path_ratio"] is None for r in rows)  # moving targets
    md = B.markdown_table(rows)
    assert md.count("\n") == len(rows) + 1


def test_every_table_says_what_its_rows_knew() -> None:
    """The terminal table, the report and the sweep's table each carry one line naming which rows
    had equal information (one knowledge value) and that the target is the same for all."""
    import io

    from rich.console import Console

    from clients.cli_sweep import _print_rows
    from clients.models import SweepRow

    rows = [{"suite": "random", "planner": p, "knowledge": k, "aim": "intercept", "runs": 2}
            for k in ("map", "sensors") for p in ("predictive", "visibility")]
    note = B.information_note(rows)
    assert "the same target" in note
    assert "map (every static obstacle from the start): predictive, visibility" in note
    assert "sensors (only what its sensors saw): predictive, visibility" in note
    buf = io.StringIO()
    B.print_table(rows, console=Console(file=buf, width=400))
    assert "Equal information within each knowledge" in buf.getvalue()
    assert "What each chaser knew: its scenario's planner.knowledge" in B.information_note([{"suite": "x"}])

    out = io.StringIO()
    sweep_rows = [SweepRow(suite="s", planner="pso-ba", group={"planner": "pso-ba", "knowledge": "sensors"}, runs=3)]
    import clients.cli_sweep as cs

    real = cs.sys.stdout
    cs.sys.stdout = out
    try:
        _print_rows(sweep_rows)
    finally:
        cs.sys.stdout = real
    text = " ".join(out.getvalue().split())
    assert "Rows of one scenario set: the same cases and the same target" in text
    assert "sensors (only what its sensors saw): pso-ba" in text


def test_static_target_path_ratio_against_the_geodesic() -> None:
    from planner_core.suites.generators import generate

    doc = generate("open", 1, 8)[0]
    doc["target"]["goal"] = doc["target"]["start"]
    doc["dynamic_obstacles"] = []
    case = B.Case("random", "static", doc)
    (rec,) = B.run_local([case], ["visibility"])
    assert rec["reference_kind"] == "geodesic"
    assert 1.0 - 1e-9 <= rec["path_ratio"] <= 1.1


# ----------------------------------------------------------------- server path (fake transport)
#
# The real server path (one sweep, the same rows as local) is tested against a live server in
# tests/service/test_sweeps_live.py; here only the mapping of a sweep's answers to records.


def test_server_unreachable_and_failed_runs() -> None:
    cases = B.build_suite("paper", 1, 0)

    def down(request: httpx.Request) -> httpx.Response:
        raise httpx.ConnectError("connection refused", request=request)

    with pytest.raises(B.ServerError):
        B.run_remote(cases, ["pso-ba"], "http://bench.test", transport=httpx.MockTransport(down))

    posted: list[dict[str, Any]] = []

    def failing(request: httpx.Request) -> httpx.Response:
        sid = "0" * 32
        if request.method == "POST":
            posted.append(json.loads(request.content))
            return httpx.Response(202, json={"id": sid, "status": "queued", "runs": 2})
        if request.url.path.endswith("/runs"):
            return httpx.Response(200, json=[{"index": 1, "scenario": "paper-s0", "seed": 0, "group": {}, "outcome": "failed",
                                              "error": "batch 0 failed after its last attempt: worker died"}])
        return httpx.Response(200, json={"id": sid, "status": "failed", "progress": {"done": 0, "failed": 1, "total": 2}})

    recs = B.run_remote(cases, ["pso-ba", "apf"], "http://bench.test", transport=httpx.MockTransport(failing), poll_s=0.0)
    # one sweep: the cases as documents, the planners as its axis
    assert len(posted) == 1 and posted[0]["planners"] == ["pso-ba", "apf"] and posted[0]["scenarios"] == [cases[0].doc]
    assert [r["planner"] for r in recs] == ["pso-ba", "apf"]
    assert recs[0]["outcome"] == "failed" and "sweep" in recs[0]["error"] and not recs[0]["success"]
    assert recs[1]["outcome"] == "failed" and "worker died" in recs[1]["error"]
    # knowledge and aim values travel as one variant per planner label, in the tasks' order
    posted.clear()
    labels = B.variants(["pso-ba", "visibility"], ["sensors", "map"], ["intercept"])
    recs = B.run_remote(cases, labels, "http://bench.test", transport=httpx.MockTransport(failing), poll_s=0.0)
    assert "planners" not in posted[0]
    assert [v["planner"] for v in posted[0]["variants"]] == [
        {"algorithm": a, "knowledge": kn, "aim": "intercept"} for a in ("pso-ba", "visibility") for kn in ("sensors", "map")]
    assert [(r["planner"], r["knowledge"], r["aim"]) for r in recs] == [
        (a, kn, "intercept") for a in ("pso-ba", "visibility") for kn in ("sensors", "map")]


def test_a_failed_chase_through_the_server_keeps_its_scores() -> None:
    """A run whose chase ended ``failed`` has a result and a scored row (docs/sweeps.md): the bench
    record made from it is the local one, not a run without a result."""
    from planner_core import run
    from planner_core.suites.scoring import score_result

    doc = {"room": {"xmin": 0, "ymin": 0, "xmax": 60, "ymax": 40},
           "static_obstacles": [{"type": "rectangle", "min": [7, 20.3], "max": [9, 21]},
                                {"type": "rectangle", "min": [7, 19], "max": [9, 19.7]},
                                {"type": "rectangle", "min": [7, 19.7], "max": [7.7, 20.3]},
                                {"type": "rectangle", "min": [8.3, 19.7], "max": [9, 20.3]}],
           "target": {"start": [50, 20], "goal": [52, 30], "step": 1.0},
           "chaser": {"start": [8, 20], "step": 1.5}, "max_iterations": 50,
           "planner": {"hard_margin": 0.5}}  # a chaser boxed in: no move keeps its margin
    case = B.Case("mine", "boxed", doc)
    result = run({**doc, "planner": {"algorithm": "pure-pursuit", "hard_margin": 0.5}}).model_dump(mode="json")
    assert result["outcome"] == "failed" and "boxed in" in (result["error"] or "")
    row = {"index": 0, "scenario": "boxed", "seed": 0, "group": {}, "elapsed_s": result["elapsed_s"],
           **score_result(result)}
    sid = "0" * 32

    def server(request: httpx.Request) -> httpx.Response:
        if request.method == "POST":
            return httpx.Response(202, json={"id": sid, "status": "queued", "runs": 1})
        if request.url.path.endswith("/runs"):
            return httpx.Response(200, json=[row])
        return httpx.Response(200, json={"id": sid, "status": "succeeded", "progress": {"done": 1, "failed": 0, "total": 1}})

    (remote,) = B.run_remote([case], ["pure-pursuit"], "http://bench.test", transport=httpx.MockTransport(server), poll_s=0.0)
    (here,) = B.run_local([case], ["pure-pursuit"], jobs=1)
    for key in ("outcome", "error", "iterations", "min_clearance", "smoothness_deg", "collisions", "path_length"):
        assert remote[key] == here[key], key
    assert remote["min_clearance"] is not None


def test_cli_knowledge_and_aim_rows(tmp_path: Path) -> None:
    p = pathchase("bench", "--suite", "paper", "--count", "1", "--planners", "pure-pursuit", "--knowledge", "sensors,map",
                  "--aim", "target,intercept", "--json")
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    check_rows(rows)
    assert [(r["knowledge"], r["aim"]) for r in rows] == [
        ("sensors", "target"), ("sensors", "intercept"), ("map", "target"), ("map", "intercept")]
    bad = pathchase("bench", "--suite", "paper", "--count", "1", "--knowledge", "oracle")
    assert bad.returncode == 2 and "--knowledge" in bad.stderr


# ----------------------------------------------------------------- the command


def test_cli_json_rows_only_on_stdout(tmp_path: Path) -> None:
    p = pathchase("bench", "--suite", "paper", "--count", "1", "--planners", "pso-ba,pure-pursuit", "--json",
                  "--out", str(tmp_path / "rep"))
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    check_rows(rows)
    assert [r["planner"] for r in rows] == ["pso-ba", "pure-pursuit"]
    names = {f.name for f in (tmp_path / "rep").iterdir()}
    assert {"report.md", "rows.json", "runs.json", "success_capture_ratio.png", "iteration_ms_vs_obstacles.png"} <= names
    assert "| pso-ba |" in (tmp_path / "rep" / "report.md").read_text()


@pytest.mark.parametrize("args,needle", [
    (["--suite", "everything"], "--suite"),
    (["--planners", "pso-ba,dijkstra"], "--planners"),
    (["--count", "0"], "--count"),
    (["--jobs", "0"], "--jobs"),
    (["--suite", "movingai", "--data", "/nonexistent"], "benchmark data"),
])
def test_cli_bad_usage_exits_2(args: list[str], needle: str) -> None:
    p = pathchase("bench", *args)
    assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr
    assert p.stdout == ""


def test_cli_a_broken_planner_is_bad_usage_saying_why(monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    from clients.cli import app
    from planner_core.planners import registry

    broken = registry.PlannerEntry("broken", "x:Y", "someone", "1.0", None, "failed to import x:Y: ImportError: no")
    monkeypatch.setitem(registry._TEMPORARY, "broken", broken)
    p = CliRunner().invoke(app, ["bench", "--suite", "paper", "--count", "1", "--planners", "pso-ba,broken", "--json"])
    assert p.exit_code == 2 and p.stdout == ""
    assert p.stderr == ('error: --planners: planner "broken" cannot be used: failed to import x:Y: '
                        "ImportError: no\n")


def test_the_terminal_table_prints_names_as_written() -> None:
    # a planner's or a scenario's name is text: "[red]" in it is not terminal markup
    import io

    from rich.console import Console

    from clients.cli_sweep import _cell

    rows = [{"suite": "paper", "planner": "[red]mine[/]", "knowledge": "sensors", "aim": "target", "runs": 1}]
    out = io.StringIO()
    B.print_table(rows, console=Console(file=out, width=300))
    assert "[red]mine[/]" in out.getvalue()
    shown = io.StringIO()
    Console(file=shown).print(_cell("[bold]group[/]"))
    assert shown.getvalue().strip() == "[bold]group[/]"


class _BrokenKernels:
    """A planner whose kernels do not compile here (its warm_up raises)."""

    def __init__(self, params: object, **more: object) -> None:
        raise AssertionError("never built: its warm-up fails first")

    @staticmethod
    def warm_up() -> None:
        raise RuntimeError("no compiler for this kernel")


def test_the_bench_warms_only_the_planners_it_runs(caplog: pytest.LogCaptureFixture) -> None:
    from planner_core.testing import temporary_planner

    cases = B.build_suite("paper", 1, 0)
    with temporary_planner("broken-kernels", _BrokenKernels), caplog.at_level("WARNING"):
        B.run_local(cases, ["pure-pursuit"])  # a broken plugin it does not run: not a word of it
        assert "broken-kernels" not in caplog.text
        recs = B.run_local(cases, ["broken-kernels"])  # one it runs: logged, and its runs fail naming it
        assert 'planner "broken-kernels": warm_up raised RuntimeError' in caplog.text
        assert recs[0]["outcome"] == "failed" and "broken-kernels" in recs[0]["error"]


def test_cli_every_planner_says_which_it_leaves_out(monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    from clients.cli import app
    from planner_core.planners import registry

    broken = registry.PlannerEntry("broken", "x:Y", "someone", "1.0", None, "failed to import x:Y: ImportError: no")
    monkeypatch.setitem(registry._TEMPORARY, "broken", broken)
    p = CliRunner().invoke(app, ["bench", "--suite", "paper", "--count", "1", "--json"])
    assert p.exit_code == 0, p.stderr
    assert "note: not run, as they cannot be used here: broken (failed to import x:Y: ImportError: no)" in p.stderr
    rows = json.loads(p.stdout)
    assert rows and "broken" not in {r["planner"] for r in rows}


@pytest.mark.parametrize("seed", ["-1", "99999999999999999999999"])
def test_cli_a_bad_seed_is_bad_usage_naming_it(seed: str) -> None:
    # every suite (paper, barn and scaling raised from deep inside before)
    for suite in ("paper", "scaling"):
        p = pathchase("bench", "--suite", suite, "--planners", "pso-ba", "--count", "1", "--seed", seed)
        assert p.returncode == 2 and p.stderr.startswith("error: --seed: must be a whole number from 0"), p.stderr
        assert "Traceback" not in p.stderr


def test_a_servers_field_errors_are_said_in_words() -> None:
    class _Answer:
        text = "not json"

        def __init__(self, body: Any) -> None:
            self.body = body

        def json(self) -> Any:
            return self.body

    detail = {"detail": [{"field": "scenarios[0]", "message": "run 0: seed must be at least 0"},
                         {"field": None, "message": "token required"}]}
    assert B._message(_Answer(detail)) == "scenarios[0]: run 0: seed must be at least 0; token required"
    assert B._message(_Answer({"detail": "queue full"})) == "queue full"


def test_cli_unreachable_server_exits_3() -> None:
    p = pathchase("bench", "--suite", "paper", "--count", "1", "--planners", "pso-ba", "--server", "http://127.0.0.1:9")
    assert p.returncode == 3 and p.stderr.startswith("error:")
    env = {"PATHCHASE_URL": "http://127.0.0.1:9"}
    p = pathchase("bench", "--suite", "paper", "--count", "1", "--planners", "pso-ba", "--json", extra_env=env)
    assert p.returncode == 3  # the URL comes from the environment too (docs/cli.md)
    p = pathchase("bench", "--suite", "paper", "--count", "1", "--planners", "pso-ba", "--json", "--local", extra_env=env)
    assert p.returncode == 0 and json.loads(p.stdout)[0]["runs"] == 1


def test_scenarios_generate(tmp_path: Path) -> None:
    p = pathchase("scenarios", "--generate", "busy", "--count", "3", "--seed", "4", "--out", str(tmp_path / "g"))
    assert p.returncode == 0, p.stderr
    files = sorted((tmp_path / "g").glob("*.json"))
    assert [f.name for f in files] == ["busy-0000.json", "busy-0001.json", "busy-0002.json"]
    from planner_core.documents import parse_scenario
    from planner_core.suites.generators import generate

    assert json.loads(files[1].read_text()) == generate("busy", 3, 4)[1]
    parse_scenario(json.loads(files[0].read_text()))
    bad = pathchase("scenarios", "--generate", "forest", "--out", str(tmp_path / "h"))
    assert bad.returncode == 2 and "forest" in bad.stderr


def test_rows_carry_mean_and_worst_capture_ratio() -> None:
    def rec(ratio: float | None, outcome: str = "captured") -> dict[str, Any]:
        return {"suite": "random", "planner": "visibility", "knowledge": "map", "aim": "intercept", "success": True,
                "collisions": 0, "capture_ratio": ratio, "path_ratio": None, "wall_s": 0.1, "iteration_ms": 1.0,
                "outcome": outcome, "smoothness_deg": 0.0, "min_clearance": 1.0, "obstacles": 3}

    (row,) = B.aggregate([rec(1.0), rec(1.2), rec(2.0), rec(None, "timeout")])
    assert row["median_capture_ratio"] == pytest.approx(1.2)
    assert row["mean_capture_ratio"] == pytest.approx((1.0 + 1.2 + 2.0) / 3)
    assert row["worst_capture_ratio"] == pytest.approx(2.0)
    assert "worst" in B.markdown_table([row]) and "mean" in B.markdown_table([row])
