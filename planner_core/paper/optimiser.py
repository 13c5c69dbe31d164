"""The hybrid PSO–BA optimiser of the paper (§3–§4.1, equations (9)–(16), Algorithm 1).

One call of :func:`pso_ba_pick` chooses the next waypoint of a robot: the best point, by the
fitness (6) of :mod:`planner_core.paper.fitness`, within the closed disc of radius ``step`` around the
robot's position.

Structure:

- one pure, vectorised numpy function per equation, acting on the whole swarm at once:
  :func:`pso_velocity` (9), :func:`pso_position` (10), :func:`ba_frequency` (11),
  :func:`ba_velocity` (12), :func:`ba_position` (13), :func:`ba_random_walk` (14),
  :func:`ba_loudness` (15), :func:`ba_pulse_rate` (16), plus :func:`project_to_disc`;
- every random number of a call is drawn up front from the caller's
  :class:`numpy.random.Generator` (:func:`draw_pso_ba`), so the result is a pure function of
  the inputs and the generator state;
- two interchangeable implementations consume those draws: a numba kernel (the hot path,
  :func:`pso_ba_pick_from_draws`) and a plain-numpy reference built from the per-equation
  functions (:func:`pso_ba_pick_reference`). They perform the same operations in the same order
  and agree to rounding (the tests assert it). The kernel is also the optimiser of
  ``predictive-pso-ba`` (:func:`run_kernel` with :data:`FITNESS_ROUTE`, the fitness of
  :mod:`planner_core.paper.route_fitness`): one Algorithm 1, two objectives.

Choices where the paper is silent (all documented in docs/optimiser_budget.md):

- BA run: the synchronous form of Yang's 2010 loop. Bats start uniformly in the disc (the goal
  replaces bat 0 when it lies within one step), v = 0, A_i = ``loudness``, r_i = r_i(0) =
  ``pulse_rate``. Per iteration t = 1, 2, …: (11)–(13) for every bat against the best of the
  start of the iteration; where rand > r_i the candidate is instead the walk (14) around that
  best; candidates outside the disc are projected onto its circle; a candidate replaces its
  bat if rand < A_i and it is strictly fitter, and then A_i ← α A_i (15) and
  r_i ← r_i(0) (1 − exp(−γ t)) (16). The global best is updated from every evaluated
  candidate, accepted or not (as in Yang's reference code). (12) keeps the paper's sign.
- PSO: particles start uniformly in the (alpha, gamma) box with zero velocity; every PSO
  iteration runs one BA per particle (so ``pso_iterations`` × ``pso_particles`` BA runs), then
  pbest, gbest and (9)–(10) with the velocity clamped to half the box per axis.
- The step completion of :func:`pso_ba_pick` (on by default, not in the paper).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from planner_core.paper.fitness import F2_PER_RADIAN, F2_ZERO_MOVE, fitness
from planner_core.paper.route_fitness import PARAMS as ROUTE_PARAMS
from planner_core.paper.route_fitness import route_fitness

__all__ = [
    "PsoBaConfig",
    "PsoBaDraws",
    "PsoBaPicker",
    "pso_velocity",
    "pso_position",
    "ba_frequency",
    "ba_velocity",
    "ba_position",
    "ba_random_walk",
    "ba_loudness",
    "ba_pulse_rate",
    "project_to_disc",
    "complete_step",
    "draw_pso_ba",
    "pso_ba_pick",
    "pso_ba_pick_from_draws",
    "pso_ba_pick_reference",
    "warm_up",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PsoBaConfig:
    """Every tuning constant of PSO–BA: a plain carrier, built from pso-ba's ``Params``
    (:func:`planner_core.planners.params.optimiser_config`).

    ``planner_core.planners.params.OptimiserParams`` is the one place these parameters are
    defined (names, defaults, bounds) and validated; this class repeats its field names and
    defaults (tests/core/test_optimiser_settings.py checks they agree) and validates nothing
    itself, so internal derivations such as the ``"ba"`` baseline's fixed alpha and gamma
    (``alpha_min == alpha_max``) can be carried. Direct library use: build it with
    ``optimiser_config(PsoBaParams(...))`` (plus ``dataclasses.replace`` for such a
    derivation), which validates.

    The four sizes were chosen by measurement (``docs/optimiser_budget.md``): 5×5×10×10 takes
    ~0.16 ms per pick with a heading error of 0.015° at p95 (paper scale 10×10×20×20: ~2 ms).
    """

    # fitness (4)–(6) and the §2.1.2 normalisation
    w1: float = 0.5
    w2: float = 0.5
    e: float = 0.001
    distance_floor: float = 0.3
    # PSO (9)–(10): particles are (alpha, gamma) pairs for BA
    pso_particles: int = 5
    pso_iterations: int = 5
    pso_c1: float = 2.0
    pso_c2: float = 2.0
    pso_inertia: float = 1.0
    alpha_min: float = 0.1
    alpha_max: float = 0.99
    gamma_min: float = 0.1
    gamma_max: float = 2.0
    # BA (11)–(16)
    ba_bats: int = 10
    ba_iterations: int = 10
    f_min: float = 0.0
    f_max: float = 2.0
    loudness: float = 1.0
    pulse_rate: float = 0.5
    ba_sigma: float = 0.1

    @property
    def ba_runs(self) -> int:
        """Number of BA runs per pick: one per particle per PSO iteration (Algorithm 1)."""
        return self.pso_particles * self.pso_iterations

    @property
    def evaluations(self) -> int:
        """Number of fitness evaluations per pick (initial bats plus one per bat-iteration)."""
        return self.ba_runs * self.ba_bats * (1 + self.ba_iterations)


# ---------------------------------------------------------------------------------------------
# One pure function per equation (numpy, vectorised over the swarm)
# ---------------------------------------------------------------------------------------------


def pso_velocity(
    v: FloatArray,
    x: FloatArray,
    pbest: FloatArray,
    gbest: FloatArray,
    r1: FloatArray,
    r2: FloatArray,
    c1: float,
    c2: float,
    inertia: float = 1.0,
    v_max: ArrayLike | None = None,
) -> FloatArray:
    """Equation (9): ``v ← w v + c1 r1 (pbest − x) + c2 r2 (gbest − x)``, per particle and axis.

    ``inertia`` w = 1.0 is the paper's equation exactly. ``v_max`` (per axis) clamps the
    velocity to ``[-v_max, v_max]``, as in the original 1995 PSO; without it (9) with
    c1 = c2 = 2 lets velocities grow without bound.
    """
    new = inertia * v + c1 * r1 * (pbest - x) + c2 * r2 * (gbest - x)
    if v_max is None:
        return new
    vm = np.asarray(v_max, dtype=np.float64)
    return np.clip(new, -vm, vm)


def pso_position(x: FloatArray, v: FloatArray, lo: ArrayLike, hi: ArrayLike) -> FloatArray:
    """Equation (10): ``x ← x + v``, clipped to the (alpha, gamma) search box ``[lo, hi]``."""
    return np.clip(x + v, lo, hi)


def ba_frequency(beta: FloatArray, f_min: float, f_max: float) -> FloatArray:
    """Equation (11): ``f_i = f_min + (f_max − f_min) β_i`` with β_i uniform in [0, 1]."""
    return f_min + (f_max - f_min) * beta


def ba_velocity(v: FloatArray, x: FloatArray, best: FloatArray, freq: FloatArray) -> FloatArray:
    """Equation (12): ``v_i ← v_i + (x_i − x*) f_i`` (the paper's and Yang's sign)."""
    return v + (x - best) * freq[..., None]


def ba_position(x: FloatArray, v: FloatArray) -> FloatArray:
    """Equation (13): ``x_i ← x_i + v_i`` (before the projection onto the step disc)."""
    return x + v


def ba_random_walk(
    best: FloatArray, eps: FloatArray, loudness_mean: float, sigma: float, step: float
) -> FloatArray:
    """Equation (14): ``x_new = x_old + σ ε A(t)``, the local walk around the current best.

    ``eps`` is uniform in [-1, 1] per axis, ``loudness_mean`` is A(t), the mean loudness of
    all bats. ``sigma`` is in units of the robot's ``step``, so the walk is scale-free.
    """
    return best + (sigma * step * loudness_mean) * eps


def ba_loudness(loudness: FloatArray, alpha: float) -> FloatArray:
    """Equation (15): ``A_i(t+1) = α A_i(t)`` with 0 < α < 1."""
    return alpha * loudness


def ba_pulse_rate(r0: float, gamma: float, t: float) -> float:
    """Equation (16): ``r_i(t+1) = r_i(0) [1 − exp(−γ t)]`` with γ > 0."""
    return r0 * (1.0 - math.exp(-gamma * t))


def complete_step(points: FloatArray, center: FloatArray, radius: float) -> FloatArray:
    """Extend each move (center → point) along its own heading to the full length ``radius``.

    The step completion of :func:`pso_ba_pick`. A zero-length move is returned unchanged (it
    has no heading).
    """
    dx = points[..., 0] - center[0]
    dy = points[..., 1] - center[1]
    n = np.sqrt(dx * dx + dy * dy)
    moved = n > 0.0
    scale = radius / np.where(moved, n, 1.0)
    extended = np.stack([center[0] + dx * scale, center[1] + dy * scale], axis=-1)
    return np.where(moved[..., None], extended, points)


def project_to_disc(points: FloatArray, center: FloatArray, radius: float) -> FloatArray:
    """Project points outside the closed disc (center, radius) radially onto its circle.

    Points inside are returned unchanged (bit for bit). A projected point lies on the circle
    up to rounding (about one ulp).
    """
    dx = points[..., 0] - center[0]
    dy = points[..., 1] - center[1]
    n = np.sqrt(dx * dx + dy * dy)
    outside = n > radius
    scale = radius / np.where(outside, n, 1.0)
    projected = np.stack([center[0] + dx * scale, center[1] + dy * scale], axis=-1)
    return np.where(outside[..., None], projected, points)


# ---------------------------------------------------------------------------------------------
# Random numbers, all drawn up front
# ---------------------------------------------------------------------------------------------


class PsoBaDraws(NamedTuple):
    """Every random number of one pick. Uniform in [0, 1) unless noted.

    Shapes use NP = pso_particles, IP = pso_iterations, NB = ba_bats, IB = ba_iterations.
    """

    pso_init: FloatArray  # (NP, 2): initial (alpha, gamma) as fractions of the box
    pso_r1: FloatArray  # (IP - 1, NP, 2): r1 of (9), per PSO update, particle, axis
    pso_r2: FloatArray  # (IP - 1, NP, 2): r2 of (9)
    bat_init: FloatArray  # (IP, NP, NB, 2): (radius, angle) fractions of the initial bats
    beta: FloatArray  # (IP, NP, IB, NB): β of (11)
    pulse: FloatArray  # (IP, NP, IB, NB): compared with r_i: walk (14) when above
    eps: FloatArray  # (IP, NP, IB, NB, 2): ε of (14), uniform in [-1, 1)
    loud: FloatArray  # (IP, NP, IB, NB): compared with A_i: acceptance when below


class _Layout(NamedTuple):
    """What every pick with one configuration shares: where each draw lies in the one buffer,
    and the kernel's scalar arguments, as floats."""

    size: int
    parts: tuple[tuple[str, int, int, tuple[int, ...]], ...]  # (name, start, stop, shape)
    eps: tuple[int, int]  # the slice of the buffer that holds ε of (14)
    scalars: tuple[float, ...]  # c1, c2, inertia, alpha/gamma box, f_min, f_max, A0, r0, sigma


