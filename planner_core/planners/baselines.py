"""Baseline planners to compare the paper's method with (``planner.algorithm``).

All of them answer ``plan(view, p, goal, k) -> (next position | None, mode)`` and obey the
invariant of :mod:`planner_core.planners.registry`: an emitted move passes
:func:`~planner_core.paper.repair.valid_moves`; when nothing else is safe they fall back to
:func:`~planner_core.paper.avoidance.escape` (mode ``"oda"``), and ``None`` means boxed in.

* ``"pso"`` and ``"ba"``: ablations. Each optimiser alone proposes the waypoint, inside the
  same LS + ODA + escape loop as the paper's method (:class:`~planner_core.paper.method.RobotPlanner`),
  with about the same number of fitness (6) evaluations per move as PSO–BA's
  ``pso_particles × pso_iterations × ba_bats × (1 + ba_iterations)`` (2,750 by default):

  - ``pso``: PSO (9)–(10) directly over waypoints in the step disc, ``pso_particles × ba_bats``
    particles for ``pso_iterations × ba_iterations`` iterations (50 × 50: 2,550 evaluations),
    the paper's c1, c2 and inertia, velocity clamped to one step, positions projected onto the
    disc. A numba kernel, pinned down by a numpy reference built from
    :mod:`planner_core.paper.optimiser`'s per-equation functions (:func:`pso_pick_reference`);
  - ``ba``: one BA run (11)–(16) with fixed α = ``ba_alpha``, γ = ``ba_gamma`` (no PSO over
    them), ``pso_particles × ba_bats`` bats for ``pso_iterations × ba_iterations`` iterations;
    it is Algorithm 1's own kernel with a one-particle, one-iteration PSO;

  both apply the same ``step_completion`` as PSO–BA.
* ``"pure-pursuit"``: the waypoint is one step straight at the goal; same LS + ODA + escape.
* ``"apf"``: an artificial potential field (Khatib 1986): a unit pull towards the goal plus,
  from every obstacle point nearer than ``apf_influence`` (ρ0; the nearest point of each
  obstacle, dynamic ones where they are now, and the room's walls), a push of
  ``apf_gain · (1/u − 1)/u²`` with u = d/ρ0. The robot moves one step along the force; when
  that move is not safe it tries headings turned by up to ±90°, then half steps, then escape.
  No local-minimum handling: that is the classical method, and its known weakness.
* ``"visibility"``: a strong reference for static worlds. Every iteration it plans the
  shortest path to the goal on a visibility graph around the static obstacles inflated by
  ``visibility_margin`` (:class:`~planner_core.geometry.geodesic.Geodesic`; circles' 64-gons first
  replaced by circumscribed 16-gons) and moves one step along it; dynamic obstacles are only
  sidestepped (headings turned by up to ±90°), then escape. When the goal does not move and
  the robot is where the last plan put it, the rest of the last path *is* the new shortest
  path, so it is reused instead of searched again (same answer, less work).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import shapely
from numba import njit

from planner_core.paper.avoidance import comfortable, escape
from planner_core.paper.fitness import fitness
from planner_core.geometry.geodesic import Geodesic, graph_polygons
from planner_core.paper.method import ODA, Proposer, RobotPlanner, oda_config
from planner_core.paper.optimiser import (
    PsoBaConfig,
    _fitness_scalar,
    _stretch_to_step,
    complete_step,
    project_to_disc,
    pso_ba_pick,
    pso_velocity,
)
from planner_core.paper.repair import valid_moves
from planner_core.geometry.obstacles import Obstacles
from planner_core.world.view import View

__all__ = [
    "ApfPlanner",
    "VisibilityPlanner",
    "advance",
    "head_for_goal",
    "KnownPolygons",
    "leave_disc",
    "route_move",
    "ba_proposer",
    "pso_pick",
    "pso_pick_reference",
    "pso_proposer",
    "pure_pursuit_proposer",
    "FACTORIES",
    "warm_up",
]

_TURNS = np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])


# ============================================================================ PSO alone


def pso_budget(settings: Any) -> tuple[int, int]:
    """(particles, iterations) of PSO alone: the hybrid's budget."""
    return (int(settings.pso_particles) * int(settings.ba_bats),
            int(settings.pso_iterations) * int(settings.ba_iterations))


