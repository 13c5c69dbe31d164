"""The ``predictive`` planners (the straight step and the PSO–BA pick), part by part: prediction, meeting point, route, moving obstacles,
the PSO–BA pick over its fitness; and the whole chase (safety by the independent recount,
determinism, both ``aim`` values)."""

from __future__ import annotations

import copy
import dataclasses
import math

import independent_geometry as ig
import numpy as np
import pytest
import shapely

from planner_core import parse_scenario
from planner_core.geometry.obstacles import Room
from planner_core.paper.optimiser import PsoBaConfig
from planner_core.planners import prediction as P
from planner_core.planners import predictive as PR
from planner_core.simulation.loop import run
from planner_core.suites.generators import generate
from planner_core.world.view import Observation, View

ROOM = Room(-50.0, -50.0, 50.0, 50.0)


def _view(statics: list[object], track: list[tuple[float, float]], p: tuple[float, float],
          knowledge: str = "map") -> View:
    """A chaser's view that knows ``statics`` whole and has observed the target at ``track``."""
    v = View(ROOM, knowledge, 10.0)
    for k, t in enumerate(track):
        v.observe(Observation(k=k, position=np.asarray(p, float), target=np.asarray(t, float),
                              remember=[(i, g) for i, g in enumerate(statics)] if k == 0 else ()))
    return v


def _planner(step: float, **settings: object) -> PR.PredictivePlanner:
    """A "predictive-pso-ba" planner (``settings``: its Params and the common knowledge,
    sensing_range, hard_margin)."""
    common = {k: settings.pop(k) for k in ("knowledge", "sensing_range", "hard_margin") if k in settings}
    return PR.PredictivePsoBa(PR.PredictiveParams(**settings), step=step, start=np.zeros(2), goal=np.zeros(2),
                                rng=np.random.default_rng(0), sensing_range=float(common.get("sensing_range", 10.0)),
                                hard_margin=float(common.get("hard_margin", 0.05)), knowledge=str(common.get("knowledge", "sensors")))


# ----------------------------------------------------------------------------- prediction


def test_prediction_of_a_straight_target_is_a_straight_line() -> None:
    track = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5]])
    m = P.estimate_motion(track)
    assert m.speed == pytest.approx(math.hypot(1.0, 0.5))
    assert m.heading == pytest.approx(math.atan2(0.5, 1.0))
    assert m.turn == 0.0
    pts = P.predict(m, 10, ROOM, np.zeros((0, 4)), 0.5)
    t = np.arange(11)[:, None]
    np.testing.assert_allclose(pts, track[-1] + t * np.array([1.0, 0.5]), atol=1e-9)


def test_prediction_of_a_turning_target_follows_the_arc() -> None:
    turn = math.radians(10.0)
    h = np.arange(8) * turn
    track = np.concatenate([[[0.0, 0.0]], np.cumsum(np.stack([np.cos(h), np.sin(h)], axis=1), axis=0)])
    m = P.estimate_motion(track)
    assert m.speed == pytest.approx(1.0)
    assert m.turn == pytest.approx(turn)
    pts = P.predict(m, 6, ROOM, np.zeros((0, 4)), 0.5)
    # by hand: heading grows by turn · decay^(t-1) per iteration, one unit step each
    x, heading, w = track[-1].copy(), h[-1], turn
    for t in range(1, 7):
        heading += w
        w *= P.TURN_DECAY
        x = x + np.array([math.cos(heading), math.sin(heading)])
        np.testing.assert_allclose(pts[t], x, atol=1e-9)
    # a wiggle is not a turn
    wiggle = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.0], [3.0, 0.1], [4.0, 0.0], [5.0, 0.1]])
    assert P.estimate_motion(wiggle).turn == 0.0


def test_prediction_of_a_straightening_target_stops_turning() -> None:
    # a target straightening out along a wall: each heading change half the last (what the
    # paper's obstacle avoidance does as it aligns with the wall), 40° in all
    changes = math.radians(20.0) * 0.5 ** np.arange(14)
    h = math.radians(90.0) + np.concatenate([[0.0], np.cumsum(changes)])
    steps = np.stack([np.cos(h), np.sin(h)], axis=1)
    truth = np.concatenate([[[0.0, 0.0]], np.cumsum(steps, axis=0)])
    seen, future = truth[:6], truth[6:]
    m = P.estimate_motion(seen)
    assert m.decay == pytest.approx(0.5)
    pts = P.predict(m, len(future), ROOM, np.zeros((0, 4)), 0.5)
    # the prediction keeps to the true continuation (it stops turning) ...
    err = np.hypot(*(pts[1:] - future).T)
    assert err.max() < 0.05
    # ... where the old estimate (the window's mean turn, decaying by TURN_DECAY) runs off it
    seen_headings = h[:5]  # the 5 displacements of ``seen``
    arc = P.predict(P.Motion(m.position, m.speed, m.heading, float(np.diff(seen_headings).mean()), P.TURN_DECAY),
                    len(future), ROOM, np.zeros((0, 4)), 0.5)
    assert np.hypot(*(arc[1:] - future).T).max() > 1.0


def _direction(v: np.ndarray) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def test_first_aim_in_the_middle_of_the_room_points_at_the_target() -> None:
    # the room is symmetric about the line through chaser and target: head along it, and as
    # far as the meeting points are on average (beyond the target: it will have moved)
    p, t0 = np.array([-30.0, 0.0]), np.zeros(2)
    q = P.first_aim(p, t0, ROOM, 1.5, 0.5)
    assert abs(q[1]) < 1e-9
    assert q[0] > t0[0]
    with pytest.raises(ValueError, match="speed"):
        P.first_aim(p, t0, ROOM, 1.5, 0.5, speed=1.0)


