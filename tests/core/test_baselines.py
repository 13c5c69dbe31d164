"""The baseline planners: same invariant as the paper's method, their own pieces by hand."""

from __future__ import annotations

import math

import independent_geometry as ig
import numpy as np
import pytest

from planner_core import parse_scenario
from planner_core.documents import PlannerSettings
from planner_core.planners import ba as BA
from planner_core.planners import pso as PS
from planner_core.planners import pure_pursuit as PP
from planner_core.planners.apf import ApfParams, ApfPlanner
from planner_core.planners.params import PsoBaParams, optimiser_config
from planner_core.planners.registry import planners
from planner_core.simulation.loop import run
from planner_core.suites.generators import generate

BASELINES = ("pso", "ba", "pure-pursuit", "apf", "visibility", "ompl")


def test_registry_holds_every_built_in_planner() -> None:
    built_in = {n for n, e in planners().items() if e.distribution == "pathchase"}
    assert built_in == {"pso-ba", *BASELINES, "predictive", "predictive-pso-ba"}
    assert PlannerSettings(algorithm="predictive-step").algorithm == "predictive"  # an alias, read as "predictive"


def test_pso_kernel_matches_the_reference() -> None:
    cfg = optimiser_config(PsoBaParams())
    rng = np.random.default_rng(5)
    for _ in range(20):
        p = rng.uniform(-50, 50, 2)
        goal = p + rng.uniform(-30, 30, 2)
        step, ref = float(rng.uniform(0.5, 2.0)), float(rng.uniform(5, 80))
        draws = PS.draw_pso(12, 9, rng)
        q, f = PS.pso_pick(p, goal, step, ref, cfg, 12, 9, draws)
        q2, f2 = PS.pso_pick_reference(p, goal, step, ref, cfg, draws)
        np.testing.assert_allclose(q, q2, rtol=0, atol=1e-9)
        assert f == pytest.approx(f2, rel=1e-9)
        assert np.hypot(*(q - p)) <= step * (1 + 1e-12)


def test_pso_alone_goes_straight_and_lands_on_a_near_goal() -> None:
    propose = PS.pso_proposer(PS.PsoParams())
    rng = np.random.default_rng(0)
    p, goal = np.array([0.0, 0.0]), np.array([30.0, 40.0])
    q = propose(p, goal, 1.5, 50.0, rng)
    assert np.hypot(*q) == pytest.approx(1.5, rel=1e-6)
    heading = math.degrees(math.atan2(q[1], q[0]) - math.atan2(40, 30))
    assert abs(heading) < 0.5
    near = np.array([0.6, 0.8])  # within one step: the exact goal
    assert propose(p, near, 1.5, 50.0, rng).tolist() == near.tolist()


def test_budgets_and_ba_alone() -> None:
    assert PS.pso_budget(PS.PsoParams()) == (50, 50)
    c = BA.ba_config(BA.BaParams(ba_alpha=0.8, ba_gamma=1.3))
    assert (c.pso_particles, c.pso_iterations, c.ba_bats, c.ba_iterations) == (1, 1, 50, 50)
    assert c.alpha_min == c.alpha_max == 0.8 and c.gamma_min == c.gamma_max == 1.3
    q = BA.ba_proposer(BA.BaParams())(np.zeros(2), np.array([10.0, 0.0]), 1.0, 10.0, np.random.default_rng(1))
    assert q[0] == pytest.approx(1.0, abs=1e-3) and abs(q[1]) < 1e-2


def test_pure_pursuit() -> None:
    propose = PP.pure_pursuit_proposer
    q = propose(np.zeros(2), np.array([3.0, 4.0]), 1.0, 5.0, None)
    assert q.tolist() == pytest.approx([0.6, 0.8])
    assert propose(np.zeros(2), np.array([0.3, 0.4]), 1.0, 5.0, None).tolist() == [0.3, 0.4]


