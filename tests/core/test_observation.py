"""docs/knowledge.md: what a planner may know. Each rule is checked by changing what a robot could not
have observed and asserting that nothing it decided changes (and, so the tests have teeth,
that the change does matter once it can be observed, or under ``"map"``).

Distances are measured here with plain shapely on the scenario's shapes, independently of
the observation layer.
"""

from __future__ import annotations

import ast
import copy
import gc
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from planner_core import parse_scenario, scenarios
from planner_core.errors import ScenarioError
from planner_core.planners.registry import planners as registered
from planner_core.simulation.loop import run
from planner_core.suites.generators import generate
from planner_core.world.truth import Room, World, reflect_step
from planner_core.world.view import View, estimate_velocity

REPO = Path(__file__).resolve().parents[2]
ALGORITHMS = sorted(n for n, e in registered().items() if e.distribution == "pathchase")


def _doc(base: str | dict, algorithm: str, knowledge: str = "sensors", aim: str = "target") -> dict:
    d = copy.deepcopy(scenarios.get(base) if isinstance(base, str) else base)
    d["planner"] = {**d.get("planner", {}), "algorithm": algorithm, "knowledge": knowledge, "aim": aim}
    d["target_planner"] = {**d.get("target_planner", {}), "knowledge": knowledge}
    return d


def _paths(doc: dict) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    r = run(parse_scenario(doc))
    return (np.asarray(r.trajectories["target"]), np.asarray(r.trajectories["chaser"]),
            list(r.modes["target"]), list(r.modes["chaser"]))


def _dist(points: np.ndarray, geom: object) -> np.ndarray:
    return shapely.distance(shapely.points(points), geom)


def _circle(c: np.ndarray, r: float) -> dict:
    return {"type": "circle", "center": [float(c[0]), float(c[1])], "radius": r}


def _far_spot(doc: dict, paths: list[np.ndarray], radius: float, clear: float) -> np.ndarray:
    """A point whose circle of ``radius`` stays over ``clear`` from every position in ``paths``
    and from the scenario's obstacles and robots' starts and goal."""
    room = doc["room"]
    pts = np.concatenate(paths)
    others = shapely.union_all([parse_scenario(doc).static_obstacles[i].polygon()
                                for i in range(len(doc["static_obstacles"]))] or [shapely.Point()])
    for x in np.linspace(room["xmin"] + radius + 1, room["xmax"] - radius - 1, 25):
        for y in np.linspace(room["ymin"] + radius + 1, room["ymax"] - radius - 1, 25):
            g = shapely.Point(x, y).buffer(radius)
            if _dist(pts, g).min() > clear and (others.is_empty or g.distance(others) > 1.0):
                return np.array([x, y])
    raise AssertionError("no far spot in this scenario")


# ------------------------------------------------------------------ far obstacles change nothing


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_far_static_and_moving_obstacles_change_nothing_under_sensors(algorithm: str) -> None:
    doc = _doc("paper", algorithm)
    base = _paths(doc)
    sr = doc["planner"].get("sensing_range", 10.0)
    spot = _far_spot(doc, [base[0], base[1]], 4.0, sr + 1.0)
    far = copy.deepcopy(doc)
    far["static_obstacles"].append(_circle(spot, 4.0))
    assert _same(_paths(far), base)
    # A moving obstacle that stays out of range of both robots all along (checked on its true
    # motion: a slow one, circling nowhere near the chase).
    moving = copy.deepcopy(doc)
    moving["dynamic_obstacles"].append({"shape": _circle(spot, 2.0), "speed": 0.2, "heading_deg": 45.0})
    w = World.from_scenario(parse_scenario(moving))
    n = len(base[1])
    offs = w.offsets_until(n)[-1]
    shape = w.dynamic[-1]
    for k in range(n):
        g = shapely.transform(shape, lambda c, o=offs[k]: c + o)
        assert min(g.distance(shapely.Point(base[0][k])), g.distance(shapely.Point(base[1][k]))) > sr + 0.5
    assert _same(_paths(moving), base)


def _same(a: tuple, b: tuple) -> bool:
    """Bit-for-bit equal trajectories and modes."""
    return all(np.array_equal(x, y) for x, y in zip(a[:2], b[:2], strict=True)) and a[2:] == b[2:]


# ------------------------------------------------------------------ obstacles on the later path