def test_first_aim_leans_where_a_goal_anywhere_in_the_room_sends_the_target() -> None:
    # the target next to the top wall, the chaser level with it on the left: most of the room
    # (so most goals) lies below, so the first move leans down from the straight line
    p, t0, step, speed = np.array([-40.0, 45.0]), np.array([0.0, 45.0]), 1.5, P.PRIOR_SPEED
    q = P.first_aim(p, t0, ROOM, step, 0.5)
    assert _direction(q - p) < -2.0
    # independently: goals drawn uniformly over the room, the same straight-line meeting point
    # for each goal's heading (found by bisection on the time), unit vectors averaged
    rng = np.random.default_rng(0)
    goals = rng.uniform(ROOM.xmin, ROOM.xmax, (4000, 2))
    total = np.zeros(2)
    for g in goals:
        u = (g - t0) / np.hypot(*(g - t0))
        x = (np.array([ROOM.xmax, ROOM.ymax]) - t0) / np.where(u > 0, u, np.inf)
        y = (np.array([ROOM.xmin, ROOM.ymin]) - t0) / np.where(u < 0, u, -np.inf)
        wall = min(np.min(np.where(x > 0, x, np.inf)), np.min(np.where(y > 0, y, np.inf)))
        lo, hi = 0.0, 1e4
        for _ in range(80):  # the first t with |T(t) − p| ≤ step · t + radius
            mid = 0.5 * (lo + hi)
            tm = t0 + u * min(speed * step * mid, wall)
            lo, hi = (lo, mid) if np.hypot(*(tm - p)) <= step * mid + 0.5 else (mid, hi)
        m = t0 + u * min(speed * step * hi, wall)
        total += (m - p) / np.hypot(*(m - p))
    assert _direction(q - p) == pytest.approx(_direction(total), abs=1.5)


def test_first_move_under_map_goes_round_the_wall_to_where_the_target_can_be_met() -> None:
    # a wall from the room's west side to x = 30 between chaser (below) and target (above):
    # the straight-line prior points north into the wall, but every way to the target's side
    # leaves round the wall's east end, so the first step heads for that corner
    wall = shapely.box(-50.0, -2.0, 30.0, 2.0)
    p, t0 = np.array([-30.0, -20.0]), np.array([-30.0, 20.0])
    pl = _planner(1.5, knowledge="map")
    pl.capture_radius = 0.5
    q = pl.aim(_view([wall], [tuple(t0)] * 2, tuple(p)), p, t0)
    corner = math.degrees(math.atan2(-2.0 - p[1], 30.0 - p[0]))  # the wall's end, seen from p
    assert _direction(q - p) == pytest.approx(corner, abs=2.0)
    assert np.hypot(*(q - p)) == pytest.approx(1.5)
    assert not shapely.intersects(shapely.LineString([p, q]), wall)
    # the straight-line prior alone would have headed into the wall
    assert abs(_direction(P.first_aim(p, t0, ROOM, 1.5, 0.5) - p) - corner) > 45.0


def test_first_move_under_map_with_nothing_in_the_way_is_the_straight_line_prior() -> None:
    # an obstacle out of every way (a box in the far corner): the same heading as the prior's
    box = shapely.box(40.0, -50.0, 50.0, -40.0)
    p, t0 = np.array([-40.0, 45.0]), np.array([0.0, 45.0])
    pl = _planner(1.5, knowledge="map")
    pl.capture_radius = 0.5
    q = pl.aim(_view([box], [tuple(t0)] * 2, tuple(p)), p, t0)
    assert np.hypot(*(q - p)) == pytest.approx(1.5)  # a step, not the prior's far point: the routes were asked
    assert _direction(q - p) == pytest.approx(_direction(P.first_aim(p, t0, ROOM, 1.5, 0.5) - p), abs=1e-6)


def test_first_move_uses_the_prior_and_a_target_seen_staying_is_headed_for() -> None:
    pl = _planner(1.5)
    pl.capture_radius = 0.5
    t0 = np.array([0.0, 45.0])
    p = (-40.0, 45.0)
    first = _view([], [(0.0, 45.0)] * 2, p)  # iteration 1: the target has not had a move yet
    np.testing.assert_allclose(pl.aim(first, np.array(p), t0), P.first_aim(np.array(p), t0, ROOM, 1.5, 0.5))
    assert abs(pl.aim(first, np.array(p), t0)[1] - 45.0) > 0.5
    stayed = _view([], [(0.0, 45.0)] * 3, p)  # it had one, and did not move: it is still
    np.testing.assert_allclose(pl.aim(stayed, np.array(p), t0), t0)
    # a prior pointing into a known obstacle is not headed for: the target is
    q = P.first_aim(np.array(p), t0, ROOM, 1.5, 0.5)
    wall = shapely.Point(q).buffer(3.0)
    walled = _view([wall], [(0.0, 45.0)] * 2, p)
    pl2 = _planner(1.5)
    pl2.capture_radius = 0.5
    np.testing.assert_allclose(pl2.aim(walled, np.array(p), t0), t0)


def test_prediction_follows_a_corridor_and_stops_at_its_end() -> None:
    # a corridor along x between two walls, closed at x = 20; the target heads 30° into its
    # upper wall
    walls = [shapely.box(-40, 2, 20, 3), shapely.box(-40, -3, 20, -2), shapely.box(20, -3, 21, 3)]
    edges = P.static_edges(walls)
    assert edges.shape == (12, 4)
    m = P.Motion(np.array([-30.0, 0.0]), 1.0, math.radians(30.0), 0.0)
    pts = P.predict(m, 200, ROOM, edges, 0.5)
    inside = shapely.contains_xy(shapely.box(-40, -1.5, 19.5, 1.5), pts[:, 0], pts[:, 1])
    assert inside.all(), "the prediction left the corridor (through a wall)"
    # it slid along the corridor, then stopped before the end wall (a head-on wall is a fork)
    assert 17.0 < pts[-1, 0] < 19.5
    assert np.all(pts[-20:] == pts[-1])
    # with nothing known, the same motion is a straight line through where the walls are
    free = P.predict(m, 200, ROOM, np.zeros((0, 4)), 0.5)
    assert free[10, 1] > 4.0


