"""The predictive planner's weighted hypotheses (:mod:`planner_core.planners.hypotheses`): the
turn-back track, the weights' update against likelihoods computed here by hand, the reversal
count, the aim's rule and its stability, and the setting's reach into the planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.planners import hypotheses as H
from planner_core.planners import predictive as PR
from planner_core.simulation.loop import run
from planner_core.suites.generators import generate


def test_back_track_retraces_the_observed_track_at_its_speed_then_stays() -> None:
    track = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 2.0]])  # a pause, then a turn north
    pts = H.back_track(track, 1.0, 6)
    want = [[2.0, 2.0], [2.0, 1.0], [2.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    np.testing.assert_allclose(pts, want, atol=1e-12)
    # half speed: half-way points along the same way back
    np.testing.assert_allclose(H.back_track(track, 0.5, 3), [[2.0, 2.0], [2.0, 1.5], [2.0, 1.0], [2.0, 0.5]], atol=1e-12)
    # a target seen once (or never moving) turns back to where it is
    np.testing.assert_allclose(H.back_track(track[:1], 1.0, 2), [[0.0, 0.0]] * 3)


def test_weights_update_by_the_likelihood_of_the_observed_step() -> None:
    # speed 1, chaser step 1.5: σ = 0.35 (the speed share is above the step floor)
    b = H.Belief(weights=np.array([0.6, 0.3, 0.1]))
    b.expect(2, np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]))  # continue, back, stop
    w = b.update(np.array([[-1.0, 0.0], [0.0, 0.0], [0.9, 0.0]]), speed=1.0, step=1.5)
    sigma = 0.35
    err2 = np.array([0.1 ** 2, 1.9 ** 2, 0.9 ** 2])
    like = np.exp(-err2 / (2 * sigma ** 2))
    prior = 0.95 * np.array([0.6, 0.3, 0.1]) + 0.05 * np.array([0.8, 0.1, 0.1])
    post = np.maximum(prior * like / (prior * like).sum(), 1e-4)
    np.testing.assert_allclose(w, post / post.sum(), rtol=1e-12)
    assert w[0] > 0.99  # the step went where "continue" said
    # the same observation again, but no prediction was made one observation before it: unchanged
    np.testing.assert_array_equal(b.update(np.array([[0.0, 0.0], [0.9, 0.0]]), 1.0, 1.5), w)


def test_a_turn_back_moves_the_weight_at_the_first_step_back() -> None:
    b = H.Belief()
    track = [np.array([float(i), 0.0]) for i in range(6)]

    def observe(step: np.ndarray) -> None:
        track.append(track[-1] + step)
        b.update(np.array(track), 1.0, 1.5)
        here = track[-1]
        # continue along the last step, back against it, stop
        last = track[-1] - track[-2]
        b.expect(len(track), np.stack([here + last, here - last, here]))

    for _ in range(3):
        observe(np.array([1.0, 0.0]))
    assert b.weights[0] > 0.95
    observe(np.array([-1.0, 0.0]))  # it turns back
    # the step back is 2 speeds from "continue", 1 from "stop", and on "back"
    assert b.weights[1] > 0.9 and b.weights[2] > b.weights[0]


def test_reversals_are_counted_once_per_turn_back() -> None:
    leg = np.arange(0.0, 20.0)
    there = np.stack([leg, np.zeros_like(leg)], axis=1)
    back = there[::-1][1:]
    track = np.concatenate([there, back, there[1:]])  # out, back, out again: two reversals
    assert H.reversals(track) == 2
    assert H.reversals(there) == 0
    assert H.reversal_rate(track) == pytest.approx(2.0 / (len(track) + H.REVERSAL_PRIOR))
    # a right-angle turn is not a reversal
    turn = np.concatenate([there, np.stack([np.full(10, 19.0), np.arange(1.0, 11.0)], axis=1)])
    assert H.reversals(turn) == 0


def test_decision_weights_move_the_chance_of_turning_back_before_the_meeting() -> None:
    w = np.array([0.8, 0.15, 0.05])
    out = H.decision_weights(w, 100, 0.01, 0.002)
    turned = 0.8 * (1.0 - math.exp(-1.0))
    other = (0.8 - turned) * (1.0 - math.exp(-0.2))
    np.testing.assert_allclose(out, [0.8 - turned - other, 0.15 + turned, 0.05 + other], rtol=1e-12)
    assert out.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(H.decision_weights(w, 0, 0.5, 0.5), w)  # a meeting now bets on nothing


def test_the_aim_rules_by_hand() -> None:
    north, south, east = np.array([0.0, 1.0]), np.array([0.0, -1.0]), np.array([1.0, 0.0])
    dirs = np.stack([north, south, east])
    # expected loss of heading along c: Σ_h w_h (1 − cos(c, h))
    w = np.array([0.45, 0.35, 0.2])
    # north: 0.35·2 + 0.2·1 = 0.9; south: 0.45·2 + 0.2 = 1.1 (east is not another way: cos 0)
    assert H.choose(dirs, w, None, "expected") == 0
    w = np.array([0.3, 0.5, 0.2])  # north 1.2, south 0.8
    assert H.choose(dirs, w, None, "expected") == 1
    # minimax: the worst loss over the hypotheses with weight ≥ 0.15: north 2, south 2 (east,
    # not another way, is not offered): the tie goes to the first
    assert H.choose(dirs, np.array([0.3, 0.5, 0.2]), None, "minimax") == 0
    ne = np.array([math.sqrt(0.5), math.sqrt(0.5)])
    sw = -ne  # opposite: another way
    d2 = np.stack([ne, sw, north])
    # stop (north, 0.1) is under the minimax floor: ne's worst 2, sw's worst 2, the first
    assert H.choose(d2, np.array([0.2, 0.7, 0.1]), None, "minimax") == 0
    # expected: ne 0.7·2 + 0.1·(1 − cos 45°) = 1.43; sw 0.2·2 + 0.1·(1 + cos 45°) = 0.57
    assert H.choose(d2, np.array([0.2, 0.7, 0.1]), None, "expected") == 1
    with pytest.raises(ValueError, match="rule"):
        H.choose(dirs, w, None, "median")


def test_the_aim_is_stable_round_a_tie_and_switches_past_the_margin() -> None:
    north, south = np.array([0.0, 1.0]), np.array([0.0, -1.0])
    dirs = np.stack([north, south, north])
    chosen: list[int] = []
    prev = None
    for k in range(40):
        # weights drifting round the tie between the two ways, by ±0.03
        wn = 0.5 + 0.03 * math.sin(k)
        prev = H.choose(dirs, np.array([wn, 1.0 - wn, 0.0]), prev, "expected")
        chosen.append(prev)
    assert len(set(chosen)) == 1  # never flips
    # a clear change (north 0.5 → 0.35: south's loss 0.7, north's 1.3) switches
    assert H.choose(dirs, np.array([0.35, 0.65, 0.0]), 0, "expected") == 1
    # ... and a change within the margin does not: north 0.47 (loss 1.06) against south 0.94
    assert H.choose(dirs, np.array([0.47, 0.53, 0.0]), 0, "expected") == 0


def test_the_setting_is_checked_and_off_by_default() -> None:
    assert PR.PredictiveParams().hypotheses == "off"
    with pytest.raises(ValueError, match="hypotheses"):
        PR.PredictiveParams(hypotheses="mean")  # type: ignore[arg-type]


@pytest.mark.parametrize("rule", ["expected", "minimax"])
def test_chases_with_hypotheses_are_safe_and_deterministic(rule: str) -> None:
    doc = generate("patrol", 1, 0)[0]
    doc["planner"] = {**doc.get("planner", {}), "algorithm": "predictive", "knowledge": "map", "hypotheses": rule}
    doc["max_iterations"] = 600
    a, b = run(doc), run(doc)
    assert a.outcome == "captured"
    assert a.metrics.chaser.collisions == 0
    assert a.trajectories.chaser == b.trajectories.chaser


def test_first_point_is_on_a_shortest_path() -> None:
    import shapely

    from planner_core.geometry.geodesic import Geodesic

    rng = np.random.default_rng(3)
    obstacles = [shapely.box(x, y, x + 8.0, y + 8.0) for x, y in rng.uniform(0.0, 90.0, (20, 2))]
    g = Geodesic(obstacles, (0.0, 0.0, 100.0, 100.0))
    checked = 0
    for a, b in rng.uniform(0.0, 100.0, (200, 2, 2)):
        path = g.shortest_path(a, b)
        f = g.first_point(a, b)
        if path is None:
            assert f is None
            continue
        assert f is not None
        # on a shortest path: the first leg plus the rest is the shortest length (measured by
        # the A* search, not the table the answer is read from)
        rest = g.shortest_path(f, b)
        assert rest is not None
        assert math.hypot(*(f - a)) + float(np.sum(np.hypot(*np.diff(rest, axis=0).T))) == pytest.approx(
            float(np.sum(np.hypot(*np.diff(path, axis=0).T))), abs=1e-6)
        checked += 1
    assert checked > 100


def _corridor_world(north: bool, south: bool) -> tuple[object, np.ndarray]:
    """A corridor y ∈ [4, 6] running east from x = 0 to a cross wall at x = 12, with side
    corridors x ∈ [10, 12] opening north and/or south at its end (walls 2 thick)."""
    import shapely

    from planner_core.geometry.obstacles import Room
    from planner_core.planners.prediction import static_edges

    walls = [shapely.box(-2.0, 6.0, 10.0, 8.0), shapely.box(-2.0, 2.0, 10.0, 4.0), shapely.box(12.0, -10.0, 14.0, 20.0)]
    if not north:
        walls.append(shapely.box(10.0, 6.0, 12.0, 8.0))
    if not south:
        walls.append(shapely.box(10.0, 2.0, 12.0, 4.0))
    return Room(-10.0, -10.0, 20.0, 20.0), static_edges(walls), walls


@pytest.mark.parametrize(("north", "south"), [(True, True), (True, False), (False, True), (False, False)])
def test_the_ways_on_from_a_fork_follow_the_side_corridors(north: bool, south: bool) -> None:
    import shapely

    from planner_core.planners import prediction as P

    room, edges, walls = _corridor_world(north, south)
    motion = P.Motion(np.array([1.0, 5.0]), 0.5, 0.0, 0.0)  # heading east along the corridor
    pts = P.predict(motion, 60, room, edges, 0.3)
    k = P.fork(pts)
    assert k is not None and 10.0 <= pts[k][0] <= 12.0  # it stops at the corridor's end
    ways = P.branches(pts, 0.5, room, edges, 0.3)
    # one way per open side corridor, none at a dead end; each begins as the prediction does
    # and then leaves the end of the corridor north (y grows past the corridor) or south
    assert len(ways) == int(north) + int(south)
    union = shapely.union_all(walls)
    went = set()
    for way in ways:
        assert way.shape == pts.shape
        np.testing.assert_array_equal(way[: k + 1], pts[: k + 1])
        end = way[-1]
        went.add("north" if end[1] > 8.0 else "south" if end[1] < 2.0 else "neither")
        # every step keeps clear of the walls (checked by shapely, not by the rollout's test)
        assert min(union.distance(shapely.Point(*q)) for q in way) >= 0.3 - 1e-9
        assert np.all(np.hypot(*np.diff(way, axis=0).T) <= 0.5 + 1e-9)
    assert went == {s for s, o in (("north", north), ("south", south)) if o}


def test_fork_weights_split_the_continue_weight() -> None:
    w = np.array([0.6, 0.3, 0.1])
    np.testing.assert_allclose(H.fork_weights(w, 2), [0.3, 0.3, 0.1, 0.15, 0.15])
    np.testing.assert_allclose(H.fork_weights(w, 0), w)
    assert H.fork_weights(w, 3).sum() == pytest.approx(1.0)
