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


def test_sensing_finds_exactly_the_obstacles_within_range() -> None:
    rng = np.random.default_rng(11)
    static = [shapely.Point(*rng.uniform(0, 100, 1), *rng.uniform(0, 50, 1)).buffer(float(rng.uniform(0.5, 4)))
              for _ in range(40)]
    dynamic = [shapely.box(*c, *(c + rng.uniform(1, 5, 2))) for c in rng.uniform(5, 40, (25, 2))]
    w = World(ROOM, static, dynamic, rng.uniform(-2, 2, (25, 2)))
    for trial in range(200):
        p = rng.uniform([-5, -5], [105, 55])
        radius = float(rng.uniform(0.5, 15))
        ids, whole = w.sense_static(p, radius)
        expected = [i for i, g in enumerate(static) if shapely.distance(shapely.Point(p), g) <= radius]
        assert ids.tolist() == expected
        for i, flag in zip(ids, whole, strict=True):  # the farthest corner of its box is in range
            x0, y0, x1, y1 = static[i].bounds
            far = max(np.hypot(x - p[0], y - p[1]) for x in (x0, x1) for y in (y0, y1))
            assert bool(flag) == bool(far <= radius)
        k = trial % 30
        off = w.offset(k)
        seen = w.sense_dynamic(p, k, radius)
        # measured in each obstacle's own frame: the point moved back by its offset
        expected = [j for j, g in enumerate(dynamic) if shapely.distance(shapely.Point(p - off[j]), g) <= radius]
        assert seen.tolist() == expected
    assert w.sense_dynamic(np.zeros(2), 0, None).tolist() == list(range(25))


def test_dynamic_clear_is_clearance_at_every_iteration_of_the_span() -> None:
    rng = np.random.default_rng(12)
    dynamic = [shapely.Point(*c).buffer(float(rng.uniform(0.5, 3)), quad_segs=4) for c in rng.uniform(5, 45, (30, 2))]
    w = World(ROOM, [], dynamic, rng.uniform(-2, 2, (30, 2)))
    for trial in range(60):
        pts = rng.uniform([0, 0], [100, 50], (12, 2))
        k, span, cap = trial % 20, trial % 7, float(rng.uniform(0.5, 6))
        want = np.ones(len(pts), dtype=bool)
        for kk in range(k, k + span):
            off = w.offset(kk)
            d = np.array([[shapely.distance(shapely.Point(q - off[j]), g) for j, g in enumerate(dynamic)] for q in pts])
            want &= d.min(axis=1) >= cap
        centre = pts.mean(axis=0)
        with w.focus(centre, 60.0, k, k + 8):  # focused or not, the same answer
            focused = w.dynamic_clear(pts, k, k + span - 1, cap)
        np.testing.assert_array_equal(w.dynamic_clear(pts, k, k + span - 1, cap), want)
        np.testing.assert_array_equal(focused, want)
