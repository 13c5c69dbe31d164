"""The scenario document, ``pathchase.scenario/1``: the room, its obstacles, the two robots and
their planners."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, ModelWrapValidatorHandler, Strict, TypeAdapter, ValidationError, model_validator

from planner_core.documents.checks import cached_geometry_errors, motion_errors
from planner_core.documents.fields import FrozenModel, Point, PositiveLength
from planner_core.documents.limits import LIMITS, SCENARIO_SCHEMA
from planner_core.documents.planner_settings import PlannerSettings
from planner_core.documents.shapes import DynamicObstacle, Room, Shape
from planner_core.errors import ScenarioError

_MaxIterations = Annotated[int, Strict(), Field(ge=1, le=LIMITS.max_iterations)]
_Seed = Annotated[int, Strict(), Field(ge=0, le=LIMITS.seed)]


def _goal_optional(schema: dict[str, Any]) -> None:
    # The goal may be left out when a track is given (it is then the track's last point).
    required = schema.get("required")
    if isinstance(required, list) and "goal" in required:
        required.remove("goal")


_POINT: TypeAdapter[Point] = TypeAdapter(Point)  # a track's last point, checked as the goal it becomes


class Target(FrozenModel):
    """Robot 1: drives from start to its own fixed goal, through ``route``'s waypoints first
    (for ever round them with ``loop``), or follows a recorded ``track`` exactly."""

    model_config = ConfigDict(frozen=True, extra="forbid", json_schema_extra=_goal_optional)

    start: Point = Field(description="Start position [x, y] (paper: (120, 120)).")
    goal: Point = Field(
        description="Its fixed goal [x, y] (paper: (20, 60)); equal to start for a static target. With a track: "
        "optional and set to the track's last point (the track is followed instead)."
    )
    step: PositiveLength = Field(description="Largest move per iteration, > 0.")
    # a route and a track hold at most one point per iteration of the longest run
    route: tuple[Point, ...] = Field(
        (), max_length=LIMITS.max_iterations,
        description="Waypoints [[x, y], ...] the target drives to in order before its goal, each planned by its "
        "own planner as the goal is; a waypoint counts as reached within half a step.",
    )
    loop: Annotated[bool, Strict()] = Field(
        False, description="With a route: after the goal, drive back to the first waypoint and round again, for ever."
    )
    track: tuple[Point, ...] = Field(
        (), max_length=LIMITS.max_iterations,
        description="A recorded track instead of goal and route: the position at iterations 1, 2, ..., each within "
        "step of the one before (the first of start), followed exactly; then the target stays at its last point.",
    )

    @model_validator(mode="before")
    @classmethod
    def _goal_of_track(cls, data: Any) -> Any:
        # a track is followed instead of the goal (spec §2): the goal is where the track ends,
        # whatever a document copied from a goal-driven one still says
        if isinstance(data, dict):
            track = data.get("track")
            if isinstance(track, (list, tuple)) and track:
                last = track[-1]
                try:
                    _POINT.validate_python(last)
                except ValidationError:
                    # a bad last point is the track's error alone, not the goal's as well: a
                    # stand-in goal (never used, the track failing validation)
                    return {**data, "goal": (0.0, 0.0)}
                return {**data, "goal": last}
        return data


class Chaser(FrozenModel):
    """Robot 2: chases the target's current position."""

    start: Point = Field(description="Start position [x, y] (paper: (160, 5)).")
    step: PositiveLength = Field(description="Largest move per iteration, > 0.")


class Scenario(FrozenModel):
    """A chase: the room, its obstacles, the two robots and their planners (docs/scenario.md)."""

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

    @model_validator(mode="wrap")
    @classmethod
    def _geometry(cls, data: Any, handler: ModelWrapValidatorHandler[Scenario]) -> Scenario:
        if isinstance(data, Scenario):
            # A Scenario is only ever made by this validation (or copied from one it passed):
            # a document holding one (a result) need not check its geometry again.
            return data
        self = handler(data)
        errors = list(cached_geometry_errors(
            self.room, self.static_obstacles, self.dynamic_obstacles, self.max_iterations,
            (("target.start", self.target.start),
             *(() if self.target.track else (("target.goal", self.target.goal),)),
             ("chaser.start", self.chaser.start)),
        ))
        errors += motion_errors(room=self.room, static=self.static_obstacles, start=self.target.start,
                                goal=self.target.goal, step=self.target.step, route=self.target.route,
                                loop=self.target.loop, track=self.target.track)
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

