"""Targets beyond one goal (docs/scenario.md): ``target.route`` (with ``loop``) and ``target.track``.

Validation names the field and the index; the simulation hands the target's planner its route's
waypoints in turn and follows a track exactly. Checked on the result's trajectories with plain
geometry, independently of the loop's own bookkeeping.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from planner_core import parse_scenario, run
from planner_core.errors import ScenarioError
from planner_core.simulation.loop import WAYPOINT_TOLERANCE
from planner_core.suites.scoring import score_result

BASE = {
    "room": {"xmin": 0, "ymin": 0, "xmax": 100, "ymax": 100},
    "static_obstacles": [{"type": "rectangle", "min": [40, 40], "max": [60, 60]},
                         {"type": "circle", "center": [80, 20], "radius": 5}],
    "target": {"start": [10, 10], "goal": [90, 90], "step": 1.0},
    # a chaser that cannot catch up: the target's whole course is run
    "chaser": {"start": [95, 5], "step": 0.01},
    "max_iterations": 400,
    "planner": {"knowledge": "map"},
    "target_planner": {"knowledge": "map"},
}


def _doc(**target: object) -> dict:
    d = copy.deepcopy(BASE)
    d["target"].update(target)
    return d


def _errors(doc: dict) -> list[tuple[str, str]]:
    with pytest.raises(ScenarioError) as e:
        parse_scenario(doc)
    return [(x["field"], x["message"]) for x in e.value.errors]


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize(("target", "field", "words"), [
    ({"route": [[10, 90], [50, 50]]}, "target.route[1]", "inside static_obstacles[0]"),
    ({"route": [[10, 90], [30, 30], [120, 50]]}, "target.route[2]", "outside the room"),
    ({"route": [[80, 23]]}, "target.route[0]", "inside static_obstacles[1]"),
    ({"loop": True}, "target.loop", "needs target.route"),
    ({"goal": None, "track": [[10.5, 10], [11.5, 10], [13.1, 10]]}, "target.track[2]",
     "1.6 from the point before, over target.step 1"),
    ({"goal": None, "track": [[11.2, 10]]}, "target.track[0]", "from start"),
    ({"goal": None, "track": [[11, 10], [11, 10], [11, -0.5]]}, "target.track[2]", "outside the room"),
    ({"goal": None, "start": [39.5, 39.5], "track": [[40.2, 40.2]]}, "target.track[0]", "inside static_obstacles[0]"),
    # both ends clear, the step between them through the box's corner (docs/scenario.md#words: a collision)
    ({"goal": None, "start": [40.5, 39.8], "track": [[39.8, 40.5]]}, "target.track[0]", "crosses static_obstacles[0]"),
    ({"goal": None, "track": [[10.5, 10]], "route": [[10, 90]]}, "target.route", "either a track or a route"),
    ({"goal": None, "track": [[10.5, 10]], "loop": True}, "target.loop", "cannot loop"),
])
def test_bad_motion_names_the_field_and_index(target: dict, field: str, words: str) -> None:
    doc = _doc(**target)
    if doc["target"].get("goal", 0) is None:
        del doc["target"]["goal"]
    errors = _errors(doc)
    assert any(f == field and words in m for f, m in errors), errors


@pytest.mark.parametrize(("target", "field", "got"), [
    ({"route": [[10, 90], [30, 30], "here"]}, "target.route[2]", "a string"),
    ({"route": {"0": [10, 90]}}, "target.route", "an object"),
    ({"route": None}, "target.route", "null"),
    ({"goal": None, "track": [[10.5, 10]] * 17 + [17, [11, 10]]}, "target.track[17]", "a number"),
])
def test_a_route_or_track_that_is_not_an_array_says_so_in_json_words(target: dict, field: str, got: str) -> None:
    doc = _doc(**target)
    if doc["target"].get("goal", 0) is None:
        del doc["target"]["goal"]
    assert _errors(doc) == [(field, f"expected an array, got {got}")]


@pytest.mark.parametrize("loop", ["yes", 1, "true", None])
def test_loop_is_a_json_boolean(loop: object) -> None:
    assert _errors(_doc(route=[[10, 90]], loop=loop)) == [("target.loop", "Input should be a valid boolean")]


def test_a_long_track_step_is_named_in_a_document_that_keeps_its_goal() -> None:
    # a track added to a goal-driven document that still says where its goal was: the track is
    # what is followed, so only the track's mistake is reported, by its index
    errors = _errors(_doc(track=[[10.5, 10], [11.0, 10], [14.0, 10]]))
    assert [f for f, _ in errors] == ["target.track[2]"]
    assert "3 from the point before, over target.step 1" in errors[0][1]


@pytest.mark.parametrize("last", [[float("nan"), 10], [11, float("inf")], "here", [11], [True, 10], [10**400, 10]])
def test_a_bad_last_track_point_is_the_tracks_error_alone(last: object) -> None:
    # the goal is the track's last point: a bad one is reported once, at its index, not as a
    # bad goal the user never wrote as well
    doc = _doc(track=[[10.5, 10], last])
    del doc["target"]["goal"]
    fields = {f for f, _ in _errors(doc)}
    assert fields and all(f.startswith("target.track[1]") for f in fields), fields


def test_a_last_track_point_given_as_numbers_of_another_kind_is_still_the_goal() -> None:
    import numpy as np

    for last in (np.array([11.0, 10.5]), (np.float32(11.0), 10.5)):
        doc = _doc(track=[[10.5, 10.0], last])
        del doc["target"]["goal"]
        assert parse_scenario(doc).target.goal == (11.0, 10.5)


def test_without_a_track_the_goal_is_required_and_with_one_it_is_the_last_point() -> None:
    doc = _doc()
    del doc["target"]["goal"]
    assert [f for f, _ in _errors(doc)] == ["target.goal"]
    doc["target"]["track"] = [[10.5, 10.0], [11.0, 10.5]]
    sc = parse_scenario(doc)
    assert sc.target.goal == (11.0, 10.5)
    # the document as run (defaults filled in) parses again to the same scenario
    again = parse_scenario(sc.model_dump(mode="json"))
    assert again == sc


def test_the_json_schema_does_not_require_a_goal() -> None:
    from planner_core.documents import Scenario

    target = Scenario.model_json_schema()["$defs"]["Target"]
    assert "goal" not in target["required"] and {"route", "loop", "track"} <= set(target["properties"])


# ------------------------------------------------------------------ the simulation


def _first_within(path: np.ndarray, p: list[float], tol: float, after: int = 0) -> int | None:
    d = np.hypot(path[after:, 0] - p[0], path[after:, 1] - p[1])
    hit = np.nonzero(d <= tol)[0]
    return after + int(hit[0]) if hit.size else None


@pytest.mark.parametrize("planner", ["pso-ba", "pure-pursuit"])
def test_the_target_visits_its_route_in_order_then_stays_at_its_goal(planner: str) -> None:
    route = [[10.0, 90.0], [30.0, 30.0]]
    doc = _doc(route=route, goal=[90.0, 10.0])
    doc["target_planner"]["algorithm"] = planner
    doc["max_iterations"] = 600
    r = run(parse_scenario(doc))
    path = np.asarray(r.trajectories["target"])
    tol = WAYPOINT_TOLERANCE * 1.0 + 1e-9
    k0 = _first_within(path, route[0], tol)
    k1 = _first_within(path, route[1], tol, after=k0 or 0)
    kg = _first_within(path, [90.0, 10.0], 1e-9, after=k1 or 0)
    assert k0 is not None and k1 is not None and kg is not None, (k0, k1, kg)
    assert 0 < k0 < k1 < kg
    # straight legs take about their length: nothing drives round in circles
    assert k0 <= 1.2 * math.dist([10, 10], route[0]) + 5
    assert np.all(path[kg:] == path[kg])  # and it stays at the goal
    assert r.metrics.target.collisions == 0


def test_a_loop_patrols_for_ever() -> None:
    route = [[10.0, 90.0]]
    doc = _doc(route=route, goal=[30.0, 10.0], loop=True)
    doc["max_iterations"] = 700
    r = run(parse_scenario(doc))
    path = np.asarray(r.trajectories["target"])
    tol = WAYPOINT_TOLERANCE + 1e-9
    visits, k, which = [], 0, 0
    course = [route[0], [30.0, 10.0]]
    while True:
        nxt = _first_within(path, course[which], tol, after=k)
        if nxt is None:
            break
        visits.append(nxt)
        k, which = nxt + 1, 1 - which
    # 10,10 -> 10,90 (80) -> 30,10 (82.5) -> 10,90 ... : at least six legs in 700 iterations
    assert len(visits) >= 6, visits
    assert r.outcome == "timeout"


@pytest.mark.parametrize("goal", ["omitted", "kept"])
def test_a_track_is_followed_exactly_then_the_target_stays(goal: str) -> None:
    t = np.linspace(0.0, 1.0, 120)
    track = np.column_stack([10.0 + 25.0 * t, 10.0 + 20.0 * np.sin(3.0 * t)])
    track = np.round(track, 6)
    steps = np.hypot(*np.diff(np.vstack([[10.0, 10.0], track]), axis=0).T)
    assert steps.max() <= 1.0
    doc = _doc(track=track.tolist())
    if goal == "omitted":
        del doc["target"]["goal"]
    else:  # the goal of the document the track was added to, (90, 90): the track is followed instead
        assert doc["target"]["goal"] == [90, 90]
    doc["max_iterations"] = 200
    sc = parse_scenario(doc)
    assert sc.target.goal == tuple(track[-1])
    r = run(sc)
    path = np.asarray(r.trajectories["target"])
    np.testing.assert_array_equal(path[1:121], track)
    assert np.all(path[121:] == track[-1])
    assert r.modes["target"][:120] == ["track"] * 120
    # scored on its actual trajectory like any other run (the hindsight bound needs no goal)
    row = score_result(r.model_dump(mode="json"))
    assert row["outcome"] == "timeout"


def test_a_captured_track_target_has_a_capture_ratio() -> None:
    track = [[10.0 + 0.8 * i, 10.0] for i in range(1, 41)]
    doc = _doc(track=track)
    del doc["target"]["goal"]
    doc["chaser"] = {"start": [30.0, 25.0], "step": 1.5}
    r = run(parse_scenario(doc))
    assert r.outcome == "captured"
    row = score_result(r.model_dump(mode="json"))
    assert row["capture_ratio"] is not None and row["capture_ratio"] >= 1.0
