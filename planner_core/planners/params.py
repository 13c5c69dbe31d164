"""The settings models the built-in planners' ``Params`` are composed of, and how a planner's
settings reach the paper's kernels (:class:`~planner_core.paper.avoidance.OdaConfig`,
:class:`~planner_core.paper.optimiser.PsoBaConfig`).

A ``Params`` model validates a document's planner fields on their own (types, bounds); checks
that also need the common robot settings (``sensing_range``, ``hard_margin``) read them from the
validation context, ``{"common": PlannerSettings}``, which
:func:`~planner_core.planners.registry.validate_params` passes. Built without a context (plain
``Params()`` in Python), only the checks within the model run.
"""

from __future__ import annotations

import functools
import math
from dataclasses import fields
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationInfo, model_validator

from planner_core.documents import PlannerSettings
from planner_core.documents.fields import PositiveLength
from planner_core.documents.limits import LIMITS
from planner_core.errors import ScenarioError
from planner_core.paper.avoidance import OdaConfig
from planner_core.paper.optimiser import PsoBaConfig

__all__ = [
    "BaseParams",
    "BatParams",
    "BudgetParams",
    "FitnessParams",
    "OdaParams",
    "OptimiserParams",
    "PsoBaParams",
    "PsoCoefficients",
    "SearchRange",
    "common_of",
    "oda_config",
    "optimiser_config",
]

# Planner setting types: strict, finite, with the bounds the method needs.
Unit = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=1.0)]  # [0, 1]
OpenUnit = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, lt=1.0)]  # (0, 1)
Floor = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, lt=1.0)]  # [0, 1)
Epsilon = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=1.0)]  # (0, 1]
Coef = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=10.0)]  # [0, 10]
Gamma = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=100.0)]  # (0, 100]
Freq = Annotated[float, Strict(), Field(allow_inf_nan=False, ge=0.0, le=100.0)]  # [0, 100]
PosSmall = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0.0, le=10.0)]  # (0, 10]
Size = Annotated[int, Strict(), Field(ge=1, le=LIMITS.swarm_size)]
Iters = Annotated[int, Strict(), Field(ge=1, le=LIMITS.optimiser_iterations)]
Sensors = Annotated[int, Strict(), Field(ge=4, le=LIMITS.n_sensors)]


class BaseParams(BaseModel):
    """Base of the built-in planners' ``Params``: frozen, unknown fields refused."""

    model_config = ConfigDict(frozen=True, extra="forbid")


def common_of(info: ValidationInfo) -> PlannerSettings | None:
    """The common robot settings passed as validation context, if any."""
    ctx = info.context
    common = ctx.get("common") if isinstance(ctx, dict) else None
    return common if isinstance(common, PlannerSettings) else None


def _raise(errors: list[tuple[str, str]]) -> None:
    if errors:
        raise ScenarioError(errors)


class OdaParams(BaseParams):
    """LS (17)–(22) and ODA (23)–(24): the safety layer of the paper's method, which the
    baselines share."""

    ds: PositiveLength = Field(0.5, description="ds of (22), LS safety distance kept from an obstacle; >= hard_margin. Ours.")
    ls_scale: PositiveLength = Field(
        1.0, description="s of (17)–(21), width of the neighbourhood around a move's segment. Ours."
    )
    n_sensors: Sensors = Field(
        12, description="Number of range sensors of §5.1 (each covers 360/n degrees). Paper's value (12)."
    )
    wall_distance: PositiveLength = Field(
        1.5, description="Desired distance to a followed wall in wall following (§5.2); < sensing_range. Ours."
    )
    memory_radius: PositiveLength = Field(
        1.0, description="Radius within which a wall-following point counts as visited (Fig. 13 memory). Ours."
    )

    @model_validator(mode="after")
    def _against_common(self, info: ValidationInfo) -> OdaParams:
        common = common_of(info)
        if common is None:
            return self
        errors: list[tuple[str, str]] = []
        if self.ds < common.hard_margin:
            errors.append(("ds", f"ds ({self.ds}) must be at least hard_margin ({common.hard_margin})"))
        if self.wall_distance >= common.sensing_range:
            errors.append(("wall_distance", f"wall_distance ({self.wall_distance}) must be less than sensing_range ({common.sensing_range})"))
        if self.wall_distance <= common.hard_margin:
            errors.append(("wall_distance", f"wall_distance ({self.wall_distance}) must be greater than hard_margin ({common.hard_margin})"))
        _raise(errors)
        return self


