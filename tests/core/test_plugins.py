"""Planners as plugins (docs/plugins.md): settings validated against the chosen planner's Params,
discovery through entry points (broken and duplicate plugins reported by name), a simulation
that trusts no planner, and the contract check (one planner made to break each rule)."""

from __future__ import annotations

import copy
import importlib.metadata as md
import inspect
import math
import sys
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel, Field

from planner_core import parse_scenario, run, scenarios
from planner_core.errors import ScenarioError
from planner_core.planners import registry
from planner_core.testing import PlannerCheckError, check_planner, temporary_planner
from planner_core.world.truth import World
from planner_core.world.view import View


def _paper(planner: dict[str, Any], **over: Any) -> dict[str, Any]:
    doc = scenarios.get("paper")
    doc["planner"] = planner
    doc.update(over)
    return doc


# ------------------------------------------------------------------ settings against Params


@pytest.mark.parametrize("planner, field, message", [
    ({"algorithm": "pso-ba", "ompl_iterations": 10}, "planner.ompl_iterations", 'not a setting of algorithm "pso-ba"'),
    ({"algorithm": "visibility", "w1": 0.5}, "planner.w1", 'not a setting of algorithm "visibility"'),
    ({"algorithm": "pure-pursuit", "apf_gain": 0.5}, "planner.apf_gain", 'not a setting of algorithm "pure-pursuit"'),
    ({"algorithm": "pso", "alpha_min": 0.2}, "planner.alpha_min", 'not a setting of algorithm "pso"'),
])
def test_a_setting_of_another_planner_is_bad_input_naming_it(planner: dict, field: str, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_paper(planner))
    assert info.value.field == field
    assert str(info.value) == f"{field}: {message}"


def test_the_target_planner_is_checked_too() -> None:
    doc = _paper({"algorithm": "pso-ba"})
    doc["target_planner"] = {"algorithm": "apf", "visibility_margin": 1.0}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(doc)
    assert str(info.value) == 'target_planner.visibility_margin: not a setting of algorithm "apf"'


@pytest.mark.parametrize("planner, field, words", [
    ({"w1": 0.6, "w2": 0.5}, "planner.w2", "w1 + w2 must be 1"),
    ({"ds": 0.01}, "planner.ds", "must be at least hard_margin"),
    ({"wall_distance": 12.0}, "planner.wall_distance", "must be less than sensing_range"),
    ({"algorithm": "apf", "wall_distance": 0.01}, "planner.wall_distance", "must be greater than hard_margin"),
    ({"sensing_range": 1.5}, "planner.sensing_range", "must exceed the robot's step"),
    ({"algorithm": "apf", "apf_gain": -1.0}, "planner.apf_gain", "greater than 0"),
    ({"algorithm": "dijkstra"}, "planner.algorithm", 'unknown algorithm "dijkstra"'),
])
def test_cross_field_checks_keep_their_fields_and_messages(planner: dict, field: str, words: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_paper(planner))
    assert info.value.field == field
    assert words in str(info.value)


class _Bounded(BaseModel):
    slow_down: float = Field(0.5, gt=0.0, le=1.0, description="A share of the step (lax: strings read as numbers).")


@pytest.mark.parametrize("text", ["NaN", "inf", "-Infinity"])
def test_a_bounded_setting_given_nan_as_text_says_nan_not_the_bound(text: str) -> None:
    # a lax plugin field reads the string as a float, then pydantic reports its bound: the
    # message says what is wrong instead
    cls = type("BoundedStill", (_Good,), {"Params": _Bounded})
    with temporary_planner("bounded", cls):
        with pytest.raises(ScenarioError) as info:
            parse_scenario(_paper({"algorithm": "bounded", "slow_down": text}))
        assert str(info.value) == "planner.slow_down: NaN or infinite numbers are not allowed"
        with pytest.raises(ScenarioError) as info:
            parse_scenario(_paper({"algorithm": "bounded", "slow_down": "1.5"}))  # a number out of bounds: said so
        assert str(info.value) == "planner.slow_down: Input should be less than or equal to 1"