def _first_sensed(path: np.ndarray, geom: object, sr: float) -> int:
    """The first position index from which the robot at ``path`` has ``geom`` within range."""
    near = np.nonzero(_dist(path, geom) <= sr)[0]
    return int(near[0]) if near.size else len(path)


def _first_difference(a: np.ndarray, b: np.ndarray) -> int:
    """The first index at which two trajectories differ (the shorter length if none)."""
    n = min(len(a), len(b))
    differ = np.nonzero(np.any(a[:n] != b[:n], axis=1))[0]
    return int(differ[0]) if differ.size else n


def assert_own_sightings(base: tuple, other: tuple, first_target: int, first_chaser: int) -> None:
    """Each robot's moves are the same up to its OWN first sighting of the change: the target
    positions ``< first_target`` (it observes only itself and the obstacles); the chaser's
    ``< first_chaser``, and also no further than the target's track stays the same (chaser
    position j is decided from target observations 0 .. j - 1). A run that ended sooner (a
    capture) is compared over its length."""
    end = min(len(base[0]), len(other[0]))
    first_target, first_chaser = min(first_target, end), min(first_chaser, end)
    assert np.array_equal(base[0][:first_target], other[0][:first_target])
    assert base[2][: first_target - 1] == other[2][: first_target - 1]
    split = _first_difference(base[0], other[0])
    upto = min(first_chaser, split + 1)
    assert np.array_equal(base[1][:upto], other[1][:upto])
    assert base[3][: upto - 1] == other[3][: upto - 1]


def _later_path_case(algorithm: str, knowledge: str) -> tuple[tuple, tuple, tuple[int, int]]:
    doc = _doc(generate("open", 1, 11)[0], algorithm, knowledge)
    doc["max_iterations"] = 400
    # A static target: the chaser's route is then planned to one fixed point from the start.
    doc["target"]["goal"] = doc["target"]["start"]
    base = _paths(doc)
    chaser = base[1]
    m = int(0.7 * (len(chaser) - 1))
    c = chaser[m]
    blocked = copy.deepcopy(doc)
    blocked["static_obstacles"].append(_circle(c, 1.5))
    g = parse_scenario(blocked).static_obstacles[-1].polygon()
    sr = doc["planner"].get("sensing_range", 10.0)
    firsts = (_first_sensed(base[0], g, sr), _first_sensed(base[1], g, sr))
    assert 5 < min(firsts) < m, (firsts, m)
    return base, _paths(blocked), firsts


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_an_obstacle_on_the_later_path_changes_nothing_before_it_is_sensed(algorithm: str) -> None:
    base, blocked, (k_target, k_chaser) = _later_path_case(algorithm, "sensors")
    # Each robot's positions 0..k were decided from its positions 0..k-1, all out of range of
    # the obstacle, k its own first sighting.
    assert_own_sightings(base, blocked, k_target + 1, k_chaser + 1)
    # ... and the obstacle does matter once sensed (the chaser's path is different).
    assert not np.array_equal(base[1], blocked[1])


def test_under_map_visibility_detours_before_sensing() -> None:
    base, blocked, firsts = _later_path_case("visibility", "map")
    k = min(firsts)
    # The whole map is known from iteration 0: the path changes before the obstacle is in range.
    assert not np.array_equal(base[1][: k + 1], blocked[1][: k + 1])


@pytest.mark.parametrize("algorithm", ["visibility", "predictive"])
def test_a_moving_obstacle_changes_nothing_before_it_is_sensed(algorithm: str) -> None:
    doc = _doc(generate("open", 1, 11)[0], algorithm)
    doc["max_iterations"] = 400
    base = _paths(doc)
    chaser = base[1]
    m = int(0.7 * (len(chaser) - 1))
    c = chaser[m]
    sr = 10.0
    # Coming in from 30 units away at 0.5 per iteration, to cross the chaser's path at m.
    room = doc["room"]
    for heading in range(0, 360, 15):
        h = math.radians(heading)
        v = 0.5 * np.array([math.cos(h), math.sin(h)])
        start = c - v * m
        if room["xmin"] + 3 < start[0] < room["xmax"] - 3 and room["ymin"] + 3 < start[1] < room["ymax"] - 3:
            if min(_dist(base[0][:1], shapely.Point(start)).min(), _dist(chaser[:1], shapely.Point(start)).min()) > sr + 3:
                break
    else:
        raise AssertionError("no approach heading")
    moving = copy.deepcopy(doc)
    moving["dynamic_obstacles"].append({"shape": _circle(start, 1.5), "speed": 0.5, "heading_deg": float(heading)})
    w = World.from_scenario(parse_scenario(moving))
    offs = w.offsets_until(len(chaser))[-1]
    shape = w.dynamic[-1]
    # At iteration j a robot at position j-1 observes the obstacle where it is at j: position
    # j is the first its sighting can change.
    firsts = []
    for path in base[:2]:
        first = len(path)
        for j in range(1, len(path)):
            g = shapely.transform(shape, lambda xy, o=offs[j]: xy + o)
            if g.distance(shapely.Point(path[j - 1])) <= sr:
                first = j
                break
        firsts.append(first)
    assert 5 < min(firsts) < len(chaser), firsts
    got = _paths(moving)
    assert_own_sightings(base, got, firsts[0], firsts[1])


