"""The boundary documents of pathchase: the scenario (``pathchase.scenario/1``) and the result
(``pathchase.result/1``) of the spec (§2–§3; docs/scenario.md and docs/result.md), as pydantic v2 models.

These models are the single source of truth for input validation: the CLI, the library and the
REST service (its request schema and OpenAPI) all validate through them. ``parse_scenario`` turns
every validation failure into a :class:`~planner_core.errors.ScenarioError` whose fields are
dotted paths with list indices (``static_obstacles[2].radius``).

Numbers are strict (a JSON string or a boolean is not a number) and finite (NaN and infinities
are rejected, including JSON ``NaN`` / ``Infinity`` literals). Scenario collections are tuples so
that a validated scenario is immutable.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    field_validator,
    model_validator,
)

from planner_core.errors import ScenarioError

if TYPE_CHECKING:  # heavy or concurrently written modules: imported lazily where used
    import shapely

    from planner_core.optimiser import PsoBaConfig

SCENARIO_SCHEMA = "pathchase.scenario/1"
RESULT_SCHEMA = "pathchase.result/1"


@dataclass(frozen=True)
class Limits:
    """Size limits of a scenario document, so that one request cannot exhaust a worker."""

    static_obstacles: int = 5000
    dynamic_obstacles: int = 500
    polygon_vertices: int = 1000  # per polygon
    total_vertices: int = 500_000  # all obstacles; a circle counts CIRCLE_SEGMENTS, a rectangle 4
    max_iterations: int = 100_000
    # (max_iterations + 1) * (dynamic obstacles + 2): points a result (and its progress events)
    # may record; keeps one result document under ~100 MB of JSON
    recorded_points: int = 2_000_000
    coordinate: float = 1e6  # |any coordinate, length or speed|
    swarm_size: int = 1000  # pso_particles, ba_bats
    optimiser_iterations: int = 1000  # pso_iterations, ba_iterations
    evaluations_per_move: int = 1_000_000  # pso_particles * pso_iterations * ba_bats * ba_iterations
    n_sensors: int = 360
    name_length: int = 200
    seed: int = 2**63 - 1  # fits a signed 64-bit column

    def as_dict(self) -> dict[str, int | float]:
        return asdict(self)


LIMITS = Limits()

# Segments of the regular polygon that stands for a circle (world geometry and vertex budget).
CIRCLE_SEGMENTS = 64

# --------------------------------------------------------------------------------------------
# Number types
# --------------------------------------------------------------------------------------------

_C = LIMITS.coordinate
# A coordinate or length of the world: strict, finite, bounded.
Coord = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-_C, le=_C)]
PositiveLength = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=_C)]
Point = tuple[Coord, Coord]
Speed = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=_C)]
Angle = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=-_C, le=_C)]


def _tolist(value: Any) -> Any:
    # Lets the simulation hand numpy arrays to the result models without importing numpy here.
    tolist = getattr(value, "tolist", None)
    return tolist() if callable(tolist) else value


# Result coordinates are computed by us, not typed in: finite, but not bounded.
Vec2 = tuple[Annotated[float, Field(allow_inf_nan=False)], Annotated[float, Field(allow_inf_nan=False)]]
PointList = Annotated[list[Vec2], BeforeValidator(_tolist)]

_MODEL_CONFIG = ConfigDict(frozen=True, extra="forbid")


class _Frozen(BaseModel):
    model_config = _MODEL_CONFIG


# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------


class Room(_Frozen):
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
        """Closed test: a point on a wall is inside (it is not *outside* the room, spec §1)."""
        x, y = point
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax

    def polygon(self) -> shapely.Polygon:
        import shapely

        return shapely.box(self.xmin, self.ymin, self.xmax, self.ymax)


class PolygonShape(_Frozen):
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
        import shapely

        poly = shapely.Polygon(ring)
        if not shapely.is_valid(poly):
            raise ValueError(f"polygon is not simple: {shapely.is_valid_reason(poly)}")
        if poly.area <= 0.0:
            raise ValueError("polygon has zero area")
        return points

    def n_vertices(self) -> int:
        return len(self.points) - (1 if self.points[0] == self.points[-1] else 0)

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        """The polygon itself (``segments`` is ignored; it exists for a uniform interface)."""
        import shapely

        return shapely.Polygon(self.points)

    def bounds(self) -> tuple[float, float, float, float]:
        xs = [p[0] for p in self.points]
        ys = [p[1] for p in self.points]
        return min(xs), min(ys), max(xs), max(ys)

    def translated(self, dx: float, dy: float) -> PolygonShape:
        return PolygonShape(type="polygon", points=tuple((x + dx, y + dy) for x, y in self.points))


def circle_rings(circles: Sequence[CircleShape], segments: int = CIRCLE_SEGMENTS) -> Any:
    """(n, segments, 2) vertices of the circumscribed regular polygons of many circles at once.

    The vertex radius is ``radius / cos(pi / segments)``; one formula for :meth:`CircleShape.polygon`
    and :func:`shape_polygons`, so both give the same geometry to the last bit.
    """
    import numpy as np

    if segments < 3:
        raise ValueError("segments must be at least 3")
    step = 2.0 * math.pi / segments
    unit = np.array([(math.cos(i * step), math.sin(i * step)) for i in range(segments)])
    centers = np.array([c.center for c in circles], dtype=float).reshape(-1, 1, 2)
    radii = np.array([c.radius for c in circles], dtype=float).reshape(-1, 1, 1) / math.cos(math.pi / segments)
    return centers + radii * unit[None, :, :]


def shape_polygons(shapes: Sequence[Any]) -> Any:
    """The polygons of many shapes (circles built in one vectorised call), as an object array."""
    import numpy as np
    import shapely

    out = np.empty(len(shapes), dtype=object)
    circles = [i for i, sh in enumerate(shapes) if isinstance(sh, CircleShape)]
    if circles:
        out[circles] = shapely.polygons(circle_rings([shapes[i] for i in circles]))
    for i, sh in enumerate(shapes):
        if not isinstance(sh, CircleShape):
            out[i] = sh.polygon()
    return out


class CircleShape(_Frozen):
    """A disc."""

    type: Literal["circle"] = Field(description='Shape tag: "circle".')
    center: Point = Field(description="Centre [x, y].")
    radius: PositiveLength = Field(description="Radius, > 0.")

    def n_vertices(self) -> int:
        return CIRCLE_SEGMENTS

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        """A regular ``segments``-gon circumscribed about the circle.

        Its edge midpoints touch the circle (vertex radius ``radius / cos(pi / segments)``), so a
        point outside the polygon is outside the circle: treating the polygon as the obstacle is
        conservative for collisions.
        """
        import shapely

        return shapely.polygons(circle_rings([self], segments)[0])

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounds of the exact disc (not of the circumscribed polygon)."""
        cx, cy = self.center
        return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius

    def translated(self, dx: float, dy: float) -> CircleShape:
        return CircleShape(type="circle", center=(self.center[0] + dx, self.center[1] + dy), radius=self.radius)


