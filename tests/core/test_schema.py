"""The scenario and result documents (docs/scenario.md, docs/result.md): every bad input of docs/scenario.md is rejected with a
``ScenarioError`` naming the field as a dotted path; valid documents round-trip."""

from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path
from typing import Any, Callable

import pytest
import shapely

from planner_core import scenarios
from planner_core.documents import (
    LIMITS,
    CircleShape,
    PlannerSettings,
    PolygonShape,
    RectangleShape,
    Result,
    Scenario,
    parse_result,
)
from planner_core.errors import ScenarioError
from planner_core.planners.params import PsoBaParams, optimiser_config
from planner_core.planners.registry import parse_scenario, planners, settings_as_run, validate_params

REPO = Path(__file__).resolve().parents[2]

BASE: dict[str, Any] = {
    "name": "base",
    "room": {"xmin": 0, "ymin": 0, "xmax": 200, "ymax": 200},
    "static_obstacles": [
        {"type": "polygon", "points": [[40, 90], [70, 90], [70, 110], [40, 110]]},
        {"type": "circle", "center": [100, 40], "radius": 12},
        {"type": "rectangle", "min": [130, 60], "max": [150, 100]},
    ],
    "dynamic_obstacles": [
        {"shape": {"type": "circle", "center": [60, 150], "radius": 5}, "speed": 0.8, "heading_deg": -30},
    ],
    "target": {"start": [120, 120], "goal": [20, 60], "step": 1.0},
    "chaser": {"start": [160, 5], "step": 1.5},
    "capture_radius": 2.0,
    "max_iterations": 1000,
    "seed": 1,
    "planner": {"algorithm": "pso-ba"},
    "target_planner": {"algorithm": "pso-ba"},
}


def doc(edit: Callable[[dict[str, Any]], Any] | None = None) -> dict[str, Any]:
    d = copy.deepcopy(BASE)
    if edit is not None:
        edit(d)
    return d


def setp(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """An edit that sets ``a.b[2].c`` to ``value``."""
    parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)]

    def edit(d: dict[str, Any]) -> None:
        node: Any = d
        for p in parts[:-1]:
            node = node[p]
        node[parts[-1]] = value

    return edit


def delp(path: str) -> Callable[[dict[str, Any]], None]:
    parts = path.split(".")

    def edit(d: dict[str, Any]) -> None:
        node: Any = d
        for p in parts[:-1]:
            node = node[p]
        del node[parts[-1]]

    return edit


def field_of(data: Any) -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    err = info.value
    assert isinstance(err, ValueError)
    assert "\n" not in str(err)
    return err.field


# ------------------------------------------------------------------ valid documents


def test_base_document_is_valid() -> None:
    sc = parse_scenario(doc())
    assert isinstance(sc, Scenario)
    assert sc.target.start == (120.0, 120.0)
    assert isinstance(sc.static_obstacles[1], CircleShape)


def test_defaults_filled_in() -> None:
    minimal = {k: BASE[k] for k in ("room", "target", "chaser")}
    sc = parse_scenario(minimal)
    assert sc.name == "unnamed"
    assert sc.static_obstacles == () and sc.dynamic_obstacles == ()
    assert sc.capture_radius == 2.0 and sc.max_iterations == 1000 and sc.seed == 0
    assert sc.planner == PlannerSettings() and sc.target_planner == PlannerSettings()
    dumped = sc.model_dump(mode="json")
    assert dumped["schema"] == "pathchase.scenario/1"
    # the planner's own settings are filled in where it runs: the result echoes them
    as_run = settings_as_run(sc.planner, validate_params(sc.planner)).model_dump(mode="json")
    assert as_run["e"] == 0.001 and as_run["n_sensors"] == 12
    assert as_run["distance_floor"] == 0.3 and as_run["knowledge"] == "sensors"