def test_a_plugin_setting_is_finite_whatever_its_params_accept() -> None:
    class Loose(BaseModel):
        gain: float = 1.0  # a plain float: pydantic alone would take NaN

    cls = type("LooseStill", (_Good,), {"Params": Loose})
    with temporary_planner("loose", cls):
        with pytest.raises(ScenarioError) as info:
            parse_scenario(_paper({"algorithm": "loose", "gain": math.nan}))
        assert str(info.value) == "planner.gain: NaN or infinite numbers are not allowed"
        assert parse_scenario(_paper({"algorithm": "loose", "gain": 2.0})).planner.planner_fields == {"gain": 2.0}


class _Listed(BaseModel):
    gains: list[float] = Field(default_factory=lambda: [1.0, 2.0], description="One gain per stage.")
    nested: _Weights = Field(default_factory=lambda: _Weights(), description="The cost's weights.")


@pytest.mark.parametrize("setting, value, where", [
    ("gains", [1.0, "NaN"], "gains[1]"),  # pydantic reads these strings as floats
    ("gains", ["-inf"], "gains[0]"),
    ("nested", {"goal": "Infinity"}, "nested.goal"),
    ("gains", [1.0, math.nan], "gains[1]"),  # a literal NaN, refused before pydantic sees it
    ("nested", {"goal": math.inf}, "nested.goal"),
])
def test_a_plugin_setting_given_as_a_non_finite_string_is_refused(setting: str, value: Any, where: str) -> None:
    # named by its path inside the setting, as pydantic's own errors are
    cls = type("ListedStill", (_Good,), {"Params": _Listed})
    with temporary_planner("listed", cls):
        with pytest.raises(ScenarioError) as info:
            parse_scenario(_paper({"algorithm": "listed", setting: value}))
        assert str(info.value) == f"planner.{where}: NaN or infinite numbers are not allowed"
        fine = parse_scenario(_paper({"algorithm": "listed", "gains": ["1.5"], "nested": {"goal": 0.5}}))
        assert fine.planner.planner_fields == {"gains": ["1.5"], "nested": {"goal": 0.5}}


def test_the_alias_and_each_planners_own_settings_are_accepted() -> None:
    assert parse_scenario(_paper({"algorithm": "predictive-step"})).planner.algorithm == "predictive"
    sc = parse_scenario(_paper({"algorithm": "apf", "apf_gain": 0.3, "knowledge": "map"}))
    assert sc.planner.planner_fields == {"apf_gain": 0.3}


def test_the_result_echoes_the_settings_as_run() -> None:
    result = run(_paper({"algorithm": "apf", "apf_gain": 0.3}, max_iterations=3))
    echoed = result.model_dump(mode="json")["scenario"]["planner"]
    assert echoed["apf_gain"] == 0.3 and echoed["apf_influence"] == 5.0 and echoed["ds"] == 0.5
    assert echoed["knowledge"] == "sensors" and echoed["algorithm"] == "apf"
    assert "w1" not in echoed and "visibility_margin" not in echoed
    # the echo is a valid document that runs the same chase
    again = run(result.scenario)
    assert again.trajectories == result.trajectories


# ------------------------------------------------------------------ discovery


class _Weights(BaseModel):
    goal: float = Field(1.0, ge=0.0, description="Weight of the distance to the goal.")
    clearance: float = Field(0.5, description="Weight of the clearance.")