@pytest.mark.parametrize("where", ["obstacle", "room wall"])
def test_a_wall_met_head_on_is_a_fork_whatever_the_sign_of_a_negligible_turn(where: str) -> None:
    # heading straight at a long wall (an obstacle's face, or the room's own wall): which way
    # the target goes along it is not in its past, so the prediction stops before the wall,
    # the same for a turn of +1e-9 and -1e-9 per iteration (a 15-degree ladder of small
    # deflections used to creep up to the wall and slide off the side the sign picked)
    walls = [shapely.box(20, -45, 21, 45)] if where == "obstacle" else []
    edges = P.static_edges(walls) if walls else np.zeros((0, 4))
    face = 20.0 if where == "obstacle" else ROOM.xmax
    for margin in (0.5, 2.0):
        for x0 in np.arange(0.0, 1.0, 0.1):  # where the steps end short of the wall
            for turn in (0.0, 1e-9, -1e-9):
                pts = P.predict(P.Motion(np.array([x0, 0.0]), 1.0, 0.0, turn), 100, ROOM, edges, margin,
                                head_on_fork=True)
                assert face - margin - 1.0 <= pts[-1, 0] <= face - margin, (margin, x0, turn)
                assert abs(pts[-1, 1]) < 1.0, f"slid along the wall from x0={x0:.1f} (margin {margin}, turn {turn})"
                assert np.all(pts[-20:] == pts[-1]), "a wall met head-on is a fork: the prediction stops"
    # without the rule (the default), the side of the slide is the sign of the negligible turn
    m0 = P.Motion(np.array([0.7, 0.0]), 1.0, 0.0, 1e-9)
    up = P.predict(m0, 100, ROOM, edges, 0.5)[-1, 1]
    down = P.predict(dataclasses.replace(m0, turn=-1e-9), 100, ROOM, edges, 0.5)[-1, 1]
    assert up > 20.0 and down < -20.0
    # met obliquely (30 degrees off its normal) the side is plain: it slides along the wall
    m = P.Motion(np.array([0.0, 0.0]), 1.0, math.radians(30.0), 0.0)
    pts = P.predict(m, 100, ROOM, edges, 0.5, head_on_fork=True)
    assert pts[-1, 1] > 20.0 and face - 1.5 < pts[-1, 0] < face
    # a target seen turning (3 degrees per iteration, fading) says the side: by the time it
    # meets the wall its predicted turn has faded under 1 degree, yet it slides the way it turns
    for sign in (1.0, -1.0) if where == "obstacle" else ():
        m = P.Motion(np.array([-10.0, 0.0]), 1.0, sign * math.radians(-26.0), sign * math.radians(3.0))
        y_end = P.predict(m, 100, ROOM, edges, 0.5, head_on_fork=True)[-1, 1]
        assert sign * y_end > 20.0, (sign, y_end)


@pytest.mark.parametrize("knowledge", ["sensors", "map"])
def test_the_planner_takes_a_head_on_wall_for_a_fork_under_sensors_only(knowledge: str) -> None:
    # a target driving straight at a long wall, its steps ending where the small turns would
    # creep up to the wall: under "sensors" the chaser's prediction stops before the wall,
    # under "map" it slides off along it (measured no better there: prediction module doc)
    wall = shapely.box(20, -45, 21, 45)
    track = [(0.7 + i, 0.0) for i in range(6)]
    v = _view([wall], track, (-30.0, 0.0), knowledge=knowledge)
    planner = _planner(1.5, knowledge=knowledge)
    planner._sync(v)
    pts, speed = planner.predicted_track(v, 100)
    assert speed == pytest.approx(1.0)
    if knowledge == "sensors":
        assert 18.0 < pts[-1, 0] < 20.0 and abs(pts[-1, 1]) < 1.0
    else:
        assert abs(pts[-1, 1]) > 20.0


def test_free_heading_is_the_last_step_taken_in_the_open() -> None:
    # east in the open, then north along a wall at x = 10 (its west face 1 away)
    wall = shapely.box(10, -20, 11, 20)
    edges = P.static_edges([wall])
    track = np.array([[float(x), -10.0] for x in range(-10, 10)] + [[9.0, float(y)] for y in range(-9, 15)])
    assert P.free_heading(track, edges, ROOM, 4.0) == pytest.approx(0.0)
    # the steps along the wall are not in the open, nor are the ones nearing it
    assert math.isnan(P.free_heading(track, edges, ROOM, 4.0, back=25))
    assert math.isnan(P.free_heading(track[:1], edges, ROOM, 4.0))


def test_free_heading_needs_steps_in_a_row_going_straight() -> None:
    # in the open, weaving 20° left and right of east: no step goes on the way the last went
    zig = np.cumsum([[0.0, 0.0]] + [[math.cos(a), math.sin(a)] for a in [math.radians(20), -math.radians(20)] * 10],
                    axis=0)
    assert math.isnan(P.free_heading(zig, np.zeros((0, 4)), ROOM, 4.0))
    assert P.free_heading(zig, np.zeros((0, 4)), ROOM, 4.0, run=1) == pytest.approx(-math.radians(20))
    # three straight steps north-east end the weave: that is the heading
    on = np.vstack([zig, zig[-1] + np.cumsum([[math.sqrt(0.5)] * 2] * 3, axis=0)])
    assert P.free_heading(on, np.zeros((0, 4)), ROOM, 4.0) == pytest.approx(math.pi / 4)


def test_a_prediction_along_a_wall_takes_the_preferred_heading_past_its_end() -> None:
    wall = shapely.box(10, -20, 11, 20)
    edges = P.static_edges([wall])
    m = P.Motion(np.array([9.0, 10.0]), 1.0, math.pi / 2.0, 0.0, prefer=0.0)
    pts = P.predict(m, 60, ROOM, edges, 0.5)
    assert not shapely.intersects_xy(wall, pts[:, 0], pts[:, 1]).any()
    # it goes on north while the wall is in its way (east is blocked), then east past its end
    beside = pts[pts[:, 1] < 19.5]
    assert np.all(beside[:, 0] < 10.0)
    far = pts[-1]
    assert far[0] > 30.0 and 20.0 < far[1] < 25.0
    # without a preferred heading it goes on north
    plain = P.predict(P.Motion(np.array([9.0, 10.0]), 1.0, math.pi / 2.0, 0.0), 60, ROOM, edges, 0.5)
    assert np.all(np.abs(plain[:, 0] - 9.0) < 1e-9) and plain[-1, 1] > 45.0  # up to the room's wall