class RectangleShape(_Frozen):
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
        return 4

    def polygon(self, segments: int = CIRCLE_SEGMENTS) -> shapely.Polygon:
        import shapely

        return shapely.box(self.min[0], self.min[1], self.max[0], self.max[1])

    def bounds(self) -> tuple[float, float, float, float]:
        return self.min[0], self.min[1], self.max[0], self.max[1]

    def translated(self, dx: float, dy: float) -> RectangleShape:
        return RectangleShape(
            type="rectangle",
            min=(self.min[0] + dx, self.min[1] + dy),
            max=(self.max[0] + dx, self.max[1] + dy),
        )


Shape = Annotated[Union[PolygonShape, CircleShape, RectangleShape], Field(discriminator="type")]
SHAPE_TYPES = ("polygon", "circle", "rectangle")


class DynamicObstacle(_Frozen):
    """An obstacle translated every iteration by (7)–(8), reflected off the room's walls."""

    shape: Shape = Field(description="Its shape at iteration 0; must lie inside the room.")
    speed: Speed = Field(
        description="v_obs of (7)–(8): distance moved per iteration, >= 0."
    )
    heading_deg: Angle = Field(
        description="phi_obs of (7)–(8) in degrees, counter-clockwise from +x."
    )


class Target(_Frozen):
    """Robot 1: drives from start to its own fixed goal."""

    start: Point = Field(description="Start position [x, y] (paper: (120, 120)).")
    goal: Point = Field(description="Its fixed goal [x, y] (paper: (20, 60)); equal to start for a static target.")
    step: PositiveLength = Field(description="Largest move per iteration, > 0.")