@functools.lru_cache(maxsize=64)
def _layout(config: PsoBaConfig) -> _Layout:
    n_p, i_p = config.pso_particles, config.pso_iterations
    n_b, i_b = config.ba_bats, config.ba_iterations
    shapes = {
        "pso_init": (n_p, 2),
        "pso_r1": (i_p - 1, n_p, 2),
        "pso_r2": (i_p - 1, n_p, 2),
        "bat_init": (i_p, n_p, n_b, 2),
        "beta": (i_p, n_p, i_b, n_b),
        "pulse": (i_p, n_p, i_b, n_b),
        "eps": (i_p, n_p, i_b, n_b, 2),
        "loud": (i_p, n_p, i_b, n_b),
    }
    parts = []
    start = 0
    for name, shape in shapes.items():
        size = math.prod(shape)
        parts.append((name, start, start + size, shape))
        start += size
    eps = next((a, b) for name, a, b, _ in parts if name == "eps")
    c = config
    scalars = tuple(float(x) for x in (
        c.pso_c1, c.pso_c2, c.pso_inertia, c.alpha_min, c.alpha_max, c.gamma_min, c.gamma_max,
        c.f_min, c.f_max, c.loudness, c.pulse_rate, c.ba_sigma))
    return _Layout(start, tuple(parts), eps, scalars)