@pytest.mark.parametrize(("setting", "knowledge", "resume"), [(True, "map", True), (False, "map", False),
                                                            (True, "sensors", False)])
def test_the_predicted_target_resumes_its_open_heading_past_a_wall_it_slides_along(setting: bool, knowledge: str,
                                                                                   resume: bool) -> None:
    # east in the open, then north along the west face of a wall (x = 10..11, y = -20..20)
    wall = shapely.box(10, -20, 11, 20)
    track = [(float(x), -30.0) for x in range(-30, 8)] + [(8.0 + 0.1 * i, -30.0 + 2.0 * i / 2.0) for i in range(1, 6)]
    track += [(8.5, y) for y in np.arange(-24.0, 10.0, 1.0)]
    view = _view([wall], track, (-40.0, 40.0), knowledge=knowledge)
    pl = _planner(1.5, resume_heading=setting, knowledge=knowledge)
    pl._sync(view)
    pts, speed = pl.predicted_track(view, 60)
    assert speed == pytest.approx(1.0)
    assert not shapely.intersects_xy(wall, pts[:, 0], pts[:, 1]).any()
    if resume:
        # past the wall's north end (y = 20) it heads east again, as it went in the open
        assert pts[-1, 0] > 25.0 and 20.0 < pts[-1, 1] < 26.0
    else:
        assert np.all(pts[:, 0] < 10.0) and pts[-1, 1] > 45.0  # on north to the room's wall


# ----------------------------------------------------------------------------- meeting point


def test_meeting_point_by_hand_without_obstacles() -> None:
    # target from (0, 0) along +x at 1 per iteration, chaser at (10, 10) with step 2:
    # |(t − 10, −10)| ≤ 2t first holds at t = 6 (t = 5: 11.18 > 10; t = 6: 10.77 ≤ 12)
    pts = np.stack([np.arange(50.0), np.zeros(50)], axis=1)
    t, q = PR.meeting_point(lambda a, b, bound: float(np.hypot(*(b - a))), np.array([10.0, 10.0]), pts, 2.0, 1.0)
    assert t == 6
    np.testing.assert_allclose(q, [6.0, 0.0])
    # within a capture radius of 1: t = 5 (11.18 ≤ 11)
    assert PR.meeting_point(lambda a, b, bound: float(np.hypot(*(b - a))), np.array([10.0, 10.0]), pts, 2.0, 1.0,
                            radius=1.3)[0] == 5


def test_meeting_point_is_measured_round_known_obstacles() -> None:
    # a wall y ∈ [4.9, 5.1], x ≤ 5 between the chaser (0, 10) and the target's line y = 0; by
    # hand: the geodesic to (t, 0), t ≥ 5, bends at the wall's top corner (5, 5.1) only (from
    # there the way down to (t, 0) clears the bottom corner): √(25 + 4.9²) + √((t − 5)² + 5.1²)
    # ≤ 2t first holds at t = 7 (t = 6: 12.198 > 12; t = 7: 12.479 ≤ 14); the straight line
    # (ignoring the wall) would say t = 6.
    wall = shapely.box(-30.0, 4.9, 5.0, 5.1)
    view = _view([wall], [(-1.0, 0.0), (0.0, 0.0)], (0.0, 10.0))
    pl = _planner(2.0)
    pl._sync(view)
    np.testing.assert_allclose(pl.aim(view, np.array([0.0, 10.0]), np.zeros(2)), [7.0, 0.0], atol=1e-9)
    d6 = math.hypot(5, 4.9) + math.hypot(1, 5.1)
    assert pl.distance(view, np.array([0.0, 10.0]), np.array([6.0, 0.0])) == pytest.approx(d6, rel=1e-9)
    free = _view([], [(-1.0, 0.0), (0.0, 0.0)], (0.0, 10.0))
    pl2 = _planner(2.0)
    pl2._sync(free)
    np.testing.assert_allclose(pl2.aim(free, np.array([0.0, 10.0]), np.zeros(2)), [6.0, 0.0], atol=1e-9)


