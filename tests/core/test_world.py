"""World geometry: dynamic obstacle motion (7)–(8) with reflection, exact clearance queries."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from planner_core.world.truth import Room, World, reflect_step

ROOM = Room(0.0, 0.0, 100.0, 50.0)


def test_linear_motion_follows_7_8() -> None:
    shape = shapely.box(40, 20, 44, 24)
    v = 0.8 * np.array([[np.cos(np.radians(-30)), np.sin(np.radians(-30))]])
    w = World(ROOM, [], [shape], v)
    # (7)–(8): new = old + v·(cos φ, sin φ), three iterations in free space.
    np.testing.assert_allclose(w.offset(3), 3 * v, atol=1e-12)
    np.testing.assert_array_equal(w.offset(0), [[0.0, 0.0]])


def test_reflection_mirrors_overshoot_and_heading() -> None:
    lo = np.array([[90.0, 10.0]])
    hi = np.array([[98.0, 14.0]])
    new, vel = reflect_step(np.zeros((1, 2)), np.array([[3.0, 0.0]]), lo, hi, ROOM)
    # The box would reach x = 101, one past the wall: it ends one inside, heading mirrored.
    np.testing.assert_allclose(new, [[1.0, 0.0]])
    np.testing.assert_allclose(vel, [[-3.0, 0.0]])


def test_dynamic_obstacle_stays_inside_room_forever() -> None:
    shape = shapely.Point(10, 10).buffer(4)
    w = World(ROOM, [], [shape], np.array([[2.7, 1.9]]))
    offs = w.offsets_until(2000)[0]
    minx, miny, maxx, maxy = shape.bounds
    assert (offs[:, 0] + minx >= -1e-9).all() and (offs[:, 0] + maxx <= 100 + 1e-9).all()
    assert (offs[:, 1] + miny >= -1e-9).all() and (offs[:, 1] + maxy <= 50 + 1e-9).all()
    # It keeps moving at its speed except on the steps where it bounces.
    steps = np.hypot(*np.diff(offs, axis=0).T)
    assert np.median(steps) == pytest.approx(np.hypot(2.7, 1.9))


def test_segment_clearance_static_and_dynamic() -> None:
    box = shapely.box(10, 10, 20, 20)
    dyn = shapely.box(50, 10, 52, 12)
    w = World(ROOM, [box], [dyn], np.array([[1.0, 0.0]]))
    a = np.array([[0.0, 15.0], [0.0, 25.0], [0.0, 30.0]])
    b = np.array([[30.0, 15.0], [30.0, 25.0], [30.0, 30.0]])
    d = w.segment_clearance(a, b, 0, cap=8.0)
    np.testing.assert_allclose(d, [0.0, 5.0, 8.0])  # crossing, 5 away, farther than the cap
    # The dynamic box is at x ∈ [55, 57] at k = 5; a vertical segment at x = 54 is 1 away.
    d = w.segment_clearance(np.array([[54.0, 0.0]]), np.array([[54.0, 40.0]]), 5, cap=3.0)
    np.testing.assert_allclose(d, [1.0])


def test_nearest_obstacle_point_is_23() -> None:
    w = World(ROOM, [shapely.box(10, 10, 20, 20)], [])
    d, o, oid = w.nearest_obstacle_point(np.array([25.0, 15.0]), 0, radius=10.0)
    assert oid == 0
    assert d == pytest.approx(5.0)
    np.testing.assert_allclose(o, [20.0, 15.0])
    assert w.nearest_obstacle_point(np.array([45.0, 15.0]), 0, radius=10.0) is None