# ------------------------------------------------------------------ the target's goal


@pytest.mark.parametrize("knowledge", ["sensors", "map"])
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_targets_goal_changes_nothing_before_its_track_does(algorithm: str, knowledge: str) -> None:
    # The chaser sees the target's positions, never its goal (the stop hedge of "predictive"
    # weighs where the target may stop without it). Moving the goal on along the same line
    # leaves the target's track the same for a while; up to the first observation that
    # differs, the chaser's moves must be the same bit for bit.
    doc = _doc(generate("open", 1, 11)[0], algorithm, knowledge, "intercept")
    doc["max_iterations"] = 400
    # a target stepping straight at its goal: the same track for either goal until the nearer
    # one is reached (the paper's fitness normalises by the distance to the goal)
    doc["target_planner"]["algorithm"] = "pure-pursuit"
    start, goal = np.array(doc["target"]["start"], float), np.array(doc["target"]["goal"], float)
    room = doc["room"]
    u = (goal - start) / np.hypot(*(goal - start))
    ex = min((room["xmax"] - 2 - goal[0]) / u[0] if u[0] > 0 else (room["xmin"] + 2 - goal[0]) / u[0] if u[0] < 0 else math.inf,
             (room["ymax"] - 2 - goal[1]) / u[1] if u[1] > 0 else (room["ymin"] + 2 - goal[1]) / u[1] if u[1] < 0 else math.inf)
    assert ex > 5.0
    further = copy.deepcopy(doc)
    further["target"]["goal"] = (goal + 0.8 * ex * u).tolist()
    base, moved = _paths(doc), _paths(further)
    n = min(len(base[0]), len(moved[0]))
    differ = np.nonzero(np.any(base[0][:n] != moved[0][:n], axis=1))[0]
    first = int(differ[0]) if differ.size else n  # the first target position that differs
    assert first > 10, first
    # chaser position j is decided from target observations 0 .. j - 1
    assert np.array_equal(base[1][:first + 1], moved[1][:first + 1])
    assert base[3][:first] == moved[3][:first]
    # ... and once the track shows it (the nearer goal reached), the chase does change
    assert first < n and not np.array_equal(base[1], moved[1])


@pytest.mark.parametrize("algorithm", ["predictive", "predictive-pso-ba"])
def test_the_stop_hedge_moves_the_aim_and_reads_no_goal(algorithm: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # The stop hedge (knowledge "map") weighs where a target it sees driving may stop. Here it
    # is at work, moving the aim off the meeting point by more than a step while the target
    # drives on (a chaser behind it); a goal moved further along the same line still changes
    # nothing before the track shows it, and the chase changes after.
    def doc(goal: list[float]) -> dict:
        return _doc({"room": {"xmin": 0.0, "ymin": 0.0, "xmax": 200.0, "ymax": 150.0},
                     "target": {"start": [20.0, 100.0], "goal": goal, "step": 1.0},
                     "chaser": {"start": [5.0, 40.0], "step": 1.5}, "max_iterations": 300, "seed": 2,
                     "target_planner": {"algorithm": "pure-pursuit"}}, algorithm, "map", "intercept")

    hedged = _record_hedges(monkeypatch)
    near = _paths(doc([70.0, 100.0]))
    calls = list(hedged)
    far = _paths(doc([180.0, 100.0]))
    first = _first_difference(near[0], far[0])
    assert first == 51, first  # 50 steps of 1 to the nearer goal, then it stays
    moved = [obs for obs, by in calls if obs <= first and by > 1.5]
    assert len(moved) >= 10, calls
    assert np.array_equal(near[1][: first + 1], far[1][: first + 1])
    assert near[3][:first] == far[3][:first]
    n = min(len(near[1]), len(far[1]))
    assert n > first + 3 and not np.array_equal(near[1][:n], far[1][:n])


def _record_hedges(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, float]]:
    """(target observations so far, how far the stop hedge moved the aim) at each of its calls."""
    from planner_core.planners.predictive import PredictivePlanner

    calls: list[tuple[int, float]] = []
    original = PredictivePlanner._hedge

    def spy(self, view, p, pts, t, q):  # type: ignore[no-untyped-def]
        out = original(self, view, p, pts, t, q)
        calls.append((len(view.target_track), float(np.hypot(*(out - q)))))
        return out

    monkeypatch.setattr(PredictivePlanner, "_hedge", spy)
    return calls