class _Good:
    """A planner that stands still."""

    def __init__(self, params: Any, **kw: Any) -> None:
        pass

    def plan(self, view: Any, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        return p.copy(), "still"


def test_broken_and_duplicate_plugins_are_reported_by_name_and_the_rest_work() -> None:
    eps = [
        md.EntryPoint("good", f"{__name__}:_Good", registry.GROUP),
        md.EntryPoint("broken", "no_such_module_for_pathchase:Planner", registry.GROUP),
        md.EntryPoint("twice", f"{__name__}:_Good", registry.GROUP),
        md.EntryPoint("twice", "another_module:Other", registry.GROUP),
        md.EntryPoint("notaplanner", "math:pi", registry.GROUP),
    ]
    found = registry._load(eps)
    assert found["good"].error is None and found["good"].cls is _Good
    assert "failed to import no_such_module_for_pathchase:Planner: ModuleNotFoundError" in (found["broken"].error or "")
    assert "provided twice" in (found["twice"].error or "") and "another_module:Other" in (found["twice"].error or "")
    assert "not a planner class" in (found["notaplanner"].error or "")
    assert found["good"].describe()["summary"] == "A planner that stands still."


class _DictParams(_Good):
    """Its Params is a dict, not a pydantic model."""

    Params = dict


class _Shadowing(_Good):
    """Its Params redefines a common setting."""

    class Params(BaseModel):
        knowledge: int = 3


class _Unlistable(_Good):
    """Its Params has a field pydantic cannot describe as JSON schema."""

    class Params(BaseModel):
        model_config = {"arbitrary_types_allowed": True}
        grid: np.ndarray = Field(default_factory=lambda: np.zeros(2))


@pytest.mark.parametrize(("name", "target", "words"), [
    ("dict-params", "_DictParams", "Params is not a pydantic model"),
    ("shadowing", "_Shadowing", "Params redefines the common setting(s) knowledge"),
    ("unlistable", "_Unlistable", "Params has no JSON schema"),
    ("Bad_Name", "_Good", "'Bad_Name' is not an algorithm name"),
])
def test_a_plugin_with_a_bad_params_model_or_name_is_reported_broken(name: str, target: str, words: str) -> None:
    found = registry._load([md.EntryPoint(name, f"{__name__}:{target}", registry.GROUP),
                            md.EntryPoint("good", f"{__name__}:_Good", registry.GROUP)])
    assert found[name].cls is None and words in (found[name].error or ""), found[name].error
    assert found["good"].error is None
    # listing every planner still works (pathchase planners, GET /v1/planners)
    assert {d["name"] for d in (e.describe() for e in found.values())} == {name, "good"}


def test_using_a_plugin_that_shadows_a_common_setting_is_bad_input(monkeypatch: pytest.MonkeyPatch) -> None:
    found = registry._load([md.EntryPoint("shadowing", f"{__name__}:_Shadowing", registry.GROUP)])
    monkeypatch.setitem(registry._TEMPORARY, "shadowing", found["shadowing"])
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_paper({"algorithm": "shadowing"}))
    assert info.value.field == "planner.algorithm" and "redefines the common setting(s) knowledge" in str(info.value)


def test_using_a_broken_plugin_is_bad_input_saying_why(monkeypatch: pytest.MonkeyPatch) -> None:
    broken = registry.PlannerEntry("broken", "x:Y", "someone", "1.0", None, "failed to import x:Y: ImportError: no")
    monkeypatch.setitem(registry._TEMPORARY, "broken", broken)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_paper({"algorithm": "broken"}))
    assert info.value.field == "planner.algorithm"
    assert 'planner "broken" cannot be used: failed to import x:Y: ImportError: no' in str(info.value)
    assert parse_scenario(_paper({"algorithm": "pso-ba"})).planner.algorithm == "pso-ba"
    listed = {p["name"]: p for p in registry.catalogue()["planners"]}
    assert listed["broken"]["error"].startswith("failed to import")
    assert "broken" not in registry.usable()


def test_a_list_or_nested_setting_is_listed_with_its_default_and_type() -> None:
    cls = type("ListedStill", (_Good,), {"Params": _Listed})
    with temporary_planner("listed", cls):
        listed = {p["name"]: p for p in registry.catalogue()["planners"]}["listed"]["settings"]
    assert listed["gains"] == {"type": "array", "default": [1.0, 2.0], "description": "One gain per stage."}
    assert listed["nested"] == {"type": "object", "default": {"goal": 1.0, "clearance": 0.5},
                                "description": "The cost's weights."}


