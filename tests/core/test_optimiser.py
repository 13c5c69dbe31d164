"""PSO (9)–(10), BA (11)–(16), Algorithm 1: per-equation cases, kernel vs reference, quality."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner_core.paper.fitness import fitness
from planner_core.paper.optimiser import (
    PsoBaConfig,
    PsoBaPicker,
    ba_frequency,
    ba_loudness,
    ba_position,
    ba_pulse_rate,
    ba_random_walk,
    ba_velocity,
    complete_step,
    draw_pso_ba,
    project_to_disc,
    pso_ba_pick,
    pso_ba_pick_from_draws,
    pso_ba_pick_reference,
    pso_position,
    pso_velocity,
    warm_up,
)

DEFAULT = PsoBaConfig()
SMALL = dataclasses.replace(DEFAULT, pso_particles=3, pso_iterations=3, ba_bats=6,
                            ba_iterations=6)


@pytest.fixture(scope="module", autouse=True)
def _compiled() -> None:
    warm_up()


def ideal_point(p: np.ndarray, g: np.ndarray, step: float) -> np.ndarray:
    """One step along the line to the goal, or the goal itself when it is within one step."""
    d = float(np.linalg.norm(g - p))
    return g.copy() if d <= step else p + (g - p) * (step / d)


def angle_error_deg(pick: np.ndarray, p: np.ndarray, g: np.ndarray) -> float:
    m, u = pick - p, g - p
    return math.degrees(math.atan2(abs(m[0] * u[1] - m[1] * u[0]), m[0] * u[0] + m[1] * u[1]))


def random_case(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float, float]:
    p = rng.uniform(0.0, 200.0, 2)
    step = float(rng.uniform(0.5, 2.0))
    if rng.random() < 0.3:  # near goals, where the distance term matters most
        a = rng.uniform(0.0, 2.0 * math.pi)
        g = p + step * rng.uniform(1.05, 5.0) * np.array([math.cos(a), math.sin(a)])
    else:
        g = rng.uniform(0.0, 200.0, 2)
        while np.linalg.norm(g - p) <= 1.05 * step:
            g = rng.uniform(0.0, 200.0, 2)
    return p, g, step, float(np.linalg.norm(g - p)) * float(rng.uniform(1.0, 3.0))


# --- configuration ----------------------------------------------------------------------------


def test_config_defaults() -> None:
    c = DEFAULT
    assert (c.w1, c.w2, c.e, c.distance_floor) == (0.5, 0.5, 0.001, 0.3)
    assert (c.pso_c1, c.pso_c2, c.pso_inertia) == (2.0, 2.0, 1.0)
    assert (c.alpha_min, c.alpha_max, c.gamma_min, c.gamma_max) == (0.1, 0.99, 0.1, 2.0)
    assert (c.f_min, c.f_max, c.loudness, c.pulse_rate, c.ba_sigma) == (0.0, 2.0, 1.0, 0.5, 0.1)
    # the measured budget (docs/optimiser_budget.md)
    assert (c.pso_particles, c.pso_iterations, c.ba_bats, c.ba_iterations) == (5, 5, 10, 10)
    assert c.evaluations == 5 * 5 * 10 * 11
    assert [f.name for f in dataclasses.fields(c)] == [
        "w1", "w2", "e", "distance_floor", "pso_particles", "pso_iterations", "pso_c1",
        "pso_c2", "pso_inertia", "alpha_min", "alpha_max", "gamma_min", "gamma_max",
        "ba_bats", "ba_iterations", "f_min", "f_max", "loudness", "pulse_rate", "ba_sigma"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.w1 = 0.2  # type: ignore[misc]


# The parameters' validation (pso-ba's Params, the one place): tests/core/test_optimiser_settings.py


# --- one function per equation ------------------------------------------------------------------


def test_pso_velocity_9() -> None:
    v, x = np.array([[0.1, 0.0]]), np.array([[0.5, 1.0]])
    pbest, gbest = np.array([[0.6, 1.0]]), np.array([0.9, 2.0])
    r1, r2 = np.array([[0.5, 0.5]]), np.array([[0.25, 0.5]])
    out = pso_velocity(v, x, pbest, gbest, r1, r2, 2.0, 2.0)
    # 0.1 + 2*0.5*0.1 + 2*0.25*0.4 = 0.4 ; 0 + 0 + 2*0.5*1 = 1
    assert out == pytest.approx(np.array([[0.4, 1.0]]))
    slowed = pso_velocity(v, x, pbest, gbest, r1, r2, 2.0, 2.0, inertia=0.5)
    assert slowed == pytest.approx(np.array([[0.35, 1.0]]))
    clamped = pso_velocity(v, x, pbest, gbest, r1, r2, 2.0, 2.0, v_max=[0.3, 0.95])
    assert clamped == pytest.approx(np.array([[0.3, 0.95]]))
    negative = pso_velocity(-v, x, x, x[0], r1, r2, 2.0, 2.0, v_max=[0.05, 1.0])
    assert negative == pytest.approx(np.array([[-0.05, 0.0]]))


def test_pso_position_10_clipped_to_box() -> None:
    x, v = np.array([[0.5, 1.0], [0.9, 0.2]]), np.array([[0.1, 0.5], [0.3, -0.5]])
    out = pso_position(x, v, [0.1, 0.1], [0.99, 2.0])
    assert out == pytest.approx(np.array([[0.6, 1.5], [0.99, 0.1]]))


def test_ba_equations_11_to_16() -> None:
    assert ba_frequency(np.array([0.0, 0.25, 1.0]), 0.0, 2.0) == pytest.approx([0.0, 0.5, 2.0])
    assert ba_frequency(np.array([0.5]), 1.0, 3.0) == pytest.approx([2.0])
    v = ba_velocity(np.array([[1.0, 0.0]]), np.array([[2.0, 1.0]]), np.array([1.0, 1.0]),
                    np.array([0.5]))
    assert v == pytest.approx(np.array([[1.5, 0.0]]))  # v + (x - x*) f
    assert ba_position(np.array([[2.0, 1.0]]), v) == pytest.approx(np.array([[3.5, 1.0]]))
    walk = ba_random_walk(np.array([1.0, 2.0]), np.array([[0.5, -1.0]]), 0.8, 0.1, 2.0)
    # sigma * step * A(t) * eps
    assert walk == pytest.approx(np.array([[1.0 + 0.08, 2.0 - 0.16]]))
    assert ba_loudness(np.array([0.5, 1.0]), 0.9) == pytest.approx([0.45, 0.9])
    assert ba_pulse_rate(0.5, 1.0, 1) == pytest.approx(0.5 * (1.0 - math.exp(-1.0)))
    assert ba_pulse_rate(0.5, 2.0, 0) == 0.0
    assert ba_pulse_rate(0.5, 2.0, 1e6) == pytest.approx(0.5)


def test_project_to_disc() -> None:
    c = np.array([1.0, 1.0])
    pts = np.array([[4.0, 5.0], [1.2, 0.9], [1.0, 1.0], [1.0, 3.0]])
    out = project_to_disc(pts, c, 2.0)
    assert out[0] == pytest.approx([1.0 + 1.2, 1.0 + 1.6])
    assert np.array_equal(out[1:3], pts[1:3])  # inside: unchanged, bit for bit
    assert np.array_equal(out[3], pts[3])  # on the circle: inside the closed disc
    assert np.linalg.norm(out[0] - c) == pytest.approx(2.0, rel=1e-15)


def test_complete_step() -> None:
    c = np.array([0.0, 0.0])
    out = complete_step(np.array([[0.3, 0.4], [0.0, 0.0], [-3.0, 4.0]]), c, 2.0)
    assert out == pytest.approx(np.array([[1.2, 1.6], [0.0, 0.0], [-1.2, 1.6]]))


# --- random numbers ------------------------------------------------------------------------------


def test_draw_shapes_and_ranges() -> None:
    c = dataclasses.replace(DEFAULT, pso_particles=3, pso_iterations=4, ba_bats=5,
                            ba_iterations=6)
    d = draw_pso_ba(c, np.random.default_rng(0))
    assert d.pso_init.shape == (3, 2)
    assert d.pso_r1.shape == d.pso_r2.shape == (3, 3, 2)
    assert d.bat_init.shape == (4, 3, 5, 2)
    assert d.beta.shape == d.pulse.shape == d.loud.shape == (4, 3, 6, 5)
    assert d.eps.shape == (4, 3, 6, 5, 2)
    for name, a in d._asdict().items():
        lo = -1.0 if name == "eps" else 0.0
        assert a.min() >= lo and a.max() < 1.0, name
    assert d.eps.min() < -0.5  # really spread over [-1, 1)


def test_determinism() -> None:
    p, g = (10.0, 20.0), (80.0, 50.0)
    a, fa = pso_ba_pick(p, g, 1.5, 100.0, DEFAULT, np.random.default_rng(7))
    b, fb = pso_ba_pick(p, g, 1.5, 100.0, DEFAULT, np.random.default_rng(7))
    assert np.array_equal(a, b) and fa == fb
    d1 = draw_pso_ba(DEFAULT, np.random.default_rng(7))
    d2 = draw_pso_ba(DEFAULT, np.random.default_rng(8))
    assert not np.array_equal(d1.bat_init, d2.bat_init)
    assert not np.array_equal(d1.beta, d2.beta)
    # the generator is advanced: consecutive calls draw fresh numbers
    rng = np.random.default_rng(7)
    assert not np.array_equal(draw_pso_ba(DEFAULT, rng).eps, draw_pso_ba(DEFAULT, rng).eps)


def test_a_picker_reusing_its_buffer_picks_as_the_one_shot_function() -> None:
    # A planner's picker draws every pick into the same buffer: each pick must still be the
    # one pso_ba_pick makes from the same generator state, draws included.
    picker = PsoBaPicker(DEFAULT)
    mine, theirs = np.random.default_rng(11), np.random.default_rng(11)
    case = np.random.default_rng(5)
    for _ in range(6):
        p, g, step, ref = random_case(case)
        a, fa = picker.pick(p, g, step, ref, mine)
        b, fb = pso_ba_pick(p, g, step, ref, DEFAULT, theirs)
        assert np.array_equal(a, b) and fa == fb
    ours = picker.draw(mine)
    raw = theirs.random(sum(x.size for x in ours))  # the layout's size, the same stream position
    flat = np.concatenate([x.reshape(-1) for x in ours])
    eps_at = sum(x.size for x in ours[:6])
    expected = raw.copy()
    expected[eps_at : eps_at + ours.eps.size] = 2.0 * raw[eps_at : eps_at + ours.eps.size] - 1.0
    assert np.array_equal(flat, expected)


# --- kernel == reference -------------------------------------------------------------------------


@pytest.mark.parametrize("config", [
    SMALL,
    dataclasses.replace(SMALL, pso_inertia=0.7, w1=0.3, w2=0.7, ba_sigma=0.4, pulse_rate=0.9,
                        f_min=0.5, pso_iterations=4, ba_bats=9),
    dataclasses.replace(SMALL, pso_particles=1, pso_iterations=1, ba_bats=1, ba_iterations=1),
])
@pytest.mark.parametrize("completion", [True, False])
def test_kernel_matches_reference(config: PsoBaConfig, completion: bool) -> None:
    rng = np.random.default_rng(123)
    for k in range(12):
        p, g, step, ref = random_case(rng)
        if k % 4 == 0:  # goal within one step
            g = p + rng.uniform(-0.7, 0.7, 2) * step
        draws = draw_pso_ba(config, rng)
        a, fa = pso_ba_pick_from_draws(p, g, step, ref, config, draws, step_completion=completion)
        b, fb = pso_ba_pick_reference(p, g, step, ref, config, draws, step_completion=completion)
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-9)
        assert fa == pytest.approx(fb, rel=1e-12)


# --- Algorithm 1 as a whole --------------------------------------------------------------------


def test_free_space_pick_is_one_step_towards_the_goal() -> None:
    rng = np.random.default_rng(2024)
    for _ in range(300):
        p, g, step, ref = random_case(rng)
        pick, fit = pso_ba_pick(p, g, step, ref, DEFAULT, rng)
        ideal = ideal_point(p, g, step)
        assert angle_error_deg(pick, p, g) < 2.0
        assert np.linalg.norm(pick - ideal) < 0.02 * step
        assert np.linalg.norm(pick - p) <= step * (1.0 + 1e-12)
        # the reported fitness is (6) of the pick, and never beats the true optimum
        assert fit == pytest.approx(float(fitness(pick, p, g, ref)), rel=1e-12)
        assert fit <= float(fitness(ideal, p, g, ref)) * (1.0 + 1e-12)


def test_goal_within_one_step_is_reached_exactly() -> None:
    rng = np.random.default_rng(5)
    best = 1.0 / (DEFAULT.w1 * DEFAULT.distance_floor + DEFAULT.e)
    for _ in range(50):
        p = rng.uniform(0.0, 200.0, 2)
        step = float(rng.uniform(0.5, 2.0))
        a = rng.uniform(0.0, 2.0 * math.pi)
        g = p + step * rng.uniform(0.0, 1.0) * np.array([math.cos(a), math.sin(a)])
        pick, fit = pso_ba_pick(p, g, step, 50.0, DEFAULT, rng)
        assert np.array_equal(pick, g)
        assert fit == pytest.approx(best)
    # exactly one step away, and the goal at the position itself
    pick, _ = pso_ba_pick((0.0, 0.0), (0.6, 0.8), 1.0, 10.0, DEFAULT, rng)
    assert np.array_equal(pick, [0.6, 0.8])
    pick, _ = pso_ba_pick((3.0, 4.0), (3.0, 4.0), 1.0, 10.0, DEFAULT, rng)
    assert np.array_equal(pick, [3.0, 4.0])


def test_saturated_distance_term_still_takes_a_full_step() -> None:
    # ref_distance (ST) shorter than the remaining distance: (1) saturates at 1, the angle
    # decides, and the completion prefers the full step on the resulting tie
    rng = np.random.default_rng(9)
    p, g = np.array([0.0, 0.0]), np.array([100.0, 40.0])
    pick, _ = pso_ba_pick(p, g, 1.0, 20.0, DEFAULT, rng)
    assert angle_error_deg(pick, p, g) < 2.0
    assert np.linalg.norm(pick - p) == pytest.approx(1.0, rel=1e-9)


def test_literal_algorithm_without_completion() -> None:
    # the paper's Algorithm 1 as is: the heading is right, the length is often short
    rng = np.random.default_rng(11)
    for _ in range(50):
        p, g, step, ref = random_case(rng)
        pick, _ = pso_ba_pick(p, g, step, ref, DEFAULT, rng, step_completion=False)
        assert angle_error_deg(pick, p, g) < 2.0
        assert np.linalg.norm(pick - p) <= step * (1.0 + 1e-12)


def test_input_validation() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        pso_ba_pick((0.0, 0.0), (1.0, 0.0), 0.0, 1.0, DEFAULT, rng)
    with pytest.raises(ValueError):
        pso_ba_pick((0.0, 0.0), (1.0, 0.0), 1.0, -1.0, DEFAULT, rng)
    with pytest.raises(ValueError):
        pso_ba_pick((0.0, float("nan")), (1.0, 0.0), 1.0, 1.0, DEFAULT, rng)
    with pytest.raises(ValueError):
        pso_ba_pick((0.0, 0.0, 0.0), (1.0, 0.0), 1.0, 1.0, DEFAULT, rng)
