"""The scenario's cross-field geometric checks: robots clear of obstacles and inside the room,
the documented size limits."""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from typing import Any

from planner_core.documents.limits import LIMITS
from planner_core.documents.shapes import CircleShape, DynamicObstacle, PolygonShape, RectangleShape, Room


@functools.lru_cache(maxsize=256)
def cached_geometry_errors(
    room: Room,
    static: tuple[PolygonShape | CircleShape | RectangleShape, ...],
    dynamic: tuple[DynamicObstacle, ...],
    max_iterations: int,
    points: tuple[tuple[str, tuple[float, float]], ...],
) -> tuple[tuple[str, str], ...]:
    """:func:`geometry_errors` of frozen arguments, kept: a sweep's runs and a bench case's
    planners ask it of one map with one set of start points."""
    return tuple(geometry_errors(room=room, static=static, dynamic=dynamic, max_iterations=max_iterations,
                                 points=points))


def geometry_errors(
    *,
    room: Room,
    static: Sequence[PolygonShape | CircleShape | RectangleShape],
    dynamic: Sequence[DynamicObstacle],
    max_iterations: int,
    points: Sequence[tuple[str, tuple[float, float]]],
) -> Iterator[tuple[str, str]]:
    """Cross-field checks of docs/scenario.md: the named ``points`` (field, position) inside the room and
    clear of every obstacle, moving obstacles inside the room, the size limits."""
    total = sum(s.n_vertices() for s in static) + sum(d.shape.n_vertices() for d in dynamic)
    if total > LIMITS.total_vertices:
        yield ("static_obstacles", f"obstacles have {total} vertices in all, over the limit of {LIMITS.total_vertices}")
        return
    recorded = (max_iterations + 1) * (len(dynamic) + 2)
    if recorded > LIMITS.recorded_points:
        yield (
            "max_iterations",
            f"(max_iterations + 1) * (dynamic obstacles + 2) = {recorded} positions to record, over the limit of "
            f"{LIMITS.recorded_points}: lower max_iterations or the number of dynamic obstacles",
        )
        return

    for j, dyn in enumerate(dynamic):
        x0, y0, x1, y1 = dyn.shape.bounds()
        if x0 < room.xmin or y0 < room.ymin or x1 > room.xmax or y1 > room.ymax:
            yield (f"dynamic_obstacles[{j}].shape", "initial shape is not inside the room")

    static_shapes = list(static)
    dynamic_shapes = [d.shape for d in dynamic]
    for field, p in points:
        if not room.contains(p):
            yield (field, f"{list(p)} is outside the room")
            continue
        hit = first_hit(static_shapes, p)
        if hit is not None:
            yield (field, f"inside static_obstacles[{hit}]")
            continue
        hit = first_hit(dynamic_shapes, p)
        if hit is not None:
            yield (field, f"inside dynamic_obstacles[{hit}] (its initial position)")


def first_hit(shapes: list[PolygonShape | CircleShape | RectangleShape], p: tuple[float, float]) -> int | None:
    """Index of the first shape whose polygon (circles: circumscribed) contains ``p`` or has it
    on its boundary (both are collisions, docs/scenario.md#words)."""
    import shapely

    x, y = p
    pt = None  # made for the first shape whose box holds p: most points are in none
    for i, shape in enumerate(shapes):
        x0, y0, x1, y1 = shape.bounds()
        pad = 0.01 * max(x1 - x0, y1 - y0)  # covers a circle's circumscribed polygon
        if x0 - pad <= x <= x1 + pad and y0 - pad <= y <= y1 + pad:
            pt = shapely.Point(p) if pt is None else pt
            if shape.polygon().intersects(pt):
                return i
    return None