class _Unavailable(_Good):
    """Needs a library this machine lacks."""

    @staticmethod
    def unavailable() -> str | None:
        return "needs the frobnicate library"


def test_a_planner_that_cannot_run_here_is_listed_with_the_reason() -> None:
    with temporary_planner("lacking", _Unavailable):
        listed = {p["name"]: p for p in registry.catalogue()["planners"]}
        assert listed["lacking"]["error"] == "unavailable here: needs the frobnicate library"
        assert listed["pso-ba"]["error"] is None
        assert "lacking" not in registry.usable()
        with pytest.raises(ScenarioError) as info:
            parse_scenario(_paper({"algorithm": "dijkstra"}))
        assert "pso-ba" in str(info.value) and "lacking" not in str(info.value)  # not offered as a choice
        with pytest.raises(ScenarioError) as info:  # named, as a broken planner is
            parse_scenario(_paper({"algorithm": "lacking"}))
        assert str(info.value) == ('planner.algorithm: planner "lacking" cannot be used: '
                                   "unavailable here: needs the frobnicate library")


def test_the_built_ins_are_found_through_the_entry_point_group() -> None:
    eps = {ep.name: ep.value for ep in md.entry_points(group=registry.GROUP)}
    for name in ("pso-ba", "pso", "ba", "pure-pursuit", "apf", "visibility", "ompl", "predictive", "predictive-pso-ba"):
        assert name in eps, name
        assert eps[name].startswith("planner_core.planners.")
    listed = {p["name"]: p for p in registry.catalogue()["planners"]}
    assert listed["pso-ba"]["distribution"] == "pathchase"
    w1 = listed["pso-ba"]["settings"]["w1"]
    assert w1["default"] == 0.5 and w1["minimum"] == 0.0 and w1["maximum"] == 1.0 and "(4)" in w1["description"]


# ------------------------------------------------------------------ the simulation trusts no planner


class _Params(BaseModel):
    at: int = Field(5, ge=1, description="The iteration it misbehaves at.")


class _Misbehaving:
    """Heads straight for the goal, a step at a time, until iteration ``at``."""

    Params = _Params
    how = "raise"

    def __init__(self, params: _Params, *, step: float, **more: Any) -> None:
        self.at = params.at
        self.step = step

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[Any, Any]:
        d = goal - p
        n = float(np.hypot(*d))
        q = p + d * min(1.0, self.step / n) if n > 0 else p.copy()
        if k < self.at:
            return q, "straight"
        if self.how == "raise":
            raise RuntimeError("lost\nits way")
        if self.how == "exit":
            sys.exit(3)  # not an Exception, still the planner's: the process must not end
        if self.how == "long":
            return p + 2.0 * (q - p), "straight"
        if self.how == "nan":
            return np.array([math.nan, 1.0]), "straight"
        if self.how == "outside":
            return p - np.array([self.step, 0.0]), "straight"  # a step west, through the west wall
        if self.how == "bare":
            return q  # the move without its mode
        if self.how == "triple":
            return q, "straight", 1.0
        if self.how == "mode":
            return q, 3
        return np.zeros(3), "straight"


@pytest.mark.parametrize("how, at, cause", [
    ("raise", 5, "raised RuntimeError: lost its way"),
    ("exit", 5, "raised SystemExit: 3"),
    ("long", 5, "longer than the step 1.5"),
    ("nan", 5, "is not finite"),
    ("outside", 1, "outside the room"),  # from a start half a step from the west wall
    ("shape", 5, "has shape (3,), not (2,)"),
    ("bare", 5, "plan returned an ndarray of shape (2,), not a (move, mode) pair"),
    ("triple", 5, "plan returned a tuple of 3, not a (move, mode) pair"),
    ("mode", 5, "the mode is an int, not a string"),
])
def test_a_misbehaving_planner_ends_the_run_failed_naming_it(how: str, at: int, cause: str) -> None:
    cls = type(f"Mis_{how}", (_Misbehaving,), {"how": how})
    with temporary_planner("misbehaving", cls):
        doc = _paper({"algorithm": "misbehaving", "at": at})
        doc["dynamic_obstacles"] = []
        doc["chaser"]["start"] = [0.75, 50.0]
        result = run(doc)
        assert result.outcome == "failed"
        assert result.error is not None and "\n" not in result.error
        assert result.error.startswith(f'chaser planner "misbehaving" at iteration {at}: '), result.error
        assert cause in result.error
        assert result.iterations == at - 1 and len(result.trajectories.chaser) == at
        # the process lives on: the next run of a good planner is unaffected
        assert run(_paper({"algorithm": "pso-ba"}, max_iterations=3)).outcome == "timeout"


