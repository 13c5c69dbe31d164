"""A run leaves the process as it found it: the result is built with the cyclic garbage
collector held off (its lists of floats cannot form cycles), and the collector is back on
afterwards, whether the run captured, failed or its result could not be built; a caller who
had switched it off finds it off."""

from __future__ import annotations

import copy
import gc

import pytest

from planner_core import run, scenarios
from planner_core.simulation import loop


def _short() -> dict:
    doc = copy.deepcopy(scenarios.get("paper"))
    doc["max_iterations"] = 3
    return doc


def test_the_collector_is_on_after_a_run_and_was_off_while_its_result_was_built(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[bool] = []
    build = loop._build_result

    def spy(*args: object, **kwargs: object) -> object:
        seen.append(gc.isenabled())
        return build(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(loop, "_build_result", spy)
    assert gc.isenabled()
    result = run(_short())
    assert result.iterations == 3 and seen == [False]
    assert gc.isenabled()


def test_the_collector_comes_back_when_building_the_result_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: object, **kwargs: object) -> object:
        raise RuntimeError("result")

    monkeypatch.setattr(loop, "_build_result", broken)
    with pytest.raises(RuntimeError, match="result"):
        run(_short())
    assert gc.isenabled()


def test_a_collector_switched_off_by_the_caller_stays_off() -> None:
    gc.disable()
    try:
        run(_short())
        assert not gc.isenabled()
    finally:
        gc.enable()
