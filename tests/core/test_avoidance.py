"""ODA (§5): side choice from the gap vector, wall following, the leave test and its memory
(Figure 13), the room-wall change of direction (Figure 11), and the last-resort escape."""

from __future__ import annotations

import numpy as np
import shapely

import planner_core
from planner_core.paper.avoidance import (
    OdaConfig,
    WallFollowing,
    blocking_obstacle,
    choose_side,
    escape,
    leave_ok,
    wall_follow,
)
from planner_core.world.truth import Room, World

CFG = OdaConfig(n_sensors=12, sensing_range=10.0, ds=0.5, ls_scale=1.0, wall_distance=1.5,
                memory_radius=1.0, hard_margin=0.05)


def test_side_is_the_shorter_way_round() -> None:
    # A wall across the way north, reaching far to the right: going round on the left is shorter.
    w = World(Room(0, 0, 200, 200), [shapely.box(45, 55, 150, 58)], [])
    p, goal = np.array([50.0, 50.0]), np.array([50.0, 90.0])
    assert blocking_obstacle(w, p, goal, 0, CFG) == 0
    assert choose_side(w, p, goal, 0, CFG) == 1  # left turn: the wall stays on the robot's right
    mirrored = World(Room(0, 0, 200, 200), [shapely.box(-50, 55, 55, 58)], [])
    assert choose_side(mirrored, p, goal, 0, CFG) == -1


def test_wall_following_runs_along_the_wall_at_its_distance() -> None:
    wall = shapely.box(0, 55, 200, 58)
    w = World(Room(-10, 0, 210, 200), [wall], [])
    p = np.array([100.0, 53.0])
    state = WallFollowing(side=1, hit_point=p.copy(), obstacle=0)
    xs, gaps = [], []
    for k in range(1, 40):
        q = wall_follow(w, p, k, state, 1.0, CFG)
        assert q is not None and np.hypot(*(q - p)) <= 1.0 + 1e-12
        p = q
        xs.append(p[0])
        gaps.append(wall.distance(shapely.Point(p)))
    # Wall on the right while heading west: x decreases, and the robot settles at wall_distance.
    assert xs[-1] < xs[0] - 30
    assert all(g > 0.5 for g in gaps) and abs(gaps[-1] - CFG.wall_distance) < 0.2


def test_leave_test_needs_a_clear_way_progress_and_no_memory_on_the_way() -> None:
    w = World(Room(0, 0, 200, 200), [shapely.box(40, 60, 60, 63)], [])
    goal = np.array([50.0, 100.0])
    state = WallFollowing(side=1, hit_point=np.array([50.0, 55.0]), obstacle=0)
    # Beside the obstacle's end with a clear way up, closer than the hit point: leave.
    p = np.array([62.0, 65.0])
    assert leave_ok(w, p, goal, 0, state, CFG)
    # Same place, but the way to the goal passes over points already walked (Figure 13): stay.
    state.memory = [np.array([58.0, 80.0]), np.array([57.0, 81.0])]
    assert not leave_ok(w, p, goal, 0, state, CFG)
    # Farther from the goal than the hit point: stay (Bug2 test) ...
    state.memory = []
    far = np.array([80.0, 50.0])
    assert not leave_ok(w, far, goal, 0, state, CFG)
    # ... unless the robot has come full circle.
    state.looped = True
    assert leave_ok(w, far, goal, 0, state, CFG)
    # The way blocked by the obstacle itself: stay.
    assert not leave_ok(w, np.array([50.0, 58.0]), goal, 0, state, CFG)


def test_room_wall_changes_the_direction() -> None:
    # An obstacle touching the room's east wall: following it eastwards ends at the wall, so the
    # follower turns back (Figure 11) and keeps going west.
    w = World(Room(0, 0, 100, 100), [shapely.box(20, 55, 100, 58)], [])
    p = np.array([95.0, 53.5])
    state = WallFollowing(side=-1, hit_point=p.copy(), obstacle=0)  # wall on the left: heading east
    for k in range(1, 15):
        p = wall_follow(w, p, k, state, 1.0, CFG)
        assert p is not None and w.room.inside(p, CFG.hard_margin)[0]
    assert state.flips >= 1 and state.side == 1 and p[0] < 92.0


def test_escape_backs_off_and_gives_up_only_when_boxed_in() -> None:
    dyn = shapely.box(10, -1, 12, 1)
    w = World(Room(-50, -50, 50, 50), [], [dyn], np.array([[-1.0, 0.0]]))
    p = np.array([8.5, 0.0])  # the box arrives here next iteration
    q = escape(w, p, np.array([20.0, 0.0]), 0, 1.5, CFG)
    assert q is not None and w.dynamic_point_clearance(q, 1, 5.0)[0] > CFG.hard_margin
    boxed = World(Room(-50, -50, 50, 50), [shapely.box(-5, -5, 5, 5).difference(shapely.box(-0.3, -0.3, 0.3, 0.3))], [])
    # A hole too small to move in: waiting is the only safe move, and escape finds it.
    assert np.allclose(escape(boxed, np.zeros(2), np.array([20.0, 0.0]), 0, 1.5, CFG), 0.0)


def test_a_robot_that_cannot_avoid_a_collision_fails_with_a_reason() -> None:
    # A wide obstacle sweeps the chaser into the corner faster than it can move: no safe move.
    doc = {
        "room": {"xmin": 0, "ymin": 0, "xmax": 100, "ymax": 100},
        "dynamic_obstacles": [{"shape": {"type": "rectangle", "min": [10, 0], "max": [14, 100]},
                               "speed": 3.0, "heading_deg": 180}],
        "target": {"start": [90, 90], "goal": [90, 90], "step": 1.0},
        "chaser": {"start": [3, 50], "step": 1.0},
        "max_iterations": 50,
    }
    result = planner_core.run(doc)
    assert result.outcome == "failed"
    assert "chaser" in result.error and "no collision-free move" in result.error
    assert result.metrics.chaser.collisions == 0
    assert len(result.trajectories.chaser) == result.iterations + 1


def test_every_builtin_scenario_is_captured_without_collision() -> None:
    for name in planner_core.suites.scenarios.names():
        r = planner_core.run(planner_core.suites.scenarios.get(name))
        assert r.outcome == "captured", name
        assert r.metrics.chaser.collisions == 0 and r.metrics.target.collisions == 0, name