def draw_pso(n: int, iters: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every random number of one PSO pick: initial (radius, angle) fractions, r1, r2 of (9)."""
    buf = rng.random(n * 2 + 2 * iters * n * 2)
    init = buf[: n * 2].reshape(n, 2)
    r1 = buf[n * 2 : n * 2 + iters * n * 2].reshape(iters, n, 2)
    r2 = buf[n * 2 + iters * n * 2 :].reshape(iters, n, 2)
    return init, r1, r2


@njit(cache=True)
def _pso_kernel(px: float, py: float, gx: float, gy: float, step: float, ref: float, goal_in_disc: bool,
                step_completion: bool, w1: float, w2: float, e: float, floor: float,
                c1: float, c2: float, inertia: float,
                init: np.ndarray, r1: np.ndarray, r2: np.ndarray) -> tuple[float, float, float]:
    n = init.shape[0]
    iters = r1.shape[0]
    x = np.empty((n, 2))
    v = np.zeros((n, 2))
    pb = np.empty((n, 2))
    pbf = np.empty(n)
    two_pi = 2.0 * math.pi
    for i in range(n):
        rad = step * math.sqrt(init[i, 0])
        ang = two_pi * init[i, 1]
        x[i, 0] = px + rad * math.cos(ang)
        x[i, 1] = py + rad * math.sin(ang)
    if goal_in_disc:
        x[0, 0] = gx
        x[0, 1] = gy
    gi = 0
    for i in range(n):
        pb[i, 0] = x[i, 0]
        pb[i, 1] = x[i, 1]
        pbf[i] = _fitness_scalar(x[i, 0], x[i, 1], px, py, gx, gy, ref, w1, w2, e, floor)
        if pbf[i] > pbf[gi]:
            gi = i
    for t in range(iters):
        gbx = pb[gi, 0]
        gby = pb[gi, 1]
        for i in range(n):
            for d in range(2):
                gbd = gbx if d == 0 else gby
                nv = inertia * v[i, d] + c1 * r1[t, i, d] * (pb[i, d] - x[i, d]) + c2 * r2[t, i, d] * (gbd - x[i, d])
                if nv > step:
                    nv = step
                elif nv < -step:
                    nv = -step
                v[i, d] = nv
                x[i, d] = x[i, d] + nv
            dx = x[i, 0] - px
            dy = x[i, 1] - py
            nn = math.sqrt(dx * dx + dy * dy)
            if nn > step:
                scale = step / nn
                x[i, 0] = px + dx * scale
                x[i, 1] = py + dy * scale
            f = _fitness_scalar(x[i, 0], x[i, 1], px, py, gx, gy, ref, w1, w2, e, floor)
            if f > pbf[i]:
                pb[i, 0] = x[i, 0]
                pb[i, 1] = x[i, 1]
                pbf[i] = f
        gi = 0
        for i in range(n):
            if pbf[i] > pbf[gi]:
                gi = i
    bx, by, bf = pb[gi, 0], pb[gi, 1], pbf[gi]
    if step_completion and not goal_in_disc:
        bx, by, bf = _stretch_to_step(bx, by, bf, px, py, gx, gy, step, ref, w1, w2, e, floor)
    return bx, by, bf


def pso_pick(p: np.ndarray, goal: np.ndarray, step: float, ref: float, config: PsoBaConfig, n: int, iters: int,
             draws: tuple[np.ndarray, np.ndarray, np.ndarray], *, step_completion: bool = True) -> tuple[np.ndarray, float]:
    """PSO alone over waypoints in the step disc (numba kernel); returns (waypoint, fitness (6))."""
    init, r1, r2 = draws
    goal_in_disc = bool(math.hypot(goal[0] - p[0], goal[1] - p[1]) <= step)
    c = config
    x, y, f = _pso_kernel(float(p[0]), float(p[1]), float(goal[0]), float(goal[1]), float(step), float(ref),
                          goal_in_disc, bool(step_completion), float(c.w1), float(c.w2), float(c.e),
                          float(c.distance_floor), float(c.pso_c1), float(c.pso_c2), float(c.pso_inertia),
                          init, r1, r2)
    return np.array([x, y]), float(f)


def pso_pick_reference(p: np.ndarray, goal: np.ndarray, step: float, ref: float, config: PsoBaConfig,
                       draws: tuple[np.ndarray, np.ndarray, np.ndarray], *,
                       step_completion: bool = True) -> tuple[np.ndarray, float]:
    """:func:`pso_pick` in plain numpy from the per-equation functions (9), (10) and (6)."""
    init, r1, r2 = draws
    p = np.asarray(p, dtype=float)
    goal = np.asarray(goal, dtype=float)
    c = config

    def fit(pts: np.ndarray) -> np.ndarray:
        return fitness(pts, p, goal, ref, w1=c.w1, w2=c.w2, e=c.e, distance_floor=c.distance_floor)

    goal_in_disc = bool(np.hypot(*(goal - p)) <= step)
    rad = step * np.sqrt(init[:, 0])
    ang = 2.0 * math.pi * init[:, 1]
    x = np.stack([p[0] + rad * np.cos(ang), p[1] + rad * np.sin(ang)], axis=-1)
    if goal_in_disc:
        x[0] = goal
    v = np.zeros_like(x)
    pb, pbf = x.copy(), fit(x)
    for t in range(r1.shape[0]):
        gb = pb[int(np.argmax(pbf))]
        v = pso_velocity(v, x, pb, gb, r1[t], r2[t], c.pso_c1, c.pso_c2, c.pso_inertia, v_max=step)  # (9)
        x = project_to_disc(x + v, p, step)  # (10), then back into the step disc
        f = fit(x)
        better = f > pbf
        pb = np.where(better[:, None], x, pb)
        pbf = np.where(better, f, pbf)
    k = int(np.argmax(pbf))
    best, best_f = pb[k].copy(), float(pbf[k])
    if step_completion and not goal_in_disc:
        full = complete_step(best, p, step)
        ff = float(fit(full))
        if ff >= best_f:
            best, best_f = full, ff
    return best, best_f


def pso_proposer(settings: Any) -> Proposer:
    config = settings.optimiser_config()
    n, iters = pso_budget(settings)
    completion = bool(settings.step_completion)

    def propose(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
        q, _ = pso_pick(p, goal, step, ref, config, n, iters, draw_pso(n, iters, rng), step_completion=completion)
        return q

    return propose


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the PSO kernel with a tiny call."""
    from planner_core.paper.optimiser import PsoBaConfig as _C

    p, g = np.zeros(2), np.ones(2)
    pso_pick(p, g, 1.0, 2.0, _C(), 2, 1, draw_pso(2, 1, np.random.default_rng(0)))


# ============================================================================ BA alone


def ba_config(settings: Any) -> PsoBaConfig:
    """Algorithm 1's configuration reduced to one BA run with fixed alpha and gamma."""
    base = settings.optimiser_config()
    a, g = float(settings.ba_alpha), float(settings.ba_gamma)
    return replace(base, pso_particles=1, pso_iterations=1, alpha_min=a, alpha_max=a, gamma_min=g, gamma_max=g,
                   ba_bats=int(settings.pso_particles) * int(settings.ba_bats),
                   ba_iterations=int(settings.pso_iterations) * int(settings.ba_iterations))


def ba_proposer(settings: Any) -> Proposer:
    config = ba_config(settings)
    completion = bool(settings.step_completion)

    def propose(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
        q, _ = pso_ba_pick(p, goal, step, ref, config, rng, step_completion=completion)
        return np.asarray(q, dtype=float)

    return propose


# ============================================================================ pure pursuit


def pure_pursuit_proposer(settings: Any) -> Proposer:
    def propose(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
        d = goal - p
        dist = float(np.hypot(*d))
        if dist <= step:
            return np.asarray(goal, dtype=float).copy()
        return p + d * (step / dist)

    return propose


# ============================================================================ shared move selection


def _first_safe(view: Obstacles, p: np.ndarray, heading: float, length: float, k: int, cfg: Any,
                clearance: float = 0.0) -> np.ndarray | None:
    """The first safe move along ``heading`` turned by 0, ±15°, … ±90°, at full then half length.

    Safe: :func:`valid_moves` and :func:`comfortable`, and (when ``clearance`` > 0) the move's
    segment keeps ``clearance`` (or 0.9 of the current clearance, if less) from static obstacles.
    """
    if length <= 0.0:
        return None
    for f, turns in ((1.0, _TURNS[:1]), (1.0, _TURNS[1:]), (0.5, _TURNS)):  # straight on first: cheap
        hs = heading + turns
        qs = p + f * length * np.stack([np.cos(hs), np.sin(hs)], axis=1)
        ok = valid_moves(view, p, qs, k, cfg.hard_margin) & comfortable(view, qs, k, cfg)
        if clearance > 0.0 and ok.any():
            here = float(view.segment_clearance(p[None, :], p[None, :], k, clearance, static=True)[0])
            need = min(clearance, 0.9 * here)
            ok &= view.segment_clearance(np.broadcast_to(p, qs.shape), qs, k, clearance) >= need
        idx = np.flatnonzero(ok)
        if idx.size:
            return qs[idx[0]]
    return None


# ============================================================================ APF


class ApfPlanner:
    """Artificial potential field (attraction to the goal, repulsion from near obstacles)."""

    mode = "apf"

    def __init__(self, settings: Any, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator) -> None:
        self.step = float(step)
        self.cfg = oda_config(settings)
        self.gain = float(settings.apf_gain)
        self.rho = float(settings.apf_influence)

    def force(self, view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
        d = goal - p
        dist = float(np.hypot(*d))
        f = d / dist if dist > 1e-12 else np.zeros(2)
        near = view.nearby(p, k, self.rho)
        pts: list[np.ndarray] = []
        if near:
            lines = shapely.shortest_line(shapely.points(p), np.asarray(near, dtype=object))
            pts.append(shapely.get_coordinates(lines).reshape(-1, 2, 2)[:, 1, :])
        r = view.room
        walls = np.array([[r.xmin, p[1]], [r.xmax, p[1]], [p[0], r.ymin], [p[0], r.ymax]])
        pts.append(walls)
        c = np.concatenate(pts)
        away = p - c
        dd = np.hypot(*away.T)
        use = (dd > 1e-12) & (dd < self.rho)
        if use.any():
            u = dd[use] / self.rho
            mag = self.gain * (1.0 / u - 1.0) / (u * u)
            f = f + (mag[:, None] * away[use] / dd[use][:, None]).sum(axis=0)
        return f

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        dist = float(np.hypot(*(goal - p)))
        if dist < 1e-12:
            if valid_moves(view, p, p, k, self.cfg.hard_margin)[0] and comfortable(view, p, k, self.cfg)[0]:
                return p.copy(), self.mode
            return escape(view, p, goal, k, self.step, self.cfg), ODA
        if dist <= self.step:
            q = np.asarray(goal, dtype=float).copy()
            if valid_moves(view, p, q, k, self.cfg.hard_margin)[0] and comfortable(view, q, k, self.cfg)[0]:
                return q, self.mode
        f = self.force(view, p, goal, k)
        heading = math.atan2(f[1], f[0]) if np.hypot(*f) > 1e-12 else math.atan2(goal[1] - p[1], goal[0] - p[0])
        q = _first_safe(view, p, heading, min(self.step, dist), k, self.cfg)
        if q is not None:
            return q, self.mode
        return escape(view, p, goal, k, self.step, self.cfg), ODA


# ============================================================================ visibility graph


def advance(path: np.ndarray, length: float) -> tuple[np.ndarray, int]:
    """The point at arc length ``length`` along ``path`` (or its end), and the index of the
    path vertex that follows it."""
    remaining = length
    for i in range(1, len(path)):
        seg = path[i] - path[i - 1]
        n = float(np.hypot(*seg))
        if n >= remaining:
            if n <= 0.0:
                continue
            return path[i - 1] + seg * (remaining / n), i
        remaining -= n
    return path[-1].copy(), len(path)


def leave_disc(path: np.ndarray, radius: float) -> tuple[np.ndarray, int]:
    """Where ``path`` first leaves the disc of ``radius`` round its start (its end if it never
    does), and the index of the path vertex that follows that point.

    Unlike :func:`advance` (arc length ``radius``), a corner inside the disc is cut: the chord
    from the start is a full ``radius`` long and gains the arc length the corner would lose.
    Whether the chord is free is the caller's to check (it passes inside the route's inflation).
    """
    p = path[0]
    for i in range(1, len(path)):
        b = path[i]
        if float(np.hypot(*(b - p))) <= radius:
            continue
        a = path[i - 1]
        d = b - a
        # |a + t d - p| = radius for t in [0, 1]: a is inside the disc, b outside, one root
        f = a - p
        qa = float(d @ d)
        qb = 2.0 * float(f @ d)
        qc = float(f @ f) - radius * radius
        t = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        return a + min(max(t, 0.0), 1.0) * d, i
    return path[-1].copy(), len(path)


def head_for_goal(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, step: float, cfg: Any,
                  mode: str) -> tuple[np.ndarray | None, str]:
    """The fallback of the route-following planners when they have no route (the robot or
    the goal within the inflation, or no path on what they know): wait at the goal, else the
    first safe move towards it, else :func:`~planner_core.paper.avoidance.escape`."""
    d = goal - p
    dist = float(np.hypot(*d))
    if dist < 1e-12:
        ok = valid_moves(view, p, p, k, cfg.hard_margin)[0] and comfortable(view, p, k, cfg)[0]
        return (p.copy(), mode) if ok else (escape(view, p, goal, k, step, cfg), ODA)
    q = _first_safe(view, p, math.atan2(d[1], d[0]), min(step, dist), k, cfg)
    if q is not None:
        return q, mode
    return escape(view, p, goal, k, step, cfg), ODA


class KnownPolygons:
    """A view's known obstacles as the polygons a graph is built on
    (:func:`~planner_core.geometry.geodesic.graph_polygons`, convex ones cut to 16 vertices), reduced
    once per iteration and knowledge version: every graph a planner builds in one iteration
    (one per inflation, and the distance graph) shares them."""

    def __init__(self) -> None:
        self._key: tuple[int, int] | None = None
        self._polygons: list[Any] = []

    def __call__(self, view: View) -> list[Any]:
        key = (view.k, view.static_version)  # the scan changes with k, the memory with the version
        if key != self._key:
            self._key, self._polygons = key, graph_polygons(view.known_obstacles(), 16)
        return self._polygons


def route_move(view: Obstacles, p: np.ndarray, path: np.ndarray, k: int, step: float, cfg: Any,
               want: float) -> tuple[np.ndarray, int] | None:
    """The route-following planners' move along ``path`` (from p): one step of arc along it,
    else, when that chord cuts a corner, the stop at the corner; the first that passes
    ``valid_moves`` and ``comfortable`` and keeps ``want`` from the obstacles (or, nearer
    than that now, 0.9 of what the robot has), with the index of the path vertex after it.
    ``None``: neither is safe (a moving obstacle is in the way)."""
    chord, nxt = advance(path, step)
    moves = [(chord, nxt)]
    if len(path) > 2 and nxt > 1:  # the chord cuts a corner: also try stopping at the corner
        moves.append((path[1].copy(), 2))
    here = float(view.segment_clearance(p[None, :], p[None, :], k, want, static=True)[0])
    for q, i in moves:
        ok = valid_moves(view, p, q, k, cfg.hard_margin)[0] and comfortable(view, q, k, cfg)[0]
        if ok and not np.array_equal(q, p):
            ok = view.segment_clearance(p[None, :], q[None, :], k, want)[0] >= min(want, 0.9 * here)
        if ok:
            return q, i
    return None


class VisibilityPlanner:
    """Shortest path around the inflated static obstacles, replanned every iteration."""

    mode = "visibility"

    def __init__(self, settings: Any, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator) -> None:
        self.step = float(step)
        self.cfg = oda_config(settings)
        # Plan around the obstacles inflated by visibility_margin; where that finds no path
        # (the robot or the goal is closer to an obstacle than that, e.g. after a part of a
        # wall was sensed right beside it) by 2 x hard_margin, then around the bare obstacles.
        self.margins = (max(float(settings.visibility_margin), 2.0 * self.cfg.hard_margin), 2.0 * self.cfg.hard_margin, 0.0)
        self._version = -1  # the view's static_version the graphs were built on
        self._built_k = -1  # the iteration whose view the graphs were built on
        self._graphs: dict[float, Geodesic] = {}
        self._known = KnownPolygons()
        self._path: np.ndarray | None = None  # the last plan, from the position it put us at
        self._goal: np.ndarray | None = None
        self._len = math.inf
        self.searches = 0  # A* runs (for the bench's diagnostics)

    def _graph(self, view: View, margin: float) -> Geodesic:
        g = self._graphs.get(margin)
        if g is None:
            self._built_k = view.k
            r = view.room
            g = Geodesic(self._known(view), (r.xmin, r.ymin, r.xmax, r.ymax), inflate=margin)
            self._graphs[margin] = g
        return g

    def _forget(self) -> None:
        self._graphs = {}
        self._path = self._goal = None
        self._len = math.inf

    def _stale(self, view: View, path: np.ndarray) -> bool:
        """Whether ``path`` runs closer than the wanted clearance to a static obstacle the view
        knows now but the graph was built without (a part only just sensed)."""
        if self._built_k == view.k or len(path) < 2:
            return False
        want = 0.5 * self.margins[0]
        c = view.segment_clearance(path[:-1], path[1:], view.k, want, dynamic=False)
        return bool(np.any(c < 0.9 * want))

    def _plan_path(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        if view.static_version != self._version:
            # The robot learnt static obstacles (always, under "sensors", as it explores):
            # plan on what it knows now, the unknown assumed free. The last path is no
            # shortcut any more.
            self._version = view.static_version
            self._forget()
        path = self._search(view, p, goal)
        if path is not None and self._stale(view, path):
            # The graph predates the current scan, which shows an obstacle on the way: plan
            # again on everything known now (else the robot would step back and forth at the
            # rim of its sensing range).
            self._forget()
            path = self._search(view, p, goal)
        return path

    def _search(self, view: View, p: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        if (self._path is not None and self._goal is not None and np.array_equal(goal, self._goal)
                and np.array_equal(p, self._path[0])):
            return self._path
        bound = math.inf
        if self._path is not None and self._goal is not None and math.isfinite(self._len):
            # The last path, from where the robot is now and to where the goal is now: the new
            # shortest path is not longer, unless those links are blocked (then search again).
            bound = self._len + float(np.hypot(*(p - self._path[0]))) + float(np.hypot(*(goal - self._goal))) + 1e-6
        for margin in self.margins:
            g = self._graph(view, margin)
            self.searches += 1
            path = g.shortest_path(p, goal, bound=bound)
            if path is None and math.isfinite(bound):
                self.searches += 1
                path = g.shortest_path(p, goal)
            if path is not None:
                return path
        return None

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        goal = np.asarray(goal, dtype=float)
        cfg = self.cfg
        path = self._plan_path(view, p, goal)
        self._path = None
        if path is None:
            # No path around the inflated obstacles (goal or robot inside them): head for the goal.
            return head_for_goal(view, p, goal, k, self.step, cfg, self.mode)
        total = float(np.hypot(*np.diff(path, axis=0).T).sum())
        move = route_move(view, p, path, k, self.step, cfg, 0.5 * self.margins[0])
        if move is not None:
            q, i = move
            self._path = np.concatenate([q[None, :], path[i:]])
            self._goal = goal.copy()
            self._len = float(np.hypot(*np.diff(self._path, axis=0).T).sum())
            return q, self.mode
        d = path[1] - p if len(path) > 1 else goal - p
        dist = float(np.hypot(*d))
        if dist > 1e-12:
            q = _first_safe(view, p, math.atan2(d[1], d[0]), min(self.step, total), k, cfg)
            if q is not None:
                return q, self.mode  # sidestep (a moving obstacle is in the way)
        return escape(view, p, goal, k, self.step, cfg), ODA


# ============================================================================ registry


def _robot(proposer_of: Any, mode: str) -> Any:
    def factory(settings: Any, step: float, start: np.ndarray, goal: np.ndarray, rng: np.random.Generator) -> Any:
        return RobotPlanner(settings, step, start, goal, rng, proposer=proposer_of(settings), mode=mode)

    return factory


#: planner.algorithm -> factory (settings, step, start, first goal, rng) -> planner
FACTORIES: dict[str, Any] = {
    "pso": _robot(pso_proposer, "pso"),
    "ba": _robot(ba_proposer, "ba"),
    "pure-pursuit": _robot(pure_pursuit_proposer, "pure-pursuit"),
    "apf": ApfPlanner,
    "visibility": VisibilityPlanner,
}
