"""The plugin against pathchase's planner contract, and its settings."""

from __future__ import annotations

import pytest

from planner_core import parse_scenario, run, scenarios
from planner_core.errors import ScenarioError
from planner_core.testing import check_planner


def test_bug2_passes_the_planner_contract() -> None:
    report = check_planner("bug2")
    assert report.ok, report.lines()


def test_its_settings_are_validated_by_pathchase() -> None:
    doc = scenarios.get("paper")
    doc["planner"] = {"algorithm": "bug2", "clearance": -1.0}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert info.value.field == "planner.clearance"
    doc["planner"] = {"algorithm": "bug2", "w1": 0.5}
    with pytest.raises(ScenarioError, match='planner.w1: not a setting of algorithm "bug2"'):
        parse_scenario(doc)


def test_it_goes_round_an_obstacle_to_a_target_behind_it() -> None:
    doc = scenarios.get("static-target")
    doc["planner"] = {"algorithm": "bug2", "side": "right"}
    result = run(doc)
    assert result.outcome == "captured" and result.metrics["chaser"].collisions == 0
    assert "bug2-follow" in result.modes.chaser
