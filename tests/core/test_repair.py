"""LS: feasibility (17)–(20), repair (21)–(22), and the hard move validity."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from planner_core.paper.repair import feasible, neighbourhood_distance, repair, valid_moves
from planner_core.world.truth import Room, World

WORLD = World(Room(0, 0, 100, 100), [shapely.box(10, -50, 20, 50)], [])


def test_both_infeasible_cases_of_figure_6() -> None:
    p = np.array([5.0, 0.0])
    inside = np.array([12.0, 0.0])  # case 1: candidate inside the obstacle
    across = np.array([25.0, 0.0])  # case 2: the segment crosses it
    clear = np.array([5.0, 3.0])
    assert feasible(WORLD, p, np.array([inside, across, clear]), 0, s=1.0).tolist() == [False, False, True]


def test_repair_22_worked_by_hand() -> None:
    # Wp = (5, 0), Wpi = (12, 0): Wq = (10, 0) is the nearest obstacle point, |Wp − Wq| = 5;
    # with ds = 0.5: Wpi' = Wp + (7, 0)·(5 − 0.5)/7 = (9.5, 0).
    p, q = np.array([5.0, 0.0]), np.array([12.0, 0.0])
    assert neighbourhood_distance(WORLD, p, q, 0, s=1.0) == pytest.approx(5.0)
    np.testing.assert_allclose(repair(WORLD, p, q, 0, s=1.0, ds=0.5), [9.5, 0.0])


def test_repair_refuses_when_closer_than_ds() -> None:
    p = np.array([9.8, 0.0])
    assert repair(WORLD, p, np.array([11.0, 0.0]), 0, s=1.0, ds=0.5) is None


def test_valid_moves_predicts_dynamic_obstacles_one_step() -> None:
    dyn = shapely.box(30, -1, 32, 1)
    w = World(Room(-100, -100, 100, 100), [], [dyn], np.array([[-2.0, 0.0]]))
    p = np.array([27.0, 0.0])
    # At k = 1 the box spans [28, 30]: staying at 27 is clear now but hit at k = 2 ([26, 28]).
    ok = valid_moves(w, p, np.array([[27.0, 0.0], [27.0, 3.0], [33.0, 0.0]]), 1, margin=0.05)
    assert ok.tolist() == [False, True, False]
    # Leaving the room is never valid.
    assert not valid_moves(WORLD, np.array([1.0, 1.0]), np.array([[-1.0, 1.0]]), 0, 0.05)[0]
