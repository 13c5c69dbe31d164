"""The result document, ``pathchase.result/1``: trajectories, modes, metrics and outcome of a run."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, ConfigDict, Field, model_validator

from planner_core.documents.fields import FrozenModel, PointList, to_list
from planner_core.documents.limits import RESULT_SCHEMA
from planner_core.documents.scenario import Scenario
from planner_core.errors import ScenarioError


class _ByRobot(FrozenModel):
    """A pair of per-robot values, readable as ``x.chaser`` or ``x["chaser"]``."""

    def __getitem__(self, robot: str) -> Any:
        if robot not in type(self).model_fields:
            raise KeyError(robot)
        return getattr(self, robot)


class Trajectories(_ByRobot):
    """Both robots' positions, iteration by iteration."""

    target: PointList = Field(description="Target positions; index k is the end of iteration k, 0 the start.")
    chaser: PointList = Field(description="Chaser positions; index k is the end of iteration k, 0 the start.")


class Modes(_ByRobot):
    """What moved each robot, iteration by iteration."""

    target: list[str] = Field(description='Per iteration, what moved the target: "pso-ba", "oda", ...')
    chaser: list[str] = Field(description='Per iteration, what moved the chaser: "pso-ba", "oda", ...')


class RobotMetrics(FrozenModel):
    """One robot's path over the run: length, smoothness, clearance, collisions."""

    path_length: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = Field(description="Path length (2).")
    smoothness_deg: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = Field(
        description="Sum of absolute heading changes between consecutive moves, degrees."
    )
    min_clearance: Annotated[float, Field(allow_inf_nan=False)] | None = Field(
        description="Smallest distance to any obstacle over the run; null when there are no obstacles."
    )
    collisions: Annotated[int, Field(ge=0)] = Field(description="Iterations with a collision (spec §1).")


class Metrics(_ByRobot):
    """Both robots' path metrics."""

    chaser: RobotMetrics
    target: RobotMetrics


class Result(FrozenModel):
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
    dynamic_obstacle_offsets: Annotated[list[PointList], BeforeValidator(to_list)] = Field(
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