def test_planner_defaults() -> None:
    p = settings_as_run(PlannerSettings(), validate_params(PlannerSettings()))
    expected = dict(
        algorithm="pso-ba", w1=0.5, w2=0.5, e=0.001, distance_floor=0.3, pso_particles=5,
        pso_iterations=5, pso_c1=2.0, pso_c2=2.0, pso_inertia=1.0, alpha_min=0.1, alpha_max=0.99,
        gamma_min=0.1, gamma_max=2.0, ba_bats=10, ba_iterations=10, f_min=0.0, f_max=2.0,
        loudness=1.0, pulse_rate=0.5, ba_sigma=0.1, step_completion=True, ds=0.5, ls_scale=1.0, n_sensors=12,
        sensing_range=10.0, wall_distance=1.5, memory_radius=1.0, hard_margin=0.05,
        knowledge="sensors", aim="target",  # docs/knowledge.md
    )
    assert p.model_dump() == expected
    baselines = {"ba": dict(ba_alpha=0.9, ba_gamma=0.9), "apf": dict(apf_gain=0.2, apf_influence=5.0),
                 "visibility": dict(visibility_margin=0.5), "ompl": dict(visibility_margin=0.5, ompl_iterations=2000)}
    for name, own in baselines.items():
        params = planners()[name].params_model
        assert params is not None and {k: params.model_fields[k].default for k in own} == own, name
    for e in planners().values():
        fields = {**PlannerSettings.model_fields, **(e.params_model.model_fields if e.params_model else {})}
        for name, info in fields.items():
            if name == "algorithm":
                continue
            assert info.description and re.search(r"\b(Paper's value|Ours)\b", info.description), (e.name, name)


@pytest.mark.parametrize("source", ["dict", "str", "bytes"])
def test_round_trip(source: str) -> None:
    sc = parse_scenario(doc())
    text = json.dumps(sc.model_dump(mode="json"))
    data: Any = {"dict": json.loads(text), "str": text, "bytes": text.encode()}[source]
    again = parse_scenario(data)
    assert again == sc
    assert again.model_dump(mode="json") == sc.model_dump(mode="json")


def test_models_are_frozen() -> None:
    sc = parse_scenario(doc())
    with pytest.raises(Exception):
        sc.seed = 3  # type: ignore[misc]
    assert isinstance(sc.static_obstacles, tuple)


def test_static_target_and_closing_vertex_allowed() -> None:
    def edit(d: dict[str, Any]) -> None:
        d["target"]["goal"] = d["target"]["start"]
        d["static_obstacles"][0]["points"].append([40, 90])  # explicit closing vertex

    sc = parse_scenario(doc(edit))
    assert sc.target.goal == sc.target.start


@pytest.mark.parametrize("name", scenarios.names())
def test_builtins_are_valid_and_round_trip(name: str) -> None:
    d = scenarios.get(name)
    sc = parse_scenario(d)
    assert sc.name == name
    assert parse_scenario(sc.model_dump(mode="json")) == sc


def test_builtin_names_and_copies() -> None:
    assert scenarios.names() == ["paper", "static-target", "u-trap", "crowd", "corridor"]
    a = scenarios.get("paper")
    a["target"]["start"] = [0, 0]
    assert scenarios.get("paper")["target"]["start"] == [120.0, 120.0]
    with pytest.raises(ScenarioError) as info:
        scenarios.get("nope")
    assert info.value.field == "scenario"


def test_paper_scenario_matches_figure_15() -> None:
    sc = parse_scenario(scenarios.get("paper"))
    assert (sc.room.xmin, sc.room.ymin, sc.room.xmax, sc.room.ymax) == (0, 0, 200, 200)
    assert sc.target.start == (120, 120) and sc.target.goal == (20, 60) and sc.target.step == 1.0
    assert sc.chaser.start == (160, 5) and sc.chaser.step == 1.5
    assert len(sc.static_obstacles) == 6
    assert {s.type for s in sc.static_obstacles} == {"polygon", "circle", "rectangle"}
    assert len(sc.dynamic_obstacles) >= 3
    assert all(0 < d.speed < 1 for d in sc.dynamic_obstacles)


def test_static_target_and_crowd_builtins() -> None:
    st = parse_scenario(scenarios.get("static-target"))
    assert st.target.start == st.target.goal
    crowd = parse_scenario(scenarios.get("crowd"))
    assert len(crowd.dynamic_obstacles) >= 10
    assert max(d.speed for d in crowd.dynamic_obstacles) <= 0.8 * crowd.target.step + 1e-12


def test_u_trap_surrounds_the_chaser() -> None:
    sc = parse_scenario(scenarios.get("u-trap"))
    u = sc.static_obstacles[0].polygon()
    chaser = shapely.Point(sc.chaser.start)
    # inside the U's convex hull but not in the U, and the way to the target crosses the U
    assert u.convex_hull.contains(chaser) and not u.intersects(chaser)
    assert shapely.LineString([sc.chaser.start, sc.target.start]).intersects(u)


# ------------------------------------------------------------------ geometry