def draw_pso_ba(config: PsoBaConfig, rng: np.random.Generator) -> PsoBaDraws:
    """Draw every random number of one pick in one call (fixed layout, so fixed stream use)."""
    return PsoBaPicker(config).draw(rng)


# ---------------------------------------------------------------------------------------------
# Plain-numpy reference, built from the per-equation functions
# ---------------------------------------------------------------------------------------------


def _ba_run_reference(
    position: FloatArray,
    goal: FloatArray,
    step: float,
    ref_distance: float,
    config: PsoBaConfig,
    alpha: float,
    gamma: float,
    bat_init: FloatArray,
    beta: FloatArray,
    pulse: FloatArray,
    eps: FloatArray,
    loud: FloatArray,
    goal_in_disc: bool,
    step_completion: bool,
) -> tuple[FloatArray, float]:
    """One BA run (11)–(16) with parameters (alpha, gamma): its best point and fitness (6)."""

    def fit(points: FloatArray) -> FloatArray:
        return fitness(points, position, goal, ref_distance, w1=config.w1, w2=config.w2,
                       e=config.e, distance_floor=config.distance_floor)

    # uniform in the disc: radius ∝ sqrt(u) gives a uniform area density
    radius = step * np.sqrt(bat_init[:, 0])
    angle = (2.0 * math.pi) * bat_init[:, 1]
    x = np.stack([position[0] + radius * np.cos(angle), position[1] + radius * np.sin(angle)],
                 axis=-1)
    if goal_in_disc:
        x[0] = goal  # so the robot can arrive exactly
    fx = fit(x)
    v = np.zeros_like(x)
    loudness = np.full(x.shape[0], config.loudness)
    rate = np.full(x.shape[0], config.pulse_rate)  # r_i(0) of (16)
    k = int(np.argmax(fx))
    best, best_fit = x[k].copy(), float(fx[k])
    for t in range(beta.shape[0]):
        freq = ba_frequency(beta[t], config.f_min, config.f_max)
        v = ba_velocity(v, x, best, freq)
        moved = project_to_disc(ba_position(x, v), position, step)
        walked = project_to_disc(
            ba_random_walk(best, eps[t], float(np.mean(loudness)), config.ba_sigma, step),
            position, step)
        cand = np.where((pulse[t] > rate)[:, None], walked, moved)
        fc = fit(cand)
        accept = (loud[t] < loudness) & (fc > fx)
        x = np.where(accept[:, None], cand, x)
        fx = np.where(accept, fc, fx)
        loudness = np.where(accept, ba_loudness(loudness, alpha), loudness)
        rate = np.where(accept, ba_pulse_rate(config.pulse_rate, gamma, t + 1), rate)
        k = int(np.argmax(fc))
        if fc[k] > best_fit:
            best, best_fit = cand[k].copy(), float(fc[k])
    if step_completion and not goal_in_disc:
        full = complete_step(best, position, step)
        full_fit = float(fit(full))
        if full_fit >= best_fit:  # ties too: prefer the full step
            best, best_fit = full, full_fit
    return best, best_fit