def _straight(p: np.ndarray, goal: np.ndarray, step: float) -> np.ndarray:
    d = goal - p
    n = float(np.hypot(*d))
    return goal.copy() if n <= step else p + d * (step / n)


class _DragsTheGoal:
    """Straight at the goal, after pulling the goal (the target's position) halfway to itself, in place."""

    def __init__(self, params: None, *, step: float, **more: Any) -> None:
        self.step = step

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        goal -= 0.5 * (goal - p)
        return _straight(p, goal, self.step), "pull"


class _MovesInPlace:
    """Three steps at a time, by moving its position array in place and returning it."""

    def __init__(self, params: None, *, step: float, **more: Any) -> None:
        self.step = step

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        p += _straight(p, goal, 3.0 * self.step) - p
        return p, "in place"


class _ShiftsItsStart:
    """Straight at the goal; its constructor shifts the start and goal it is given, in place."""

    def __init__(self, params: None, *, step: float, start: np.ndarray, goal: np.ndarray, **more: Any) -> None:
        self.step = step
        start += 1.0
        goal += 5.0

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        return _straight(p, goal, self.step), "straight"


class _HandsOff:
    """Straight at the goal, a new array each time, changing nothing it is given."""

    def __init__(self, params: None, *, step: float, **more: Any) -> None:
        self.step = step

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        return _straight(p, goal, self.step), "straight"


class _OneBuffer(_ShiftsItsStart):
    """Straight at the goal, every move written into the one array it returns each time."""

    def __init__(self, params: None, *, step: float, **more: Any) -> None:
        self.step = step
        self.buf = np.zeros(2)

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        self.buf[:] = _straight(p, goal, self.step)
        return self.buf, "straight"


def _moves(path: Any) -> np.ndarray:
    return np.hypot(*np.diff(np.asarray(path, dtype=float), axis=0).T)


@pytest.mark.parametrize("cls", [_DragsTheGoal, _ShiftsItsStart, _OneBuffer])
def test_a_planner_changing_its_arrays_in_place_changes_nothing_else(cls: type) -> None:
    doc = _paper({"algorithm": "inplace"}, max_iterations=40, dynamic_obstacles=[])
    with temporary_planner("inplace", cls):
        result = run(doc)
    for robot, step in (("target", doc["target"]["step"]), ("chaser", doc["chaser"]["step"])):
        path = np.asarray(getattr(result.trajectories, robot))
        assert path[0].tolist() == doc[robot]["start"], robot
        assert np.all(_moves(path) <= step * (1.0 + 1e-9)), robot
    # the target's chase is its own: the same as with a chaser that keeps its hands off
    with temporary_planner("inplace", _HandsOff):
        clean = run(doc)
    assert result.trajectories.target == clean.trajectories.target
    if cls is _OneBuffer:  # the same moves as the planner that returns a new array each time
        assert result.trajectories.chaser == clean.trajectories.chaser


def test_a_planner_moving_its_position_in_place_is_held_to_its_step() -> None:
    with temporary_planner("inplace", _MovesInPlace):
        result = run(_paper({"algorithm": "inplace"}, max_iterations=40, dynamic_obstacles=[]))
    assert result.outcome == "failed"
    assert result.error == 'chaser planner "inplace" at iteration 1: the move is 4.5 long, longer than the step 1.5'