# ------------------------------------------------------------------ the target's route

ROUTE_SPLIT_ROOM = {"xmin": 0.0, "ymin": 0.0, "xmax": 200.0, "ymax": 150.0}


def _route_doc(algorithm: str, knowledge: str, goal: list[float]) -> dict:
    """A target driving 50 units to its route's waypoint (20, 30) -> (70, 30), then to ``goal``;
    the chaser far enough away that it cannot capture before the target turns."""
    doc = {
        "room": ROUTE_SPLIT_ROOM,
        "static_obstacles": [{"type": "rectangle", "min": [95.0, 60.0], "max": [115.0, 95.0]},
                             {"type": "circle", "center": [150.0, 100.0], "radius": 8.0}],
        "target": {"start": [20.0, 30.0], "route": [[70.0, 30.0]], "goal": goal, "step": 1.0},
        "chaser": {"start": [190.0, 140.0], "step": 1.5},
        "max_iterations": 110,
        "seed": 5,
    }
    return _doc(doc, algorithm, knowledge, "intercept")


@pytest.mark.parametrize("knowledge", ["sensors", "map"])
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_targets_route_changes_nothing_before_its_track_does(algorithm: str, knowledge: str) -> None:
    # docs/knowledge.md: the chaser sees positions only, never the route. Two targets with the same first
    # waypoint and different goals after it share their first 40+ positions (the target's
    # planner is handed the same waypoint) and then split; the chaser's moves must be the
    # same bit for bit up to the split, and differ after it.
    left = _paths(_route_doc(algorithm, knowledge, [60.0, 130.0]))
    right = _paths(_route_doc(algorithm, knowledge, [180.0, 20.0]))
    split = _first_difference(left[0], right[0])
    assert 40 <= split < 70, split
    assert np.array_equal(left[1][: split + 1], right[1][: split + 1])
    assert left[3][:split] == right[3][:split]
    n = min(len(left[1]), len(right[1]))
    assert n > split + 5 and not np.array_equal(left[1][:n], right[1][:n])


# ------------------------------------------------------------------ structure


ALLOWED_WORLD_IMPORTERS = {"world", "observer", "simulation", "metrics"}  # the truth's own side


def test_no_planner_module_imports_the_world() -> None:
    offenders = []
    for path in sorted((REPO / "planner_core").rglob("*.py")):
        if ALLOWED_WORLD_IMPORTERS & {path.stem, *path.relative_to(REPO / "planner_core").parts[:-1]}:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = {a.name for a in node.names}
                if node.module == "planner_core.world.truth" or (node.module == "planner_core" and "world" in names):
                    offenders.append(path.name)
            elif isinstance(node, ast.Import) and any(a.name == "planner_core.world.truth" for a in node.names):
                offenders.append(path.name)
    assert offenders == []