def _reference_pick(p: FloatArray, g: FloatArray, step: float, ref_distance: float, config: PsoBaConfig,
                    draws: PsoBaDraws, step_completion: bool) -> tuple[FloatArray, float]:
    """Algorithm 1 in plain numpy from the per-equation functions, consuming ``draws``.

    Slow (Python loops over PSO iterations, particles and BA iterations); it exists to pin the
    numba kernel down (:func:`pso_ba_pick_from_draws` with ``reference``).
    """
    goal_in_disc = _goal_in_disc(p, g, step)
    lo = np.array([config.alpha_min, config.gamma_min])
    hi = np.array([config.alpha_max, config.gamma_max])
    v_max = 0.5 * (hi - lo)
    n_p, i_p = config.pso_particles, config.pso_iterations

    x = lo + (hi - lo) * draws.pso_init  # step 2: random (alpha, gamma) in the box
    v = np.zeros_like(x)
    pbest = x.copy()
    pbest_fit = np.full(n_p, -np.inf)
    gbest = x[0].copy()
    out, out_fit = p.copy(), -math.inf
    for it in range(i_p):
        if it > 0:  # step 9: (9)-(10) between PSO iterations
            v = pso_velocity(v, x, pbest, gbest, draws.pso_r1[it - 1], draws.pso_r2[it - 1],
                             config.pso_c1, config.pso_c2, config.pso_inertia, v_max)
            x = pso_position(x, v, lo, hi)
        for j in range(n_p):  # steps 3-6: a BA run per particle, its best bat is its fitness
            point, value = _ba_run_reference(
                p, g, step, ref_distance, config, float(x[j, 0]), float(x[j, 1]),
                draws.bat_init[it, j], draws.beta[it, j], draws.pulse[it, j],
                draws.eps[it, j], draws.loud[it, j], goal_in_disc, step_completion)
            if value > out_fit:
                out, out_fit = point, value
            if value > pbest_fit[j]:
                pbest[j] = x[j]
                pbest_fit[j] = value
        gbest = pbest[int(np.argmax(pbest_fit))].copy()  # step 7
    return np.array(out, dtype=np.float64), float(out_fit)


# ---------------------------------------------------------------------------------------------
# numba kernel: same operations, same order, scalar loops
# ---------------------------------------------------------------------------------------------
# numba freezes the module globals it reads (F2_ZERO_MOVE, F2_PER_RADIAN) into the cached
# machine code; the cache is keyed on this file only, so touch it if those constants change.

@njit(cache=True)
def _fitness_scalar(cx: float, cy: float, px: float, py: float, gx: float, gy: float,
                    ref: float, w1: float, w2: float, e: float, floor: float) -> float:
    """(1)–(6) for one candidate; mirrors :func:`planner_core.paper.fitness.fitness`."""
    dx = cx - gx
    dy = cy - gy
    q = math.sqrt(dx * dx + dy * dy) / ref
    if q > 1.0:
        q = 1.0
    f1 = floor + (1.0 - floor) * q
    mx = cx - px
    my = cy - py
    ux = gx - px
    uy = gy - py
    if cx == gx and cy == gy:
        f2 = 0.0
    elif mx == 0.0 and my == 0.0:
        f2 = 0.0 if (ux == 0.0 and uy == 0.0) else F2_ZERO_MOVE
    else:
        cross = mx * uy - my * ux
        dot = mx * ux + my * uy
        f2 = math.atan2(abs(cross), dot) * F2_PER_RADIAN
    return 1.0 / ((w1 * f1 + w2 * f2) + e)


@njit(cache=True, inline="always")
def _keep_better(best: np.ndarray, best_fit: np.ndarray, i: int, x: float, y: float, f: float) -> None:
    """Swarm member i's personal best becomes (x, y) with fitness f when that is strictly fitter."""
    if f > best_fit[i]:
        best[i, 0] = x
        best[i, 1] = y
        best_fit[i] = f


@njit(cache=True, inline="always")
def _first_argmax(values: np.ndarray) -> int:
    """The index of the largest value, the first of equal ones (the swarm's global best)."""
    g = 0
    for j in range(values.shape[0]):
        if values[j] > values[g]:
            g = j
    return g


#: what Algorithm 1's kernel maximises: the paper's fitness (1)–(6), or the route-following
#: fitness of :mod:`planner_core.paper.route_fitness` (``predictive-pso-ba``)
FITNESS_PAPER = 0
FITNESS_ROUTE = 1
FITNESS_PARAMS = len(ROUTE_PARAMS)  # the kernel's parameter slots (the paper's fitness uses the first 7)