class Chaser(_Frozen):
    """Robot 2: chases the target's current position."""

    start: Point = Field(description="Start position [x, y] (paper: (160, 5)).")
    step: PositiveLength = Field(description="Largest move per iteration, > 0.")


# --------------------------------------------------------------------------------------------
# Planner settings
# --------------------------------------------------------------------------------------------


# Planner setting types: strict, finite, with the bounds the method needs.
_Unit = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=1.0)]  # [0, 1]
_OpenUnit = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, lt=1.0)]  # (0, 1)
_Floor = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, lt=1.0)]  # [0, 1)
_Epsilon = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=1.0)]  # (0, 1]
_Coef = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=10.0)]  # [0, 10]
_Gamma = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=100.0)]  # (0, 100]
_Freq = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=100.0)]  # [0, 100]
_PosSmall = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=10.0)]  # (0, 10]
_Size = Annotated[int, Strict(), Field(ge=1, le=LIMITS.swarm_size)]
_Iters = Annotated[int, Strict(), Field(ge=1, le=LIMITS.optimiser_iterations)]
_Sensors = Annotated[int, Strict(), Field(ge=4, le=LIMITS.n_sensors)]
_MaxIterations = Annotated[int, Strict(), Field(ge=1, le=LIMITS.max_iterations)]
_Seed = Annotated[int, Strict(), Field(ge=0, le=LIMITS.seed)]