@pytest.mark.parametrize("segments", [8, 16, 64])
def test_circle_polygon_is_circumscribed(segments: int) -> None:
    c = CircleShape(type="circle", center=(10.0, -4.0), radius=3.0)
    poly = c.polygon(segments)
    assert len(poly.exterior.coords) == segments + 1
    disc = shapely.Point(10.0, -4.0).buffer(3.0, quad_segs=256)
    assert poly.buffer(1e-9).contains(disc)
    # edge midpoints touch the circle: no larger than needed
    assert poly.exterior.distance(shapely.Point(10.0, -4.0)) == pytest.approx(3.0, abs=1e-9)
    # a point just outside the polygon is outside the circle
    vx, vy = poly.exterior.coords[0]
    assert math.hypot(vx - 10.0, vy + 4.0) == pytest.approx(3.0 / math.cos(math.pi / segments))


def test_other_shapes_polygons() -> None:
    r = RectangleShape(type="rectangle", min=(1.0, 2.0), max=(4.0, 6.0))
    assert r.polygon().area == pytest.approx(12.0)
    p = PolygonShape(type="polygon", points=((0, 0), (4, 0), (0, 3)))
    assert p.polygon().area == pytest.approx(6.0)


# ------------------------------------------------------------------ bad input (docs/scenario.md)