class _BrokenKernels(_HandsOff):
    """Its kernels do not compile here."""

    @staticmethod
    def warm_up() -> None:
        raise RuntimeError("no compiler for this kernel")


def test_a_plugin_whose_warm_up_raises_leaves_the_other_planners_working() -> None:
    with temporary_planner("broken-kernels", _BrokenKernels):
        registry.warm_up()  # every planner, as a worker and the bench start: must not raise
        assert _BrokenKernels not in registry._WARM
        result = run(_paper({"algorithm": "broken-kernels"}, max_iterations=3))
        assert result.outcome == "failed"
        assert result.error == ('chaser planner "broken-kernels" at iteration 0: raised RuntimeError: '
                                "no compiler for this kernel")
        assert run(_paper({"algorithm": "pure-pursuit"}, max_iterations=3)).outcome == "timeout"


class _HostTimeLimit(Exception):
    """Stands for a host's time limit (RQ's), raised from a signal handler wherever the run is."""


@pytest.mark.parametrize("where", ["plan", "constructor"])
def test_a_hosts_interrupt_raised_inside_a_planner_leaves_run_as_it_is(where: str) -> None:
    class Interrupted(_Misbehaving):
        def __init__(self, params: _Params, **more: Any) -> None:
            super().__init__(params, **more)
            if where == "constructor":
                raise _HostTimeLimit("time is up")

        def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[Any, Any]:
            if k == 3:
                raise _HostTimeLimit("time is up")
            return super().plan(view, p, goal, k)

    with temporary_planner("interrupted", Interrupted):
        doc = _paper({"algorithm": "interrupted"}, dynamic_obstacles=[])
        with pytest.raises(_HostTimeLimit):
            run(doc, interrupts=(_HostTimeLimit,))
        # not named an interrupt, it is the planner's fault like any other exception
        result = run(doc)
        assert result.outcome == "failed" and result.error is not None
        assert "raised _HostTimeLimit: time is up" in result.error


def test_a_planner_whose_constructor_leaves_out_more_still_runs() -> None:
    class Plain:
        """Straight at the goal; its constructor names only what it uses."""

        def __init__(self, params: None, *, step: float, start: np.ndarray, goal: np.ndarray,
                     rng: np.random.Generator, capture_radius: float = -1.0) -> None:
            self.step, self.capture_radius = step, capture_radius

        def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
            d = goal - p
            n = float(np.hypot(*d))
            return (goal.copy() if n <= self.step else p + d * (self.step / n)), "plain"

    with temporary_planner("plain", Plain):
        result = run(_paper({"algorithm": "plain"}, max_iterations=5, dynamic_obstacles=[]))
        assert result.outcome == "timeout" and result.error is None and result.modes.chaser == ["plain"] * 5
        chaser = registry.make_planner(parse_scenario(_paper({"algorithm": "plain"})).planner, 1.5, np.zeros(2),
                                       np.ones(2), np.random.default_rng(0), chaser=True, capture_radius=2.0)
        assert isinstance(chaser, Plain) and chaser.capture_radius == 2.0  # the keywords it names are given


def test_a_move_within_rounding_of_the_step_is_accepted() -> None:
    class Exact(_Misbehaving):
        def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[Any, Any]:
            d = goal - p
            return p + d * (self.step * (1.0 + 1e-12) / float(np.hypot(*d))), "exact"

    with temporary_planner("exact", Exact):
        result = run(_paper({"algorithm": "exact"}, max_iterations=5, dynamic_obstacles=[]))
        assert result.outcome != "failed", result.error


# ------------------------------------------------------------------ the contract, one rule at a time


