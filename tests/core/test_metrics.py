"""The result's metrics (docs/result.md) where a run's path touches, crosses or grazes obstacles:
``collisions`` counted as shapely's own predicates count them, on the world's polygons."""

from __future__ import annotations

import copy

import numpy as np
import shapely

from planner_core import parse_scenario, scenarios
from planner_core.simulation import metrics
from planner_core.world.truth import World


def _static_paper() -> dict:
    doc = copy.deepcopy(scenarios.get("paper"))
    doc["dynamic_obstacles"] = []
    return doc


def _shapely_count(world: World, path: np.ndarray) -> int:
    """Iterations with a collision (docs/scenario.md#words) by shapely's intersects, one geometry at a time."""
    hit = 0
    for k, p in enumerate(path):
        inside = world.room.xmin <= p[0] <= world.room.xmax and world.room.ymin <= p[1] <= world.room.ymax
        geom = shapely.Point(p) if k == 0 or np.array_equal(path[k - 1], p) else shapely.LineString([path[k - 1], p])
        pos = shapely.Point(p)
        if not inside or any(g.intersects(pos) or g.intersects(geom) for g in world.static):
            hit += 1
    return hit


def _paths(world: World, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Random walks from obstacle vertices and edge points (touching), random points (crossing)."""
    on = []
    for g in world.static:
        c = shapely.get_coordinates(g)
        i = rng.integers(0, len(c) - 1, 10)
        on.append(c)
        on.append(c[i] + rng.random((10, 1)) * (c[i + 1] - c[i]))
    pts = np.concatenate(on)
    r = world.room
    out = []
    for t in range(n):
        m = int(rng.integers(1, 25))
        if t % 3 == 0:
            p = pts[rng.integers(0, len(pts), m)]
        elif t % 3 == 1:
            p = np.column_stack([rng.uniform(r.xmin - 5, r.xmax, m), rng.uniform(r.ymin, r.ymax + 5, m)])
        else:
            p = pts[rng.integers(0, len(pts))] + np.cumsum(rng.normal(0.0, 1.0, (m, 2)), axis=0)
            p[rng.integers(0, m)] = p[0]  # a robot that stays put: a point, not a segment
        out.append(p)
    return out


def test_collisions_count_what_shapely_counts_on_touching_and_crossing_paths() -> None:
    world = World.from_scenario(parse_scenario(_static_paper()))
    rng = np.random.default_rng(23)
    counts = []
    for path in _paths(world, rng, 300):
        want = _shapely_count(world, path)
        assert metrics.collisions(world, path) == want, path.tolist()
        counts.append(want)
    assert sum(c > 0 for c in counts) > 150 and sum(c == 0 for c in counts) > 20  # both kinds were tried


def test_a_path_grazing_an_edge_within_rounding_counts_as_touching() -> None:
    world = World.from_scenario(parse_scenario(_static_paper()))
    # the rectangle [130, 150] x [60, 100]: along its left edge, on it, and a hair away
    on = np.array([[130.0, 70.0], [130.0, 80.0]])
    off = on - [1e-6, 0.0]
    assert metrics.collisions(world, on) == 2
    assert metrics.collisions(world, off) == 0
    assert metrics.collisions(world, np.array([[129.0, 61.0], [131.0, 59.0]])) == 1  # the move cuts the corner


def _shapely_min_clearance(world: World, path: np.ndarray) -> float:
    """The least shapely.distance from any position to any obstacle: every static one, and every
    moving one at that position's iteration (its scenario shape moved by its offset)."""
    pts = shapely.points(path)
    best = np.inf
    if len(world.static):
        best = float(shapely.distance(pts[:, None], np.asarray(world.static)[None, :]).min())
    if world.n_dynamic:
        offs = world.offsets_until(len(path) - 1)  # (n_dyn, n, 2)
        for j, g in enumerate(world.dynamic):
            local = shapely.points(path - offs[j])  # the position in the obstacle's own frame
            best = min(best, float(shapely.distance(local, g).min()))
    return best


def test_min_clearance_is_the_least_shapely_distance_to_every_obstacle() -> None:
    from clients.bench import scaling_world

    rng = np.random.default_rng(5)
    worlds = [World.from_scenario(parse_scenario(_static_paper())),
              World.from_scenario(parse_scenario(scenarios.get("paper"))),
              World.from_scenario(parse_scenario(scaling_world(300, 0)))]
    for world in worlds:
        r = world.room
        for t in range(40):
            m = int(rng.integers(1, 60))
            start = np.array([rng.uniform(r.xmin, r.xmax), rng.uniform(r.ymin, r.ymax)])
            path = start + np.cumsum(rng.normal(0.0, 1.0 + 3.0 * (t % 2), (m, 2)), axis=0)
            assert metrics.min_clearance(world, path) == _shapely_min_clearance(world, path), path.tolist()