class PlannerSettings(_Frozen):
    """Every tuning constant of the paper's method (PSO–BA + LS + ODA) for one robot."""

    algorithm: Literal["pso-ba", "pso", "ba", "pure-pursuit", "apf", "visibility", "ompl", "predictive",
                       "predictive-pso-ba", "predictive-step"] = Field(
        "pso-ba",
        description=(
            'Planner: "pso-ba" is the paper\'s PSO–BA + LS + ODA (default). Baselines (ours, '
            'planner_core/baselines.py): "pso" and "ba" (each optimiser alone in the same LS + ODA '
            'loop), "pure-pursuit" (straight at the goal, same LS + ODA), "apf" (artificial potential '
            'field), "visibility" (shortest path on a visibility graph around the inflated static '
            'obstacles, replanned every iteration), "ompl" (OMPL\'s RRTConnect + path simplification; needs '
            'the peers extra, planner_core/ompl_planner.py). '
            '"predictive" (planner_core/predictive.py): target prediction '
            'from its observed positions, the earliest reachable meeting point by the geodesic round the known '
            'obstacles, a route on what the robot knows, the route\'s straight step (the fallbacks ranked by '
            'length, security and smoothness); it does its own interception whatever "aim" says. '
            '"predictive-pso-ba": the same with the local waypoint chosen by the paper\'s PSO–BA over that '
            'fitness (measured: more clearance, no shorter chases, more CPU; see the README). '
            '"predictive-step" is read as "predictive" (its name in earlier results).'
        ),
    )

    @field_validator("algorithm", mode="before")
    @classmethod
    def _alias(cls, v: object) -> object:
        # the straight-step planner was "predictive-step" before it became the default
        return "predictive" if v == "predictive-step" else v
    # fitness (1)–(6)
    w1: _Unit = Field(0.5, description="Weight of the distance objective f1 in (4); w1 + w2 = 1 (5). Ours (paper leaves it open).")
    w2: _Unit = Field(0.5, description="Weight of the angle objective f2 in (4); w1 + w2 = 1 (5). Ours (paper leaves it open).")
    e: _Epsilon = Field(0.001, description="e of (6), keeps 1 / (f + e) finite. Paper's value (0.001).")
    distance_floor: _Floor = Field(
        0.3, description="Lower end of the normalised distance range [floor, 1] of §2.1.2. Paper's value (0.3)."
    )
    # PSO (9)–(10) over (alpha, gamma)
    pso_particles: _Size = Field(5, description="NP, PSO particles (alpha, gamma) of Algorithm 1. Ours.")
    pso_iterations: _Iters = Field(5, description="PSO iterations of Algorithm 1 per move. Ours.")
    pso_c1: _Coef = Field(2.0, description="c1 of (9), cognitive coefficient. Ours (the usual 2.0).")
    pso_c2: _Coef = Field(2.0, description="c2 of (9), social coefficient. Ours (the usual 2.0).")
    pso_inertia: _Unit = Field(
        1.0, description="Factor on v_i(t) in (9); 1.0 is (9) as printed. Ours."
    )
    alpha_min: _OpenUnit = Field(
        0.1, description="Lower end of the PSO search range for BA's alpha of (15) (0 < alpha < 1). Ours."
    )
    alpha_max: _OpenUnit = Field(
        0.99, description="Upper end of the PSO search range for BA's alpha of (15); > alpha_min. Ours."
    )
    gamma_min: _Gamma = Field(
        0.1, description="Lower end of the PSO search range for BA's gamma of (16) (gamma > 0). Ours."
    )
    gamma_max: _Gamma = Field(
        2.0, description="Upper end of the PSO search range for BA's gamma of (16); > gamma_min. Ours."
    )
    # BA (11)–(16)
    ba_bats: _Size = Field(10, description="NB, bats per BA run of Algorithm 1. Ours.")
    ba_iterations: _Iters = Field(10, description="BA iterations per PSO particle. Ours.")
    f_min: _Freq = Field(0.0, description="f_min of (11), lowest bat frequency. Ours.")
    f_max: _Freq = Field(2.0, description="f_max of (11), highest bat frequency; >= f_min. Ours.")
    loudness: _PosSmall = Field(1.0, description="A_i(0), initial loudness of (14)–(15). Ours.")
    pulse_rate: _Unit = Field(0.5, description="r_i(0), initial pulse rate of (16). Ours.")
    ba_sigma: _PosSmall = Field(
        0.1, description="sigma of the random walk (14), in units of the robot's step. Ours."
    )
    step_completion: Annotated[bool, Strict()] = Field(
        True,
        description=(
            "After each BA run, also try its best waypoint stretched to the full step along its own "
            "heading, kept only if its fitness (6) is not worse. Not in the paper (false gives the "
            "literal Algorithm 1). Ours: at any practical budget the bats rarely land exactly "
            "on the step circle (docs/optimiser_budget.md)."
        ),
    )
    # LS (17)–(22)
    ds: PositiveLength = Field(0.5, description="ds of (22), LS safety distance kept from an obstacle; >= hard_margin. Ours.")
    ls_scale: PositiveLength = Field(
        1.0, description="s of (17)–(21), width of the neighbourhood around a move's segment. Ours."
    )
    # ODA (23)–(24), Figures 8–14
    n_sensors: _Sensors = Field(
        12, description="Number of range sensors of §5.1 (each covers 360/n degrees). Paper's value (12)."
    )
    sensing_range: PositiveLength = Field(10.0, description="sr of (23) and of the room-wall test of §5.2. Ours.")
    wall_distance: PositiveLength = Field(
        1.5, description="Desired distance to a followed wall in wall following (§5.2); < sensing_range. Ours."
    )
    memory_radius: PositiveLength = Field(
        1.0, description="Radius within which a wall-following point counts as visited (Fig. 13 memory). Ours."
    )
    hard_margin: PositiveLength = Field(
        0.05, description="Minimum clearance every emitted move keeps from every obstacle and wall (safety). Ours."
    )
    # baselines (planner_core/baselines.py); unused by "pso-ba"
    ba_alpha: _OpenUnit = Field(0.9, description='alpha of (15) for "ba" alone (fixed, no PSO). Ours (Yang\'s usual 0.9).')
    ba_gamma: _Gamma = Field(0.9, description='gamma of (16) for "ba" alone (fixed, no PSO). Ours (Yang\'s usual 0.9).')
    apf_gain: _PosSmall = Field(
        0.2,
        description=(
            '"apf": repulsive gain; an obstacle at distance d < apf_influence pushes with '
            "apf_gain * (1/u - 1) / u**2, u = d / apf_influence (Khatib's field, dimensionless), "
            "against a unit pull towards the goal. Ours."
        ),
    )
    apf_influence: PositiveLength = Field(
        5.0, description='"apf": distance beyond which an obstacle does not repel (rho0). Ours.'
    )
    visibility_margin: PositiveLength = Field(
        0.5, description=('"visibility", "ompl": inflation of the static obstacles around which the path is planned '
                          '(at least 2 x hard_margin is used); "predictive", "predictive-pso-ba": the same under '
                          'knowledge "sensors", 0.6 x it under "map", and half the clearance their fitness wants. Ours.')
    )
    ompl_iterations: Annotated[int, Strict(), Field(ge=1, le=100_000)] = Field(
        2000, description='"ompl": RRTConnect iterations per search (the budget of one replanning; a count, never wall time, so runs are deterministic). Ours.'
    )
    knowledge: Literal["sensors", "map"] = Field(
        "sensors",
        description=(
            'What the planner knows of the static obstacles (spec section 9): "sensors" (default, the '
            "paper's unknown environment): the parts within sensing_range of a position the robot has "
            'occupied, remembered, the rest assumed free; moving obstacles only while within sensing_range. '
            '"map": every static obstacle from iteration 0, every moving obstacle\'s current position. '
            "Moving obstacles' later positions are always the planner's own estimate. Ours (spec section 9)."
        ),
    )
    aim: Literal["target", "intercept"] = Field(
        "target",
        description=(
            'Where the chaser heads (spec section 9): "target" (default, the paper) the target\'s observed '
            'position; "intercept" the earliest point where it can meet the target, predicted from the '
            "target's observed positions (constant velocity) and measured with the planner's own distance "
            "estimate (geodesic around the known obstacles). The target ignores it. Ours (spec section 9)."
        ),
    )

    @model_validator(mode="after")
    def _consistent(self) -> PlannerSettings:
        errors: list[tuple[str, str]] = []
        if not math.isclose(self.w1 + self.w2, 1.0, rel_tol=0.0, abs_tol=1e-9):
            errors.append(("w2", f"w1 + w2 must be 1 (equation (5)), got {self.w1} + {self.w2}"))
        if self.alpha_min >= self.alpha_max:
            errors.append(("alpha_max", f"alpha_max ({self.alpha_max}) must be greater than alpha_min ({self.alpha_min})"))
        if self.gamma_min >= self.gamma_max:
            errors.append(("gamma_max", f"gamma_max ({self.gamma_max}) must be greater than gamma_min ({self.gamma_min})"))
        if self.f_min > self.f_max:
            errors.append(("f_max", f"f_max ({self.f_max}) must not be less than f_min ({self.f_min})"))
        if self.algorithm == "ompl":
            from planner_core.ompl_planner import available, missing_message  # ompl itself only if asked for

            if not available():
                errors.append(("algorithm", missing_message()))
        if self.ds < self.hard_margin:
            errors.append(("ds", f"ds ({self.ds}) must be at least hard_margin ({self.hard_margin})"))
        if self.wall_distance >= self.sensing_range:
            errors.append(("wall_distance", f"wall_distance ({self.wall_distance}) must be less than sensing_range ({self.sensing_range})"))
        if self.wall_distance <= self.hard_margin:
            errors.append(("wall_distance", f"wall_distance ({self.wall_distance}) must be greater than hard_margin ({self.hard_margin})"))
        work = self.pso_particles * self.pso_iterations * self.ba_bats * self.ba_iterations
        if work > LIMITS.evaluations_per_move:
            errors.append((
                "ba_iterations",
                f"pso_particles * pso_iterations * ba_bats * ba_iterations = {work} exceeds "
                f"the limit of {LIMITS.evaluations_per_move} fitness evaluations per move",
            ))
        if errors:
            raise ScenarioError(errors)
        return self

    def optimiser_config(self) -> PsoBaConfig:
        """The optimiser's own configuration: every ``PsoBaConfig`` field, taken by name from here."""
        from dataclasses import fields

        from planner_core.optimiser import PsoBaConfig

        return PsoBaConfig(**{f.name: getattr(self, f.name) for f in fields(PsoBaConfig)})