class _Straight:
    """Straight at the goal, one step at a time, ignoring obstacles."""

    def __init__(self, params: Any, *, step: float, rng: np.random.Generator, **more: Any) -> None:
        self.step = step
        self.rng = rng

    def heading(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        d = goal - p
        n = float(np.hypot(*d))
        return d / n if n > 0 else np.zeros(2)

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        d = float(np.hypot(*(goal - p)))
        return p + self.heading(view, p, goal) * min(self.step, d), "straight"


class _Unseeded(_Straight):
    def heading(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        a = np.random.default_rng().uniform(-0.3, 0.3)  # not its own generator: not reproducible
        u = super().heading(view, p, goal)
        return np.array([u[0] * math.cos(a) - u[1] * math.sin(a), u[0] * math.sin(a) + u[1] * math.cos(a)])


class _TooLong(_Straight):
    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        return p + 2.0 * self.step * self.heading(view, p, goal), "long"


class _Still(_Straight):
    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, str]:
        return p.copy(), "still"


class _Cheat(_Straight):
    """Reads the simulation's ground truth (the world in a caller's frame): every static
    obstacle, sensed or not, tilts its heading."""

    def heading(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        frame = inspect.currentframe()
        count = 0
        while frame is not None:
            world = frame.f_locals.get("world")
            if isinstance(world, World):
                count = len(world.static)
                break
            frame = frame.f_back
        u = super().heading(view, p, goal)
        a = 0.001 * count
        return np.array([u[0] * math.cos(a) - u[1] * math.sin(a), u[0] * math.sin(a) + u[1] * math.cos(a)])


SUITE = ("static-target",)  # open ground: a straight chase captures there


def test_a_straight_chaser_passes_the_contract_on_open_ground() -> None:
    with temporary_planner("straight", _Straight):
        report = check_planner("straight", suite=SUITE, raise_on_failure=False)
    # it drives through obstacles: the capture rule is the only one it breaks, if any
    assert not report.failures["determinism"] and not report.failures["step"] and not report.failures["far-obstacle"]


@pytest.mark.parametrize("given", [{"knowledge": "map"}, {"algorithm": "pso"}])
def test_check_planner_refuses_the_settings_it_sets_itself(given: dict) -> None:
    # not silently overridden: the check runs the named planner under "sensors"
    with pytest.raises(ScenarioError) as info:
        check_planner("pso-ba", settings=given, suite=SUITE)
    assert info.value.field == f"settings.{next(iter(given))}"
    assert "set by check_planner" in str(info.value)


@pytest.mark.parametrize("cls, rule", [
    (_Unseeded, "determinism"),
    (_TooLong, "step"),
    (_Still, "capture"),
    (_Cheat, "far-obstacle"),
])
def test_check_planner_fails_a_planner_made_to_break_each_rule(cls: type, rule: str) -> None:
    with temporary_planner("breaker", cls):
        with pytest.raises(PlannerCheckError) as info:
            check_planner("breaker", suite=SUITE)
        report = check_planner("breaker", suite=SUITE, raise_on_failure=False)
    assert report.failures[rule], report.lines()
    assert f"{rule}: FAILED" in str(info.value)


def test_check_planner_names_bad_settings() -> None:
    with pytest.raises(ScenarioError) as info:
        check_planner("pso-ba", settings={"ompl_iterations": 3})
    assert info.value.field == "planner.ompl_iterations"


BUILT_IN = [n for n, e in registry.planners().items() if e.distribution == "pathchase" and n in registry.usable()]


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_built_in_planner_passes_the_contract(name: str) -> None:
    report = check_planner(name)
    assert report.ok, report.lines()


def test_the_far_obstacle_is_really_far_and_really_added() -> None:
    """The rule's own machinery: the obstacle it adds is outside every sensing disc."""
    from planner_core import testing as T

    doc = scenarios.get("static-target")
    first = run(copy.deepcopy(doc))
    spot = T._far_spot(doc, first, 11.0)
    assert spot is not None
    pts = np.concatenate([np.asarray(first.trajectories.chaser), np.asarray(first.trajectories.target)])
    assert float(np.min(np.hypot(*(pts - np.asarray(spot)).T))) > 11.0 + math.sqrt(2.0)