@njit(cache=True, inline="always")  # inlined into each kernel: no call per evaluation
def _fitness_of(kind: int, cx: float, cy: float, px: float, py: float, step: float, f: tuple[float, ...],
                field: np.ndarray) -> float:
    """The kernel's fitness: ``f`` is (gx, gy, ref, w1, w2, e, floor, ...) for the paper's,
    :data:`planner_core.paper.route_fitness.PARAMS` for the route's (which also reads ``field``).
    A tuple of scalars, not an array: the kernel unpacks its parameters once, so they stay in
    registers through its loops."""
    if kind == FITNESS_PAPER:
        return _fitness_scalar(cx, cy, px, py, f[0], f[1], f[2], f[3], f[4], f[5], f[6])
    return route_fitness(cx, cy, px, py, step, f, field)


@njit(cache=True)
def _complete_step(kind: int, bx: float, by: float, bf: float, px: float, py: float, step: float,
                   f: tuple[float, ...], field: np.ndarray) -> tuple[float, float, float]:
    """Step completion: the best point stretched to the full step along its own heading, kept
    when its fitness is not worse (ties too: prefer the full step)."""
    dx = bx - px
    dy = by - py
    n = math.sqrt(dx * dx + dy * dy)
    if n > 0.0:
        scale = step / n
        cx = px + dx * scale
        cy = py + dy * scale
        fc = _fitness_of(kind, cx, cy, px, py, step, f, field)
        if fc >= bf:
            return cx, cy, fc
    return bx, by, bf