# --------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------


class Scenario(_Frozen):
    """A chase: the room, its obstacles, the two robots and their planners (spec §2)."""

    model_config = ConfigDict(frozen=True, extra="forbid", serialize_by_alias=True)

    schema_: Literal["pathchase.scenario/1"] = Field(
        SCENARIO_SCHEMA, alias="schema", description='Document schema, "pathchase.scenario/1" (optional).'
    )
    name: Annotated[str, Field(max_length=LIMITS.name_length)] = Field("unnamed", description="Free-form name.")
    room: Room = Field(description="The room.")
    static_obstacles: tuple[Shape, ...] = Field(
        (), max_length=LIMITS.static_obstacles, description="Obstacles that never move."
    )
    dynamic_obstacles: tuple[DynamicObstacle, ...] = Field(
        (), max_length=LIMITS.dynamic_obstacles, description="Obstacles moving linearly by (7)–(8)."
    )
    target: Target = Field(description="Robot 1, the moving target.")
    chaser: Chaser = Field(description="Robot 2, the chaser.")
    capture_radius: PositiveLength = Field(
        2.0, description="The chaser captures the target when within this distance of it."
    )
    max_iterations: _MaxIterations = Field(
        1000, description="The run stops with outcome timeout after this many iterations."
    )
    seed: _Seed = Field(0, description="Seed of the run's random generator (same seed, same result).")
    planner: PlannerSettings = Field(default_factory=PlannerSettings, description="The chaser's planner.")
    target_planner: PlannerSettings = Field(default_factory=PlannerSettings, description="The target's planner.")

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        errors = list(_geometry_errors(self))
        # A robot that moves further in one iteration than it can sense could drive into an
        # obstacle it has not seen yet: under "sensors" its range must exceed its step.
        for who, robot, ps in (("planner", self.chaser, self.planner), ("target_planner", self.target, self.target_planner)):
            if ps.knowledge == "sensors" and ps.sensing_range <= robot.step + 2.0 * ps.hard_margin:
                errors.append((
                    f"{who}.sensing_range",
                    f"sensing_range ({ps.sensing_range}) must exceed the robot's step + 2 x hard_margin "
                    f"({robot.step + 2.0 * ps.hard_margin}) under knowledge \"sensors\"",
                ))
        if errors:
            raise ScenarioError(errors)
        return self