def test_meeting_point_hint_never_changes_the_answer() -> None:
    # A hint only saves geodesic searches. Checked against brute force (every index's exact
    # geodesic round one wall, no bounds, no skipping) for hints
    # that are right, early, late and far off, chaser behind the wall.
    from planner_core.geometry.geodesic import Geodesic

    wall = shapely.box(-30.0, 4.9, 5.0, 5.1)
    g = Geodesic([wall], (ROOM.xmin, ROOM.ymin, ROOM.xmax, ROOM.ymax))
    rng = np.random.default_rng(7)
    tried = 0
    for _ in range(60):
        speed = float(rng.uniform(0.3, 1.2))
        heading = float(rng.uniform(-np.pi, np.pi))
        start = np.array([rng.uniform(-20, 20), rng.uniform(-20, 2)])
        pts = start + speed * np.arange(80)[:, None] * np.array([math.cos(heading), math.sin(heading)])
        pts = np.clip(pts, -49.0, 49.0)
        if shapely.LineString(pts).distance(wall) < 0.1:
            continue  # a predicted track never enters a known obstacle (the rollout keeps clear)
        p = np.array([rng.uniform(-20, 20), rng.uniform(8, 30)])
        step = float(rng.uniform(1.0, 2.0))

        def dist(a: np.ndarray, b: np.ndarray, bound: float) -> float:
            d = g.distance(a, b)
            return d if d <= bound else math.inf

        brute = [i for i in range(len(pts)) if g.distance(p, pts[i]) <= i * step + 1.0 + 1e-9]
        if not brute:
            continue
        want = PR.meeting_point(dist, p, pts, step, speed, 1.0)
        assert want[0] == brute[0]
        for hint in {brute[0], brute[0] - 1, brute[0] + 1, brute[0] + 9, brute[0] - 9, 0, len(pts) - 1}:
            got = PR.meeting_point(dist, p, pts, step, speed, 1.0, hint=hint)
            assert got[0] == want[0], (hint, got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
        tried += 1
    assert tried >= 10


# ----------------------------------------------------------------------------- the stop hedge


def test_stop_mass_is_the_uniform_goal_prior_along_the_track() -> None:
    # Checked by a Riemann sum: density ∝ (d0 + s) over the track's arc length, each sample
    # to the first candidate at or past it, the rest of the track to the last candidate.
    rng = np.random.default_rng(3)
    pts = np.cumsum(np.concatenate([[[0.0, 0.0]], rng.uniform(-1, 1, (40, 2))]), axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    d0 = 7.5
    cand = PR.hedge_candidates(25, 8)
    assert cand[-1] == 25 and len(cand) == 8 and np.all(np.diff(cand) > 0) and cand[0] > 0
    x = np.linspace(0.0, s[-1], 400001)[:-1] + s[-1] / 800000  # midpoints
    dens = (d0 + x) * (s[-1] / 400000)
    owner = np.minimum(np.searchsorted(s[cand], x, side="left"), len(cand) - 1)
    want = np.bincount(owner, weights=dens, minlength=len(cand))
    np.testing.assert_allclose(PR.stop_mass(s, cand, d0), want, rtol=1e-4)  # a bin edge splits a sample


def test_hedge_picks_the_least_expected_first_order_loss_under_its_prior() -> None:
    # Brute force, written apart from the code: stops sampled finely along the track up to
    # ``reach`` with density ∝ (d0 + s), each sending the chaser to the first candidate at or
    # past it, the rest of the track to the meeting point; the expected first-order loss
    # 1 − e · e_c of heading for each candidate c. The pick is its minimiser, for a prior
    # near the chaser's start, a flat one (d0 huge) and one cut short by the room (reach):
    # three different picks, so each part of the prior decides.
    pts = np.stack([np.minimum(np.arange(150.0), 100.0), np.zeros(150)], axis=1)
    p = np.array([-20.0, -40.0])
    t, _ = PR.meeting_point(lambda a, b, bound: float(np.hypot(*(b - a))), p, pts, 2.0, 1.0)
    cand = PR.hedge_candidates(t)
    picks = set()
    for d0, reach in [(0.0, math.inf), (1e6, math.inf), (0.0, 12.0)]:
        end = min(100.0, reach)
        x = np.linspace(0.0, end, 200001)[1:]
        w = d0 + x
        goes_to = cand[np.minimum(np.searchsorted(cand.astype(float), x - 1e-12), len(cand) - 1)]
        goes_to = np.where(x > t, t, goes_to)
        e = (pts[cand] - p) / np.hypot(*(pts[cand] - p).T)[:, None]
        hyp = (pts[goes_to] - p) / np.hypot(*(pts[goes_to] - p).T)[:, None]
        loss = [float((w * (1.0 - hyp @ ec)).sum()) for ec in e]
        want = int(cand[int(np.argmin(loss))])
        got = PR.hedge(p, pts, t, d0, cand, reach)
        assert got == want, (d0, reach, got, want)
        picks.add(got)
    assert len(picks) == 3


def test_room_exit_is_where_the_ray_leaves_the_room() -> None:
    a = np.array([10.0, -20.0])
    for ang in np.linspace(0.0, 2.0 * np.pi, 37):
        u = np.array([math.cos(ang), math.sin(ang)])
        d = float(P.room_exit(ROOM, a, u)[0])
        q = a + d * u
        # on the room's boundary (shapely), and every point before it inside
        assert shapely.box(ROOM.xmin, ROOM.ymin, ROOM.xmax, ROOM.ymax).exterior.distance(shapely.Point(q)) < 1e-9
        assert shapely.box(ROOM.xmin, ROOM.ymin, ROOM.xmax, ROOM.ymax).contains(shapely.Point(a + 0.999 * d * u))


def _chase_a_stopping_target(p0: tuple[float, float], stop: float, hedged: bool, v: float = 1.0,
                             step: float = 2.0, first_seen: float = -10.0, end: float = 100.0,
                             radius: float = 1.0) -> int:
    """The capture iteration of a chaser at ``p0`` heading each iteration for the meeting point
    (or, ``hedged``, the stop hedge's pick) of a target driving +x from the origin at ``v``
    that stops at x = ``stop`` (first seen at x = ``first_seen``; its predicted track ends at
    x = ``end``, where the room does); a target seen not to move is headed for."""
    p = np.array(p0, dtype=float)
    x = 0.0
    for k in range(1, 400):
        nx = min(x + v, stop)
        moved, x = nx > x + 1e-12, nx
        target = np.array([x, 0.0])
        if np.hypot(*(target - p)) <= radius:
            return k
        q = target
        if moved:
            pts = np.stack([np.minimum(x + np.arange(200.0) * v, end), np.zeros(200)], axis=1)
            t, q = PR.meeting_point(lambda a, b, bound: float(np.hypot(*(b - a))), p, pts, step, v, radius)
            if hedged and t >= 2:
                q = pts[PR.hedge(p, pts, t, x - first_seen, PR.hedge_candidates(t))]
        d = q - p
        p = q.copy() if np.hypot(*d) <= step else p + step * d / np.hypot(*d)
        if np.hypot(*(target - p)) <= radius:
            return k
    return 400


def test_hedge_catches_a_target_stopping_at_an_unknown_goal_sooner_on_average() -> None:
    # Closed loop, as the planner runs it (re-planned every iteration on what has been seen):
    # a target whose goal, where it stops, is anywhere on its track, with the prior's density
    # (∝ distance from where it was first seen). Averaged over 100 stops, the hedge catches it
    # sooner than heading for the meeting point, and sooner more often than later.
    stops = np.linspace(0.5, 100.0, 100)
    w = stops + 10.0
    for p0 in [(-20.0, -60.0), (0.0, -60.0)]:
        meet = np.array([_chase_a_stopping_target(p0, s, False) for s in stops])
        hedged = np.array([_chase_a_stopping_target(p0, s, True) for s in stops])
        assert (w * hedged).sum() / w.sum() < (w * meet).sum() / w.sum() - 0.01
        assert (hedged < meet).sum() >= 3 and (hedged < meet).sum() > (hedged > meet).sum()


def test_hedge_is_used_under_map_only_and_only_in_sight() -> None:
    track = [(-3.0, 0.0), (-2.0, 0.0), (-1.0, 0.0), (0.0, 0.0)]
    p = np.array([-20.0, -40.0])  # behind the target
    meet = {}
    for knowledge in ("map", "sensors"):
        pl = _planner(2.0, knowledge=knowledge)
        view = _view([], track, tuple(p), knowledge)
        pl._sync(view)
        meet[knowledge] = (pl.aim(view, p, np.zeros(2)), pl._meet_time)
    # the same meeting time; under "sensors" the aim is the meeting point, under "map" a
    # point of the predicted track before it (hedged against a stop)
    assert meet["map"][1] == meet["sensors"][1]
    t = meet["sensors"][1] - (len(track) - 1)
    np.testing.assert_allclose(meet["sensors"][0], [t, 0.0], atol=1e-9)
    assert abs(meet["map"][0][1]) < 1e-9 and 0.0 < meet["map"][0][0] < t - 0.5
    # a known obstacle hiding part of the track from the chaser: no hedge (its directions
    # are straight lines), the meeting point
    wall = shapely.box(-3.0, -12.0, 1.0, -10.0)
    assert not shapely.LineString([p, (6.0, 0.0)]).disjoint(wall)
    pl = _planner(2.0, knowledge="map")
    view = _view([wall], track, tuple(p), "map")
    pl._sync(view)
    hid = pl.aim(view, p, np.zeros(2))
    t2 = pl._meet_time - (len(track) - 1)
    np.testing.assert_allclose(hid, [t2, 0.0], atol=1e-9)


def test_corner_cut_is_a_full_step_on_the_route() -> None:
    from planner_core.planners.moves import advance, leave_disc

    path = np.array([[0.0, 0.0], [0.6, 0.0], [0.6, 5.0]])
    q, i = leave_disc(path, 1.0)
    assert i == 2
    assert math.hypot(*q) == pytest.approx(1.0, abs=1e-12)  # a full step of chord
    # on the route (its second leg), and further along it than the arc-length step
    assert shapely.LineString(path).distance(shapely.Point(q)) < 1e-12
    a, _ = advance(path, 1.0)
    line = shapely.LineString(path)
    assert line.project(shapely.Point(q)) > line.project(shapely.Point(a)) + 0.1
    # a path that never leaves the disc ends there
    q2, i2 = leave_disc(np.array([[0.0, 0.0], [0.3, 0.4]]), 1.0)
    np.testing.assert_array_equal(q2, [0.3, 0.4])
    assert i2 == 2


@pytest.mark.parametrize(("knowledge", "kept"), [("map", 0.3), ("sensors", 0.5)])
def test_the_route_keeps_less_from_a_wholly_known_map(knowledge: str, kept: float) -> None:
    """Under "map" the route is planned round obstacles inflated by 0.6 × visibility_margin
    (0.3), under "sensors" by all of it (0.5): what a robot has sensed of an obstacle may not
    be all of it. Measured by shapely's distance from the route to the box."""
    box = shapely.box(-5.0, -5.0, 5.0, 5.0)
    p, target = np.array([-20.0, 0.0]), (20.0, 0.0)
    view = _view([box], [target] * 3, tuple(p), knowledge=knowledge)
    planner = PR.PredictivePlanner(PR.PredictiveParams(), step=1.5, start=p, goal=p, rng=np.random.default_rng(0),
                                   sensing_range=10.0, hard_margin=0.05, knowledge=knowledge)
    planner.plan(view, p, np.zeros(2), 2)
    route = shapely.LineString(planner.route)
    assert route.distance(box) == pytest.approx(kept, abs=1e-6)
    assert planner.want == pytest.approx(1.0)  # the clearance the fitness asks for is the same


def test_a_corner_whose_chord_is_blocked_is_rounded_with_a_full_step() -> None:
    """Round the end of a wall: the chord to where the route leaves the step's disc passes
    closer to the wall's end than the hard margin, so neither it nor stopping at the corner
    is the move; a full step past the corner as close as is safe gets further."""
    wall = shapely.box(-20.0, -1.0, 0.0, 0.0)
    target = (0.5, -20.0)  # seen standing still, below the wall
    p = np.array([-0.8, 0.5])  # on the top of the wall's inflation, the corner 1.3 ahead
    view = _view([wall], [target] * 3, tuple(p))
    planner = PR.PredictivePlanner(PR.PredictiveParams(), step=1.5, start=p, goal=p, rng=np.random.default_rng(0),
                                   sensing_range=10.0, hard_margin=0.05)
    q, _ = planner.plan(view, p, np.zeros(2), 2)
    path = planner.route
    np.testing.assert_allclose(path[1], [0.5, 0.5], atol=1e-6)  # the route turns at the corner
    from planner_core.planners.moves import advance, leave_disc

    cut, _ = leave_disc(path, 1.5)
    hm = planner.cfg.hard_margin
    assert shapely.LineString([p, cut]).distance(wall) < hm  # the chord is not safe
    assert math.hypot(*(q - p)) == pytest.approx(1.5, abs=1e-9)  # a full step
    assert shapely.LineString([p, q]).distance(wall) >= hm - 1e-12  # and a safe one
    arc, _ = advance(path, 1.5)
    here = shapely.Point(target)
    # q sees the target, so this is its distance to go; the corner and the arc-length step are further
    assert shapely.LineString([q, target]).distance(wall) > 0.0
    assert here.distance(shapely.Point(q)) < min(here.distance(shapely.Point(arc)), here.distance(shapely.Point(path[1]))) - 0.2


def test_sensors_routes_are_free_of_everything_known_when_used() -> None:
    # The graphs are rebuilt lazily under "sensors" (only when the route meets what is known
    # now): every route the chaser follows must still keep clear of every obstacle it knows at
    # that iteration. Checked with shapely on the view's own pieces, not with the planner's graph.
    doc = _maze_with_still_target(5)
    doc["planner"] = {"algorithm": "predictive", "knowledge": "sensors"}
    sc, pl, obs, cp, tp = _chaser_under_sensors(doc)
    checked = 0
    for k in range(1, 200):
        view = obs.observe(k, cp, tp)
        q, _ = pl.plan(view, cp, tp, k)
        known = shapely.union_all(view.static_geometries())
        route = shapely.LineString(pl.route) if len(pl.route) > 1 else None
        if route is not None and not known.is_empty and pl._route_margin > 0:
            assert route.distance(known) >= 0.5 * pl._route_margin, k
            checked += 1
        if q is None or np.hypot(*(q - tp)) <= sc.capture_radius:
            break
        cp = q
    assert checked > 20
    assert pl.builds < checked  # graphs were kept across knowledge changes, not rebuilt each time


# ----------------------------------------------------------------------------- route


def _maze_with_still_target(seed: int = 3) -> dict:
    doc = copy.deepcopy(generate("maze", 1, seed)[0])
    doc["target"]["goal"] = list(doc["target"]["start"])  # the target stays where it is
    return doc


def _chaser_under_sensors(doc: dict) -> tuple:
    """The scenario, the chaser's planner and its sensors observer (iteration 0 observed), and
    the robots' start positions: for stepping a chase by hand."""
    from planner_core.planners.registry import make_planner
    from planner_core.world.observer import Observer
    from planner_core.world.truth import World

    sc = parse_scenario(doc)
    world = World.from_scenario(sc)
    cp, tp = np.asarray(sc.chaser.start, float), np.asarray(sc.target.start, float)
    pl = make_planner(sc.planner, sc.chaser.step, cp, tp, np.random.default_rng(0), chaser=True)
    obs = Observer(world, "sensors", sc.planner.sensing_range, chaser=True)
    obs.observe(0, cp, tp)
    return sc, pl, obs, cp, tp


@pytest.mark.parametrize("knowledge", ["map", "sensors"])
def test_route_escapes_a_maze_by_replanning_not_wall_following(knowledge: str) -> None:
    doc = _maze_with_still_target()
    doc["planner"] = {"algorithm": "predictive", "knowledge": knowledge}
    sc = parse_scenario(doc)
    res = run(sc).model_dump(mode="json")
    assert res["outcome"] == "captured"
    assert ig.count_collisions(res, "chaser") == 0
    modes = res["modes"]["chaser"]
    assert "oda" not in modes  # never fell back to the escape, let alone wall following
    # near the geodesic optimum on the full map; under sensors, longer but finite
    from planner_core.geometry.geodesic import Geodesic
    world = [s.polygon() for s in sc.static_obstacles]
    g = Geodesic(world, sc.room.bounds if hasattr(sc.room, "bounds") else None)
    best = g.distance(sc.chaser.start, sc.target.start)
    length = ig.path_length(res, "chaser")
    if knowledge == "map":
        assert length <= 1.05 * best
    else:
        assert length <= 3.0 * best


def test_sensors_route_is_replanned_as_the_map_grows() -> None:
    doc = _maze_with_still_target()
    doc["planner"] = {"algorithm": "predictive", "knowledge": "sensors"}
    sc, pl, obs, cp, tp = _chaser_under_sensors(doc)
    routes, versions = [], []
    for k in range(1, 120):
        view = obs.observe(k, cp, tp)
        q, _ = pl.plan(view, cp, tp, k)
        routes.append(len(pl.route))
        versions.append(view.static_version)
        cp = q
    # the first route knows nothing in the way (or little); later ones bend round what was seen
    assert routes[0] <= routes[-1]
    assert max(routes) > 2
    assert versions[-1] > versions[0]


# ----------------------------------------------------------------------------- moving obstacles


def _crossing_doc(algorithm: str) -> dict:
    """An open room, a still target 40 ahead, a large moving obstacle timed to cross the
    straight route just as the chaser gets there."""
    return {
        "room": {"xmin": -20, "ymin": -40, "xmax": 60, "ymax": 40},
        "static_obstacles": [],
        "dynamic_obstacles": [{"shape": {"type": "circle", "center": [20.0, -20.0], "radius": 3.0},
                               "speed": 1.0, "heading_deg": 90.0}],
        "target": {"start": [40.0, 0.0], "goal": [40.0, 0.0], "step": 0.5},
        "chaser": {"start": [0.0, 0.0], "step": 1.0},
        "capture_radius": 1.0,
        "max_iterations": 400,
        "planner": {"algorithm": algorithm, "knowledge": "sensors"},
    }


@pytest.mark.parametrize("algorithm", ["predictive", "predictive-pso-ba"])
def test_a_moving_obstacle_crossing_the_route_is_passed_safely(algorithm: str) -> None:
    doc = _crossing_doc(algorithm)
    res = run(parse_scenario(doc)).model_dump(mode="json")
    assert res["outcome"] == "captured"
    assert ig.count_collisions(res, "chaser") == 0
    c = np.asarray(res["trajectories"]["chaser"])
    offs = np.asarray(res["dynamic_obstacle_offsets"])  # (obstacles, iterations + 1, 2)
    centre = np.array([20.0, -20.0]) + offs[0]
    gap = np.hypot(*(c - centre).T) - 3.0
    assert gap.min() > 0.0
    # it neither waited long behind it nor went far round: 39 iterations in a straight line
    assert res["capture_iteration"] <= 39 + 12
    # and the obstacle did matter: without it, a straight chase
    free = copy.deepcopy(doc)
    free["dynamic_obstacles"] = []
    free_res = run(parse_scenario(free))
    assert free_res.capture_iteration == 39
    assert not np.allclose(np.asarray(free_res.trajectories["chaser"])[:30], c[:30])


def test_the_default_uses_the_optimiser_only_near_moving_obstacles(monkeypatch: pytest.MonkeyPatch) -> None:
    """``predictive`` picks by PSO–BA exactly where a moving obstacle comes within a step plus
    the wanted clearance over the next 5 iterations, checked against where the obstacle
    really is (its recorded offsets, a circle: exact distances); the straight step elsewhere."""
    calls: list[tuple[int, np.ndarray, bool]] = []
    near_moving = PR.PredictivePlanner.near_moving

    def spy(self: PR.PredictivePlanner, view: View, p: np.ndarray, k: int) -> bool:
        out = near_moving(self, view, p, k)
        calls.append((k, p.copy(), out))
        return out

    picks: list[int] = []
    field_pick = PR.field_pick

    def spy_pick(*a: object, **kw: object) -> object:
        picks.append(1)
        return field_pick(*a, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(PR.PredictivePlanner, "near_moving", spy)
    monkeypatch.setattr(PR, "field_pick", spy_pick)
    from planner_core.planners.registry import warm_up

    warm_up({"predictive", "pso-ba"})  # what a run warms first (the chaser's and the target's kernels)
    warming = len(picks)
    picks.clear()
    res = run(parse_scenario(_crossing_doc("predictive"))).model_dump(mode="json")
    del picks[:warming]  # the run's own warm-up
    offs = np.asarray(res["dynamic_obstacle_offsets"])[0]  # (iterations + 1, 2)
    reach = 1.0 + 2.0 * 0.5  # the step + 2 × visibility_margin
    checked = 0
    for k, p, near in calls:
        if k + 6 > len(offs):
            continue  # the run ended before that horizon (the robot predicts on; we cannot check)
        centres = np.array([20.0, -20.0]) + offs[k + 1:k + 6]
        gap = float(np.min(np.hypot(*(centres - p).T))) - 3.0
        if abs(gap - reach) > 0.05:  # the obstacle is a circumscribed polygon: not at the border
            assert near == (gap < reach), (k, gap)
            checked += 1
    assert checked > 30
    assert 0 < sum(near for _, _, near in calls) == len(picks) < len(calls)


# ----------------------------------------------------------------------------- the pick


def _wall_objective(y: float, want: float = 1.0) -> PR.Objective:
    """At (0, y) beside a wall along y = 0 (below), the route straight along +x."""
    step = 1.0
    p = np.array([0.0, y])
    g = np.linspace(-step, step, PR.LATTICE)
    _, yy = np.meshgrid(p[0] + g, p[1] + g, indexing="ij")
    field = np.clip(yy, 0.0, want)  # clearance = height above the wall
    straight = p + np.array([step, 0.0])
    after = p + np.array([30.0, 0.0])
    return PR.Objective(p, step, straight, after, 0.0, 30.0, np.array([1.0, 0.0]), field, want)


def test_clearance_changes_the_pick() -> None:
    cfg = PsoBaConfig()
    # far from the wall: the straight step is the optimum and the pick stays on it
    far = _wall_objective(5.0)
    q, f = PR.field_pick(far, cfg, np.random.default_rng(1))
    np.testing.assert_allclose(q, far.straight, atol=2e-2)
    assert f >= float(far(far.straight[None, :])[0]) - 1e-12
    # 0.3 from the wall (want 1.0): the pick moves away from it, trading a little length
    near = _wall_objective(0.3)
    q, f = PR.field_pick(near, cfg, np.random.default_rng(1))
    assert q[1] > 0.3 + 0.05
    assert np.hypot(*(q - near.p)) == pytest.approx(1.0, abs=1e-6)  # a full step still
    assert f > float(near(near.straight[None, :])[0])
    # with the security weight off, the wall does not matter
    blind = _wall_objective(0.3)
    blind.weights = (PR.W_LENGTH, 0.0, PR.W_TURN)
    q, _ = PR.field_pick(blind, cfg, np.random.default_rng(1))
    assert abs(q[1] - 0.3) < 0.05


def test_the_pick_is_never_worse_than_the_straight_step() -> None:
    cfg = PsoBaConfig()
    rng = np.random.default_rng(7)
    for _ in range(30):
        y = float(rng.uniform(0.0, 2.0))
        obj = _wall_objective(y)
        obj.heading = np.array([math.cos(rng.uniform(-3, 3)), math.sin(rng.uniform(-3, 3))])
        obj.heading /= np.hypot(*obj.heading)
        _, f = PR.field_pick(obj, cfg, rng)
        assert f >= float(obj(obj.straight[None, :])[0]) - 1e-12


# ----------------------------------------------------------------------------- the chase


@pytest.mark.parametrize("algorithm", ["predictive", "predictive-pso-ba"])
@pytest.mark.parametrize("family", ["busy", "trap", "maze"])
def test_chase_is_safe_deterministic_and_a_valid_document(family: str, algorithm: str) -> None:
    doc = copy.deepcopy(generate(family, 1, 5)[0])
    doc["planner"] = {"algorithm": algorithm, "knowledge": "sensors"}
    a = run(parse_scenario(doc)).model_dump(mode="json")
    b = run(parse_scenario(doc)).model_dump(mode="json")
    ig.check_document(a)
    assert a["outcome"] == "captured"
    assert ig.count_collisions(a, "chaser") == 0
    assert a["trajectories"] == b["trajectories"] and a["modes"] == b["modes"]


def test_both_aims_give_the_same_chase() -> None:
    doc = copy.deepcopy(generate("open", 1, 2)[0])
    out = []
    for aim in ("target", "intercept"):
        doc["planner"] = {"algorithm": "predictive", "knowledge": "map", "aim": aim}
        out.append(run(parse_scenario(doc)).trajectories["chaser"])
    assert out[0] == out[1]


@pytest.mark.parametrize("algorithm", ["predictive", "predictive-pso-ba"])
def test_paper_scenario_caught_within_86_iterations_under_sensors(algorithm: str) -> None:
    # issue 10's acceptance: the paper reports 88, the bound on our layout is 84
    from planner_core import scenarios

    doc = scenarios.get("paper")
    doc["planner"] = {"algorithm": algorithm, "knowledge": "sensors"}
    res = run(parse_scenario(doc)).model_dump(mode="json")
    assert res["outcome"] == "captured"
    assert res["capture_iteration"] <= 86
    assert ig.count_collisions(res, "chaser") == 0
    assert ig.count_collisions(res, "target") == 0
