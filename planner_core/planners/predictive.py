"""``planner.algorithm = "predictive"`` / ``"predictive-pso-ba"``: predict the target, route to
the meeting point, take the route's straight step (``"predictive"``, except near moving
obstacles) or pick the local waypoint with the paper's PSO–BA over a fitness with conflicting
objectives (``"predictive-pso-ba"``, and ``"predictive"`` near moving obstacles).

Which is the default was measured, side by side on every suite (README, "Does the optimiser
matter?"): on every move the PSO–BA pick keeps more clearance but catches no sooner and costs
more CPU per iteration, so ``"predictive"`` takes the straight step and uses the optimiser
only where the objectives conflict, near moving obstacles (item 4); the optimiser on every
move is the variant.

Every iteration, from the chaser's :class:`~planner_core.world.view.View` only:

1. **Prediction** (:mod:`planner_core.planners.prediction`): the target's track from its observed
   positions (turn rate, how fast it fades, and velocity over a short window), rolled out
   along the known obstacles (in a corridor it follows the corridor). Before the target's
   first move can be seen (the chaser's first move), the chaser heads where a prior over the
   target's unknown goal points (:func:`~planner_core.planners.prediction.first_aim`).
   Under ``"map"`` that first step goes round the known obstacles: it takes the weighted mean
   of the directions in which the routes to the prior's meeting points leave the chaser, each
   meeting point cut short where the target's straight drive to it meets an obstacle (in a
   maze, the straight-line mean can point into a wall, and the way round it can set off the
   other way). Measured on the random suite, ``map``, 60 chases × 6 seeds, against the
   straight-line prior: 23 chases sooner, 6 later (14 iterations fewer; the median ≤ 1.01 on
   5 seeds instead of 3); ``patrol`` 1 sooner, 0 later; ``track`` 1 sooner, 2 later;
   ``movingai`` the same captures but one (an iteration later); ``barn`` and ``paper``
   unchanged. It asks a route per heading, so only on graphs with a vertex table (elsewhere
   the straight-line prior).
   Under ``"map"`` (``resume_heading``), a target sliding along an obstacle is predicted to
   take again, past its end, the heading of its last straight run in the open
   (:func:`~planner_core.planners.prediction.free_heading`): a target driving to a goal goes
   straight for it where nothing is in the way. Measured on the random suite, ``map``, 60
   chases × 6 seeds, against the prediction without it: 14 chases sooner, 10 later (407
   iterations fewer; seed 5's maze-0006 521 → 164, its bound 163); ``patrol`` 0 sooner, 5
   later; ``track`` median 1.0137 → 1.0145. Under ``"sensors"`` it made more chases later than
   sooner (a step that looks clear may be beside an obstacle not seen yet), so it is not used
   there (docs: notes on ``predictive``).
2. **Meeting point**: the earliest predicted position T(t) with D(p, T(t)) ≤ t · step + capture radius, D the
   geodesic around the *known* static obstacles (:class:`~planner_core.geometry.geodesic.Geodesic`,
   exact on the obstacles' polygons, circles as circumscribed 16-gons). Straight-line
   distance is a lower bound of D, so candidates it rules out are never searched; a bounded
   search tells how many iterations later the next candidate can be at the earliest (the gap
   closes by at most step + target speed per iteration), so no earlier meeting is skipped.
   The last iteration's meeting time is tried first and, when it still holds and the time
   before it does not, rules out a window of earlier times by the same bound (fewer searches,
   the same answer).
   **Stop hedge** (under ``"map"``): the target drives to a goal the chaser does not know, and
   a quarter of the random suite's chases end with it standing at its goal; the meeting
   point bets that it is still driving then. Where every candidate (24 points of the
   predicted track up to the meeting point) is in sight, the chaser heads for the one that
   loses least in expectation over where the target stops (:func:`hedge`; the goal uniform
   over the room, so ahead on its track with density ∝ distance from where it was first
   seen, and no further than where its straight line from there leaves the room). Measured
   on the random suite, ``map``, 60 chases × 6 seeds, against the meeting point: 44 chases
   sooner, 21 later (37 iterations in sum); the median ≤ 1.01 on 3 seeds before and after
   (0, 3 and 4 before; 0, 1 and 3 after). Without the room limit: 35 sooner, 16 later; a flat density
   instead of the prior (without the limit): 39 sooner, 25 later. Under ``"sensors"`` it
   changed as many sooner as later (the nearer aims run into obstacles not yet seen), so it
   is not used there.
   **Hypotheses** (``hypotheses``, ``"off"`` by default): the aim over weighted hypotheses of
   the target's future (:mod:`planner_core.planners.hypotheses`: it goes on as predicted,
   turns back along its observed track, stops, or takes one of the ways on from the fork the
   prediction stops at), headed for only where one's route sets off the other way round an
   obstacle than the meeting point's. Measured under ``map`` against ``"off"`` (60 chases
   each): ``"expected"`` on ``patrol`` 1 chase sooner, 14 later (median 1.010 → 1.012, worst
   1.60 → 1.65); on the random suite's seed 1, median equal, worst 1.56 → 1.69; on seed 5,
   worst 3.20 → 1.69, median 1.012 → 1.013. ``"minimax"``: ``patrol`` 0 sooner, 3 later; seed
   1, 1 sooner (a maze, 1.42 → 1.06), 2 later, median and worst equal. Neither wins, so it
   stays off.
3. **Route**: the shortest path to the meeting point around the known static obstacles
   inflated by ``visibility_margin`` under ``"sensors"`` and by 0.6 × ``visibility_margin``
   under ``"map"`` (then by 2 × ``hard_margin``, then not at all, when the robot or the point
   is inside the inflation). The whole map known, a closer route loses less round each
   corner (measured on the random suite, ``map``, 0.3 instead of 0.5: 7 chases sooner, 1
   later; on two other seeds of it 8 and 1, 9 and 0); under ``"sensors"`` what is known of
   an obstacle ends where a range disc did, the rest of it may lie just beyond, and a closer
   route runs into it more often (the same change there: 6 sooner and 12 later, 8 and 6).
   The security objective still asks for 2 × ``visibility_margin`` of clearance. Under
   ``"sensors"`` the unknown is assumed free and the route is replanned on the growing map: a
   maze is escaped by replanning, not by following walls. The graphs are rebuilt only when the route found on them runs into an
   obstacle learnt since (a shortest path among fewer obstacles that is still free among
   the new ones is still the shortest); most pieces a robot senses are off its route.
   The straight step along the route cuts a corner that lies within the step where the chord
   is safe (a full step of chord instead of a step of arc); where that chord passes too close
   to the obstacle at the corner (the end of a wall), it is a full step past the corner as
   close to the chord as is safe, if that gets further along the route than the step of arc
   (measured: random ``map``, maze-0004 77 instead of 78; ``sensors``, three chases one
   iteration sooner; none later).
4. **Local waypoint**: ``"predictive-pso-ba"`` takes the best point of the step disc by the
   fitness below, chosen by the paper's Algorithm 1 (PSO (9)–(10) over BA's (α, γ), BA
   (11)–(16) over waypoints; the same draws and update order as
   :mod:`planner_core.paper.optimiser`, with this fitness in the kernel). Bat 0 of every BA run
   starts on the route's straight step, so the pick is never worse than it by the fitness.
   ``"predictive"`` does the same only where the objectives conflict, a moving obstacle
   coming within a step plus the wanted clearance over the fitness's horizon
   (:meth:`PredictivePlanner.near_moving`); elsewhere it takes the route's straight step (the
   best length, and clear of everything static by the route's inflation), the fitness only
   ranking the fallback moves. Measured on the random suite (60 chases; it changes only
   chases with moving obstacles near the chaser): ``sensors`` busy-0003 66 → 65, ``map``
   busy-0003 and open-0012 one iteration sooner, none later; on two other seeds of the suite
   one chase of 240 runs later (busy-0011, ``sensors``, 89 → 91), none sooner.
5. **Safety**: the pick is emitted only if it passes :func:`~planner_core.paper.repair.valid_moves`
   and keeps ``ds`` from the moving obstacles for 3 iterations
   (:func:`~planner_core.paper.avoidance.comfortable`); else the best such move of a fixed fan
   (24 headings × 1, ½, ¼ step, and waiting), by the same fitness; else
   :func:`~planner_core.paper.avoidance.escape` (mode ``"oda"``); ``None`` (boxed in) only when
   every move, waiting included, would collide.

Fitness of a waypoint q (maximised; the form 1 / (cost + e) of the paper's (6)):

* **length** (weight ``W_LENGTH``): how much less the route shortens than a full step along it,
  ``(|q − v| + L(v → meeting point) − (L(p → meeting point) − step)) / step`` ≥ 0, v the route
  vertex after the straight step (0 for the straight step itself);
* **security** (``W_SECURITY``): ``(1 − c(q) / c_want)²`` for c < c_want = 2 ×
  ``visibility_margin``, c the clearance at q from the known static obstacles and the room's
  walls now and from the moving obstacles at iterations k + 1 … k + ``DYNAMIC_HORIZON`` (their
  estimated positions; a prediction j iterations ahead counts ``(j − 1) · step / 2`` less,
  since the robot will have moved by then). c is sampled on a 13 × 13 lattice over the step
  disc's square (one vectorised query per horizon iteration) and interpolated bilinearly
  (clearance is 1-Lipschitz, so the error is below one lattice cell, step / 6; the emitted move
  is checked exactly anyway);
* **smoothness** (``W_TURN``): the turn from the previous move's heading, / 180°.

The route's straight step scores (0, security of its end, its turn): the optimiser moves
away from it only where clearance or smoothness buy more than the length they cost.

``planner.aim``: the planner always does its own interception (the meeting point above); both
values of ``aim`` are accepted and give the same chase (the spec's default ``"target"`` included),
since heading for the observed position is strictly a worse use of the same observations.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from pydantic import Field

from planner_core.documents.fields import PositiveLength
from planner_core.geometry.geodesic import Geodesic, path_length
from planner_core.paper.avoidance import comfortable, escape
from planner_core.paper.method import ODA
from planner_core.paper.optimiser import FITNESS_ROUTE, PsoBaConfig, draw_pso_ba, run_kernel
from planner_core.paper.repair import valid_moves
from planner_core.paper.route_fitness import route_fitness_many
from planner_core.planners import hypotheses, prediction
from planner_core.planners.moves import KnownPolygons, advance, leave_disc
from planner_core.planners.params import OdaParams, OptimiserParams, oda_config, optimiser_config
from planner_core.world.view import View

__all__ = ["PredictiveParams", "PredictivePlanner", "PredictivePsoBa", "field_pick", "hedge", "hedge_candidates", "meeting_point",
           "stop_mass", "warm_up"]

W_LENGTH = 1.0  # length objective: one step of lost progress costs 1
W_SECURITY = 0.5  # security objective: standing on an obstacle costs half a lost step
W_TURN = 0.1  # smoothness: reversing costs a tenth of a lost step
#: under ``"map"`` the route is planned round the obstacles inflated by this share of
#: ``visibility_margin`` (module doc, item 3)
MAP_ROUTE_SHARE = 0.6
#: points sampled along the target's straight drive to a prior meeting point, to cut it
#: short at the first obstacle (:meth:`PredictivePlanner._first_aim_around`)
FIRST_RAY_SAMPLES = 33
DYNAMIC_HORIZON = 5  # iterations of the moving obstacles' predicted positions the fitness sees
LATTICE = 13  # clearance samples per side of the step disc's square
PREDICTION_MARGIN = 0.5  # distance (× its speed) the predicted target keeps from known obstacles
#: the stop hedge (:func:`hedge`, used under ``"map"``): candidate aims along the predicted
#: track up to the meeting point
HEDGE_CANDIDATES = 24
_MAX_GEODESICS = 24  # geodesic searches per meeting-point search before settling
_BOUNDED_SKIP = 8  # iterations of slack a bounded search allows past the one it tests
_FAN = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)


# ============================================================================ meeting point


def meeting_point(distance: Any, p: np.ndarray, pts: np.ndarray, step: float, speed: float,
                  radius: float = 0.0, hint: int | None = None,
                  upper: Any = None) -> tuple[int, np.ndarray]:
    """(t, T(t)): the earliest predicted position ``pts[t]`` with distance(p, pts[t]) ≤ t·step + radius.

    ``distance(p, q, bound)`` is a distance at least the straight line (``inf`` past ``bound``).
    When no predicted position qualifies within ``_MAX_GEODESICS`` searches, the last predicted
    position (the target outruns the chaser on this prediction: follow its track).

    ``hint`` (the last iteration's meeting time, as an index of ``pts``) only saves searches:
    the answer is the same. If ``hint`` qualifies and ``hint − 1`` falls short by a gap g,
    no index within g / (step + speed) before it can qualify either (the gap changes by at
    most step + speed per index), so only the indices before that window are searched.
    ``upper(i)``, an upper bound of distance(p, pts[i]) (``inf`` if none), settles whether
    ``hint`` qualifies without a search when it is within reach.
    """
    t = np.arange(len(pts), dtype=float)
    reach = t * step + radius
    euclid = np.hypot(*(pts - p).T)
    ok = np.nonzero(euclid <= reach + 1e-12)[0]
    if not ok.size:
        return len(pts) - 1, pts[-1].copy()
    i = int(ok[0])
    rate = step + max(speed, 0.0)
    skip = _BOUNDED_SKIP * rate
    stop = len(pts)  # indices from here on are known not to be earlier than the answer
    answer: int | None = None
    if hint is not None and i < hint < len(pts):
        before = hint - 1
        if euclid[hint] <= reach[hint] + 1e-12 and (
                (upper is not None and upper(hint) - reach[hint] <= 1e-9)
                or distance(p, pts[hint], reach[hint] + 1e-9) - reach[hint] <= 1e-9):
            gap = euclid[before] - reach[before]
            if gap <= 1e-12:
                gap = distance(p, pts[before], reach[before] + skip) - reach[before]
            if gap > 1e-9:
                answer = hint
                stop = before - (int(gap / rate) if math.isfinite(gap) else _BOUNDED_SKIP) + 1
    for _ in range(_MAX_GEODESICS):
        if i >= min(stop, len(pts)):
            break
        # straight-line lower bound first: free
        if euclid[i] > reach[i] + 1e-12:
            i += max(1, math.ceil((euclid[i] - reach[i]) / rate))
            continue
        d = distance(p, pts[i], reach[i] + skip)
        gap = d - reach[i]
        if gap <= 1e-9:
            return i, pts[i].copy()
        # the gap shrinks by at most step + speed per iteration: no earlier meeting is skipped
        i += max(1, math.ceil(gap / rate)) if math.isfinite(gap) else _BOUNDED_SKIP
    if answer is not None and i >= stop:
        return answer, pts[answer].copy()
    return len(pts) - 1, pts[-1].copy()


def hedge_candidates(t: int, n: int = HEDGE_CANDIDATES) -> np.ndarray:
    """Indices 1 … t of the predicted track, at most ``n`` of them evenly spread, t last."""
    if t < 1:
        return np.zeros(0, dtype=int)
    # np.linspace(0, t, n + 1) rounded half to even (as np.round), in Python floats: the same
    # values in a fraction of the calls' cost (rising, so repeats are neighbours)
    share = float(t) / n
    out: list[int] = []
    for i in range(1, n + 1):
        j = round(i * share) if i < n else int(t)
        if j > 0 and (not out or j != out[-1]):
            out.append(j)
    return np.array(out, dtype=int)


def stop_mass(s: np.ndarray, candidates: np.ndarray, d0: float) -> np.ndarray:
    """The prior chance that the target's goal (where it stops) lies on each candidate's
    stretch of its predicted track.

    ``s``: arc length along the predicted track from the target's position now (``s[0] = 0``,
    one value per predicted position, the last where the goal can be at the furthest:
    :func:`hedge` clips it there); ``d0``: how far the target is from where it was first
    seen. Its goal is equally likely anywhere in the room (the prior of
    :func:`~planner_core.planners.prediction.first_aim`) and lies ahead on its track, so the chance it
    is within ds of the point at distance r from where the target started grows as r (the
    area of a thin sector there): density ∝ (d0 + s). Candidate J[i] takes the stretch
    (s[J[i − 1]], s[J[i]]] (J[−1] = 0), the first candidate at or past a stop: a target
    stopping between two candidates is still driving when the chaser passes the earlier one,
    so the later one is where the chaser must go (to the nearest track point that covers it);
    the last candidate (the meeting point) also takes the rest of the track, where the target
    is met on its way.
    """
    j = np.asarray(candidates, dtype=int)
    if not j.size:
        return np.zeros(0)
    lo = np.concatenate([[0], j[:-1]])
    w = ((d0 + s[j]) ** 2 - (d0 + s[lo]) ** 2) / 2.0
    w[-1] += ((d0 + s[-1]) ** 2 - (d0 + s[j[-1]]) ** 2) / 2.0
    return np.asarray(w, dtype=float)


def hedge(p: np.ndarray, pts: np.ndarray, t: int, d0: float, candidates: np.ndarray,
          reach: float = math.inf) -> int:
    """The index of ``pts`` to head for, hedging the meeting point ``pts[t]`` against the
    target stopping before it (its goal is ahead, where is not known).

    ``reach``: the furthest along the track (arc length from ``pts[0]``) the goal can be;
    the planner passes where the target's straight line from where it was first seen
    through where it is now leaves the room (the goal is in the room; the predicted track
    may go on along the walls). Measured on the random suite, ``map``, 60 chases × 6 seeds,
    against no such limit: 16 chases sooner, 7 later.

    Under the hypothesis that the target stops at a candidate pts[j] (j < t) the chaser must
    go there; that it goes on past the meeting time, to pts[t]. A step at angle φ off the
    direction a hypothesis wants costs step · (1 − cos φ) under it, to first order, so the
    step losing least in expectation points along the mean of the hypotheses' unit
    directions, weighted by :func:`stop_mass`; returned is the candidate whose direction is
    nearest that mean. Straight-line directions: the caller uses it only where every
    candidate is in sight of p (where the routes bend round an obstacle, a first leg says
    little about the loss past the corner; measured on the random suite, ``map``, 60 chases
    × 6 seeds: hedging over the routes' first legs made the mazes 207 iterations later in
    sum, the in-sight rule 4 sooner).
    """
    j = np.asarray(candidates, dtype=int)
    if not j.size:
        return int(t)
    s = np.minimum(np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]), reach)
    w = stop_mass(s, j, float(d0))
    d = pts[j] - p
    n = np.hypot(*d.T)
    e = np.where(n[:, None] > 1e-12, d / np.maximum(n, 1e-12)[:, None], 0.0)
    mean = (w[:, None] * e).sum(axis=0)
    if not np.hypot(*mean) > 1e-12:
        return int(t)
    return int(j[int(np.argmax(e @ mean))])


# ============================================================================ fitness and pick


class Objective:
    """The predictive fitness around one position (its lattice and route terms), for a pick."""

    def __init__(self, p: np.ndarray, step: float, straight: np.ndarray, after: np.ndarray, rest: float,
                 togo: float, heading: np.ndarray | None, field: np.ndarray | Callable[[], np.ndarray], want: float,
                 weights: tuple[float, float, float] = (W_LENGTH, W_SECURITY, W_TURN), e: float = 1e-3, *,
                 onward: np.ndarray | None = None, straight_safe: bool = False) -> None:
        self.p = np.asarray(p, dtype=float)
        self.step = float(step)
        self.straight = np.asarray(straight, dtype=float)
        self.after = np.asarray(after, dtype=float)
        self.rest = float(rest)
        self.togo = float(togo)
        self.heading = np.zeros(2) if heading is None else np.asarray(heading, dtype=float)
        # the lattice is computed when first needed: the straight-step planner needs it only
        # when the straight step is not safe
        self._field = field if callable(field) else np.ascontiguousarray(field, dtype=float)
        #: the route after the straight step (``after`` first, ``rest`` long), if known
        self.onward = onward
        self.straight_safe = straight_safe  # the straight step already passed the safety checks
        self.origin = self.p - self.step
        self.want = float(want)
        self.weights = weights
        self.e = float(e)

    @property
    def field(self) -> np.ndarray:
        """The clearance lattice (see :func:`clearance_field`)."""
        if callable(self._field):
            self._field = np.ascontiguousarray(self._field(), dtype=float)
        return self._field

    @property
    def cell(self) -> float:
        """The lattice's spacing."""
        return 2.0 * self.step / float(self.field.shape[0] - 1)

    def params(self) -> np.ndarray:
        """The fitness's parameters, in the slots of :data:`planner_core.paper.route_fitness.PARAMS`."""
        wl, ws, wt = self.weights
        return np.array([self.after[0], self.after[1], self.rest, self.togo, self.heading[0], self.heading[1],
                         self.origin[0], self.origin[1], self.cell, self.want, wl, ws, wt, self.e], dtype=float)

    def __call__(self, qs: np.ndarray) -> np.ndarray:
        """Fitness of each waypoint (n, 2)."""
        q = np.ascontiguousarray(np.asarray(qs, dtype=float).reshape(-1, 2))
        return route_fitness_many(q, float(self.p[0]), float(self.p[1]), self.step, self.params(), self.field)