BAD: list[tuple[str, Callable[[dict[str, Any]], Any], str]] = [
    # robots inside obstacles or outside the room
    ("start in static polygon", setp("target.start", [50, 100]), "target.start"),
    ("start on static boundary", setp("target.start", [40, 100]), "target.start"),
    ("goal in static circle", setp("target.goal", [100, 45]), "target.goal"),
    ("chaser in static rectangle", setp("chaser.start", [140, 80]), "chaser.start"),
    ("chaser in initial dynamic obstacle", setp("chaser.start", [61, 151]), "chaser.start"),
    ("goal in initial dynamic obstacle", setp("target.goal", [60, 146]), "target.goal"),
    ("start outside room", setp("target.start", [250, 120]), "target.start"),
    ("goal outside room", setp("target.goal", [20, -1]), "target.goal"),
    ("chaser outside room", setp("chaser.start", [-5, 5]), "chaser.start"),
    # polygons
    ("self-intersecting polygon", setp("static_obstacles[0].points", [[0, 0], [10, 10], [10, 0], [0, 10]]), "static_obstacles[0].points"),
    ("two-point polygon", setp("static_obstacles[0].points", [[0, 0], [10, 10]]), "static_obstacles[0].points"),
    ("repeated-point polygon", setp("static_obstacles[0].points", [[0, 0], [10, 10], [0, 0], [10, 10]]), "static_obstacles[0].points"),
    ("collinear polygon", setp("static_obstacles[0].points", [[0, 0], [5, 5], [10, 10]]), "static_obstacles[0].points"),
    ("point with three coords", setp("static_obstacles[0].points", [[40, 90, 1], [70, 90], [70, 110]]), "static_obstacles[0].points[0]"),
    # non-finite numbers
    ("NaN coordinate", setp("target.start", [float("nan"), 5]), "target.start[0]"),
    ("infinite radius", setp("static_obstacles[1].radius", float("inf")), "static_obstacles[1].radius"),
    ("infinite speed", setp("dynamic_obstacles[0].speed", float("-inf")), "dynamic_obstacles[0].speed"),
    ("NaN planner value", setp("planner.e", float("nan")), "planner.e"),
    # non-positive sizes
    ("zero step", setp("target.step", 0), "target.step"),
    ("negative chaser step", setp("chaser.step", -1.5), "chaser.step"),
    ("zero radius", setp("static_obstacles[1].radius", 0), "static_obstacles[1].radius"),
    ("negative dynamic radius", setp("dynamic_obstacles[0].shape.radius", -2), "dynamic_obstacles[0].shape.radius"),
    ("room xmax <= xmin", setp("room.xmax", 0), "room.xmax"),
    ("room ymax < ymin", setp("room.ymax", -10), "room.ymax"),
    ("empty rectangle", setp("static_obstacles[2].max", [130, 100]), "static_obstacles[2].max"),
    ("zero capture radius", setp("capture_radius", 0), "capture_radius"),
    ("negative speed", setp("dynamic_obstacles[0].speed", -0.1), "dynamic_obstacles[0].speed"),
    # unknown type / algorithm / fields
    ("unknown shape type", setp("static_obstacles[1].type", "hexagon"), "static_obstacles[1].type"),
    ("missing shape type", lambda d: d["static_obstacles"][1].pop("type"), "static_obstacles[1].type"),
    ("unknown dynamic shape type", setp("dynamic_obstacles[0].shape.type", "blob"), "dynamic_obstacles[0].shape.type"),
    ("unknown algorithm", setp("planner.algorithm", "a-star"), "planner.algorithm"),
    ("unknown target algorithm", setp("target_planner.algorithm", "rrt"), "target_planner.algorithm"),
    ("unknown field", setp("target.speed", 3), "target.speed"),
    ("unknown planner field", setp("planner.inertia", 0.7), "planner.inertia"),
    ("wrong schema", setp("schema", "pathchase.scenario/2"), "schema"),
    ("missing target", delp("target"), "target"),
    ("missing room side", delp("room.ymax"), "room.ymax"),
    # types
    ("string number", setp("target.step", "1.0"), "target.step"),
    ("boolean number", setp("chaser.step", True), "chaser.step"),
    ("fractional max_iterations", setp("max_iterations", 10.5), "max_iterations"),
    ("negative seed", setp("seed", -1), "seed"),
    # planner consistency
    ("weights do not sum to 1", lambda d: (setp("planner.w1", 0.7)(d), setp("planner.w2", 0.5)(d)), "planner.w2"),
    ("alpha out of (0, 1)", setp("planner.alpha_max", 1.0), "planner.alpha_max"),
    ("alpha range empty", setp("planner.alpha_min", 0.995), "planner.alpha_max"),
    ("gamma not positive", setp("planner.gamma_min", 0.0), "planner.gamma_min"),
    ("ds below hard_margin", setp("target_planner.ds", 0.01), "target_planner.ds"),
    ("zero hard margin", setp("planner.hard_margin", 0.0), "planner.hard_margin"),
    ("zero particles", setp("planner.pso_particles", 0), "planner.pso_particles"),
    ("too many bats", setp("planner.ba_bats", LIMITS.swarm_size + 1), "planner.ba_bats"),
    ("too few sensors", setp("planner.n_sensors", 2), "planner.n_sensors"),
    ("f range reversed", setp("planner.f_min", 3.0), "planner.f_max"),
    # limits
    ("too many iterations", setp("max_iterations", LIMITS.max_iterations + 1), "max_iterations"),
    ("coordinate too large", setp("target.goal", [2e6, 5]), "target.goal[0]"),
    ("polygon with too many vertices", setp("static_obstacles[0].points", [
        [100 + 50 * math.cos(2 * math.pi * i / 1001), 100 + 50 * math.sin(2 * math.pi * i / 1001)] for i in range(1001)
    ]), "static_obstacles[0].points"),
    ("too many static obstacles", setp("static_obstacles", [
        {"type": "rectangle", "min": [1, 1], "max": [2, 2]}] * (LIMITS.static_obstacles + 1)), "static_obstacles"),
    ("too many dynamic obstacles", setp("dynamic_obstacles", [
        {"shape": {"type": "circle", "center": [5, 190], "radius": 1}, "speed": 0, "heading_deg": 0}] * (LIMITS.dynamic_obstacles + 1)), "dynamic_obstacles"),
    # dynamic obstacle outside the room
    ("dynamic obstacle crosses a wall", setp("dynamic_obstacles[0].shape.center", [197, 150]), "dynamic_obstacles[0].shape"),
    ("dynamic obstacle outside", setp("dynamic_obstacles[0].shape", {"type": "rectangle", "min": [-20, 10], "max": [-10, 20]}), "dynamic_obstacles[0].shape"),
]


@pytest.mark.parametrize(("case", "edit", "field"), BAD, ids=[c for c, _, _ in BAD])
def test_bad_input_names_the_field(case: str, edit: Callable[[dict[str, Any]], Any], field: str) -> None:
    assert field_of(doc(edit)) == field


def test_total_vertex_limit() -> None:
    ring = [[10 + 5 * math.cos(2 * math.pi * i / 1000), 10 + 5 * math.sin(2 * math.pi * i / 1000)] for i in range(1000)]
    n = LIMITS.total_vertices // 1000 + 1
    d = doc(setp("static_obstacles", [{"type": "polygon", "points": ring}] * n))
    assert field_of(d) == "static_obstacles"


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_json_non_finite_literals_rejected(literal: str) -> None:
    text = json.dumps(doc()).replace('"radius": 12', f'"radius": {literal}')
    assert literal in text
    assert field_of(text) == "static_obstacles[1].radius"


