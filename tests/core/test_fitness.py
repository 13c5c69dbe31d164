"""Equations (1)–(6) with the §2.1.2 normalisation, on hand-worked cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.paper.fitness import (
    F2_ZERO_MOVE,
    f1_distance,
    f2_angle,
    fitness,
    fitness_from_objective,
    goal_distance,
    weighted_objective,
)

P0 = np.array([0.0, 0.0])
GOAL = np.array([10.0, 0.0])


def test_hand_worked_example() -> None:
    # position (0,0), goal (10,0), ST 10, candidate (1,0): one unit straight at the goal
    c = np.array([[1.0, 0.0]])
    assert goal_distance(c, GOAL) == pytest.approx([9.0])
    assert f1_distance(c, GOAL, 10.0) == pytest.approx([0.3 + 0.7 * 0.9])  # 0.93
    assert f2_angle(c, P0, GOAL) == pytest.approx([0.0])
    f = weighted_objective(f1_distance(c, GOAL, 10.0), f2_angle(c, P0, GOAL))
    assert f == pytest.approx([0.5 * 0.93])
    assert fitness_from_objective(f) == pytest.approx([1.0 / (0.465 + 0.001)])
    assert fitness(c, P0, GOAL, 10.0) == pytest.approx([1.0 / (0.465 + 0.001)])


def test_f1_range_floor_and_saturation() -> None:
    c = np.array([[10.0, 0.0], [5.0, 0.0], [-10.0, 0.0], [-100.0, 0.0]])
    # at the goal: the floor; half way: floor + 0.7/2; at/after ST: saturated at 1
    assert f1_distance(c, GOAL, 10.0) == pytest.approx([0.3, 0.65, 1.0, 1.0])
    assert f1_distance(c[:1], GOAL, 10.0, distance_floor=0.0) == pytest.approx([0.0])


def test_f2_angles_normalised_by_90_degrees() -> None:
    c = np.array([[0.0, 1.0], [-1.0, 0.0], [1.0, 1.0], [1.0, -1.0], [3.0, 0.0]])
    assert f2_angle(c, P0, GOAL) == pytest.approx([1.0, 2.0, 0.5, 0.5, 0.0])


def test_f2_wraps_across_180_degrees() -> None:
    # goal at heading 170°, move at heading -170°: the difference is 20°, not 340°
    g = 10.0 * np.array([math.cos(math.radians(170)), math.sin(math.radians(170))])
    c = np.array([[math.cos(math.radians(-170)), math.sin(math.radians(-170))]])
    assert f2_angle(c, P0, g) == pytest.approx([20.0 / 90.0])


def test_f2_degenerate_cases() -> None:
    p = np.array([3.0, 4.0])
    # a zero-length move is the worst; a candidate at the goal is perfect
    assert f2_angle(np.array([p]), p, GOAL)[0] == F2_ZERO_MOVE == 2.0
    assert f2_angle(np.array([GOAL]), p, GOAL)[0] == 0.0
    # goal at the position: staying has angle 0 and the angle never penalises
    assert f2_angle(np.array([p, p + 1.0]), p, p) == pytest.approx([0.0, 0.0])
    # ... so the fitness is best for staying at the goal
    fit = fitness(np.array([p, p + 0.5]), p, p, 10.0)
    assert fit[0] > fit[1]
    assert fit[0] == pytest.approx(1.0 / (0.5 * 0.3 + 0.001))


def test_shapes_single_point_and_batch() -> None:
    assert np.shape(fitness(np.array([1.0, 0.0]), P0, GOAL, 10.0)) == ()
    batch = np.random.default_rng(0).uniform(-5, 5, size=(7, 2))
    out = fitness(batch, P0, GOAL, 10.0)
    assert out.shape == (7,)
    for i in range(7):
        assert out[i] == fitness(batch[i], P0, GOAL, 10.0)


def test_weights_and_e() -> None:
    f = weighted_objective(np.array([0.4]), np.array([1.0]), w1=0.25, w2=0.75)
    assert f == pytest.approx([0.25 * 0.4 + 0.75])
    assert fitness_from_objective(np.array([0.0]), e=0.001) == pytest.approx([1000.0])
    with pytest.raises(ValueError):
        weighted_objective(np.array([0.4]), np.array([1.0]), w1=0.5, w2=0.6)  # violates (5)
    with pytest.raises(ValueError):
        fitness_from_objective(np.array([0.0]), e=0.0)
    with pytest.raises(ValueError):
        f1_distance(np.array([[0.0, 0.0]]), GOAL, 0.0)
    with pytest.raises(ValueError):
        goal_distance(np.array([1.0, 2.0, 3.0]), GOAL)


def test_the_ideal_point_is_the_optimum_of_the_disc() -> None:
    # dense polar grid over the unit disc: one step straight at the goal wins
    r, a = np.meshgrid(np.linspace(0.0, 1.0, 101), np.radians(np.linspace(-180, 180, 721)))
    grid = np.stack([(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel()], axis=-1)
    fit = fitness(grid, P0, GOAL, 20.0)
    assert grid[np.argmax(fit)] == pytest.approx([1.0, 0.0], abs=1e-12)