def field_pick(obj: Objective, config: PsoBaConfig, rng: np.random.Generator, *,
               step_completion: bool = True) -> tuple[np.ndarray, float]:
    """Algorithm 1 over the step disc by the objective ``obj``, bat 0 of every BA run on the
    straight step (:func:`planner_core.paper.optimiser.run_kernel`, the paper's kernel with this
    fitness); (waypoint, fitness)."""
    return run_kernel(FITNESS_ROUTE, obj.params(), obj.field, obj.p, obj.step, obj.straight,
                      bool(step_completion), config, draw_pso_ba(config, rng))


def clearance_field(view: View, p: np.ndarray, step: float, k: int, cap: float,
                    n: int = LATTICE, horizon: int = DYNAMIC_HORIZON) -> np.ndarray:
    """Clearance (capped at ``cap``) on an n × n lattice over p ± step: static obstacles and
    walls now, moving obstacles at k + 1 … k + horizon (a prediction j ahead counts (j − 1) ·
    step / 2 less); indexed [x, y]."""
    g = np.linspace(-step, step, n)
    xx, yy = np.meshgrid(p[0] + g, p[1] + g, indexing="ij")
    pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
    c = np.minimum(view.room.wall_distance(pts), cap)
    if view.has_static():
        c = np.minimum(c, view.segment_clearance(pts, pts, k, cap, dynamic=False))
    if view.n_dynamic:
        for j in range(1, horizon + 1):
            slack = (j - 1) * 0.5 * step
            if slack >= cap:
                break
            c = np.minimum(c, view.dynamic_point_clearance(pts, k + j, cap - slack) + slack)
    return np.asarray(c, dtype=float).reshape(n, n)


