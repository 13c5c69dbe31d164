"""Sensing vector, gap vector and bearings (§5.1, (24), Figure 8)."""

from __future__ import annotations

import numpy as np
import shapely

from planner_core.paper.sensors import bearing, gap_vector, sector_of, sense
from planner_core.world.truth import Room, World


def test_bearing_is_24_clockwise_from_y() -> None:
    # (24): α = atan((Ox − Wpx)/(Oy − Wpy)): 0 straight ahead (+y), 90° to the right (+x).
    np.testing.assert_allclose(np.degrees(bearing(np.array([[0, 1], [1, 0], [0, -1], [-1, 0]]))), [0, 90, 180, 270])
    assert list(sector_of(np.radians([0, 29.9, 30, 359]), 12)) == [0, 0, 1, 11]


def test_figure_8_sensing_and_gap_vectors() -> None:
    # A wall straight ahead: the paper's Vs = [1 1 0 0 0 0 0 0 0 0 1 1].
    w = World(Room(0, 0, 100, 100), [shapely.box(45, 55, 55, 58)], [])
    r = sense(w, np.array([50.0, 50.0]), 0, 12, 10.0)
    assert r.vs.astype(int).tolist() == [1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1]
    # Vg(i) = NOT(Vs(i) OR Vs(i+1)): the paper's Vg = [0 0 1 1 1 1 1 1 1 0 0 (0)].
    assert r.vg.astype(int).tolist() == [0, 0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0]
    # Range readings are exact distances: the wall is 5 ahead.
    assert abs(r.ranges[0] - 5.0) < 1e-9 and abs(r.ranges[11] - 5.0) < 1e-9
    assert (r.ranges[2:10] == 10.0).all()


def test_gap_vector_by_hand() -> None:
    vs = np.array([0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], dtype=bool)
    assert gap_vector(vs).astype(int).tolist() == [0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]


def test_out_of_range_obstacle_not_sensed_and_dynamic_sensed_where_it_is() -> None:
    dyn = shapely.box(70, 48, 72, 52)
    w = World(Room(0, 0, 100, 100), [shapely.box(40, 75, 60, 78)], [dyn], np.array([[-1.0, 0.0]]))
    p = np.array([50.0, 50.0])
    assert not sense(w, p, 0, 12, 10.0).vs.any()
    # After 12 iterations the dynamic box spans x ∈ [58, 60]: 8 to the right (bearing 90°).
    r = sense(w, p, 12, 12, 10.0)
    assert r.vs.astype(int).tolist() == [0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0]
    assert abs(r.ranges[2] - 8.0) < 1e-9