def test_apf_force_pushes_away_from_a_near_wall() -> None:
    from planner_core.world.truth import World

    doc = {"room": {"xmin": 0, "ymin": 0, "xmax": 100, "ymax": 100},
           "static_obstacles": [{"type": "rectangle", "min": [40, 10], "max": [60, 48]}],
           "target": {"start": [90, 50], "goal": [90, 50], "step": 1.0}, "chaser": {"start": [50, 50], "step": 1.0}}
    sc = parse_scenario(doc)
    w = World.from_scenario(sc)
    apf = ApfPlanner(ApfParams(), step=1.0, start=np.array([50.0, 50.0]), goal=np.array([90.0, 50.0]),
                     rng=np.random.default_rng(0), sensing_range=sc.planner.sensing_range, hard_margin=sc.planner.hard_margin)
    f = apf.force(w, np.array([50.0, 50.0]), np.array([90.0, 50.0]), 0)
    assert f[0] == pytest.approx(1.0) and f[1] > 0.5  # pull along +x, push up from the block 2 below
    q, mode = apf.plan(w, np.array([50.0, 50.0]), np.array([90.0, 50.0]), 1)
    assert mode == "apf" and np.hypot(*(q - [50, 50])) == pytest.approx(1.0) and q[1] > 50


def _short(doc: dict, algorithm: str, max_iterations: int) -> dict:
    return {**doc, "planner": {"algorithm": algorithm}, "max_iterations": max_iterations}


CASES = [(fam, i) for fam in ("open", "trap", "busy", "maze") for i in range(1)]


@pytest.mark.parametrize("algorithm", BASELINES)
@pytest.mark.parametrize("family,index", CASES)
def test_invariants_on_generated_scenarios(algorithm: str, family: str, index: int) -> None:
    doc = _short(generate(family, index + 1, 11)[index], algorithm, 400)
    res = run(doc).model_dump(mode="json")
    step = doc["chaser"]["step"]
    assert ig.count_collisions(res, "chaser") == 0
    assert ig.count_collisions(res, "target") == 0
    assert ig.max_step(res, "chaser") <= step * (1 + 1e-9)
    assert res["outcome"] in ("captured", "timeout")  # never boxed in on a solvable case
    assert set(res["modes"]["chaser"]) <= {algorithm, "oda"}
    assert len(res["modes"]["chaser"]) == res["iterations"]
    ig.check_document(res)


def test_visibility_is_near_optimal_on_a_static_target() -> None:
    from planner_core.geometry.geodesic import Geodesic

    doc = generate("maze", 1, 4)[0]
    doc["target"]["goal"] = doc["target"]["start"]
    doc["planner"] = {"algorithm": "visibility"}
    sc = parse_scenario(doc)
    res = run(sc)
    assert res.outcome == "captured"
    r = sc.room
    geo = Geodesic([s.polygon() for s in sc.static_obstacles], (r.xmin, r.ymin, r.xmax, r.ymax))
    best = geo.distance(sc.chaser.start, sc.target.goal)
    length = res.metrics.chaser.path_length + float(np.hypot(*(np.array(res.trajectories.chaser[-1]) - sc.target.goal)))
    assert best <= length <= 1.10 * best
    assert set(res.modes.chaser) == {"visibility"}


def test_visibility_replans_only_when_needed() -> None:
    from planner_core.planners.registry import make_planner
    from planner_core.world.observer import Observer
    from planner_core.world.truth import World

    doc = generate("open", 1, 2)[0]
    doc["target"]["goal"] = doc["target"]["start"]
    doc["dynamic_obstacles"] = []
    sc = parse_scenario({**doc, "planner": {"algorithm": "visibility"}})
    w = World.from_scenario(sc)
    p = np.asarray(sc.chaser.start, dtype=float)
    goal = np.asarray(sc.target.goal, dtype=float)
    pl = make_planner(sc.planner, sc.chaser.step, p, goal, np.random.default_rng(0))
    eyes = Observer(w, "map", sc.planner.sensing_range, chaser=True)
    eyes.observe(0, p, goal)
    for k in range(1, 30):
        p, mode = pl.plan(eyes.observe(k, p, goal), p, goal, k)
        assert mode == "visibility"
    assert pl.searches == 1  # a static goal: the first path is followed, not searched again