def _geometry_errors(sc: Scenario) -> Iterator[tuple[str, str]]:
    """Cross-field checks of spec §2: robots clear of obstacles and inside the room, sizes."""
    import shapely

    total = sum(s.n_vertices() for s in sc.static_obstacles) + sum(
        d.shape.n_vertices() for d in sc.dynamic_obstacles
    )
    if total > LIMITS.total_vertices:
        yield ("static_obstacles", f"obstacles have {total} vertices in all, over the limit of {LIMITS.total_vertices}")
        return
    points = (sc.max_iterations + 1) * (len(sc.dynamic_obstacles) + 2)
    if points > LIMITS.recorded_points:
        yield (
            "max_iterations",
            f"(max_iterations + 1) * (dynamic obstacles + 2) = {points} positions to record, over the limit of "
            f"{LIMITS.recorded_points}: lower max_iterations or the number of dynamic obstacles",
        )
        return

    room = sc.room
    for j, dyn in enumerate(sc.dynamic_obstacles):
        x0, y0, x1, y1 = dyn.shape.bounds()
        if x0 < room.xmin or y0 < room.ymin or x1 > room.xmax or y1 > room.ymax:
            yield (f"dynamic_obstacles[{j}].shape", "initial shape is not inside the room")

    static = list(sc.static_obstacles)
    dynamic = [d.shape for d in sc.dynamic_obstacles]
    points = (
        ("target.start", sc.target.start),
        ("target.goal", sc.target.goal),
        ("chaser.start", sc.chaser.start),
    )
    for field, p in points:
        if not room.contains(p):
            yield (field, f"{list(p)} is outside the room")
            continue
        hit = _first_hit(static, p)
        if hit is not None:
            yield (field, f"inside static_obstacles[{hit}]")
            continue
        hit = _first_hit(dynamic, p)
        if hit is not None:
            yield (field, f"inside dynamic_obstacles[{hit}] (its initial position)")