@pytest.mark.parametrize("text", ["{", "[1, 2]", "", "\xff"])
def test_not_a_json_object(text: str) -> None:
    assert field_of(text) == "document"


def test_all_errors_are_reported() -> None:
    def edit(d: dict[str, Any]) -> None:
        d["target"]["step"] = 0
        d["static_obstacles"][1]["radius"] = -1

    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(edit))
    fields = {e["field"] for e in info.value.errors}
    assert fields == {"target.step", "static_obstacles[1].radius"}


def test_error_message_mentions_the_obstacle() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc(setp("target.start", [50, 100])))
    assert str(info.value) == "target.start: inside static_obstacles[0]"


def test_optimiser_config_carries_the_settings() -> None:
    pytest.importorskip("planner_core.paper.optimiser")
    from dataclasses import fields

    p = PsoBaParams(pso_particles=7, w1=0.3, w2=0.7)
    cfg = optimiser_config(p)
    for f in fields(cfg):
        assert getattr(cfg, f.name) == getattr(p, f.name), f.name
    assert cfg.pso_particles == 7 and cfg.w1 == 0.3


# ------------------------------------------------------------------ result document


def hand_result(**over: Any) -> dict[str, Any]:
    sc = parse_scenario(doc()).model_dump(mode="json")
    res: dict[str, Any] = {
        "schema": "pathchase.result/1",
        "scenario": sc,
        "outcome": "captured",
        "iterations": 2,
        "capture_iteration": 2,
        "trajectories": {"target": [[120, 120], [119, 119.5], [118, 119]], "chaser": [[160, 5], [159, 6], [158, 7]]},
        "dynamic_obstacle_offsets": [[[0, 0], [0.69, -0.4], [1.38, -0.8]]],
        "modes": {"target": ["pso-ba", "pso-ba"], "chaser": ["pso-ba", "oda"]},
        "metrics": {
            "chaser": {"path_length": 2.8, "smoothness_deg": 0.0, "min_clearance": 10.0, "collisions": 0},
            "target": {"path_length": 2.2, "smoothness_deg": 0.0, "min_clearance": None, "collisions": 0},
        },
        "elapsed_s": 0.01,
        "error": None,
    }
    res.update(over)
    return res


def test_result_round_trip_and_access() -> None:
    r = parse_result(hand_result())
    assert isinstance(r, Result)
    assert r.trajectories["chaser"] == r.trajectories.chaser
    assert r.metrics["target"].min_clearance is None
    dumped = r.model_dump(mode="json")
    assert dumped["schema"] == "pathchase.result/1"
    assert parse_result(json.dumps(dumped)) == r


def test_result_allows_extra_fields() -> None:
    r = Result.model_validate(hand_result(bench={"ratio": 1.0}))
    assert r.model_dump(mode="json")["bench"] == {"ratio": 1.0}


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"iterations": 3}, "trajectories.target"),
        ({"outcome": "timeout"}, "capture_iteration"),
        ({"dynamic_obstacle_offsets": []}, "dynamic_obstacle_offsets"),
        ({"outcome": "lost"}, "outcome"),
    ],
)
def test_result_consistency(over: dict[str, Any], field: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_result(hand_result(**over))
    assert info.value.field == field


# The documentation's settings and limits tables are generated from these models when the site is
# built: tests/docs/test_site.py checks them.


def test_recorded_points_limit_names_max_iterations() -> None:
    from planner_core.errors import ScenarioError as _E

    doc = {
        "room": {"xmin": 0, "ymin": 0, "xmax": 1000, "ymax": 1000},
        "dynamic_obstacles": [
            {"shape": {"type": "circle", "center": [500 + 3 * (i % 20), 100 + 3 * (i // 20)], "radius": 1},
             "speed": 0.5, "heading_deg": 0}
            for i in range(100)
        ],
        "target": {"start": [10, 10], "goal": [20, 20], "step": 1.0},
        "chaser": {"start": [30, 30], "step": 1.5},
        "max_iterations": 100_000,
    }
    try:
        parse_scenario(doc)
    except _E as exc:
        assert exc.field == "max_iterations" and "limit" in str(exc)
    else:  # pragma: no cover - the assertion below reports it
        raise AssertionError("a scenario recording 10.2M positions was accepted")
    doc["max_iterations"] = 10_000
    assert parse_scenario(doc).max_iterations == 10_000