class FitnessParams(BaseParams):
    """The fitness (1)–(6) of a waypoint."""

    w1: Unit = Field(0.5, description=("Weight of the distance objective f1 in (4); w1 + w2 = 1 (5), so given alone "
                                       "it sets w2 to 1 - w1. Ours (paper leaves it open)."))
    w2: Unit = Field(0.5, description=("Weight of the angle objective f2 in (4); w1 + w2 = 1 (5), so given alone "
                                       "it sets w1 to 1 - w2. Ours (paper leaves it open)."))
    e: Epsilon = Field(0.001, description="e of (6), keeps 1 / (f + e) finite. Paper's value (0.001).")
    distance_floor: Floor = Field(
        0.3, description="Lower end of the normalised distance range [floor, 1] of §2.1.2. Paper's value (0.3)."
    )
    step_completion: Annotated[bool, Strict()] = Field(
        True,
        description=(
            "After each optimiser run, also try its best waypoint stretched to the full step along its own "
            "heading, kept only if its fitness (6) is not worse. Not in the paper (false gives the "
            "literal Algorithm 1). Ours: at any practical budget the bats rarely land exactly "
            "on the step circle (docs/optimiser_budget.md)."
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _complement(cls, data: object) -> object:
        # (5) fixes one weight by the other: settings that give only w1 (or only w2) mean the
        # other is 1 - it, not its default
        if isinstance(data, dict) and ("w1" in data) != ("w2" in data):
            given, other = ("w1", "w2") if "w1" in data else ("w2", "w1")
            value = data[given]
            if isinstance(value, (int, float)) and not isinstance(value, bool) and 0.0 <= value <= 1.0:
                return {**data, other: 1.0 - float(value)}
        return data

    @model_validator(mode="after")
    def _weights(self) -> FitnessParams:
        if not math.isclose(self.w1 + self.w2, 1.0, rel_tol=0.0, abs_tol=1e-9):
            raise ScenarioError("w2", f"w1 + w2 must be 1 (equation (5)), got {self.w1} + {self.w2}")
        return self


class BudgetParams(BaseParams):
    """Algorithm 1's sizes: PSO's particles and iterations over BA's (alpha, gamma), BA's bats
    and iterations per particle."""

    pso_particles: Size = Field(5, description="NP, PSO particles (alpha, gamma) of Algorithm 1. Ours.")
    pso_iterations: Iters = Field(5, description="PSO iterations of Algorithm 1 per move. Ours.")
    ba_bats: Size = Field(10, description="NB, bats per BA run of Algorithm 1. Ours.")
    ba_iterations: Iters = Field(10, description="BA iterations per PSO particle. Ours.")

    @model_validator(mode="after")
    def _budget(self) -> BudgetParams:
        work = self.pso_particles * self.pso_iterations * self.ba_bats * self.ba_iterations
        if work > LIMITS.evaluations_per_move:
            raise ScenarioError(
                "ba_iterations",
                f"pso_particles * pso_iterations * ba_bats * ba_iterations = {work} exceeds "
                f"the limit of {LIMITS.evaluations_per_move} fitness evaluations per move",
            )
        return self


class PsoCoefficients(BaseParams):
    """PSO's velocity update (9)."""

    pso_c1: Coef = Field(2.0, description="c1 of (9), cognitive coefficient. Ours (the usual 2.0).")
    pso_c2: Coef = Field(2.0, description="c2 of (9), social coefficient. Ours (the usual 2.0).")
    pso_inertia: Unit = Field(1.0, description="Factor on v_i(t) in (9); 1.0 is (9) as printed. Ours.")


class SearchRange(BaseParams):
    """The ranges PSO searches BA's alpha of (15) and gamma of (16) in."""

    alpha_min: OpenUnit = Field(
        0.1, description="Lower end of the PSO search range for BA's alpha of (15) (0 < alpha < 1). Ours."
    )
    alpha_max: OpenUnit = Field(
        0.99, description="Upper end of the PSO search range for BA's alpha of (15); > alpha_min. Ours."
    )
    gamma_min: Gamma = Field(
        0.1, description="Lower end of the PSO search range for BA's gamma of (16) (gamma > 0). Ours."
    )
    gamma_max: Gamma = Field(
        2.0, description="Upper end of the PSO search range for BA's gamma of (16); > gamma_min. Ours."
    )

    @model_validator(mode="after")
    def _ranges(self) -> SearchRange:
        errors: list[tuple[str, str]] = []
        if self.alpha_min >= self.alpha_max:
            errors.append(("alpha_max", f"alpha_max ({self.alpha_max}) must be greater than alpha_min ({self.alpha_min})"))
        if self.gamma_min >= self.gamma_max:
            errors.append(("gamma_max", f"gamma_max ({self.gamma_max}) must be greater than gamma_min ({self.gamma_min})"))
        _raise(errors)
        return self


class BatParams(BaseParams):
    """BA (11)–(16): the bats' frequencies, loudness, pulse rate and random walk."""

    f_min: Freq = Field(0.0, description="f_min of (11), lowest bat frequency. Ours.")
    f_max: Freq = Field(2.0, description="f_max of (11), highest bat frequency; >= f_min. Ours.")
    loudness: PosSmall = Field(1.0, description="A_i(0), initial loudness of (14)–(15). Ours.")
    pulse_rate: Unit = Field(0.5, description="r_i(0), initial pulse rate of (16). Ours.")
    ba_sigma: PosSmall = Field(0.1, description="sigma of the random walk (14), in units of the robot's step. Ours.")

    @model_validator(mode="after")
    def _frequencies(self) -> BatParams:
        if self.f_min > self.f_max:
            raise ScenarioError("f_max", f"f_max ({self.f_max}) must not be less than f_min ({self.f_min})")
        return self


class OptimiserParams(FitnessParams, BudgetParams, PsoCoefficients, SearchRange, BatParams):
    """Every constant of the paper's optimiser: the fitness (1)–(6), Algorithm 1's PSO (9)–(10)
    over BA's (alpha, gamma) and BA (11)–(16)."""


class PsoBaParams(OptimiserParams, OdaParams):
    """Every tuning constant of the paper's method, PSO–BA + LS + ODA (docs/scenario.md): the optimiser's
    and the safety layer's; ``sensing_range`` (sr of (23)) and ``hard_margin`` are common
    settings of every planner."""


def optimiser_config(params: BaseModel) -> PsoBaConfig:
    """The optimiser's configuration: each ``PsoBaConfig`` field taken by name from ``params``
    where it has it (a planner without a constant does not use it: its default is kept)."""
    if type(params).model_config.get("frozen"):
        try:
            return _frozen_config(params)
        except TypeError:  # a field that cannot be hashed
            pass
    return _config(params)


@functools.lru_cache(maxsize=256)
def _frozen_config(params: BaseModel) -> PsoBaConfig:
    """:func:`_config` of frozen ``params``: the configuration is frozen too, so one serves every
    planner built with equal settings (a sweep's runs, both robots of a run)."""
    return _config(params)


def _config(params: BaseModel) -> PsoBaConfig:
    have = type(params).model_fields
    return PsoBaConfig(**{f.name: getattr(params, f.name) for f in fields(PsoBaConfig) if f.name in have})


def oda_config(params: OdaParams, *, sensing_range: float, hard_margin: float) -> OdaConfig:
    """The safety layer's constants: ``params``' and the robot's common ``sensing_range`` and
    ``hard_margin``."""
    return OdaConfig(
        n_sensors=int(params.n_sensors),
        sensing_range=float(sensing_range),
        ds=float(params.ds),
        ls_scale=float(params.ls_scale),
        wall_distance=float(params.wall_distance),
        memory_radius=float(params.memory_radius),
        hard_margin=float(hard_margin),
    )