def _first_hit(shapes: list[PolygonShape | CircleShape | RectangleShape], p: tuple[float, float]) -> int | None:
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


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


class _ByRobot(_Frozen):
    """A pair of per-robot values, readable as ``x.chaser`` or ``x["chaser"]``."""

    def __getitem__(self, robot: str) -> Any:
        if robot not in type(self).model_fields:
            raise KeyError(robot)
        return getattr(self, robot)


class Trajectories(_ByRobot):
    target: PointList = Field(description="Target positions; index k is the end of iteration k, 0 the start.")
    chaser: PointList = Field(description="Chaser positions; index k is the end of iteration k, 0 the start.")


class Modes(_ByRobot):
    target: list[str] = Field(description='Per iteration, what moved the target: "pso-ba", "oda", ...')
    chaser: list[str] = Field(description='Per iteration, what moved the chaser: "pso-ba", "oda", ...')


class RobotMetrics(_Frozen):
    path_length: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = Field(description="Path length (2).")
    smoothness_deg: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = Field(
        description="Sum of absolute heading changes between consecutive moves, degrees."
    )
    min_clearance: Annotated[float, Field(allow_inf_nan=False)] | None = Field(
        description="Smallest distance to any obstacle over the run; null when there are no obstacles."
    )
    collisions: Annotated[int, Field(ge=0)] = Field(description="Iterations with a collision (spec §1).")


class Metrics(_ByRobot):
    chaser: RobotMetrics
    target: RobotMetrics


class Result(_Frozen):
    """The result document of spec §3. Extra fields are kept so the document can grow."""

    model_config = ConfigDict(frozen=True, extra="allow", serialize_by_alias=True)

    schema_: Literal["pathchase.result/1"] = Field(RESULT_SCHEMA, alias="schema", description='"pathchase.result/1".')
    scenario: Scenario = Field(description="The scenario as run, defaults filled in.")
    outcome: Literal["captured", "timeout", "failed"] = Field(
        description="captured; timeout (max_iterations reached); failed (no safe move, see error)."
    )
    iterations: Annotated[int, Field(ge=0)] = Field(description="Iterations run.")
    capture_iteration: Annotated[int, Field(ge=0)] | None = Field(
        None, description="The iteration of capture, null unless captured."
    )
    trajectories: Trajectories
    dynamic_obstacle_offsets: Annotated[list[PointList], BeforeValidator(_tolist)] = Field(
        description="[j][k]: translation of dynamic obstacle j at iteration k from its scenario shape."
    )
    modes: Modes
    metrics: Metrics
    elapsed_s: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = Field(description="Wall time of the run, seconds.")
    error: str | None = Field(None, description="Why the run failed, when outcome is failed.")

    @model_validator(mode="after")
    def _consistent(self) -> Result:
        n = self.iterations
        errors: list[tuple[str, str]] = []
        for robot in ("target", "chaser"):
            if len(self.trajectories[robot]) != n + 1:
                errors.append((f"trajectories.{robot}", f"has {len(self.trajectories[robot])} points, expected iterations + 1 = {n + 1}"))
            if len(self.modes[robot]) != n:
                errors.append((f"modes.{robot}", f"has {len(self.modes[robot])} entries, expected iterations = {n}"))
        if len(self.dynamic_obstacle_offsets) != len(self.scenario.dynamic_obstacles):
            errors.append(("dynamic_obstacle_offsets", "needs one list per dynamic obstacle"))
        for j, offs in enumerate(self.dynamic_obstacle_offsets):
            if len(offs) != n + 1:
                errors.append((f"dynamic_obstacle_offsets[{j}]", f"has {len(offs)} offsets, expected {n + 1}"))
        if (self.outcome == "captured") != (self.capture_iteration is not None):
            errors.append(("capture_iteration", "is set exactly when the outcome is captured"))
        if errors:
            raise ScenarioError(errors)
        return self


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------