def motion_errors(
    *,
    room: Room,
    static: Sequence[PolygonShape | CircleShape | RectangleShape],
    start: tuple[float, float],
    goal: tuple[float, float],
    step: float,
    route: Sequence[tuple[float, float]],
    loop: bool,
    track: Sequence[tuple[float, float]],
) -> list[tuple[str, str]]:
    """Checks of the target's motion (docs/scenario.md): ``route`` waypoints and ``track`` points in the
    room and outside every static obstacle, each track step within ``step`` and clear of the
    static obstacles, a track given instead of (not beside) a route, ``loop`` only with a route.
    Each error names the field and index of the first offending point."""
    errors: list[tuple[str, str]] = []
    if track:
        if route:
            errors.append(("target.route", "a target follows either a track or a route, not both"))
        if loop:
            errors.append(("target.loop", "a track is followed once, it cannot loop"))
    elif loop and not route:
        errors.append(("target.loop", "a patrol needs target.route (at least one waypoint)"))
    shapes = list(static)
    for field, pts in (("target.route", route), ("target.track", track)):
        bad = _first_bad_point(room, shapes, pts)
        if bad is not None:
            errors.append((f"{field}[{bad[0]}]", bad[1]))
    # The steps are checked whenever the points are good, so that a long or crossing step is
    # named beside a misplaced goal or route rather than hidden by it.
    if track and not any(field.startswith("target.track[") for field, _ in errors):
        bad = _first_bad_step(shapes, start, step, track)
        if bad is not None:
            errors.append((f"target.track[{bad[0]}]", bad[1]))
    return errors


def _polygons(shapes: Sequence[PolygonShape | CircleShape | RectangleShape]) -> list[Any]:
    return [s.polygon() for s in shapes]


def _first_bad_point(
    room: Room, shapes: Sequence[PolygonShape | CircleShape | RectangleShape], pts: Sequence[tuple[float, float]]
) -> tuple[int, str] | None:
    """(index, message) of the first point outside the room or in (or on) a static obstacle."""
    if not pts:
        return None
    import numpy as np
    import shapely

    xy = np.asarray(pts, dtype=float).reshape(-1, 2)
    outside = (xy[:, 0] < room.xmin) | (xy[:, 0] > room.xmax) | (xy[:, 1] < room.ymin) | (xy[:, 1] > room.ymax)
    first_out = int(np.argmax(outside)) if outside.any() else len(xy)
    first_in, hit = len(xy), -1
    if shapes:
        tree = shapely.STRtree(_polygons(shapes))
        pi, si = tree.query(shapely.points(xy), predicate="intersects")
        if pi.size:
            j = int(np.argmin(pi))
            first_in, hit = int(pi[j]), int(si[pi == pi[j]].min())
    if first_out == len(xy) and first_in == len(xy):
        return None
    if first_out <= first_in:
        return first_out, f"{xy[first_out].tolist()} is outside the room"
    return first_in, f"inside static_obstacles[{hit}]"


def _first_bad_step(
    shapes: Sequence[PolygonShape | CircleShape | RectangleShape],
    start: tuple[float, float],
    step: float,
    track: Sequence[tuple[float, float]],
) -> tuple[int, str] | None:
    """(index, message) of the first track step longer than ``step`` or through a static obstacle
    (its straight segment, docs/scenario.md#words), the first step from ``start``."""
    import numpy as np
    import shapely

    xy = np.asarray(track, dtype=float).reshape(-1, 2)
    prev = np.vstack([np.asarray(start, dtype=float)[None, :], xy[:-1]])
    length = np.hypot(*(xy - prev).T)
    # Rounding: a track written out with a few decimals may exceed the step by a hair.
    long = length > step * (1.0 + 1e-9) + 1e-12
    first_long = int(np.argmax(long)) if long.any() else len(xy)
    first_cross, hit = len(xy), -1
    if shapes:
        segs = shapely.linestrings(np.stack([prev, xy], axis=1))
        pi, si = shapely.STRtree(_polygons(shapes)).query(segs, predicate="intersects")
        if pi.size:
            j = int(np.argmin(pi))
            first_cross, hit = int(pi[j]), int(si[pi == pi[j]].min())
    if first_long == len(xy) and first_cross == len(xy):
        return None
    if first_long <= first_cross:
        before = "start" if first_long == 0 else "the point before"
        return first_long, f"{length[first_long]:.6g} from {before}, over target.step {step:g}"
    return first_cross, f"the step to it from the point before crosses static_obstacles[{hit}]"
