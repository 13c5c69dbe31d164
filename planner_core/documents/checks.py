"""The scenario's cross-field geometric checks: robots clear of obstacles and inside the room,
the documented size limits."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from planner_core.documents.limits import LIMITS
from planner_core.documents.shapes import CircleShape, DynamicObstacle, PolygonShape, RectangleShape, Room


def geometry_errors(
    *,
    room: Room,
    static: Sequence[PolygonShape | CircleShape | RectangleShape],
    dynamic: Sequence[DynamicObstacle],
    max_iterations: int,
    points: Sequence[tuple[str, tuple[float, float]]],
) -> Iterator[tuple[str, str]]:
    """Cross-field checks of spec §2: the named ``points`` (field, position) inside the room and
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
    on its boundary (both are collisions, spec §1)."""
    import shapely

    x, y = p
    pt = shapely.Point(p)
    for i, shape in enumerate(shapes):
        x0, y0, x1, y1 = shape.bounds()
        pad = 0.01 * max(x1 - x0, y1 - y0)  # covers a circle's circumscribed polygon
        if x0 - pad <= x <= x1 + pad and y0 - pad <= y <= y1 + pad and shape.polygon().intersects(pt):
            return i
    return None

