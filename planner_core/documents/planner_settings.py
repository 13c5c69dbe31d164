"""The robot settings every planner shares (the document's ``planner`` and ``target_planner``).

A document's ``planner`` holds these common settings and the fields of the chosen planner's own
``Params`` (docs/plugins.md). This layer imports no planner: it keeps the planner's fields as they were
given (``model_extra``); :func:`planner_core.planners.registry.check_scenario` validates them
against the chosen planner's ``Params``, which is what :func:`planner_core.parse_scenario` and
:func:`planner_core.run` do.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field, field_validator

from planner_core.documents.fields import FrozenModel, PositiveLength

#: An algorithm name: the entry-point name of a planner (docs/plugins.md).
ALGORITHM_PATTERN = r"^[a-z][a-z0-9-]*$"
#: Old algorithm names still read as the planner they became.
ALGORITHM_ALIASES: dict[str, str] = {"predictive-step": "predictive"}
#: The common settings' names (every other field of ``planner`` belongs to the planner's Params).
COMMON_SETTINGS: tuple[str, ...] = ("algorithm", "knowledge", "aim", "sensing_range", "hard_margin")


class PlannerSettings(FrozenModel):
    """One robot's planner: the common settings below, and the chosen planner's own settings
    (the fields of its ``Params``, listed by ``pathchase planners`` and ``GET /v1/planners``)."""

    model_config = ConfigDict(frozen=True, extra="allow")

    algorithm: str = Field(
        "pso-ba", max_length=64, pattern=ALGORITHM_PATTERN,
        description=(
            'The planner, by its registered name (`pathchase planners` lists them): "pso-ba" is the paper\'s '
            'PSO–BA + LS + ODA (default); the baselines "pso", "ba", "pure-pursuit", "apf", "visibility", '
            '"ompl"; "predictive" and "predictive-pso-ba"; or a plugin\'s name. "predictive-step" is read '
            'as "predictive" (its name in earlier results).'
        ),
    )
    knowledge: Literal["sensors", "map"] = Field(
        "sensors",
        description=(
            'What the planner knows of the static obstacles (docs/knowledge.md): "sensors" (default, the '
            "paper's unknown environment): the parts within sensing_range of a position the robot has "
            'occupied, remembered, the rest assumed free; moving obstacles only while within sensing_range. '
            '"map": every static obstacle from iteration 0, every moving obstacle\'s current position. '
            "Moving obstacles' later positions are always the planner's own estimate. Ours (docs/knowledge.md)."
        ),
    )
    aim: Literal["target", "intercept"] = Field(
        "target",
        description=(
            'Where the chaser heads (docs/knowledge.md): "target" (default, the paper) the target\'s observed '
            'position; "intercept" the earliest point where it can meet the target, predicted from the '
            "target's observed positions (constant velocity) and measured with the planner's own distance "
            "estimate (geodesic around the known obstacles). The target ignores it. Ours (docs/knowledge.md)."
        ),
    )
    sensing_range: PositiveLength = Field(
        10.0, description="sr of (23): how far the robot senses obstacles, and the room-wall test of §5.2. Ours."
    )
    hard_margin: PositiveLength = Field(
        0.05, description="Minimum clearance every emitted move keeps from every obstacle and wall (safety). Ours."
    )

    @field_validator("algorithm", mode="before")
    @classmethod
    def _alias(cls, v: object) -> object:
        return ALGORITHM_ALIASES.get(v, v) if isinstance(v, str) else v

    @property
    def planner_fields(self) -> dict[str, Any]:
        """The fields given for the chosen planner's own ``Params`` (not validated here)."""
        return dict(self.model_extra or {})
