"""The boundary documents of pathchase: the scenario (``pathchase.scenario/1``) and the result
(``pathchase.result/1``) of the spec , as pydantic v2 models.

These models are the single source of truth for input validation: the CLI, the library and the
REST service (its request schema and OpenAPI) all validate through them. ``parse_scenario`` turns
every validation failure into a :class:`~planner_core.errors.ScenarioError` whose fields are
dotted paths with list indices (``static_obstacles[2].radius``).

Numbers are strict (a JSON string or a boolean is not a number) and finite (NaN and infinities
are rejected, including JSON ``NaN`` / ``Infinity`` literals). Scenario collections are tuples so
that a validated scenario is immutable.
"""

from planner_core.documents.limits import CIRCLE_SEGMENTS, LIMITS, RESULT_SCHEMA, SCENARIO_SCHEMA, Limits
from planner_core.documents.loading import load_document, parse_result, parse_scenario, scenario_error_from_validation
from planner_core.documents.planner_settings import PlannerSettings
from planner_core.documents.result import Metrics, Modes, Result, RobotMetrics, Trajectories
from planner_core.documents.scenario import Chaser, Scenario, Target
from planner_core.documents.shapes import CircleShape, DynamicObstacle, PolygonShape, RectangleShape, Room, Shape, shape_polygons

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
    "shape_polygons",
    "Target",
    "Trajectories",
    "load_document",
    "parse_result",
    "parse_scenario",
    "scenario_error_from_validation",
]
