"""The planner settings of a robot (the document's ``planner`` and ``target_planner``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field, Strict, field_validator, model_validator

from planner_core.documents.fields import FrozenModel, PositiveLength
from planner_core.documents.limits import LIMITS
from planner_core.errors import ScenarioError

if TYPE_CHECKING:
    from planner_core.paper.optimiser import PsoBaConfig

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


class PlannerSettings(FrozenModel):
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
            from planner_core.planners.ompl_planner import available, missing_message  # ompl itself only if asked for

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

        from planner_core.paper.optimiser import PsoBaConfig

        return PsoBaConfig(**{f.name: getattr(self, f.name) for f in fields(PsoBaConfig)})