# ============================================================================ the planner


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) this planner's kernels."""
    prediction.warm_up()
    obj = Objective(np.zeros(2), 1.0, np.array([1.0, 0.0]), np.array([2.0, 0.0]), 0.0, 2.0, None,
                    np.ones((3, 3)), 1.0)
    field_pick(obj, PsoBaConfig(pso_particles=1, pso_iterations=2, ba_bats=2, ba_iterations=1),
               np.random.default_rng(0))
    obj(np.zeros((1, 2)))


class PredictiveParams(OptimiserParams, OdaParams):
    """The predictive planners' settings: the route's inflation, the optimiser's constants (its
    PSO–BA pick near moving obstacles, and everywhere for ``"predictive-pso-ba"``), and the LS +
    ODA constants (its safety checks and escape)."""

    visibility_margin: PositiveLength = Field(
        0.5, description=('Inflation of the static obstacles the route is planned round under knowledge "sensors", '
                          '0.6 x it under "map" (at least 2 x hard_margin), and half the clearance the fitness wants. Ours.')
    )
    hypotheses: Literal["off", "expected", "minimax"] = Field(
        "off", description=('Where the chaser heads over several weighted hypotheses of the target\'s future (it goes '
                                 'on, turns back, stops): the one whose first direction loses least in expectation over '
                                 'their weights ("expected"), or at worst ("minimax"); "off": the single prediction\'s '
                                 'meeting point. Ours.')
    )
    resume_heading: bool = Field(
        True, description=('Under knowledge "map": predict that a target sliding along an obstacle takes again, past '
                           'its end, the heading it last drove straight in the open (the way to its goal, for a target '
                           'that drives to one); false, or under "sensors": it goes on along its current heading. Ours.')
    )


