"""Safety of the chase, judged by an independent checker (``independent_geometry``).

1. Self-tests of the checker on hand-made result documents (no planner needed).
2. A representative few chases (``paper`` and 3 generated cases per family) through
   ``planner_core.simulation.loop.run``: captured, zero collisions, every step within the robot's
   step, the document consistent with docs/result.md.
3. ``pathchase run FILE --json`` as a subprocess (what the acceptance suite runs).
4. Determinism: same document → same result; another seed → another trajectory.

The wide sweep over many generated cases is ``scripts/sweep.py``, not a test.
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import independent_geometry as ig
import numpy as np
import pytest

from planner_core.suites.generators import FAMILIES, generate

CASE_SEED = 20240611
PER_FAMILY = 3

# --------------------------------------------------------------------------- checker self-tests

RECT = {"type": "rectangle", "min": [10.0, 10.0], "max": [20.0, 20.0]}
CIRCLE = {"type": "circle", "center": [50.0, 50.0], "radius": 5.0}


def test_segment_clipping_a_rectangle_corner_is_counted(helpers):
    scn = helpers.base_scenario(static_obstacles=[RECT])
    # (8, 17.5) -> (11, 20.5): both ends outside, crosses x = 10 at y = 19.5 (inside the box)
    doc = helpers.hand_result(scn, [[8.0, 17.5], [11.0, 20.5]])
    assert ig.collision_iterations(doc, "chaser") == [1]
    assert "segment through static_obstacles[0]" in ig.collision_details(doc, "chaser")[1]
    assert ig.count_collisions(doc, "target") == 0


def test_segment_passing_a_corner_0_01_away_is_not_counted(helpers):
    scn = helpers.base_scenario(static_obstacles=[RECT])
    d = 0.01 * math.sqrt(2.0)  # the line x - y = -10 - d is 0.01 from the corner (10, 20)
    doc = helpers.hand_result(scn, [[8.0, 18.0 + d], [12.0, 22.0 + d]])
    assert ig.count_collisions(doc, "chaser") == 0
    # ... and the same line shifted onto the corner (touching) is counted
    doc = helpers.hand_result(scn, [[8.0, 18.0], [12.0, 22.0]])
    assert ig.collision_iterations(doc, "chaser") == [1]


def test_point_exactly_on_a_circle_boundary_is_counted(helpers):
    scn = helpers.base_scenario(static_obstacles=[CIRCLE], chaser={"start": [60.0, 50.0], "step": 5.0})
    doc = helpers.hand_result(scn, [[60.0, 50.0], [55.0, 50.0], [53.0, 54.0], [55.01, 50.0]])
    details = ig.collision_details(doc, "chaser")
    # k=1 ends on the boundary (55, 50); k=2 ends on the boundary (3-4-5); k=3 0.01 outside but
    # its segment from (53, 54) starts on the boundary
    assert list(details) == [1, 2, 3]
    assert "position in static_obstacles[0]" in details[1]
    assert "position in static_obstacles[0]" in details[2]
    assert details[3] == ["segment through static_obstacles[0]"]
    doc = helpers.hand_result(scn, [[60.0, 50.0], [55.01, 50.0]])
    assert ig.count_collisions(doc, "chaser") == 0


def test_segment_tangent_to_a_circle_is_counted(helpers):
    scn = helpers.base_scenario(static_obstacles=[CIRCLE], chaser={"start": [47.0, 55.0], "step": 10.0})
    assert ig.count_collisions(helpers.hand_result(scn, [[47.0, 55.0], [53.0, 55.0]]), "chaser") == 1
    scn["chaser"]["start"] = [40.0, 55.01]
    assert ig.count_collisions(helpers.hand_result(scn, [[40.0, 55.01], [60.0, 55.01]]), "chaser") == 0


def test_dynamic_obstacle_moving_onto_the_robot_is_counted(helpers):
    dyn = {"shape": {"type": "circle", "center": [30.0, 30.0], "radius": 2.0},
           "speed": 1.0, "heading_deg": 0.0}
    scn = helpers.base_scenario(dynamic_obstacles=[dyn], chaser={"start": [34.0, 30.0], "step": 1.5})
    # the robot waits at (34, 30); the obstacle's centre is at 31 (k=1), 32 (k=2: boundary)
    doc = helpers.hand_result(scn, [[34.0, 30.0]] * 3)
    assert ig.collision_iterations(doc, "chaser") == [2]
    assert ig.collision_details(doc, "chaser")[2] == [
        "position in dynamic_obstacles[0]", "segment through dynamic_obstacles[0]"]


def test_dynamic_obstacle_is_judged_at_the_end_of_the_iteration(helpers):
    # a rectangle moving up by 4 per iteration; the robot's segment in iteration 1 crosses where
    # the rectangle WAS (k=0) but not where it is at the end of iteration 1: no collision
    dyn = {"shape": {"type": "rectangle", "min": [40.0, 40.0], "max": [44.0, 44.0]},
           "speed": 4.0, "heading_deg": 90.0}
    scn = helpers.base_scenario(dynamic_obstacles=[dyn], chaser={"start": [38.0, 42.0], "step": 8.0})
    doc = helpers.hand_result(scn, [[38.0, 42.0], [46.0, 42.0]])
    assert ig.count_collisions(doc, "chaser") == 0
    # the same kind of move two units higher crosses where it is at the end of iteration 1
    scn["chaser"]["start"] = [38.0, 46.0]
    doc = helpers.hand_result(scn, [[38.0, 46.0], [46.0, 46.0]])
    assert ig.collision_details(doc, "chaser") == {1: ["segment through dynamic_obstacles[0]"]}


def test_outside_the_room_is_counted_and_the_wall_itself_is_not(helpers):
    scn = helpers.base_scenario(chaser={"start": [1.0, 5.0], "step": 2.0})
    doc = helpers.hand_result(scn, [[1.0, 5.0], [0.0, 5.0], [-0.1, 5.0], [0.5, 5.0]])
    assert ig.collision_details(doc, "chaser") == {2: ["outside the room"]}


def test_polygon_obstacle_and_translated_dynamic_polygon(helpers):
    tri = {"type": "polygon", "points": [[60.0, 10.0], [70.0, 10.0], [65.0, 20.0]]}
    dyn = {"shape": {"type": "polygon", "points": [[60.0, 60.0], [64.0, 60.0], [62.0, 64.0]]},
           "speed": 2.0, "heading_deg": 180.0}
    scn = helpers.base_scenario(static_obstacles=[tri], dynamic_obstacles=[dyn],
                                chaser={"start": [65.0, 5.0], "step": 10.0})
    # k=1 ends inside the triangle; k=2 ends where the dynamic triangle is at k=2 (x - 4)
    doc = helpers.hand_result(scn, [[65.0, 5.0], [65.0, 12.0], [58.0, 61.0]])
    details = ig.collision_details(doc, "chaser")
    assert "position in static_obstacles[0]" in details[1]
    assert "position in dynamic_obstacles[0]" in details[2]


def test_recomputed_offsets_reflect_off_the_walls(helpers):
    dyn = {"shape": {"type": "circle", "center": [5.0, 50.0], "radius": 2.0},
           "speed": 1.0, "heading_deg": 180.0}
    scn = helpers.base_scenario(dynamic_obstacles=[dyn])
    offs = ig.recompute_offsets(scn, 6)
    # bbox x: [3, 7]; at k=3 it touches x=0; k=4 would overshoot by 1: mirrored back, heading +x
    assert np.allclose(offs[0, :, 0], [0, -1, -2, -3, -2, -1, 0])
    assert np.allclose(offs[0, :, 1], 0.0)
    # a corner: both axes mirror
    dyn2 = {"shape": {"type": "rectangle", "min": [97.0, 97.0], "max": [99.0, 99.0]},
            "speed": math.sqrt(2.0) * 1.5, "heading_deg": 45.0}
    offs2 = ig.recompute_offsets(helpers.base_scenario(dynamic_obstacles=[dyn2]), 2)
    assert np.allclose(offs2[0], [[0, 0], [0.5, 0.5], [-1.0, -1.0]])  # 1 slack, overshoot 0.5


def test_check_document_accepts_a_consistent_document(helpers):
    dyn = {"shape": {"type": "circle", "center": [70.0, 30.0], "radius": 3.0},
           "speed": 0.8, "heading_deg": 33.0}
    scn = helpers.base_scenario(static_obstacles=[RECT, CIRCLE], dynamic_obstacles=[dyn],
                                chaser={"start": [80.0, 85.0], "step": 5.0})
    chaser = [[80.0, 85.0], [84.0, 88.0], [88.5, 89.5]]
    doc = helpers.hand_result(scn, chaser, target=[[90.0, 90.0]] * 3, outcome="captured")
    ig.check_document(doc)
    ig.check_document(json.loads(json.dumps(doc)))
    assert ig.max_step(doc, "chaser") == pytest.approx(5.0)
    assert ig.max_step(doc, "target") == 0.0


@pytest.mark.parametrize("breakage, message", [
    (lambda d: d.update(schema="pathchase.result/2"), "schema"),
    (lambda d: d.update(outcome="won"), "outcome"),
    (lambda d: d["trajectories"]["chaser"].pop(), "trajectories.chaser"),
    (lambda d: d["trajectories"]["target"].__setitem__(0, [1.0, 1.0]), "start"),
    (lambda d: d["modes"]["chaser"].pop(), "modes.chaser"),
    (lambda d: d["modes"]["target"].__setitem__(0, "teleport"), "modes.target"),
    (lambda d: d.update(capture_iteration=1), "capture_iteration"),
    (lambda d: d["metrics"]["chaser"].update(path_length=1.0), "path_length"),
    (lambda d: d["metrics"]["chaser"].update(collisions=1), "collisions"),
    (lambda d: d["metrics"]["target"].update(min_clearance=1e6), "min_clearance"),
    (lambda d: d["dynamic_obstacle_offsets"][0][2].__setitem__(0, 5.0), "dynamic_obstacle_offsets[0][2]"),
    (lambda d: d["dynamic_obstacle_offsets"][0][0].__setitem__(0, 0.1), "[0, 0]"),
    (lambda d: d["dynamic_obstacle_offsets"][0].pop(), "dynamic_obstacle_offsets has shape"),
])
def test_check_document_rejects_inconsistencies(helpers, breakage, message):
    dyn = {"shape": {"type": "circle", "center": [70.0, 30.0], "radius": 3.0},
           "speed": 0.8, "heading_deg": 33.0}
    scn = helpers.base_scenario(static_obstacles=[RECT], dynamic_obstacles=[dyn],
                                chaser={"start": [80.0, 85.0], "step": 5.0})
    doc = helpers.hand_result(scn, [[80.0, 85.0], [84.0, 88.0], [88.5, 89.5]],
                              target=[[90.0, 90.0]] * 3, outcome="captured")
    breakage(doc)
    with pytest.raises(AssertionError, match=message.replace("[", r"\[").replace("]", r"\]")):
        ig.check_document(doc)


def test_check_document_rejects_a_missed_earlier_capture(helpers):
    scn = helpers.base_scenario(chaser={"start": [80.0, 85.0], "step": 5.0})
    doc = helpers.hand_result(scn, [[80.0, 85.0], [89.0, 89.0], [85.0, 85.0]],
                              target=[[90.0, 90.0]] * 3, outcome="timeout")
    with pytest.raises(AssertionError, match="within capture_radius at iteration 1"):
        ig.check_document(doc)
    doc = helpers.hand_result(scn, [[80.0, 85.0], [89.0, 89.0], [89.5, 89.5]],
                              target=[[90.0, 90.0]] * 3, outcome="captured")
    with pytest.raises(AssertionError, match="already at iteration 1"):
        ig.check_document(doc)


# --------------------------------------------------------------------------- chases


def _cases() -> list[tuple[str, object]]:
    cases: list[tuple[str, object]] = [("paper", None)]
    for family in FAMILIES:
        for doc in generate(family, PER_FAMILY, CASE_SEED):
            cases.append((doc["name"], doc))
    return cases


CASES = _cases()


def _scenario(helpers, doc):
    if doc is None:
        return helpers.require("suites.scenarios").get("paper")
    return doc


def assert_safe(doc: dict) -> None:
    """The acceptance criteria for one chase, with messages that say what went wrong."""
    problems = []
    if doc["outcome"] != "captured":
        problems.append(f"outcome {doc['outcome']} after {doc['iterations']} iterations"
                        f" ({doc.get('error') or 'no error'})")
    for robot in ig.ROBOTS:
        details = ig.collision_details(doc, robot)
        if details:
            k = next(iter(details))
            problems.append(f"{robot}: {len(details)} collisions, first at iteration {k}: "
                            f"{details[k]}")
        step = float(doc["scenario"][robot]["step"])
        longest = ig.max_step(doc, robot)
        if longest > step + 1e-9:
            problems.append(f"{robot}: a step of {longest} > {step}")
    try:
        ig.check_document(doc)
    except AssertionError as exc:
        problems.append(f"inconsistent document: {exc}")
    assert not problems, f"{doc['scenario'].get('name')}: " + "; ".join(problems)


@pytest.mark.parametrize("name, scenario", CASES, ids=[c[0] for c in CASES])
def test_chase_is_captured_and_collision_free(helpers, name, scenario):
    doc = helpers.run_document(_scenario(helpers, scenario), key=name)
    assert_safe(doc)


# Regression cases found by scripts/sweep.py: (family, seed, index). The chaser used to
# wall-follow around one free-standing maze wall for ever (ODA loop detection now ends it).
REGRESSIONS = [
    ("maze", 4, 34),
    ("maze", 7, 55),
    ("maze", 8, 10),
]


@pytest.mark.parametrize("family, seed, index", REGRESSIONS,
                         ids=[f"{f}-s{s}-{i:04d}" for f, s, i in REGRESSIONS])
def test_regression_cases(helpers, family, seed, index):
    scenario = generate(family, index + 1, seed)[index]
    assert_safe(helpers.run_document(scenario))


def test_same_document_gives_the_same_result_and_another_seed_another(helpers):
    scenario = _scenario(helpers, None)
    first = helpers.run_document(scenario, key="paper")
    again = helpers.run_document(scenario)
    strip = lambda d: {k: v for k, v in d.items() if k != "elapsed_s"}  # noqa: E731
    assert json.dumps(strip(first), sort_keys=True) == json.dumps(strip(again), sort_keys=True)
    other = copy.deepcopy(scenario)
    other["seed"] = int(first["scenario"].get("seed", 0)) + 1
    moved = helpers.run_document(other)
    assert moved["trajectories"] != first["trajectories"]


def test_generated_case_is_deterministic(helpers):
    scenario = generate("busy", 1, CASE_SEED)[0]
    first = helpers.run_document(scenario, key=scenario["name"])
    again = helpers.run_document(scenario)
    first, again = dict(first), dict(again)
    first.pop("elapsed_s"), again.pop("elapsed_s")
    assert first == again


def _pathchase() -> str:
    """The installed console script (the acceptance suite runs exactly that)."""
    exe = Path(sys.executable).with_name("pathchase")
    return str(exe) if exe.exists() else (shutil.which("pathchase") or str(exe))


def test_cli_run_json_on_a_generated_file(helpers, tmp_path):
    helpers.require("simulation.loop")
    scenario = generate("open", 1, CASE_SEED + 1)[0]
    path = tmp_path / "case.json"
    path.write_text(json.dumps(scenario))
    proc = subprocess.run([_pathchase(), "run", str(path), "--json"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout)
    assert doc["scenario"]["name"] == scenario["name"]
    assert_safe(doc)
    # the CLI and the library give the same document
    lib = helpers.run_document(scenario)
    doc.pop("elapsed_s"), lib.pop("elapsed_s")
    assert doc == lib
