"""``planner.algorithm = "ompl"``: OMPL's RRTConnect as a peer baseline.

Determinism (docs/result.md) is checked where it can break: OMPL's random numbers are process-global,
so the same seed must give the same path after other seeds were used in the same process.
Paths are checked free with plain shapely on the scenario's shapes (not the planner's queries).
"""

from __future__ import annotations

import copy
import sys

import independent_geometry as ig
import numpy as np
import pytest
import shapely

from planner_core import parse_scenario
from planner_core.errors import ScenarioError
from planner_core.planners import ompl_planner
from planner_core.planners.registry import make_planner
from planner_core.simulation.loop import run
from planner_core.suites.generators import generate
from planner_core.world.observer import Observer
from planner_core.world.truth import World

pytest.importorskip("ompl", reason="the peers extra (ompl) is part of the test extra")


def _maze() -> dict:
    doc = generate("maze", 1, 4)[0]
    doc["dynamic_obstacles"] = []
    return doc


def _map_view(doc: dict):
    sc = parse_scenario({**doc, "planner": {"algorithm": "ompl", "knowledge": "map"}})
    w = World.from_scenario(sc)
    p = np.asarray(sc.chaser.start, dtype=float)
    goal = np.asarray(sc.target.start, dtype=float)
    eyes = Observer(w, "map", sc.planner.sensing_range, chaser=True)
    return sc, w, eyes, p, goal


def _polygons(sc) -> shapely.Geometry:
    return shapely.union_all([s.polygon() for s in sc.static_obstacles])


def test_solve_same_seed_same_path_after_other_seeds_and_the_path_is_free() -> None:
    from ompl import util as ou

    sc, _, eyes, p, goal = _map_view(_maze())
    view = eyes.observe(0, p, goal)
    walls = _polygons(sc)
    assert shapely.LineString([p, goal]).distance(walls) < 0.5  # a search is needed
    level = ou.getLogLevel()
    a = ompl_planner.solve(view, p, goal, 0, 0.5, 2000, 11)
    b = ompl_planner.solve(view, p, goal, 0, 0.5, 2000, 12)
    c = ompl_planner.solve(view, p, goal, 0, 0.5, 2000, 11)
    assert ou.getLogLevel() == level  # OMPL's log is silenced for our calls only
    assert a is not None and b is not None
    assert np.array_equal(a, c)  # bit for bit, after another seed reseeded OMPL's generator
    assert not np.array_equal(a, b)
    assert np.array_equal(a[0], p) and np.array_equal(a[-1], goal)
    for path in (a, b):
        assert shapely.LineString(path).distance(walls) >= 0.5 - 1e-9
        r = sc.room
        assert ((path[:, 0] >= r.xmin + 0.5) & (path[:, 0] <= r.xmax - 0.5)).all()
        assert ((path[:, 1] >= r.ymin + 0.5) & (path[:, 1] <= r.ymax - 0.5)).all()


def test_budget_is_a_count_of_iterations() -> None:
    sc, _, eyes, p, goal = _map_view(_maze())
    view = eyes.observe(0, p, goal)
    # One RRTConnect iteration cannot connect the start to a goal behind walls; the default can.
    assert ompl_planner.solve(view, p, goal, 0, 0.5, 1, 3) is None
    assert ompl_planner.solve(view, p, goal, 0, 0.5, 2000, 3) is not None


def _drive(doc: dict, seed: int, iterations: int) -> tuple[np.ndarray, list[str], list[float], int]:
    """The chaser's own loop on a static world with a static goal: positions, modes, the
    remaining planned length after each move, searches."""
    sc, w, eyes, p, goal = _map_view(doc)
    pl = make_planner(sc.planner, sc.chaser.step, p, goal, np.random.default_rng(seed))
    eyes.observe(0, p, goal)
    pts, modes, remaining = [p], [], []
    for k in range(1, iterations):
        p, mode = pl.plan(eyes.observe(k, p, goal), p, goal, k)
        pts.append(p)
        modes.append(mode)
        rest = pl._rest
        remaining.append(float(np.hypot(*np.diff(np.concatenate([p[None, :], rest]), axis=0).T).sum()))
    return np.asarray(pts), modes, remaining, pl.searches


def test_planner_seeded_from_the_generator_and_keeps_a_plan_no_longer() -> None:
    doc = _maze()
    a, ma, rem, searches = _drive(doc, 1, 40)
    b, _, _, _ = _drive(doc, 2, 40)
    c, _, _, _ = _drive(doc, 1, 40)
    assert set(ma) == {"ompl"} and searches >= 1
    assert np.array_equal(a, c)
    assert not np.array_equal(a, b)  # the seed reaches OMPL
    # The plan is kept unless a new one is shorter: the way left never gets longer.
    assert all(later <= earlier + 1e-9 for earlier, later in zip(rem[:-1], rem[1:], strict=True))
    assert np.hypot(*np.diff(a, axis=0).T).max() <= parse_scenario(doc).chaser.step * (1 + 1e-12)


