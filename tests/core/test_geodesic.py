"""Geodesic distances around static obstacles and the hindsight lower bound (docs/knowledge.md#the-hindsight-lower-bound)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from planner_core.documents import CircleShape, parse_scenario
from planner_core.geometry import geodesic as G
from planner_core.geometry.geodesic import Geodesic, hindsight_lower_bound, outer_reduced
from planner_core.simulation.loop import run

ROOM = (-20.0, -20.0, 40.0, 40.0)
U = Polygon([(0, 0), (10, 0), (10, 10), (8, 10), (8, 2), (2, 2), (2, 10), (0, 10)])


def test_free_straight_line() -> None:
    g = Geodesic([shapely.box(4, 4, 6, 6)], ROOM)
    assert g.distance((0, 0), (10, 0)) == pytest.approx(10.0)
    assert g.shortest_path((0, 0), (10, 0)).tolist() == [[0, 0], [10, 0]]


def test_around_a_box_exact() -> None:
    g = Geodesic([shapely.box(4, -5, 6, 5)], ROOM)
    # over one corner pair: (0,0) -> (4,±5) -> (6,±5) -> (10,0)
    assert g.distance((0, 0), (10, 0)) == pytest.approx(2 * math.hypot(4, 5) + 2)


def test_wall_attached_to_the_room_forces_the_other_side() -> None:
    g = Geodesic([shapely.box(4, -30, 6, 5)], ROOM)  # reaches out of the room below
    path = g.shortest_path((0, 0), (10, 0))
    assert path[1].tolist() == [4, 5] and path[2].tolist() == [6, 5]
    assert g.distance((0, 0), (10, 0)) == pytest.approx(2 * math.hypot(4, 5) + 2)


def test_out_of_a_u_trap_exact() -> None:
    g = Geodesic([U], ROOM)
    # from inside the U, over a top corner of an arm, down the outside, round the bottom
    want = math.hypot(3, 5) + 2 + 10 + math.hypot(5, 5)
    assert g.distance((5, 5), (5, -5)) == pytest.approx(want)


def test_hole_pocket_and_unreachable() -> None:
    frame = shapely.box(0, 0, 10, 10).difference(shapely.box(2, 2, 8, 8))
    g = Geodesic([frame, shapely.box(4, 4, 5, 5)], (-5, -5, 15, 15))
    assert g.distance((3, 3), (7, 7)) == pytest.approx(math.hypot(2, 1) + math.hypot(2, 3))
    assert g.distance((3, 3), (12, 12)) == math.inf
    assert g.distance((4.5, 4.5), (3, 3)) == math.inf  # start inside an obstacle


def test_two_boxes_gap_and_grazing() -> None:
    # two boxes side by side with a gap: the straight line through the gap is free
    g = Geodesic([shapely.box(0, 1, 4, 3), shapely.box(0, -3, 4, -1)], ROOM)
    assert g.distance((-2, 0), (6, 0)) == pytest.approx(8.0)
    # running exactly along an edge is allowed (the geodesic is an infimum)
    g2 = Geodesic([shapely.box(0, 0, 4, 2)], ROOM)
    assert g2.distance((-1, 2), (5, 2)) == pytest.approx(6.0)


def test_circle_between_euclid_and_box() -> None:
    c = CircleShape(type="circle", center=(5.0, 0.0), radius=2.0).polygon()
    g = Geodesic([c], ROOM)
    d = g.distance((0, 0), (10, 0))
    exact = 2 * (math.sqrt(25 - 4) + 2 * math.asin(2 / 5))  # tangent lines + arc
    assert exact <= d <= exact * 1.001


def test_inflated_paths_keep_the_margin() -> None:
    obstacles = [shapely.box(4, -5, 6, 5), CircleShape(type="circle", center=(14.0, 3.0), radius=2.5).polygon()]
    g = Geodesic(obstacles, ROOM, inflate=0.75, reduce_to=16)
    path = g.shortest_path((0, 0), (20, 3))
    assert path is not None
    segs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
    for ob in obstacles:
        assert shapely.distance(segs, ob).min() >= 0.75 - 1e-9


def test_outer_reduced_contains() -> None:
    circle = CircleShape(type="circle", center=(3.0, 4.0), radius=2.0).polygon()
    r = outer_reduced(circle, 16)
    assert len(r.exterior.coords) - 1 == 16
    assert r.buffer(1e-9).covers(circle) and r.area < 1.02 * circle.area
    tri = Polygon([(0, 0), (1, 0), (0, 1)])
    assert outer_reduced(tri) is tri
    assert outer_reduced(U) is U  # not convex


def test_tiling_does_not_change_distances(monkeypatch: pytest.MonkeyPatch) -> None:
    # a comb: one polygon with many vertices (tiled for the visibility tests)
    pts = [(0.0, 0.0), (121.0, 0.0), (121.0, 3.0)]
    for i in range(60, 0, -1):  # teeth [2i - 1, 2i] x [3, 10], gaps (2i, 2i + 1)
        x = 2.0 * i
        pts += [(x, 3.0), (x, 10.0), (x - 1.0, 10.0), (x - 1.0, 3.0)]
    pts += [(0.0, 3.0)]
    comb = Polygon(pts)
    assert comb.is_valid and len(pts) > G._TILE_VERTICES
    room = (-5, -5, 130, 20)
    tiled = Geodesic([comb], room)
    assert len(tiled._test) > 1
    monkeypatch.setattr(G, "_TILE_VERTICES", 10**6)
    whole = Geodesic([comb], room)
    assert len(whole._test) == 1
    for a, b in [((2.5, 8.0), (118.5, 8.0)), ((2.5, 8.0), (60.0, -3.0)), ((-2, 12), (124, 12)), ((40.5, 4), (80.5, 9))]:
        assert tiled.distance(a, b) == pytest.approx(whole.distance(a, b))
    # between two teeth: out over the tooth between them
    assert tiled.distance((2.5, 8.0), (4.5, 8.0)) == pytest.approx(2 * math.hypot(0.5, 2.0) + 1.0)


@pytest.mark.parametrize("family", ["open", "trap", "busy", "maze"])
def test_distance_table_equals_the_search(family: str) -> None:
    # Small graphs answer distance() from an all-pairs table; it must be the A* search's
    # distance (shortest_path's length) on the same graph, bare and inflated, and agree on
    # what is unreachable; a bound longer than the distance changes nothing.
    from planner_core.suites.generators import generate

    rng = np.random.default_rng(11)
    blocked = 0
    for doc in generate(family, 2, 5):
        sc = parse_scenario(doc)
        r = sc.room
        for inflate in (0.0, 0.5):
            g = Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax),
                         inflate=inflate, reduce_to=16)
            assert 0 < g.n_vertices <= G._TABLE_VERTICES
            pts = np.column_stack([rng.uniform(r.xmin, r.xmax, 40), rng.uniform(r.ymin, r.ymax, 40)])
            for a in pts[:3]:
                for b in pts[3:]:
                    path = g.shortest_path(a, b)
                    d = g.distance(a, b)
                    if path is None:
                        assert d == math.inf
                        continue
                    assert d == pytest.approx(G.path_length(path), rel=1e-12, abs=1e-12)
                    assert g.distance(a, b, bound=d * 1.01 + 1e-9) == pytest.approx(d, rel=1e-12)
                    if d > 0.0:
                        assert g.distance(a, b, bound=0.99 * d) == math.inf
                    blocked += len(path) > 2
    assert blocked > 0  # the table was used, not only straight lines


@pytest.mark.parametrize("tabled", [True, False])
def test_first_points_are_first_point_one_by_one(tabled: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    # the batched query answers what first_point answers for each point (NaN where it has
    # none), from the table and from the search; each answer starts a shortest path: from a
    # to it and on by the search's own path is as long as the search's a -> b
    from planner_core.suites.generators import generate

    if not tabled:
        monkeypatch.setattr(G, "_TABLE_VERTICES", 0)
    rng = np.random.default_rng(3)
    doc = generate("maze", 1, 2)[0]
    sc = parse_scenario(doc)
    r = sc.room
    g = Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax), inflate=0.3)
    assert g.tabled is tabled
    pts = np.column_stack([rng.uniform(r.xmin, r.xmax, 60), rng.uniform(r.ymin, r.ymax, 60)])
    a = next(p for p in pts if g.free(p[None, :])[0])
    got = g.first_points(a, pts)
    routed = 0
    for b, f in zip(pts, got, strict=True):
        g._from = None  # each point on its own, from a fresh source row
        one = g.first_point(a, b)
        if one is None:
            assert np.isnan(f).all()
            assert g.shortest_path(a, b) is None
            continue
        assert f.tolist() == one.tolist()
        path = g.shortest_path(a, b)
        assert path is not None
        rest = g.shortest_path(f, b)
        assert rest is not None
        assert math.hypot(*(f - a)) + G.path_length(rest) == pytest.approx(G.path_length(path), rel=1e-9)
        routed += len(path) > 2
    assert routed > 5  # most answers are a vertex round an obstacle, not b itself
    # none, none free, and from a point inside an obstacle: NaN rows of the asked shape
    inside = np.array([[p.x, p.y] for p in (sc.static_obstacles[0].polygon().representative_point(),)])
    assert g.first_points(a, np.zeros((0, 2))).shape == (0, 2)
    assert np.isnan(g.first_points(a, np.repeat(inside, 3, axis=0))).all()
    assert np.isnan(g.first_points(inside[0], pts)).all()


# ----------------------------------------------------------------- the lower bound (docs/knowledge.md)


def test_lower_bound_static_target_exact() -> None:
    free = Geodesic([], ROOM)
    assert hindsight_lower_bound(free, (0, 0), [(10, 0)] * 20, 1.5, 2.0) == 6  # ceil(8 / 1.5)
    assert hindsight_lower_bound(free, (0, 0), [(10, 0)] * 20, 2.0, 2.0) == 4  # 8 / 2 exactly
    walled = Geodesic([shapely.box(4, -5, 6, 5)], ROOM)
    d = 2 * math.hypot(4, 5) + 2
    assert hindsight_lower_bound(walled, (0, 0), [(10, 0)] * 20, 1.5, 2.0) == math.ceil((d - 2) / 1.5)
    assert hindsight_lower_bound(free, (0, 0), [(1, 0)] * 3, 1.5, 2.0) == 0  # captured at the start
    assert hindsight_lower_bound(free, (0, 0), [(10, 0)] * 3, 1.5, 2.0) is None  # trajectory too short


def test_lower_bound_moving_target_exact() -> None:
    free = Geodesic([], ROOM)
    traj = [(20.0 - k, 0.0) for k in range(30)]  # comes straight at the chaser, 1 per iteration
    assert hindsight_lower_bound(free, (0, 0), traj, 1.0, 0.0) == 10  # 20 - k <= k
    away = [(5.0 + 0.5 * k, 0.0) for k in range(40)]  # runs away at half the chaser's speed
    assert hindsight_lower_bound(free, (0, 0), away, 1.0, 1.0) == 8  # 5 + k/2 <= k + 1
    # behind a wall: the target drives along it; the bound follows the detour
    walled = Geodesic([shapely.box(4, -5, 6, 5)], ROOM)
    traj2 = [(10.0, 0.0 + 0.2 * k) for k in range(60)]
    k = hindsight_lower_bound(walled, (0, 0), traj2, 1.0, 0.5)
    assert walled.distance((0, 0), traj2[k]) <= k + 0.5 + 1e-9
    assert all(walled.distance((0, 0), traj2[j]) > j + 0.5 for j in range(k))


@pytest.mark.parametrize("planner", ["pso-ba", "visibility"])
def test_lower_bound_never_exceeds_an_actual_capture(planner: str, paper_doc, trap_doc) -> None:
    for doc in (paper_doc, trap_doc):
        doc = {**doc, "planner": {"algorithm": planner}}
        sc = parse_scenario(doc)
        res = run(sc)
        assert res.outcome == "captured"
        r = sc.room
        geo = Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax))
        lb = hindsight_lower_bound(geo, sc.chaser.start, res.trajectories.target, sc.chaser.step, sc.capture_radius)
        assert lb is not None and 1 <= lb <= res.capture_iteration


@pytest.fixture
def paper_doc() -> dict:
    from planner_core import scenarios

    return scenarios.get("paper")


@pytest.fixture
def trap_doc() -> dict:
    from planner_core.suites.generators import generate

    return generate("trap", 1, 3)[0]