def load_document(data: str | bytes | bytearray) -> Any:
    """JSON text to Python values. ``NaN``/``Infinity`` literals become floats and are then
    rejected by the models with their field path; a syntax error names the field ``document``."""
    try:
        return json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError("document", f"invalid JSON: {exc}") from None
    except RecursionError:
        raise ScenarioError("document", "invalid JSON: nested too deeply") from None


def _loc_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in SHAPE_TYPES:
            continue  # the discriminated union's tag, not a field of the document
        else:
            out += f".{part}" if out else str(part)
    return out


def _join(prefix: str, field: str) -> str:
    if not prefix:
        return field
    if not field:
        return prefix
    return f"{prefix}{field}" if field.startswith("[") else f"{prefix}.{field}"


def _one_line(message: str) -> str:
    return " ".join(message.split())


def scenario_error_from_validation(exc: ValidationError) -> ScenarioError:
    """A pydantic ``ValidationError`` as a ``ScenarioError`` with dotted field paths."""
    pairs: list[tuple[str, str]] = []
    for err in exc.errors(include_url=False):
        path = _loc_path(tuple(err["loc"]))
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, ScenarioError):
            # raised by a model validator: its fields are relative to the model at `path`
            pairs.extend((_join(path, e["field"]), _one_line(e["message"])) for e in inner.errors)
            continue
        msg = err["msg"]
        for prefix in ("Value error, ", "Assertion failed, "):
            msg = msg.removeprefix(prefix)
        ctx = err.get("ctx") or {}
        if err["type"] == "too_long":
            msg = f"at most {ctx.get('max_length')} items allowed (a documented limit), got {ctx.get('actual_length')}"
            if ctx.get("max_length") == 2:
                msg = "a point is [x, y]"
        elif err["type"] == "too_short" and ctx.get("min_length") == 2:
            msg = "a point is [x, y]"
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            path = _join(path, "type")
            msg = f"unknown shape type (expected one of {', '.join(SHAPE_TYPES)})" if err["type"] == "union_tag_invalid" else "missing shape type"
        pairs.append((path or "document", _one_line(msg)))
    return ScenarioError(pairs)


def _validate(model: type[BaseModel], data: Any) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise scenario_error_from_validation(exc) from None


def parse_scenario(data: Mapping[str, Any] | str | bytes | Scenario) -> Scenario:
    """Validate a scenario document (a mapping, or JSON text) into an immutable ``Scenario``.

    Parameters
    ----------
    data
        The document: a mapping, JSON text (``str`` or ``bytes``), or a ``Scenario``, which is
        returned as it is.

    Returns
    -------
    Scenario
        The scenario, with every default filled in.

    Raises
    ------
    ScenarioError
        Naming every offending field as a dotted path (``.errors``: ``[{"field", "message"}]``).
    """
    if isinstance(data, Scenario):
        return data
    if isinstance(data, (str, bytes, bytearray)):
        data = load_document(data)
    if not isinstance(data, Mapping):
        raise ScenarioError("document", f"a scenario must be a JSON object, got {type(data).__name__}")
    return _validate(Scenario, dict(data))


def parse_result(data: Mapping[str, Any] | str | bytes) -> Result:
    """Validate a result document (for clients reading ``pathchase.result/1``)."""
    if isinstance(data, (str, bytes, bytearray)):
        data = load_document(data)
    if not isinstance(data, Mapping):
        raise ScenarioError("document", f"a result must be a JSON object, got {type(data).__name__}")
    return _validate(Result, dict(data))


__all__ = [
    "CIRCLE_SEGMENTS",
    "LIMITS",
    "RESULT_SCHEMA",
    "SCENARIO_SCHEMA",
    "Chaser",
    "CircleShape",
    "DynamicObstacle",
    "Limits",
    "Metrics",
    "Modes",
    "PlannerSettings",
    "PolygonShape",
    "RectangleShape",
    "Result",
    "RobotMetrics",
    "Room",
    "Scenario",
    "Shape",
    "Target",
    "Trajectories",
    "load_document",
    "parse_result",
    "parse_scenario",
    "scenario_error_from_validation",
]