@njit(cache=True)
def _stretch_to_step(bx: float, by: float, bf: float, px: float, py: float, gx: float, gy: float,
                     step: float, ref: float, w1: float, w2: float, e: float,
                     floor: float) -> tuple[float, float, float]:
    """Step completion by the paper's fitness (6) (:func:`_complete_step`)."""
    f = (gx, gy, ref, w1, w2, e, floor, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return _complete_step(FITNESS_PAPER, bx, by, bf, px, py, step, f, np.zeros((1, 1)))


@njit(cache=True, inline="always")  # inlined into each kernel: no call per evaluation
def _fitness_many(kind: int, n: int, cx: np.ndarray, cy: np.ndarray, px: float, py: float, step: float,
                  f: tuple[float, ...], field: np.ndarray, out: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> None:
    """``out[i]`` = :func:`_fitness_of` of candidate (cx[i], cy[i]) for i < n, with the same
    operations on each. The paper's fitness runs in three loops (the distance term and the two
    products, then every atan2, then the combination), so the libm calls follow one another
    instead of each waiting on its own candidate's square root and divisions; ``t1``, ``t2``
    hold the intermediate terms."""
    if kind == FITNESS_PAPER:
        gx, gy, ref, w1, w2, e, floor = f[0], f[1], f[2], f[3], f[4], f[5], f[6]
        ux = gx - px
        uy = gy - py
        for i in range(n):
            dx = cx[i] - gx
            dy = cy[i] - gy
            q = math.sqrt(dx * dx + dy * dy) / ref
            if q > 1.0:
                q = 1.0
            out[i] = floor + (1.0 - floor) * q  # f1, until the last loop
            mx = cx[i] - px
            my = cy[i] - py
            t1[i] = abs(mx * uy - my * ux)
            t2[i] = mx * ux + my * uy
        for i in range(n):
            t1[i] = math.atan2(t1[i], t2[i])
        still = 0.0 if (ux == 0.0 and uy == 0.0) else F2_ZERO_MOVE
        for i in range(n):
            if cx[i] == gx and cy[i] == gy:
                f2 = 0.0
            elif cx[i] - px == 0.0 and cy[i] - py == 0.0:
                f2 = still
            else:
                f2 = t1[i] * F2_PER_RADIAN
            out[i] = 1.0 / ((w1 * out[i] + w2 * f2) + e)
    else:
        for i in range(n):
            out[i] = route_fitness(cx[i], cy[i], px, py, step, f, field)


@njit(cache=True, inline="always")  # inlined into each kernel: no call per evaluation
def _algorithm1(
    kind: int, fa: np.ndarray, field: np.ndarray,
    px: float, py: float, step: float, sx0: float, sy0: float, seeded: bool, completion: bool,
    c1: float, c2: float, inertia: float,
    a_lo: float, a_hi: float, g_lo: float, g_hi: float,
    f_min: float, f_max: float, loudness0: float, r0: float, sigma: float,
    pso_init: np.ndarray, pso_r1: np.ndarray, pso_r2: np.ndarray, bat_init: np.ndarray,
    beta: np.ndarray, pulse: np.ndarray, eps: np.ndarray, loud: np.ndarray,
) -> tuple[float, float, float]:
    """Algorithm 1 over the step disc round (px, py) by the fitness ``kind``. ``seeded``: bat 0
    of every BA run starts at (sx0, sy0) (the goal within the step; the route's straight step).
    ``completion``: the step completion of :func:`pso_ba_pick` at the end of every BA run."""
    fp = (fa[0], fa[1], fa[2], fa[3], fa[4], fa[5], fa[6], fa[7], fa[8], fa[9], fa[10], fa[11], fa[12], fa[13])
    n_p = pso_init.shape[0]
    i_p = bat_init.shape[0]
    n_b = bat_init.shape[2]
    i_b = beta.shape[2]
    lo = (a_lo, g_lo)
    hi = (a_hi, g_hi)
    v_max = (0.5 * (a_hi - a_lo), 0.5 * (g_hi - g_lo))

    xs = np.empty((n_p, 2))
    vs = np.zeros((n_p, 2))
    pbest = np.empty((n_p, 2))
    pbest_fit = np.full(n_p, -np.inf)
    for j in range(n_p):
        for d in range(2):
            xs[j, d] = lo[d] + (hi[d] - lo[d]) * pso_init[j, d]
            pbest[j, d] = xs[j, d]
    gb0 = xs[0, 0]
    gb1 = xs[0, 1]
    out_x, out_y, out_fit = px, py, -np.inf

    # BA scratch, reused by every run: the bats, their velocities, fitness, loudness and
    # pulse rate, one iteration's candidates and their fitness, and the fitness's temporaries
    scratch = np.empty((12, n_b))
    bx, by, bvx, bvy, bfit, bA, br = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5], scratch[6]
    cx, cy, fc, t1, t2 = scratch[7], scratch[8], scratch[9], scratch[10], scratch[11]
    two_pi = 2.0 * math.pi

    for it in range(i_p):
        if it > 0:  # (9)-(10)
            for j in range(n_p):
                for d in range(2):
                    gbd = gb0 if d == 0 else gb1
                    nv = (inertia * vs[j, d] + c1 * pso_r1[it - 1, j, d] * (pbest[j, d] - xs[j, d])
                          + c2 * pso_r2[it - 1, j, d] * (gbd - xs[j, d]))
                    if nv > v_max[d]:
                        nv = v_max[d]
                    elif nv < -v_max[d]:
                        nv = -v_max[d]
                    vs[j, d] = nv
                    nx = xs[j, d] + nv
                    if nx < lo[d]:
                        nx = lo[d]
                    elif nx > hi[d]:
                        nx = hi[d]
                    xs[j, d] = nx
        for j in range(n_p):
            alpha = xs[j, 0]
            gamma = xs[j, 1]
            # --- one BA run (11)-(16) ---
            b_init = bat_init[it, j]
            for i in range(n_b):
                rad = step * math.sqrt(b_init[i, 0])
                ang = two_pi * b_init[i, 1]
                bx[i] = px + rad * math.cos(ang)
                by[i] = py + rad * math.sin(ang)
                bvx[i] = 0.0
                bvy[i] = 0.0
                bA[i] = loudness0
                br[i] = r0
            if seeded:
                bx[0] = sx0
                by[0] = sy0
            _fitness_many(kind, n_b, bx, by, px, py, step, fp, field, bfit, t1, t2)
            k = 0
            for i in range(n_b):
                if bfit[i] > bfit[k]:
                    k = i
            sx, sy, s_fit = bx[k], by[k], bfit[k]
            for t in range(i_b):
                a_sum = 0.0
                for i in range(n_b):
                    a_sum += bA[i]
                walk = sigma * step * (a_sum / n_b)
                rate_t = r0 * (1.0 - math.exp(-gamma * (t + 1)))
                # synchronous: every bat uses the best of the start of this iteration, so the
                # candidates are made, evaluated and judged in three passes over the bats
                b_t = beta[it, j, t]
                p_t = pulse[it, j, t]
                e_t = eps[it, j, t]
                for i in range(n_b):
                    f = f_min + (f_max - f_min) * b_t[i]
                    vx = bvx[i] + (bx[i] - sx) * f
                    vy = bvy[i] + (by[i] - sy) * f
                    bvx[i] = vx
                    bvy[i] = vy
                    if p_t[i] > br[i]:
                        x = sx + walk * e_t[i, 0]
                        y = sy + walk * e_t[i, 1]
                    else:
                        x = bx[i] + vx
                        y = by[i] + vy
                    dx = x - px
                    dy = y - py
                    n = math.sqrt(dx * dx + dy * dy)
                    if n > step:
                        scale = step / n
                        x = px + dx * scale
                        y = py + dy * scale
                    cx[i] = x
                    cy[i] = y
                _fitness_many(kind, n_b, cx, cy, px, py, step, fp, field, fc, t1, t2)
                l_t = loud[it, j, t]
                kx, ky, k_fit = sx, sy, -np.inf
                for i in range(n_b):
                    if l_t[i] < bA[i] and fc[i] > bfit[i]:
                        bx[i] = cx[i]
                        by[i] = cy[i]
                        bfit[i] = fc[i]
                        bA[i] = alpha * bA[i]
                        br[i] = rate_t
                    if fc[i] > k_fit:
                        kx, ky, k_fit = cx[i], cy[i], fc[i]
                if k_fit > s_fit:
                    sx, sy, s_fit = kx, ky, k_fit
            if completion:
                sx, sy, s_fit = _complete_step(kind, sx, sy, s_fit, px, py, step, fp, field)
            # --- end of the BA run: its best bat is the particle's fitness ---
            if s_fit > out_fit:
                out_x, out_y, out_fit = sx, sy, s_fit
            _keep_better(pbest, pbest_fit, j, xs[j, 0], xs[j, 1], s_fit)
        g = _first_argmax(pbest_fit)
        gb0 = pbest[g, 0]
        gb1 = pbest[g, 1]
    return out_x, out_y, out_fit


# One compiled kernel per fitness, both from the one body above: inlined with ``kind`` a
# constant (a closure cell, part of numba's cache key), each evaluates its own fitness with no
# branch (a shared kernel branching per evaluation cost the paper's pick ~10 %).
def _kernel_for(kind: int) -> Any:
    @njit(cache=True)
    def kernel(fa: np.ndarray, field: np.ndarray, px: float, py: float, step: float, sx0: float, sy0: float,
               seeded: bool, completion: bool, c1: float, c2: float, inertia: float, a_lo: float, a_hi: float,
               g_lo: float, g_hi: float, f_min: float, f_max: float, loudness0: float, r0: float, sigma: float,
               pso_init: np.ndarray, pso_r1: np.ndarray, pso_r2: np.ndarray, bat_init: np.ndarray,
               beta: np.ndarray, pulse: np.ndarray, eps: np.ndarray, loud: np.ndarray) -> tuple[float, float, float]:
        return _algorithm1(kind, fa, field, px, py, step, sx0, sy0, seeded, completion, c1, c2, inertia,
                           a_lo, a_hi, g_lo, g_hi, f_min, f_max, loudness0, r0, sigma, pso_init, pso_r1, pso_r2,
                           bat_init, beta, pulse, eps, loud)

    return kernel


_KERNELS = {FITNESS_PAPER: _kernel_for(FITNESS_PAPER), FITNESS_ROUTE: _kernel_for(FITNESS_ROUTE)}


# ---------------------------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------------------------


def _check_inputs(position: ArrayLike, goal: ArrayLike, step: float,
                  ref_distance: float) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(position, dtype=np.float64).reshape(-1)
    g = np.asarray(goal, dtype=np.float64).reshape(-1)
    if p.shape != (2,) or g.shape != (2,):
        raise ValueError("position and goal must be points (x, y)")
    if not (math.isfinite(p[0]) and math.isfinite(p[1]) and math.isfinite(g[0]) and math.isfinite(g[1])):
        raise ValueError("position and goal must be finite")
    if not (step > 0.0 and math.isfinite(step)):
        raise ValueError(f"step must be positive and finite, got {step!r}")
    if not (ref_distance > 0.0 and math.isfinite(ref_distance)):
        raise ValueError(f"ref_distance must be positive and finite, got {ref_distance!r}")
    return p, g


def _goal_in_disc(p: FloatArray, g: FloatArray, step: float) -> bool:
    dx = g[0] - p[0]
    dy = g[1] - p[1]
    return bool(math.sqrt(dx * dx + dy * dy) <= step)


class PsoBaPicker:
    """Algorithm 1's pick with one configuration, for a caller that picks again and again (a
    planner): the draws of every pick go into one buffer with the layout's views made once,
    and the kernel's constant arguments are built once. One picker per robot and thread: each
    draw overwrites the last one's numbers."""

    def __init__(self, config: PsoBaConfig) -> None:
        """A picker with the constants ``config``."""
        self.config = config
        self._layout = _layout(config)
        c = config
        self._fa = np.array((0.0, 0.0, 1.0, c.w1, c.w2, c.e, c.distance_floor, *_NO_ROUTE), dtype=np.float64)
        self._buf: FloatArray | None = None
        self._eps: FloatArray = np.zeros(0)
        self._draws: PsoBaDraws | None = None

    def draw(self, rng: np.random.Generator) -> PsoBaDraws:
        """Every random number of one pick from ``rng`` (one draw of the layout's size: the same
        numbers as ``rng.random(size)``), valid until this picker's next draw."""
        if self._draws is None:
            layout = self._layout
            buf = self._buf = np.empty(layout.size)
            self._eps = buf[layout.eps[0] : layout.eps[1]]
            self._draws = PsoBaDraws(*(buf[a:b].reshape(shape) for _, a, b, shape in layout.parts))
        rng.random(out=self._buf)
        # in place: the same two roundings as 2.0 * eps - 1.0, without two temporaries
        np.multiply(self._eps, 2.0, out=self._eps)
        np.subtract(self._eps, 1.0, out=self._eps)
        return self._draws

    def pick(self, position: ArrayLike, goal: ArrayLike, step: float, ref_distance: float,
             rng: np.random.Generator, *, step_completion: bool = True) -> tuple[FloatArray, float]:
        """:func:`pso_ba_pick` with this picker's configuration."""
        return self.pick_from(position, goal, step, ref_distance, self.draw(rng), step_completion=step_completion)

    def pick_from(self, position: ArrayLike, goal: ArrayLike, step: float, ref_distance: float,
                  draws: PsoBaDraws, *, step_completion: bool = True) -> tuple[FloatArray, float]:
        """:func:`pso_ba_pick_from_draws` with this picker's configuration (the numba kernel)."""
        p, g = _check_inputs(position, goal, step, ref_distance)
        inside = _goal_in_disc(p, g, step)
        fa = self._fa  # the kernel copies its parameters in, so the array is reused
        fa[0], fa[1], fa[2] = g[0], g[1], ref_distance
        s = g if inside else p
        x, y, fit = _KERNELS[FITNESS_PAPER](
            fa, _NO_FIELD, float(p[0]), float(p[1]), float(step), float(s[0]), float(s[1]), inside,
            bool(step_completion) and not inside, *self._layout.scalars, *draws)
        return np.array([x, y]), float(fit)


def pso_ba_pick_from_draws(
    position: ArrayLike,
    goal: ArrayLike,
    step: float,
    ref_distance: float,
    config: PsoBaConfig,
    draws: PsoBaDraws,
    *,
    step_completion: bool = True,
    reference: bool = False,
) -> tuple[FloatArray, float]:
    """Algorithm 1 consuming pre-drawn random numbers ``draws``: by the numba kernel, or with
    ``reference`` by the plain-numpy reference (same operations, same order)."""
    if reference:
        p, g = _check_inputs(position, goal, step, ref_distance)
        return _reference_pick(p, g, step, ref_distance, config, draws, bool(step_completion))
    return PsoBaPicker(config).pick_from(position, goal, step, ref_distance, draws, step_completion=step_completion)


#: :func:`pso_ba_pick_from_draws` by the plain-numpy reference
pso_ba_pick_reference = functools.partial(pso_ba_pick_from_draws, reference=True)

_NO_FIELD = np.zeros((1, 1))
_NO_ROUTE = (0.0,) * (FITNESS_PARAMS - 7)  # the route's parameter slots, unused by the paper's fitness


def run_kernel(kind: int, fa: NDArray[np.float64], field: NDArray[np.float64], position: FloatArray,
               step: float, seed: FloatArray | None, completion: bool, config: PsoBaConfig,
               draws: PsoBaDraws) -> tuple[FloatArray, float]:
    """Algorithm 1 by the numba kernel over the fitness ``kind`` (:data:`FITNESS_PAPER`,
    :data:`FITNESS_ROUTE`) with its ``FITNESS_PARAMS`` parameters ``fa`` (and lattice
    ``field``); ``seed``: the point bat 0 of every BA run starts at."""
    if len(fa) != FITNESS_PARAMS:
        raise ValueError(f"fa: {FITNESS_PARAMS} parameters expected, got {len(fa)}")
    sx, sy = (float(position[0]), float(position[1])) if seed is None else (float(seed[0]), float(seed[1]))
    x, y, fit = _KERNELS[int(kind)](
        np.ascontiguousarray(fa, dtype=np.float64), np.ascontiguousarray(field, dtype=np.float64),
        float(position[0]), float(position[1]), float(step), sx, sy, seed is not None, bool(completion),
        *_layout(config).scalars,
        draws.pso_init, draws.pso_r1, draws.pso_r2, draws.bat_init,
        draws.beta, draws.pulse, draws.eps, draws.loud,
    )
    return np.array([x, y]), float(fit)


def pso_ba_pick(
    position: ArrayLike,
    goal: ArrayLike,
    step: float,
    ref_distance: float,
    config: PsoBaConfig,
    rng: np.random.Generator,
    *,
    step_completion: bool = True,
) -> tuple[FloatArray, float]:
    """Best waypoint (shape (2,)) within the disc of radius `step` around `position`.

    Returns ``(waypoint, fitness)``, the fitness (6) of the waypoint.

    Algorithm 1: PSO (9)–(10) over BA's (alpha, gamma) in the configured box; each particle's
    fitness is the best bat of a BA run (11)–(16) with its parameters; the result is the best
    point found over all BA runs. ``ref_distance`` is ST of §2.1.2 (normally the start→goal
    distance; beyond it the distance term saturates). If the goal lies within ``step`` it is
    one of the initial bats, so it is returned exactly (it is the unique optimum there).

    ``step_completion`` (default on; not in the paper): at the end of each BA run, its best
    point is also tried extended along its own heading to the full ``step``
    (:func:`complete_step`) and kept if its fitness (6) is not worse. With ST much longer than
    the step, (1) changes by only ``w1 (1 − floor) step / ST`` over a whole step while (3)
    changes by ``w2 / 90`` per degree, so the fitness is a narrow ridge along the line to the
    goal on which BA's isotropic moves resolve the heading well but the length poorly (picks
    5–20 % short at the default budget, see docs/optimiser_budget.md). The completion is
    fitness-monotone: it never lowers the fitness of a run, and it is skipped when the goal
    is within one step. ``step_completion=False`` is the literal Algorithm 1.

    All randomness comes from ``rng`` (one draw of a fixed size per call), so equal generator
    states give identical picks. The first call compiles the kernel unless :func:`warm_up`
    was called (or the on-disk numba cache is warm).
    """
    return PsoBaPicker(config).pick(position, goal, step, ref_distance, rng, step_completion=step_completion)


def warm_up() -> None:
    """Compile (or load from the cache) the numba kernel with a tiny call."""
    config = PsoBaConfig(pso_particles=1, pso_iterations=2, ba_bats=2, ba_iterations=1)
    pso_ba_pick((0.0, 0.0), (1.0, 0.0), 1.0, 1.0, config, np.random.default_rng(0))
