"""The geometry of a map is built once per process (its polygons, validity, index, packed
edges): runs of one map with other seeds and settings share it, and nothing a run does is
left in it for the next one."""

from __future__ import annotations

import copy

import pytest

from planner_core import ScenarioError, parse_scenario, run, scenarios


def _doc(**over: object) -> dict:
    doc = copy.deepcopy(scenarios.get("paper"))
    doc.update(over)
    return doc


@pytest.mark.parametrize("planner", ["pso-ba", "predictive"])
def test_a_run_is_the_same_whatever_ran_on_its_map_before(planner: str) -> None:
    doc = _doc(max_iterations=30, planner={"algorithm": planner})
    first = run(doc).model_dump(mode="json")
    other = run({**doc, "seed": 7, "max_iterations": 60}).model_dump(mode="json")  # same map, further on
    again = run(doc).model_dump(mode="json")
    for r in (first, again):
        r.pop("elapsed_s")
    assert again == first
    # the moving obstacles start again from the document, not from where the last run left them
    assert other["dynamic_obstacle_offsets"][0][:31] == first["dynamic_obstacle_offsets"][0]


def test_an_invalid_polygon_is_refused_every_time_it_is_read() -> None:
    doc = _doc()
    doc["static_obstacles"] = [{"type": "polygon", "points": [[10, 10], [20, 20], [20, 10], [10, 20]]}]  # a bow tie
    for _ in range(2):
        with pytest.raises(ScenarioError) as err:
            parse_scenario(doc)
        assert any(e["field"].startswith("static_obstacles[0]") and "not simple" in e["message"] for e in err.value.errors)


@pytest.mark.parametrize("points", [[[10, 10], [20, 20], [30, 30]], [[10, 10], [30, 30], [20, 20], [15, 15]]])
def test_a_flat_polygon_is_said_to_have_zero_area(points: list[list[float]]) -> None:
    # every point on one line: GEOS calls it a self-intersection, the document's rule is the area
    doc = _doc()
    doc["static_obstacles"] = [{"type": "polygon", "points": points}]
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc)
    assert [e["message"] for e in err.value.errors if e["field"].startswith("static_obstacles[0]")] == [
        "polygon has zero area: its points lie on one line"]


def test_a_robot_inside_an_obstacle_is_refused_on_a_map_already_read() -> None:
    parse_scenario(_doc())
    with pytest.raises(ScenarioError) as err:
        parse_scenario(_doc(chaser={"start": [140.0, 80.0], "step": 1.5}))  # inside the rectangle
    assert [e["field"] for e in err.value.errors] == ["chaser.start"]
