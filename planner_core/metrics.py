"""Per-robot metrics of a run (spec §3), on exact geometry."""

from __future__ import annotations

import numpy as np
import shapely

from planner_core.world import World, segments


def path_length(path: np.ndarray) -> float:
    """(2): SPL = Σ d(p(t), p(t+1))."""
    path = np.asarray(path, dtype=float)
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def smoothness_deg(path: np.ndarray) -> float:
    """Sum of absolute heading changes between consecutive (non-zero) moves, in degrees."""
    d = np.diff(np.asarray(path, dtype=float), axis=0)
    d = d[np.hypot(*d.T) > 1e-12] if len(d) else d
    if len(d) < 2:
        return 0.0
    h = np.arctan2(d[:, 1], d[:, 0])
    turn = np.mod(np.diff(h) + np.pi, 2 * np.pi) - np.pi
    return float(np.degrees(np.abs(turn)).sum())


def collisions(world: World, path: np.ndarray) -> int:
    """Iterations with a collision as defined in spec §1 (touching counts)."""
    path = np.asarray(path, dtype=float)
    n = len(path)
    hit = ~world.room.inside(path)
    pts = shapely.points(path)
    segs = segments(path[:-1], path[1:]) if n > 1 else np.zeros(0, dtype=object)
    if world.tree is not None:
        hit[np.unique(world.tree.query(pts, predicate="intersects")[0])] = True
        if n > 1:
            hit[1 + np.unique(world.tree.query(segs, predicate="intersects")[0])] = True
    if world.n_dynamic:
        offs = world.offsets_until(n - 1)  # (n_dyn, n, 2)
        for j in range(world.n_dynamic):
            local = path - offs[j]
            hit |= shapely.intersects(shapely.points(local), world.dynamic[j])
            if n > 1:
                # The segment of iteration k against the obstacle where it is at the end of k.
                seg = segments(path[:-1] - offs[j, 1:], local[1:])
                hit[1:] |= shapely.intersects(seg, world.dynamic[j])
    return int(hit.sum())


def min_clearance(world: World, path: np.ndarray) -> float | None:
    """Smallest distance from the robot to any obstacle over the run (None: no obstacles)."""
    path = np.asarray(path, dtype=float)
    best = np.inf
    if world.tree is not None:
        _, dist = world.tree.query_nearest(shapely.points(path), return_distance=True, all_matches=False)
        best = min(best, float(dist.min()))
    if world.n_dynamic:
        offs = world.offsets_until(len(path) - 1)
        for j in range(world.n_dynamic):
            best = min(best, float(shapely.distance(shapely.points(path - offs[j]), world.dynamic[j]).min()))
    return None if not np.isfinite(best) else best


def robot_metrics(world: World, path: np.ndarray) -> dict[str, float | int | None]:
    return {
        "path_length": path_length(path),
        "smoothness_deg": smoothness_deg(path),
        "min_clearance": min_clearance(world, path),
        "collisions": collisions(world, path),
    }
