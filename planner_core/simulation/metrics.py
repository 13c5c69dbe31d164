"""Per-robot metrics of a run (docs/result.md), on exact geometry."""

from __future__ import annotations

from typing import cast

import numpy as np
import shapely

from planner_core.world.truth import World, segments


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


def _chunks(n: int, size: int = 512) -> list[slice]:
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def _box_gap(lo: np.ndarray, hi: np.ndarray, qlo: np.ndarray, qhi: np.ndarray) -> np.ndarray:
    """Distance between axis-aligned boxes (broadcast): an exact lower bound of geometry distance."""
    gap = np.maximum(np.maximum(lo - qhi, qlo - hi), 0.0)
    return cast("np.ndarray", np.hypot(gap[..., 0], gap[..., 1]))


#: Relative to the coordinates' size: far above the rounding of a distance, far below any gap
#: a planner keeps.
_TOUCH = 1e-7


def collisions(world: World, path: np.ndarray) -> int:
    """Iterations with a collision as defined in docs/scenario.md#words (touching counts)."""
    path = np.asarray(path, dtype=float)
    n = len(path)
    hit = ~world.room.inside(path)
    if world.tree is not None:
        # Only a position or move whose distance to the static obstacles is within rounding of
        # zero can touch one: the compiled distances (shapely.distance's numbers) pick those,
        # and shapely's own intersects decides them.
        tol = _TOUCH * max(1.0, float(np.abs(path).max()) if n else 1.0)
        near = np.nonzero(world.segment_clearance(path, path, 0, 2.0 * tol, dynamic=False) <= tol)[0]
        if near.size:
            hit[near[np.unique(world.tree.query(shapely.points(path[near]), predicate="intersects")[0])]] = True
        if n > 1:
            a, b = path[:-1], path[1:]
            near = np.nonzero(world.segment_clearance(a, b, 0, 2.0 * tol, dynamic=False) <= tol)[0]
            if near.size:
                seg = segments(a[near], b[near])
                hit[1 + near[np.unique(world.tree.query(seg, predicate="intersects")[0])]] = True
    if world.n_dynamic:
        offs = world.offsets_until(n - 1)  # (n_dyn, n, 2)
        bounds = world.dynamic_bounds
        prev = np.concatenate([path[:1], path[:-1]])  # segment of iteration k: prev[k] → path[k]
        for sl in _chunks(n):
            # Only (obstacle, iteration) pairs whose boxes meet the segment's box need geometry.
            lo = bounds[:, None, :2] + offs[:, sl]
            hi = bounds[:, None, 2:] + offs[:, sl]
            seg_lo = np.minimum(prev[sl], path[sl])[None]
            seg_hi = np.maximum(prev[sl], path[sl])[None]
            j, kk = np.nonzero(_box_gap(lo, hi, seg_lo, seg_hi) == 0.0)
            if not j.size:
                continue
            k = kk + sl.start
            local = segments(prev[k] - offs[j, k], path[k] - offs[j, k])
            bad = shapely.intersects(local, world.dynamic[j])
            hit[k[bad]] = True
    return int(hit.sum())


#: Below this many static obstacles, every distance from every point costs less than the tree's
#: query that would bound them.
_FEW_OBSTACLES = 64


def min_clearance(world: World, path: np.ndarray) -> float | None:
    """Smallest distance from the robot to any obstacle over the run (None: no obstacles)."""
    path = np.asarray(path, dtype=float)
    best = np.inf
    if world.has_static() and len(path):
        cap = np.inf
        if world.n_static >= _FEW_OBSTACLES:
            # The tree's nearest distance bounds the answer from above, so the packed distances
            # (shapely.distance's numbers) need only look at the obstacles within that bound of
            # the path, not at every obstacle from every point.
            cap = float(world.static_nearest_distance(path).min()) * (1.0 + 1e-9) + 1e-12
        best = min(best, float(world.segment_clearance(path, path, 0, cap, dynamic=False).min()))
    if world.n_dynamic:
        offs = world.offsets_until(len(path) - 1)
        bounds = world.dynamic_bounds
        diag = np.hypot(bounds[:, 2] - bounds[:, 0], bounds[:, 3] - bounds[:, 1])[:, None]
        for sl in _chunks(len(path)):
            lo = bounds[:, None, :2] + offs[:, sl]
            hi = bounds[:, None, 2:] + offs[:, sl]
            low = _box_gap(lo, hi, path[None, sl], path[None, sl])  # ≤ the true distance
            # The true distance is at most box gap + box diagonal: only pairs whose lower bound
            # beats the best such upper bound (and the best so far) can hold the minimum.
            cut = min(best, float((low + diag).min()))
            j, kk = np.nonzero(low <= cut)
            if not j.size:
                continue
            k = kk + sl.start
            at = path[k] - offs[j, k]
            best = min(best, float(world.dynamic_distances(at, at, j).min()))
    return None if not np.isfinite(best) else best


def robot_metrics(world: World, path: np.ndarray) -> dict[str, float | int | None]:
    """A robot's metrics of docs/result.md over ``path`` (its positions, start first) in ``world``."""
    return {
        "path_length": path_length(path),
        "smoothness_deg": smoothness_deg(path),
        "min_clearance": min_clearance(world, path),
        "collisions": collisions(world, path),
    }
