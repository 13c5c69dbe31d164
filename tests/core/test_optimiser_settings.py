"""The optimiser's parameters have one source of truth, pso-ba's ``Params`` (``PsoBaParams``):
it defines and validates them; ``PsoBaConfig`` only carries them (same names and defaults, no
rule of its own)."""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest

from planner_core import parse_scenario, scenarios
from planner_core.errors import ScenarioError
from planner_core.paper.optimiser import PsoBaConfig
from planner_core.planners.params import PsoBaParams, optimiser_config
from planner_core.planners.registry import validate_params


def with_planner(**change: object) -> dict:
    doc = copy.deepcopy(scenarios.get("paper"))
    doc["planner"] = {**doc.get("planner", {}), **change}
    return doc


def test_every_config_field_is_a_planner_setting_with_the_same_default() -> None:
    settings = PsoBaParams.model_fields
    for f in dataclasses.fields(PsoBaConfig):
        assert f.name in settings, f.name
        assert f.default == settings[f.name].default, f.name
    assert optimiser_config(PsoBaParams()) == PsoBaConfig()
    changed = optimiser_config(PsoBaParams(alpha_min=0.2, ba_bats=7, w1=0.25, w2=0.75))
    assert (changed.alpha_min, changed.ba_bats, changed.w1, changed.w2) == (0.2, 7, 0.25, 0.75)


def test_the_config_carries_without_validating() -> None:
    """The "ba" baseline's fixed alpha and gamma are a degenerate box: the carrier takes it."""
    assert not hasattr(PsoBaConfig, "__post_init__")
    fixed = dataclasses.replace(optimiser_config(PsoBaParams()), alpha_min=0.9, alpha_max=0.9, gamma_min=0.9, gamma_max=0.9)
    assert fixed.alpha_min == fixed.alpha_max == 0.9


@pytest.mark.parametrize("change, field", [
    ({"w1": 0.6, "w2": 0.5}, "planner.w2"),
    ({"ba_bats": 0}, "planner.ba_bats"),
    ({"pso_iterations": 2.5}, "planner.pso_iterations"),
    ({"alpha_max": 1.0}, "planner.alpha_max"),
    ({"e": 0.0}, "planner.e"),
    ({"loudness": math.nan}, "planner.loudness"),
    # the search box needs width: alpha_min < alpha_max, gamma_min < gamma_max (the one rule)
    ({"alpha_min": 0.5, "alpha_max": 0.5}, "planner.alpha_max"),
    ({"gamma_min": 1.5, "gamma_max": 1.5}, "planner.gamma_max"),
    ({"alpha_min": 0.6, "alpha_max": 0.5}, "planner.alpha_max"),
    ({"f_min": 3.0, "f_max": 2.0}, "planner.f_max"),
])
def test_planner_settings_validate_the_optimiser_parameters(change: dict, field: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_planner(**change))
    assert info.value.field == field, info.value.errors


def test_equal_frequencies_are_allowed() -> None:
    params = validate_params(parse_scenario(with_planner(f_min=1.0, f_max=1.0)).planner)
    assert isinstance(params, PsoBaParams) and optimiser_config(params).f_max == 1.0


@pytest.mark.parametrize("given, both", [({"w1": 0.3}, {"w1": 0.3, "w2": 0.7}), ({"w2": 0.8}, {"w1": 1.0 - 0.8, "w2": 0.8})])
def test_one_weight_given_alone_sets_the_other_by_equation_5(given: dict, both: dict) -> None:
    from planner_core import run

    alone, explicit = with_planner(**given), with_planner(**both)
    for doc in (alone, explicit):
        doc["max_iterations"] = 15
    ran = run(alone).model_dump(mode="json")
    assert {k: ran["scenario"]["planner"][k] for k in ("w1", "w2")} == both  # the settings as run
    assert ran["trajectories"] == run(explicit).model_dump(mode="json")["trajectories"]
