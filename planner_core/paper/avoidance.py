"""Obstacle detection and avoidance (ODA, §5): wall following (Figures 9–14).

When the sensors detect an obstacle on the way to the goal, the robot follows the obstacle's
"wall" to the left or to the right, keeping ``wall_distance`` from the nearest obstacle point
(23). The side is chosen from the gap vector: the free gap nearest the goal's bearing, turning
the shorter way. Near the room boundary (|Wpx − xmin| ≤ sr, …, Figure 10) a follower that
cannot go on changes direction (Figure 11). Every point passed while following is remembered:
the robot returns to PSO–BA only when the way to the goal is clear, that way does not lead back
over remembered points (the exception of Figure 13), and it is closer to the goal than where it
started following (the classical Bug2 leave test, which the paper leaves implicit and which
guarantees a follower never loops around a static obstacle for ever).

:func:`escape` is the last resort of every planner: when no module proposes a safe move, pick
the collision-free move (or wait) that keeps the most room from the obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
import shapely

from planner_core.geometry.obstacles import Obstacles, repeated
from planner_core.paper.repair import repair, valid_moves
from planner_core.paper.sensors import bearing, gap_bearings, sense

_TURN = np.radians(15.0)  # heading increment when the preferred heading is blocked (Δ/2)
_LOOP_START = 10  # wall-following points that mark where an episode started
_ESCAPE_HORIZON = 6  # iterations of dynamic obstacles an escape move looks ahead


@dataclass(frozen=True)
class OdaConfig:
    """The ODA constants of a planner (its ``OdaParams`` and the common ``sensing_range`` and
    ``hard_margin``: :func:`planner_core.planners.params.oda_config`)."""

    n_sensors: int
    sensing_range: float
    ds: float
    ls_scale: float
    wall_distance: float
    memory_radius: float
    hard_margin: float


@dataclass
class WallFollowing:
    """State of one wall-following episode."""

    side: int  # +1: obstacle kept on the robot's right; −1: on its left
    hit_point: np.ndarray
    obstacle: int  # id of the obstacle being followed (at first the one that blocked the way)
    memory: list[np.ndarray] = field(default_factory=list)
    steps: int = 0
    flips: int = 0
    far: bool = False  # has the robot been well away from the hit point yet
    looped: bool = False  # came back round to the hit point: leave as soon as the way is clear
    lost: bool = False  # the followed obstacle is out of reach: the episode is over


def blocking_obstacle(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, cfg: OdaConfig) -> int | None:
    """The static obstacle sensed on the way to the goal within the sensing range, or ``None``.

    Only static obstacles start wall following: following the wall of a moving obstacle drags
    the robot along with it. Moving obstacles are left to LS, the one-step prediction of
    :func:`~planner_core.paper.repair.valid_moves` and :func:`escape`.

    The straight segment towards the goal, up to ``min(sr, |goal − p|)``, must keep ``ds`` from
    the obstacles (or the clearance the robot already has, when that is less: a robot close to
    a wall may still drive along or away from it). Of the obstacles that fail this, the one
    nearest the robot blocks.
    """
    d = goal - p
    dist = float(np.hypot(*d))
    if dist < 1e-12:
        return None
    end = p + d / dist * min(cfg.sensing_range, dist)
    _, around = view.near_segment(p, p, k, cfg.ds, dynamic=False)
    here = float(around.min()) if around.size else cfg.ds
    need = min(cfg.ds, 0.9 * here)
    ids, dists = view.near_segment(p, end, k, need, dynamic=False)
    hits = ids[dists < need]
    if hits.size <= 1:
        return int(hits[0]) if hits.size else None
    here_pt = shapely.Point(p)
    near = [float(shapely.distance(here_pt, view.obstacle(int(i), k))) for i in hits]
    return int(hits[int(np.argmin(near))])


def way_blocked(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, cfg: OdaConfig) -> bool:
    """Whether an obstacle is sensed on the way to the goal (see :func:`blocking_obstacle`)."""
    return blocking_obstacle(view, p, goal, k, cfg) is not None


def choose_side(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, cfg: OdaConfig) -> int:
    """Pick the wall-following side from the gap vector (Figure 8).

    Take the free gap nearest to the goal's bearing; if it lies counter-clockwise of the goal
    (a left turn) keep the obstacle on the right (+1), else on the left (−1).
    """
    reading = sense(view, p, k, cfg.n_sensors, cfg.sensing_range)
    gb = bearing(goal - p)
    free = np.nonzero(reading.vg)[0]
    if free.size == 0:
        return 1
    # Signed bearing difference in (−π, π]: positive = clockwise of the goal = a right turn.
    diff = np.mod(gap_bearings(cfg.n_sensors)[free] - gb + np.pi, 2 * np.pi) - np.pi
    best = free[np.argmin(np.abs(diff))]
    signed = np.mod(gap_bearings(cfg.n_sensors)[best] - gb + np.pi, 2 * np.pi) - np.pi
    return -1 if signed > 0 else 1


def _near_wall(view: Obstacles, p: np.ndarray, sr: float) -> bool:
    """Figure 10: the room boundary is within the sensing range."""
    r = view.room
    return bool(min(p[0] - r.xmin, r.xmax - p[0], p[1] - r.ymin, r.ymax - p[1]) <= sr)


def wall_follow(
    view: Obstacles, p: np.ndarray, k: int, state: WallFollowing, step: float, cfg: OdaConfig
) -> np.ndarray | None:
    """One wall-following move, or ``None`` when there is nothing to follow or no safe move."""
    # Follow the obstacle that blocked the way; one that comes nearer than the wall distance
    # is the wall the robot actually runs along now, and it stays the followed one (switching
    # back as soon as it is out of reach would bounce the robot between the two, as in a door).
    near = view.nearest_obstacle_point(p, k, cfg.wall_distance, dynamic=False)
    if near is not None:
        state.obstacle = near[2]
    else:
        near = view.nearest_obstacle_point(p, k, 3.0 * cfg.sensing_range, among={state.obstacle}, dynamic=False)
    if near is None:
        state.lost = True
        return None
    d, c, _ = near
    # Loop detection: back near where the episode started, after having been well away.
    start = np.asarray([state.hit_point, *state.memory[:_LOOP_START]])
    gone = float(np.hypot(*(start - p).T).min())
    # "Away" is relative to the step, so a loop round an obstacle smaller than the sensing
    # range is caught too.
    state.far = state.far or gone > 4.0 * step + 2.0 * cfg.memory_radius
    if state.far and gone < 2.0 * step + cfg.memory_radius:
        state.looped = True
    state.memory.append(p.copy())
    state.steps += 1
    q, h0 = _follow_heading(view, p, c, d, k, state.side, step, cfg)
    ahead = p + 2.0 * step * np.array([np.cos(h0), np.sin(h0)])
    into_wall = not bool(view.room.inside(ahead, cfg.ds)[0])
    if (q is None or into_wall) and _near_wall(view, p, cfg.sensing_range) and state.flips < 4:
        # Figure 11: the room boundary ends this way round the obstacle; go back the other way.
        state.side = -state.side
        state.flips += 1
        q2, _ = _follow_heading(view, p, c, d, k, state.side, step, cfg)
        if q2 is not None:
            return q2
    return q


def _follow_heading(
    view: Obstacles, p: np.ndarray, c: np.ndarray, d: float, k: int, side: int, step: float, cfg: OdaConfig
) -> tuple[np.ndarray | None, float]:
    """Try headings from the wall tangent outwards; return the move and the tangent heading."""
    theta_o = float(np.arctan2(c[1] - p[1], c[0] - p[0]))
    # Turn towards the wall when too far from it, away when too close (±45° at most).
    corr = np.clip((d - cfg.wall_distance) / cfg.wall_distance, -1.0, 1.0) * np.pi / 4
    h0 = theta_o + side * (np.pi / 2 - corr)
    turns = np.concatenate([np.arange(0, 13), -np.arange(1, 4)])
    headings = h0 + side * turns * _TURN
    qs = p + step * np.stack([np.cos(headings), np.sin(headings)], axis=1)
    ok = valid_moves(view, p, qs, k, cfg.hard_margin)
    here = float(view.point_clearance(p, k, cfg.ds)[0])
    roomy = view.segment_clearance(repeated(p, len(qs)), qs, k, cfg.ds) >= min(cfg.ds, 0.9 * here)
    good = np.nonzero(ok & roomy)[0]
    if good.size:
        return qs[good[0]], h0
    for i in range(len(qs)):
        r = repair(view, p, qs[i], k, cfg.ls_scale, cfg.ds)
        if r is not None and np.hypot(*(r - p)) > 0.05 * step and valid_moves(view, p, r, k, cfg.hard_margin)[0]:
            return r, h0
    return None, h0


def leave_ok(view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, state: WallFollowing, cfg: OdaConfig) -> bool:
    """Return to PSO–BA: way clear, not back over remembered points (Fig. 13), and progress."""
    if way_blocked(view, p, goal, k, cfg):
        return False
    dist = float(np.hypot(*(goal - p)))
    if not state.looped and dist >= float(np.hypot(*(goal - state.hit_point))) - 1e-9:
        return False
    if state.memory:
        mem = np.asarray(state.memory)
        # Points just passed are near p by construction; only older ones say "been there".
        old = mem[np.hypot(*(mem - p).T) > cfg.memory_radius + 2.0 * cfg.sensing_range / 5]
        if old.size:
            u = (goal - p) / max(dist, 1e-12)
            t = np.clip((old - p) @ u, 0.0, dist)
            off = np.hypot(*(old - (p + t[:, None] * u)).T)
            if np.any(off < cfg.memory_radius):
                return False
    return True


def escape(
    view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int, step: float, cfg: OdaConfig,
    last_move: np.ndarray | None = None,
) -> np.ndarray | None:
    """The safe move (or wait) that keeps the most room from obstacles, towards the goal.

    Candidates are waiting and moves of 1, ½ and ¼ step in 24 directions; only collision-free
    ones count. Each is judged by rolling it out: the robot keeps that velocity for
    ``_ESCAPE_HORIZON`` iterations (stopping where a static obstacle or wall would be hit), and
    the rollout's smallest clearance from the moving obstacles, one iteration ahead of each
    position, is the main score: a direction that leads out of a closing gap scores high, one
    that waits for the gap to close scores low. Room from static obstacles and walls, progress
    and how little it turns away from ``last_move`` (no zigzag) break ties.
    ``None`` only when every move, waiting included, would collide.
    """
    angles = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    qs = np.concatenate([p[None, :], *(p + f * step * dirs for f in (1.0, 0.5, 0.25))])
    ok = valid_moves(view, p, qs, k, cfg.hard_margin)
    if not ok.any():
        return None
    qs = qs[ok]
    cap = 3.0 * step + cfg.ds
    dyn = np.full(len(qs), cap)
    if view.n_dynamic:
        v = qs - p
        pos = qs.copy()
        for i in range(1, _ESCAPE_HORIZON + 1):
            dyn = np.minimum(dyn, view.dynamic_point_clearance(pos, k + i, cap))
            nxt = pos + v
            free = view.room.inside(nxt, cfg.ds) & (view.segment_clearance(pos, nxt, k + i, cfg.ds, dynamic=False) >= cfg.ds)
            # Where the rollout would hit a wall or a static obstacle, it stops there.
            pos = np.where(free[:, None], nxt, pos)
            v = np.where(free[:, None], v, 0.0)
    stat = np.minimum(view.point_clearance(qs, k, cap), cap)
    wall = np.minimum(view.room.wall_distance(qs), cap)
    progress = -np.hypot(*(qs - goal).T) / step
    score = 4.0 * dyn / cap + 1.0 * stat / cap + 0.5 * wall / cap + 0.1 * progress
    if last_move is not None and np.hypot(*last_move) > 1e-12:
        d = qs - p
        moving = np.hypot(*d.T) > 1e-12
        turn = np.abs(np.arctan2(last_move[0] * d[:, 1] - last_move[1] * d[:, 0], d @ last_move))
        score -= np.where(moving, 0.3 * turn / np.pi, 0.0)
    return cast("np.ndarray", qs[int(np.argmax(score))])


def comfortable(view: Obstacles, qs: np.ndarray, k: int, cfg: OdaConfig, horizon: int = 3) -> np.ndarray:
    """Whether each end point keeps ``ds`` from the dynamic obstacles over the next iterations."""
    return view.dynamic_clear(qs, k + 1, k + horizon, cfg.ds)
