"""The room and the obstacles of the scenario document: the shapes (polygon, circle, rectangle)
and the moving obstacle, a shape with a speed and a heading."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from planner_core.documents.fields import Angle, Coord, FrozenModel, Point, PositiveLength, Speed
from planner_core.documents.limits import CIRCLE_SEGMENTS, LIMITS
from planner_core.errors import ScenarioError

if TYPE_CHECKING:
    import shapely

class Room(FrozenModel):
    """The axis-aligned rectangular room that holds everything."""

    xmin: Coord = Field(description="Left wall (x of the room's lower-left corner).")
    ymin: Coord = Field(description="Bottom wall (y of the room's lower-left corner).")
    xmax: Coord = Field(description="Right wall; must be greater than xmin.")
    ymax: Coord = Field(description="Top wall; must be greater than ymin.")

    @model_validator(mode="after")
    def _positive_size(self) -> Room:
        errors = []
        if self.xmax <= self.xmin:
            errors.append(("xmax", f"room width must be positive (xmax {self.xmax} <= xmin {self.xmin})"))
        if self.ymax <= self.ymin:
            errors.append(("ymax", f"room height must be positive (ymax {self.ymax} <= ymin {self.ymin})"))
        if errors:
            raise ScenarioError(errors)
        return self

    def contains(self, point: tuple[float, float]) -> bool:
        """Closed test: a point on a wall is inside (it is not *outside* the room, docs/scenario.md#words)."""
        x, y = point
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax

    def polygon(self) -> shapely.Polygon:
        """The room as a rectangle polygon."""
        import shapely

        return shapely.box(self.xmin, self.ymin, self.xmax, self.ymax)


class PolygonShape(FrozenModel):
    """A simple polygon given by its vertices (either orientation; closing vertex optional)."""

    type: Literal["polygon"] = Field(description='Shape tag: "polygon".')
    points: tuple[Point, ...] = Field(
        description="Vertices [[x, y], ...]: at least 3 distinct points, a simple (non self-intersecting) ring.",
    )

    @field_validator("points", mode="before")
    @classmethod
    def _cap(cls, points: Any) -> Any:
        # before the per-vertex validation, so an oversized polygon costs nothing
        if isinstance(points, (list, tuple)) and len(points) > LIMITS.polygon_vertices + 1:  # +1: closing vertex
            raise ValueError(f"at most {LIMITS.polygon_vertices} vertices per polygon, got {len(points)}")
        return points

    @field_validator("points")
    @classmethod
    def _simple(cls, points: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
        ring = points[:-1] if len(points) > 1 and points[0] == points[-1] else points
        if len(set(ring)) < 3:
            raise ValueError(f"a polygon needs at least 3 distinct points, got {len(set(ring))}")
        if len(ring) > LIMITS.polygon_vertices:
            raise ValueError(f"at most {LIMITS.polygon_vertices} vertices per polygon, got {len(ring)}")
        problem = _ring_problem(ring)
        if problem is not None:
            raise ValueError(problem)
        return points

    def n_vertices(self) -> int:
        """The number of distinct vertices (a closing vertex not counted)."""
        return len(self.points) - (1 if self.points[0] == self.points[-1] else 0)

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        """The polygon itself (``segments`` is ignored; it exists for a uniform interface)."""
        return _polygon_of(self)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the vertices."""
        xs = [p[0] for p in self.points]
        ys = [p[1] for p in self.points]
        return min(xs), min(ys), max(xs), max(ys)

    def translated(self, dx: float, dy: float) -> PolygonShape:
        """The same polygon moved by (dx, dy)."""
        return PolygonShape(type="polygon", points=tuple((x + dx, y + dy) for x, y in self.points))


@functools.lru_cache(maxsize=8)
def _unit_polygon(segments: int) -> Any:
    """(segments, 2) vertices of the regular polygon on the unit circle (read only)."""
    import numpy as np

    step = 2.0 * math.pi / segments
    unit = np.array([(math.cos(i * step), math.sin(i * step)) for i in range(segments)])
    unit.flags.writeable = False
    return unit


def circle_rings(circles: Sequence[CircleShape], segments: int = CIRCLE_SEGMENTS) -> Any:
    """(n, segments, 2) vertices of the circumscribed regular polygons of many circles at once.

    The vertex radius is ``radius / cos(pi / segments)``; one formula for :meth:`CircleShape.polygon`
    and :func:`shape_polygons`, so both give the same geometry to the last bit.
    """
    import numpy as np

    if segments < 3:
        raise ValueError("segments must be at least 3")
    unit = _unit_polygon(segments)
    centers = np.array([c.center for c in circles], dtype=float).reshape(-1, 1, 2)
    radii = np.array([c.radius for c in circles], dtype=float).reshape(-1, 1, 1) / math.cos(math.pi / segments)
    return centers + radii * unit[None, :, :]


def shape_polygons(shapes: Sequence[Any]) -> Any:
    """The polygons of many shapes, as an object array."""
    import numpy as np

    out = np.empty(len(shapes), dtype=object)
    for i, sh in enumerate(shapes):
        out[i] = sh.polygon()
    return out


#: Shapes whose polygon is kept: a sweep's runs, and every run of a bench case, repeat one map.
SHAPE_CACHE = 4096


@functools.lru_cache(maxsize=SHAPE_CACHE)
def _ring_problem(ring: tuple[tuple[float, float], ...]) -> str | None:
    """Why the ring of distinct vertices ``ring`` is not a simple polygon of positive area (None: it is)."""
    import shapely

    poly = shapely.Polygon(ring)
    if not shapely.is_valid(poly):
        if shapely.convex_hull(shapely.multipoints(ring)).area == 0.0:  # flat: GEOS says self-intersection
            return "polygon has zero area: its points lie on one line"
        return f"polygon is not simple: {shapely.is_valid_reason(poly)}"
    if poly.area <= 0.0:
        return "polygon has zero area"
    return None


@functools.lru_cache(maxsize=SHAPE_CACHE)
def _polygon_of(shape: PolygonShape | CircleShape | RectangleShape) -> shapely.Polygon:
    """The polygon of a shape (a circle's circumscribed ``CIRCLE_SEGMENTS``-gon). Shapes are
    frozen and shapely geometries immutable, so one polygon serves every equal shape (equal
    fields: the same numbers, so the same polygon)."""
    import shapely

    if isinstance(shape, CircleShape):
        polygon: shapely.Polygon = shapely.polygons(circle_rings([shape])[0])
        return polygon
    if isinstance(shape, RectangleShape):
        return shapely.box(shape.min[0], shape.min[1], shape.max[0], shape.max[1])
    return shapely.Polygon(shape.points)


class CircleShape(FrozenModel):
    """A disc."""

    type: Literal["circle"] = Field(description='Shape tag: "circle".')
    center: Point = Field(description="Centre [x, y].")
    radius: PositiveLength = Field(description="Radius, > 0.")

    def n_vertices(self) -> int:
        """The vertex count of the polygon standing for the circle (``CIRCLE_SEGMENTS``)."""
        return CIRCLE_SEGMENTS

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        """A regular ``segments``-gon circumscribed about the circle.

        Its edge midpoints touch the circle (vertex radius ``radius / cos(pi / segments)``), so a
        point outside the polygon is outside the circle: treating the polygon as the obstacle is
        conservative for collisions.
        """
        if segments == CIRCLE_SEGMENTS:
            return _polygon_of(self)
        import shapely

        polygon: shapely.Polygon = shapely.polygons(circle_rings([self], segments)[0])
        return polygon

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounds of the exact disc (not of the circumscribed polygon)."""
        cx, cy = self.center
        return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius

    def translated(self, dx: float, dy: float) -> CircleShape:
        """The same circle moved by (dx, dy)."""
        return CircleShape(type="circle", center=(self.center[0] + dx, self.center[1] + dy), radius=self.radius)


class RectangleShape(FrozenModel):
    """An axis-aligned rectangle."""

    type: Literal["rectangle"] = Field(description='Shape tag: "rectangle".')
    min: Point = Field(description="Lower-left corner [x, y].")
    max: Point = Field(description="Upper-right corner [x, y]; both coordinates greater than min's.")

    @model_validator(mode="after")
    def _positive_size(self) -> RectangleShape:
        if not (self.max[0] > self.min[0] and self.max[1] > self.min[1]):
            raise ScenarioError("max", f"rectangle size must be positive: max {list(self.max)} must exceed min {list(self.min)} in x and y")
        return self

    def n_vertices(self) -> int:
        """4."""
        return 4

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        """The rectangle as a polygon (``segments`` is ignored; it exists for a uniform interface)."""
        return _polygon_of(self)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax): the corners."""
        return self.min[0], self.min[1], self.max[0], self.max[1]

    def translated(self, dx: float, dy: float) -> RectangleShape:
        """The same rectangle moved by (dx, dy)."""
        return RectangleShape(
            type="rectangle",
            min=(self.min[0] + dx, self.min[1] + dy),
            max=(self.max[0] + dx, self.max[1] + dy),
        )


Shape = Annotated[PolygonShape | CircleShape | RectangleShape, Field(discriminator="type")]
SHAPE_TYPES = ("polygon", "circle", "rectangle")


class DynamicObstacle(FrozenModel):
    """An obstacle translated every iteration by (7)–(8), reflected off the room's walls."""

    shape: Shape = Field(description="Its shape at iteration 0; must lie inside the room.")
    speed: Speed = Field(
        description="v_obs of (7)–(8): distance moved per iteration, >= 0."
    )
    heading_deg: Angle = Field(
        description="phi_obs of (7)–(8) in degrees, counter-clockwise from +x."
    )