class PredictivePlanner:
    """Predicts the target from its observed positions, routes to the earliest reachable
    meeting point, takes the route's straight step (the PSO–BA pick near moving obstacles).

    It does its own interception whatever ``aim`` says (module doc).
    """

    aims_itself = True  # does its own interception: never wrapped by planner_core.planners.aim.Aimed

    Params = PredictiveParams
    optimiser = False  # the PSO–BA pick everywhere ("predictive-pso-ba"), not only near moving obstacles
    warm_up = staticmethod(warm_up)

    def __init__(self, params: PredictiveParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, knowledge: str = "sensors",
                 capture_radius: float = 0.0, **more: Any) -> None:
        """One robot's predictive planner (see :mod:`planner_core.planners.protocol` for the keywords)."""
        settings = params if params is not None else PredictiveParams()
        self.step = float(step)
        self.cfg = oda_config(settings, sensing_range=sensing_range, hard_margin=hard_margin)
        self.rng = rng
        self.mode = "predictive-pso-ba" if self.optimiser else "predictive"
        self.config: PsoBaConfig = optimiser_config(settings)
        self.completion = bool(settings.step_completion)
        hm = self.cfg.hard_margin
        margin = max(float(settings.visibility_margin), 2.0 * hm)
        self.want = 2.0 * margin  # the clearance the security objective asks for
        whole_map = knowledge == "map"
        #: every static obstacle known from the start: the first move's prior is reached round them
        #: (module doc, item 1)
        self.whole_map = whole_map
        if whole_map:
            # the whole obstacle is known: plan closer (module doc, item 3)
            margin = max(MAP_ROUTE_SHARE * margin, 2.0 * hm)
        self.margins = (margin, 2.0 * hm, 0.0)
        #: hedge the meeting point against the target stopping short of it (:func:`hedge`):
        #: under "map" only (module doc, item 2)
        self.hedged = whole_map
        self.hypotheses = str(settings.hypotheses)
        #: a sliding target resumes its heading in the open (:func:`prediction.free_heading`):
        #: under "map" only (module doc, item 1)
        self.resume_heading = bool(settings.resume_heading) and whole_map
        self.belief = hypotheses.Belief()
        self._prediction_margin = 0.0
        self._chosen: int | None = None  # the hypothesis headed for last (hysteresis)
        self._version = -1
        self._built_version = -1  # the view's static_version the graphs were built on
        self._graphs: dict[float, Geodesic] = {}
        self._edges = np.zeros((0, 4))
        self._heading: np.ndarray | None = None
        self._last_route: tuple[float, np.ndarray, np.ndarray, float] | None = None  # margin, p, goal, length
        self._route_margin = 0.0  # the inflation the last route was planned with
        self.builds = 0  # visibility graphs built (diagnostics)
        self._known = KnownPolygons()  # what the graphs are built on, reduced once per iteration
        self._meet_time: int | None = None  # the last meeting point's time (target observations)
        #: (the rest of the last route, from the position the last move put us at; its length)
        self._upper: tuple[np.ndarray, float] | None = None
        self.capture_radius = float(capture_radius)  # 0.0 for the target
        #: the last aim: the meeting point, or the stop hedge's pick (diagnostics, tests)
        self.meeting: np.ndarray | None = None
        self.route: np.ndarray | None = None  # the last route (diagnostics, tests)

    # ------------------------------------------------------------------ what the robot knows
    def _sync(self, view: View) -> None:
        if view.static_version != self._version:
            # Learnt obstacles (under "sensors", as it explores). The graphs are not rebuilt
            # yet: a shortest path on fewer obstacles that is still free among the new ones is
            # still the shortest, so they are rebuilt only when the route runs into what is
            # known now (:meth:`plan_route`); most new pieces are off the route.
            self._version = view.static_version
            self._edges = prediction.static_edges(view.static_geometries())

    def _forget(self, view: View) -> None:
        self._graphs = {}
        self._last_route = None
        self._built_version = view.static_version

    def _stale(self, view: View, path: np.ndarray, margin: float) -> bool:
        """Whether ``path`` (planned on graphs older than the view's knowledge) runs closer
        than its inflation to an obstacle known now."""
        if self._built_version == view.static_version or len(path) < 2:
            return False
        need = 0.81 * max(margin, 2.0 * self.cfg.hard_margin)  # the inflation, less rounding slack
        c = view.segment_clearance(path[:-1], path[1:], view.k, need, dynamic=False)
        return bool(np.any(c < need))

    def graph(self, view: View, margin: float) -> Geodesic:
        """The visibility graph around the known obstacles inflated by ``margin`` (kept until a
        route on it meets an obstacle learnt since: :meth:`plan_route`)."""
        g = self._graphs.get(margin)
        if g is None:
            if not self._graphs:
                self._built_version = view.static_version
            self.builds += 1
            r = view.room
            g = Geodesic(self._known(view), (r.xmin, r.ymin, r.xmax, r.ymax), inflate=margin)
            self._graphs[margin] = g
        return g

    def distance(self, view: View, p: np.ndarray, q: np.ndarray, bound: float = math.inf) -> float:
        """Geodesic p → q around the known static obstacles (straight when clear)."""
        if not view.has_static():
            return float(np.hypot(*(q - p)))
        return self.graph(view, 0.0).distance(p, q, bound=bound)

    def plan_route(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Shortest path p → goal around the known obstacles, inflated as much as possible.

        Planned on the graphs only (no straight-line shortcut through the live view), so the
        route changes only when the remembered map does. The search is bounded by the last
        route's length plus how far the robot and the goal have moved since: the new shortest
        path is not longer (the same answer, much less search); only when that bounded search
        finds nothing (new knowledge made it longer) is it searched again without the bound.
        """
        if not view.has_static():
            return np.stack([p, goal])
        path = self._route(view, p, goal)
        if self._stale(view, path, self._route_margin):
            self._forget(view)
            path = self._route(view, p, goal)
        return path

    def _route(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        last = self._last_route
        for m in self.margins:
            g = self.graph(view, m)
            path = None
            if last is not None and last[0] == m:
                bound = last[3] + float(np.hypot(*(p - last[1]))) + float(np.hypot(*(goal - last[2]))) + 1e-6
                path = g.shortest_path(p, goal, bound=bound)
            if path is None:
                path = g.shortest_path(p, goal)
            if path is not None:
                self._last_route = (m, p.copy(), np.asarray(goal, dtype=float).copy(), path_length(path))
                self._route_margin = m
                return path
        self._last_route = None
        self._route_margin = 0.0
        return np.stack([p, goal])  # unreachable as far as it knows: head for it

    def predicted_track(self, view: View, horizon: int) -> tuple[np.ndarray, float]:
        """The target's predicted positions and estimated speed, from its observed positions."""
        motion = prediction.estimate_motion(view.target_track)
        if motion.speed <= 0.0:
            return motion.position[None, :].copy(), 0.0
        # the predicted target keeps PREDICTION_MARGIN steps from known walls, or what it has now
        here = float(np.min(view.room.wall_distance(motion.position)))
        if len(self._edges):
            here = min(here, float(view.static_nearest_distance(motion.position[None, :])[0]))
        margin = max(0.0, min(PREDICTION_MARGIN * motion.speed, 0.9 * here))
        self._prediction_margin = margin
        if self.resume_heading and len(self._edges):
            track, clear = view.target_track, prediction.FREE_CLEARANCE * motion.speed
            # in the open its heading is the way it wants to go already; along an obstacle, the
            # way it went when it was last going straight in the open
            if math.isnan(prediction.free_heading(track, self._edges, view.room, clear, back=1, run=1)):
                prefer = prediction.free_heading(track, self._edges, view.room, clear)
                if not math.isnan(prefer):
                    motion = dataclasses.replace(motion, prefer=prefer)
        pts = prediction.predict(motion, horizon, view.room, self._edges, margin, head_on_fork=not self.whole_map)
        return pts, motion.speed

    def aim(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The meeting point (the chaser), or the goal (no target track: the target's planner)."""
        if not len(view.target_track):
            return np.asarray(goal, dtype=float)
        r = view.room
        diag = math.hypot(r.xmax - r.xmin, r.ymax - r.ymin)
        horizon = min(int(math.ceil(2.0 * diag / self.step)) + 1, 4000)
        pts, speed = self.predicted_track(view, horizon)
        if speed <= 0.0:
            if len(view.target_track) <= 2:
                # the first move: the target has had no iteration to move yet, so its heading
                # is not observed; a prior over where it goes, not a bet that it stays (unless
                # that point is inside a known obstacle: then the target itself); under "map",
                # the prior's meeting points reached round the known obstacles (module doc, item 1)
                around = self._first_aim_around(view, p, pts[0]) if self.whole_map and view.has_static() else None
                if around is not None:
                    return around
                q = prediction.first_aim(p, pts[0], view.room, self.step, self.capture_radius)
                if not view.has_static() or self.graph(view, 0.0).free(q[None, :])[0]:
                    return q
            return np.asarray(pts[0], dtype=float)
        now = len(view.target_track) - 1  # pts[0] is the target's observation number ``now``
        hint = None if self._meet_time is None else self._meet_time - now
        t, q = meeting_point(lambda a, b, bound: self.distance(view, a, b, bound), p, pts, self.step, speed,
                             self.capture_radius, hint=hint, upper=self._upper_bound(view, p, pts))
        self._meet_time = now + t
        if self.hedged and t >= 2:
            q = self._hedge(view, p, pts, t, q)
        if self.hypotheses != "off":
            q = self._hypotheses(view, p, pts, speed, t, q, horizon)
        return q

    def _first_aim_around(self, view: View, p: np.ndarray, t0: np.ndarray) -> np.ndarray | None:
        """The first move's aim under ``"map"`` (module doc, item 1): one step from p along the
        weighted mean of the directions in which the routes round the known obstacles leave p
        for the prior's meeting points (:func:`~planner_core.planners.prediction.prior_meetings`,
        with their weights), each cut short where the target's straight drive from ``t0`` to it
        leaves the free space. The graph is the route's (the first inflation that leaves both
        robots outside it, as for the route). ``None`` when no route leaves p, when that step is
        not clear, and on a graph with no vertex table (none, or too large for one: each route
        would then be a search of its own)."""
        for margin in self.margins:
            g = self.graph(view, margin)
            if g.free(np.stack([p, t0])).all():
                break
        else:
            return None
        if not g.tabled:
            return None
        m, w = prediction.prior_meetings(p, t0, view.room, self.step, self.capture_radius)
        room_ahead = w > 0.0
        m, w = m[room_ahead], w[room_ahead]
        if not len(w):
            return None
        r = view.room
        along = np.linspace(0.0, 1.0, FIRST_RAY_SAMPLES)
        rays = t0 + along[None, :, None] * (m - t0)[:, None, :]  # (heading, sample, 2)
        # a meeting point capped at the room's edge can lie an ulp outside it
        rays = np.clip(rays, (r.xmin, r.ymin), (r.xmax, r.ymax))
        seen = g.visible(t0, rays[:, 1:].reshape(-1, 2)).reshape(len(w), len(along) - 1)
        last = np.where(seen.all(axis=1), len(along) - 1, np.argmin(seen, axis=1))  # the last sample seen
        first = g.first_points(p, rays[np.arange(len(w)), last])
        found = ~np.isnan(first[:, 0])
        u = prediction.weighted_heading(first[found] - p, w[found])
        if u is None:
            return None
        q = p + u * self.step
        return q if g.free(q[None, :])[0] and g.visible(p, q)[0] else None

    def _hypotheses(self, view: View, p: np.ndarray, pts: np.ndarray, speed: float, t: int, q: np.ndarray,
                    horizon: int) -> np.ndarray:
        """The aim over the weighted hypotheses (:mod:`planner_core.planners.hypotheses`):
        ``q`` (the continue hypothesis's aim), the back or stop hypothesis's meeting point, or
        that of a way on from the fork the prediction stops at (:func:`prediction.branches`:
        the left turn's, then the right turn's, so an index names the same way from one
        iteration to the next)."""
        track = view.target_track

        def meeting(way: np.ndarray) -> np.ndarray:
            return meeting_point(lambda a, b, bound: self.distance(view, a, b, bound), p, way, self.step, speed,
                                 self.capture_radius)[1]

        w = self.belief.update(track, speed, self.step)
        back = hypotheses.back_track(track, speed, horizon)
        m_back = meeting(back)
        self.belief.expect(len(track), np.stack([pts[min(1, len(pts) - 1)], back[min(1, len(back) - 1)], pts[0]]))
        rate = hypotheses.reversal_rate(track)
        dw = hypotheses.decision_weights(w, t, rate, hypotheses.DRIFT)
        aims = [np.asarray(q, dtype=float), m_back, np.asarray(pts[0], dtype=float)]
        ways = prediction.branches(pts, speed, view.room, self._edges, self._prediction_margin,
                                   head_on_fork=not self.whole_map)
        aims.extend(meeting(way) for way in ways)
        dw = hypotheses.fork_weights(dw, len(ways))
        dirs = np.stack([self._first_direction(view, p, a) for a in aims])
        previous = self._chosen if self._chosen is not None and self._chosen < len(aims) else None
        c = hypotheses.choose(dirs, dw, previous, self.hypotheses)
        self._chosen = c
        return np.array(aims[c], dtype=float)

    def _first_direction(self, view: View, p: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The unit direction of the first leg of the shortest path p → a round the known
        obstacles (the straight line when none is found); zero when a is here."""
        first = a
        if view.has_static():
            nxt = self.graph(view, 0.0).first_point(p, a)
            if nxt is not None:
                first = nxt
        d = np.asarray(first, dtype=float) - p
        n = float(np.hypot(*d))
        return d / n if n > 1e-9 else np.zeros(2)

    def _hedge(self, view: View, p: np.ndarray, pts: np.ndarray, t: int, q: np.ndarray) -> np.ndarray:
        """The stop hedge's aim (:func:`hedge`) when every candidate is in sight of p (the
        points of the track between candidates are not tested), else ``q``."""
        j = hedge_candidates(t)
        if view.has_static() and not self.graph(view, 0.0).visible(p, pts[j]).all():
            return q
        first = view.target_track[0]
        d0 = float(np.hypot(*(pts[0] - first)))
        reach = float(prediction.room_exit(view.room, first, (pts[0] - first) / d0)[0]) - d0 if d0 > 1e-9 else math.inf
        return np.array(pts[hedge(p, pts, t, d0, j, max(reach, 0.0))], dtype=float)

    def _upper_bound(self, view: View, p: np.ndarray, pts: np.ndarray) -> Any:
        """An upper bound of the geodesic p → pts[i] from the last route, or None.

        When the last move was the route's straight step, p is on that route; if the rest of
        it is still free on the graph the distance is measured on (new knowledge may have
        closed it), it is a path from p to the last meeting point m, so D(p, x) ≤ its length
        + |m − x| for any x that m sees.
        """
        u = self._upper
        if u is None or not view.has_static() or not np.array_equal(u[0][0], p):
            return None
        onward, rest = u
        g = self.graph(view, 0.0)
        if len(onward) > 1 and not g.visible(onward[:-1], onward[1:]).all():
            return None
        m = onward[-1]

        def bound(i: int) -> float:
            x = pts[i]
            if np.array_equal(x, m):
                return rest
            return rest + float(np.hypot(*(x - m))) if g.visible(m, x)[0] else math.inf

        return bound

    # ------------------------------------------------------------------ one move
    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The next position at iteration k (``None``: boxed in) and the mode that chose it."""
        self._sync(view)
        p = np.asarray(p, dtype=float)
        meet = self.aim(view, p, goal)
        self.meeting = meet
        path = self.plan_route(view, p, meet)
        self.route = path
        with view.focus(p, self.step + 2.0 * self.want + self.cfg.ds, k, k + DYNAMIC_HORIZON + 1):
            obj = self.objective(view, p, path, k)
            q = self._move(view, p, path, k, obj)
        self._upper = None
        if q is not None and obj.onward is not None and np.array_equal(q, obj.straight):
            # the rest of the route from q: on to the vertex after the step, then along it
            self._upper = (np.concatenate([q[None, :], obj.onward]), float(np.hypot(*(obj.after - q))) + obj.rest)
        mode = self.mode
        if q is None:
            q, mode = escape(view, p, meet, k, self.step, self.cfg, self._heading), ODA
        if q is not None:
            d = q - p
            if np.hypot(*d) > 1e-12:
                self._heading = d / np.hypot(*d)
        return q, mode

    def objective(self, view: View, p: np.ndarray, path: np.ndarray, k: int) -> Objective:
        """The local waypoint's fitness: length, security and smoothness along ``path``."""
        togo = path_length(path)
        straight, i = advance(path, self.step)
        safe = False
        if i > 1:
            # a corner within the step: cut it where the chord is free (a full step of chord
            # gains the arc length the corner costs)
            cut, j = leave_disc(path, self.step)
            if self._ok(view, p, cut[None, :], k)[0]:
                straight, i, safe = cut, j, True
        onward = path[i:] if i < len(path) else path[-1:]

        def field() -> np.ndarray:
            return clearance_field(view, p, self.step, k, self.want)

        return Objective(p, self.step, straight, onward[0], path_length(onward), togo, self._heading, field,
                         self.want, onward=onward, straight_safe=safe)

    def _round_corner(self, view: View, p: np.ndarray, path: np.ndarray, k: int) -> np.ndarray | None:
        """A full step past the route's corner path[1] when the cut chord (:func:`leave_disc`)
        is not safe: the heading nearest the chord's, between it and the corner's, that is
        safe (bisection, 6 halvings), if it ends further along the route than the step of
        arc (:func:`advance`); ``None`` otherwise."""
        cut, i = leave_disc(path, self.step)
        if i < 2:
            return None
        a0 = math.atan2(path[1, 1] - p[1], path[1, 0] - p[0])
        turn = (math.atan2(cut[1] - p[1], cut[0] - p[0]) - a0 + math.pi) % (2.0 * math.pi) - math.pi

        def at(f: float) -> np.ndarray:
            return p + self.step * np.array([math.cos(a0 + f * turn), math.sin(a0 + f * turn)])

        if not self._ok(view, p, at(0.0)[None, :], k)[0]:
            return None
        lo, hi = 0.0, 1.0  # safe, not safe
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if self._ok(view, p, at(mid)[None, :], k)[0]:
                lo = mid
            else:
                hi = mid
        q = at(lo)
        arc, j = advance(path, self.step)
        arc_togo = float(np.hypot(*(path[j] - arc))) + path_length(path[j:]) if j < len(path) else 0.0
        # an estimate (q is past the corner, beside the next leg); the move is checked anyway
        if float(np.hypot(*(path[i] - q))) + path_length(path[i:]) < arc_togo - 1e-9:
            return q
        return None

    def _ok(self, view: View, p: np.ndarray, qs: np.ndarray, k: int) -> np.ndarray:
        return np.asarray(valid_moves(view, p, qs, k, self.cfg.hard_margin) & comfortable(view, qs, k, self.cfg), dtype=bool)

    def near_moving(self, view: View, p: np.ndarray, k: int) -> bool:
        """Whether a moving obstacle comes within a step plus the wanted clearance of p over
        the fitness's horizon (as the robot predicts it): where length and security conflict."""
        if not view.n_dynamic:
            return False
        reach = self.step + self.want
        return not bool(view.dynamic_clear(p[None, :], k + 1, k + DYNAMIC_HORIZON, reach)[0])

    def _move(self, view: View, p: np.ndarray, path: np.ndarray, k: int, obj: Objective) -> np.ndarray | None:
        if self.optimiser or self.near_moving(view, p, k):
            q, _ = field_pick(obj, self.config, self.rng, step_completion=self.completion)
            first = [q]
        elif obj.straight_safe:
            return obj.straight.copy()  # checked when the corner was cut
        else:
            first = [obj.straight]
            if len(path) > 2 and float(np.hypot(*(path[1] - p))) < self.step:
                rounded = self._round_corner(view, p, path, k)
                if rounded is not None:
                    first.insert(0, rounded)
                first.append(path[1].copy())  # the chord cuts a corner: also try stopping at it
        firsts = np.asarray(first)
        ok = self._ok(view, p, firsts, k)
        if ok.any():
            return np.array(firsts[int(np.argmax(ok))], dtype=float)
        # the pick is not safe (a moving obstacle, or a corner cut): the best safe move of a fan
        d = obj.straight - p
        base = math.atan2(d[1], d[0]) if np.hypot(*d) > 1e-12 else 0.0
        dirs = np.stack([np.cos(base + _FAN), np.sin(base + _FAN)], axis=1)
        qs = np.concatenate([p + f * self.step * dirs for f in (1.0, 0.5, 0.25)] + [p[None, :]])
        ok = self._ok(view, p, qs, k)
        if not ok.any():
            return None
        fit = np.where(ok, obj(qs), -np.inf)
        return np.array(qs[int(np.argmax(fit))], dtype=float)


class PredictivePsoBa(PredictivePlanner):
    """The predictive planner with the local waypoint picked by the paper's PSO–BA over its
    fitness everywhere (more clearance, no shorter chases, more CPU than ``"predictive"``)."""

    optimiser = True