def _reaches_world(root: object, depth: int = 4) -> bool:
    """Whether a World instance is reachable from ``root`` through object references."""
    seen: set[int] = set()
    frontier = [root]
    for _ in range(depth):
        nxt = []
        for o in frontier:
            for r in gc.get_referents(o):
                if isinstance(r, World):
                    return True
                if id(r) in seen or isinstance(r, (type, type(gc))) or callable(r) and not hasattr(r, "__dict__"):
                    continue
                seen.add(id(r))
                nxt.append(r)
        frontier = nxt
    return False


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_planners_receive_a_view_that_cannot_reach_the_world(algorithm: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import planner_core.simulation.loop as sim

    received: list[object] = []
    planners: list[object] = []
    real = sim.make_planner

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        pl = real(*args, **kwargs)
        planners.append(pl)
        inner = pl.plan

        def plan(view, p, goal, k):  # type: ignore[no-untyped-def]
            received.append(view)
            return inner(view, p, goal, k)

        pl.plan = plan  # type: ignore[method-assign]
        return pl

    monkeypatch.setattr(sim, "make_planner", spy)
    doc = _doc("crowd", algorithm, aim="intercept")
    doc["max_iterations"] = 40
    run(parse_scenario(doc))
    assert received and all(isinstance(v, View) and not isinstance(v, World) for v in received)
    assert not any(_reaches_world(v) for v in {id(v): v for v in received}.values())
    assert not any(_reaches_world(pl.__dict__) for pl in planners)


# ------------------------------------------------------------------ what a view holds


def test_sensors_knowledge_never_exceeds_the_sensed_discs() -> None:
    """Every static piece a view knows lies within sensing range of a visited position."""
    import planner_core.world.observer as obs_mod

    doc = _doc("paper", "visibility")
    sc = parse_scenario(doc)
    w = World.from_scenario(sc)
    eyes = obs_mod.Observer(w, "sensors", sc.planner.sensing_range)
    path = _paths(doc)[1]
    for k, p in enumerate(path[:80]):
        view = eyes.observe(k, p)
        allowed = shapely.union_all(shapely.buffer(shapely.points(path[: k + 1]), sc.planner.sensing_range, quad_segs=64))
        for g in view.static_geometries():
            assert shapely.difference(g, allowed).area < 1e-9
        # ... and it knows all of every obstacle within range now, but for the disc's rim
        # (an inscribed 64-gon): compare with the truth in 0.998 of the range.
        inner = shapely.Point(p).buffer(0.998 * sc.planner.sensing_range)
        truth = shapely.union_all([shapely.intersection(s, inner) for s in w.static])
        known = shapely.union_all(view.static_geometries() or [shapely.Point()])
        assert shapely.difference(truth, known).area < 1e-6


def test_the_scans_range_disc_is_the_buffer_of_the_position() -> None:
    # the observer builds each scan's disc from one ring round the origin; it must be the
    # buffer of the robot's position to the last bit, vertex order included
    import planner_core.world.observer as obs_mod

    rng = np.random.default_rng(2)
    w = World(Room(-1e4, -1e4, 1e4, 1e4), [])
    for sr in (0.7, 10.0, 33.3):
        eyes = obs_mod.Observer(w, "sensors", sr)
        for scale in (1.0, 100.0, 5000.0):
            for p in rng.uniform(-scale, scale, (300, 2)):
                want = shapely.buffer(shapely.Point(p), sr, quad_segs=16)
                got = eyes.range_disc(p)
                np.testing.assert_array_equal(shapely.get_coordinates(got), shapely.get_coordinates(want))


@pytest.mark.parametrize(("family", "index", "every"), [("maze", 1, 1), ("maze", 1, 7), ("open", 0, 1), ("open", 0, 5)])
def test_known_obstacles_are_the_union_of_everything_remembered(family: str, index: int, every: int) -> None:
    """The view unites each obstacle's pieces incrementally (its union so far with the pieces
    remembered since; started again when the obstacle becomes known whole): asked every
    ``every`` iterations of a chase under sensors (planners ask only when they rebuild, so
    several observations pile up in between), each obstacle's region is the union of its
    remembered pieces, redone from scratch, and within the truth (a long maze chase; an open
    one where an obstacle is remembered in pieces and then becomes known whole)."""
    import planner_core.world.observer as obs_mod

    doc = _doc(generate(family, index + 1, 3)[index], "predictive")
    sc = parse_scenario(doc)
    w = World.from_scenario(sc)
    eyes = obs_mod.Observer(w, "sensors", sc.planner.sensing_range, chaser=True)
    path = _paths(doc)[1]
    truth = shapely.union_all(list(w.static))
    versions, pieces_then_whole, count = set(), False, {}
    for k, p in enumerate(path):
        view = eyes.observe(k, p, path[0])
        owners = view._memory.owners
        now = {i: int((owners == i).sum()) for i in np.unique(owners).tolist()}
        # memory only grows, but for an obstacle becoming whole: its pieces give way to it
        pieces_then_whole |= any(n < count.get(i, 0) for i, n in now.items())
        count = now
        if k % every:
            continue
        view.known_obstacles(scan=False)
        for oid in np.unique(owners).tolist():
            mine = shapely.union_all(view._known.get(oid) or [shapely.Point()])
            again = shapely.union_all(list(view._memory.geoms[owners == oid]))
            assert shapely.symmetric_difference(mine, again).area < 1e-6 * max(again.area, 1.0), (k, oid)
            assert shapely.difference(mine, truth).area < 1e-6
        versions.add(view.static_version)
    assert len(versions) > 4  # knowledge grew many times along the chase
    if family == "open":
        assert pieces_then_whole, "no obstacle was known in pieces and then whole: the restart is untested"


def test_moving_obstacles_out_of_range_are_not_in_the_view() -> None:
    import planner_core.world.observer as obs_mod

    doc = _doc("crowd", "pso-ba")
    sc = parse_scenario(doc)
    w = World.from_scenario(sc)
    sr = sc.planner.sensing_range
    eyes = obs_mod.Observer(w, "sensors", sr)
    p = np.asarray(sc.chaser.start, dtype=float)
    for k in range(30):
        view = eyes.observe(k, p)
        truth_near = [j for j in range(w.n_dynamic)
                      if shapely.transform(w.dynamic[j], lambda c, o=w.offset(k)[j]: c + o).distance(shapely.Point(p)) <= sr]
        assert view.n_dynamic == len(truth_near)
    every = obs_mod.Observer(w, "map", sr)
    assert every.observe(0, p).n_dynamic == w.n_dynamic


def test_velocity_estimate_follows_a_bounce() -> None:
    room = Room(0.0, 0.0, 10.0, 10.0)
    lo, hi = np.array([0.0, 4.0]), np.array([1.0, 5.0])  # a unit box at x in [0, 1]
    o = np.array([[7.5, 0.0]])
    v = np.array([[0.8, 0.3]])
    seen = []
    for k in range(8):
        seen.append((k, o[0].copy()))
        est = estimate_velocity(seen, lo, hi, room)
        o_next, v_next = reflect_step(o, v, lo[None], hi[None], room)
        if len(seen) >= 2:
            # the estimate's prediction is where the obstacle really goes next
            pred, _ = reflect_step(o, est[None, :], lo[None], hi[None], room)
            assert np.allclose(pred, o_next, atol=1e-9), k
        o, v = o_next, v_next


# ------------------------------------------------------------------ aim and bad input


def test_paper_with_intercept_captures_within_90_iterations() -> None:
    d = scenarios.get("paper")
    d["planner"] = {"aim": "intercept"}
    r = run(parse_scenario(d))
    assert r.outcome == "captured" and r.capture_iteration is not None and r.capture_iteration <= 90
    assert r.metrics.chaser.collisions == 0 and r.metrics.target.collisions == 0
    assert r.scenario.planner.aim == "intercept" and r.scenario.planner.knowledge == "sensors"


@pytest.mark.parametrize(("field", "value"), [("knowledge", "oracle"), ("aim", "ahead"), ("knowledge", 3)])
def test_unknown_knowledge_or_aim_is_rejected_naming_the_field(field: str, value: object) -> None:
    for who in ("planner", "target_planner"):
        d = scenarios.get("paper")
        d[who] = {field: value}
        with pytest.raises(ScenarioError) as e:
            parse_scenario(d)
        assert e.value.field == f"{who}.{field}"


def test_sensing_range_must_exceed_the_step_under_sensors() -> None:
    d = scenarios.get("paper")
    d["planner"] = {"sensing_range": 1.5, "wall_distance": 1.0}
    with pytest.raises(ScenarioError) as e:
        parse_scenario(d)
    assert e.value.field == "planner.sensing_range"
    d["planner"]["knowledge"] = "map"  # with the map the range only drives ODA
    parse_scenario(d)


@pytest.mark.parametrize("rule", ["expected", "minimax"])
def test_the_hypotheses_aim_reads_no_route_either(rule: str) -> None:
    # the same proof for predictive's multi-hypothesis aim (planner.hypotheses), which weighs
    # where the target may go next: still from its observed positions only
    docs = [_route_doc("predictive", "map", goal) for goal in ([60.0, 130.0], [180.0, 20.0])]
    for doc in docs:
        doc["planner"]["hypotheses"] = rule
    left, right = (_paths(doc) for doc in docs)
    split = _first_difference(left[0], right[0])
    assert 40 <= split < 70, split
    assert np.array_equal(left[1][: split + 1], right[1][: split + 1])
    n = min(len(left[1]), len(right[1]))
    assert n > split + 5 and not np.array_equal(left[1][:n], right[1][:n])