def _ompl_doc(doc: dict, **planner) -> dict:
    return {**copy.deepcopy(doc), "planner": {"algorithm": "ompl", **planner}}


def test_same_seed_same_result_bit_for_bit_and_a_different_seed_differs() -> None:
    doc = _ompl_doc(generate("trap", 1, 5)[0], ompl_iterations=500)
    doc["max_iterations"] = 120
    calls = {"n": 0}
    real = ompl_planner.solve

    def counting(*args):
        calls["n"] += 1
        return real(*args)

    mp = pytest.MonkeyPatch()
    mp.setattr(ompl_planner, "solve", counting)
    try:
        one = run(doc).model_dump(mode="json")
        other = run({**doc, "seed": doc.get("seed", 0) + 1}).model_dump(mode="json")
        two = run(doc).model_dump(mode="json")
    finally:
        mp.undo()
    assert calls["n"] > 0  # OMPL actually searched in these runs
    for r in (one, two):
        r.pop("elapsed_s")
    assert one == two
    assert one["trajectories"]["chaser"] != other["trajectories"]["chaser"]


@pytest.mark.parametrize("family", ["trap", "busy", "maze"])
def test_moves_are_valid_under_sensors_with_moving_obstacles(family: str) -> None:
    doc = _ompl_doc(generate(family, 1, 21)[0])
    doc["max_iterations"] = 300
    res = run(doc).model_dump(mode="json")
    assert ig.count_collisions(res, "chaser") == 0
    assert ig.max_step(res, "chaser") <= doc["chaser"]["step"] * (1 + 1e-9)
    assert set(res["modes"]["chaser"]) <= {"ompl", "oda"}
    assert res["outcome"] in ("captured", "timeout")
    ig.check_document(res)


# ------------------------------------------------------------------ without the peers extra


@pytest.fixture
def no_ompl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``import ompl`` fail as it does where the wheel is not installed."""
    # A None entry in sys.modules makes the import raise ImportError; monkeypatch restores it.
    names = {"ompl", "ompl.base", "ompl.geometric", "ompl.util", *(m for m in sys.modules if m.startswith("ompl."))}
    for name in names:
        monkeypatch.setitem(sys.modules, name, None)


@pytest.mark.parametrize("robot", ["planner", "target_planner"])
def test_missing_ompl_is_a_scenario_error_naming_the_field(no_ompl: None, robot: str) -> None:
    assert not ompl_planner.available()
    doc = copy.deepcopy(_maze())
    doc[robot] = {"algorithm": "ompl"}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert info.value.field == f"{robot}.algorithm"
    assert "pathchase[peers]" in str(info.value)
    parse_scenario({**doc, robot: {"algorithm": "visibility"}})  # the others are unaffected


def test_missing_ompl_is_a_422_from_the_service(no_ompl: None) -> None:
    import json

    from service.errors import ApiError
    from service.routers.jobs import _validate

    body = json.dumps(_ompl_doc(_maze())).encode()
    with pytest.raises(ApiError) as info:
        _validate(body)
    assert info.value.status == 422
    assert info.value.items and info.value.items[0]["field"] == "planner.algorithm"


def test_missing_ompl_refuses_to_build_the_planner(no_ompl: None) -> None:
    with pytest.raises(ScenarioError, match="peers"):
        ompl_planner.OmplPlanner(ompl_planner.OmplParams(), step=1.0, start=np.zeros(2), goal=np.ones(2),
                                 rng=np.random.default_rng(0), sensing_range=10.0, hard_margin=0.05)


def test_a_goal_or_start_inside_a_known_obstacle_is_no_plan() -> None:
    """OMPL's RRTConnect waits (sleeping, outside the iteration budget) for a valid goal sample:
    an intercept point predicted inside a known obstacle must be refused before the search."""
    from planner_core.geometry.obstacles import Room
    from planner_core.world.view import Observation, View

    view = View(Room(0.0, 0.0, 50.0, 50.0), "map", 10.0)
    view.observe(Observation(k=0, position=np.array([5.0, 5.0]), remember=[(0, shapely.box(20, 20, 30, 30))]))
    inside, free = np.array([25.0, 25.0]), np.array([45.0, 45.0])
    assert ompl_planner.solve(view, np.array([5.0, 5.0]), inside, 0, 0.5, 2000, 7) is None
    assert ompl_planner.solve(view, inside, free, 0, 0.5, 2000, 7) is None
    path = ompl_planner.solve(view, np.array([5.0, 5.0]), free, 0, 0.5, 2000, 7)
    assert path is not None and np.array_equal(path[-1], free)
