"""Target prediction from observed positions only (the chaser does not know the target's goal).

The motion model is a constant turn rate and velocity (CTRV) estimated over a short window of
the target's observed positions, rolled out *inside what the chaser knows*: a predicted step
that would run into a known static obstacle (or a room wall) is turned, by the smallest angle
that clears it, to run along that obstacle. So in a corridor the prediction follows the
corridor instead of a straight line through its walls, which is what a target steering round
obstacles does (the paper's target follows walls, §5.2).

* speed: the median of the last ``window`` observed step lengths (a half step while following a
  wall is not taken for a stop);
* heading: the last observed displacement;
* turn rate: kept only when the heading changes over the window agree in sign (a wiggle is not
  a turn). The ratio of successive changes r (their median, in [0, 1]) tells an arc (r ≈ 1)
  from a target straightening out along a wall (r ≈ ½: the paper's target does that, e.g. in
  the random suite's open-0005 its heading changes by 12.7°, 6.4°, 3.1°, 1.5° as it lines up
  with a wall): the next turn is the last one times r, capped at ``MAX_TURN``, and it shrinks by
  min(r, ``TURN_DECAY``) per predicted iteration (a turn seen now does not last for ever).
  Measured on the random suite (map, 60 chases): six captures sooner, none later, than with
  the window's mean turn decaying by ``TURN_DECAY`` (which over-turns a straightening target);
* a predicted step blocked by a known obstacle turns by the smallest angle that clears it (in
  15° steps, the side it is already turning first) and goes on that way: it slides along an
  oblique wall and follows a corridor. When that turn exceeds ``MAX_DEFLECTION`` (a corridor's
  end, a wall met head-on, a junction), the way the target goes is not in its past: it is
  predicted to stop there, so the chaser heads for where the target's future branches instead
  of betting on one branch. Measured on the random suite's mazes (map, straight-step
  variant): worst capture ratio 1.36 with this rule; 1.74 when the prediction instead tried
  its old bearing again after each slide and stopped only where both sides needed about the
  same turn (it bets on a branch); 1.58 with no fork rule at all;
* a wall met head-on is a fork too (``predict``'s ``head_on_fork``): a step blocked straight
  ahead whose smallest clearing turn clears mirrored too, of a target observed not turning
  (``HEAD_ON_TURN``), is predicted to stop there. Without it the 15° turns creep up to the wall
  and slide off along it the side the sign of a negligible turn picks, and that side can flip
  from one iteration to the next. ``predictive`` uses it under ``sensors`` only: under ``map``
  it measured no better (the paper scenario's ``predictive-pso-ba`` one iteration later on 9
  of 10 seeds), nor did sliding off towards the target's preferred heading (no capture
  changed);
* with fewer than two observations, or a target that has not moved, the target is predicted
  still; but before its first move could be seen (the chaser's first move) the chaser heads
  where a prior over the target's unknown heading points (:func:`first_aim`), not at the
  target, since heading straight at it is a bet that it stays.

The rollout is a numba kernel over the known obstacles' edges (:func:`static_edges`), so a
prediction of a few hundred iterations costs well under a millisecond on the suites' maps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numba import njit

from planner_core.geometry.obstacles import Room
from planner_core.geometry.segment_visibility import pack, seg_dist2

__all__ = ["Motion", "branches", "estimate_motion", "first_aim", "fork", "free_heading", "predict", "prior_meetings", "room_exit", "static_edges",
           "warm_up", "weighted_heading"]

WINDOW = 5  # observed displacements the motion is estimated over
MAX_TURN = math.radians(20.0)  # the largest turn rate believed, per iteration
TURN_DECAY = 0.9  # a predicted turn rate shrinks by this factor per iteration
#: a predicted step that must turn more than this to clear a known obstacle is a fork (a
#: corridor's end, a junction): which way the target goes is not in its past, so it is
#: predicted to stop there, where its future branches
MAX_DEFLECTION = math.radians(50.0)
#: a predicted step blocked straight ahead, of a target observed turning by at most this per
#: iteration, whose smallest clearing turn clears mirrored too, has met a wall head-on: a fork
HEAD_ON_TURN = math.radians(1.0)
#: the way the target wants to go (:func:`free_heading`): a step is in the open when both its
#: ends are FREE_CLEARANCE target steps from everything known, and the heading counts when
#: FREE_RUN such steps in a row turn by at most FREE_STRAIGHT each (a target weaving round
#: moving obstacles or curving off a wall is not going straight for anything), among its last
#: FREE_BACK steps. A prediction takes that heading again when it runs more than PREFER_OFF off
#: it and PREFER_AHEAD steps that way are clear. Measured (random suite, ``map``, 60 chases ×
#: 6 seeds, against no preferred heading): with 9 target steps of clearance and runs of 3, 14
#: chases sooner and 10 later (407 iterations fewer in all); 4 steps of clearance and single
#: steps, 16 sooner and 27 later; 12 steps, 11 sooner and 9 later, two worst cases not rescued.
PREFER_OFF = math.radians(65.0)
PREFER_AHEAD = 3
FREE_CLEARANCE = 9.0
FREE_BACK = 400
FREE_RUN = 3
FREE_STRAIGHT = math.radians(5.0)
#: a way on from a fork (:func:`branches`) gets at least this many steps from it
WAY_MIN_STEPS = 3
#: the first move's prior (:func:`first_aim`): the target's assumed speed as a fraction of the
#: chaser's step, and the number of headings averaged over
PRIOR_SPEED = 0.6
PRIOR_HEADINGS = 72
_DEFLECTIONS = np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90,
                           105, -105, 120, -120, 135, -135, 150, -150, 165, -165, 180])


@dataclass(frozen=True)
class Motion:
    """The target's estimated motion: where it is, how fast, which way, turning how fast."""

    position: np.ndarray
    speed: float
    heading: float
    turn: float
    #: the factor the turn rate shrinks by per iteration (estimated; TURN_DECAY at most)
    decay: float = TURN_DECAY
    #: the heading of the target's last straight run in the open (:func:`free_heading`; NaN:
    #: none), the way it wants to go while it slides along an obstacle
    prefer: float = math.nan


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _median(x: np.ndarray) -> float:
    """``np.median`` of a few finite values (the same number: the middle one, or the two
    middle ones' sum halved), without its overhead (most of an estimate's cost)."""
    v = sorted(x.tolist())
    m = len(v) // 2
    return float(v[m]) if len(v) % 2 else (v[m - 1] + v[m]) / 2.0


def estimate_motion(track: np.ndarray, window: int = WINDOW) -> Motion:
    """CTRV estimate from the last ``window`` displacements of ``track`` (see module doc)."""
    track = np.asarray(track, dtype=float).reshape(-1, 2)
    last = track[-1].copy()
    if len(track) < 2:
        return Motion(last, 0.0, 0.0, 0.0)
    d = np.diff(track[-(window + 1):], axis=0)
    n = np.hypot(*d.T)
    moving = n > 1e-12
    if not moving[-1]:
        return Motion(last, 0.0, 0.0, 0.0)
    speed = _median(n[moving])
    h = np.arctan2(d[moving, 1], d[moving, 0])
    turn, decay = 0.0, TURN_DECAY
    if len(h) >= 3:
        dh = _wrap(np.diff(h))
        if np.all(dh > 0) or np.all(dh < 0):
            # how the turn changes from one iteration to the next: about 1 on an arc, about ½
            # where the target straightens out along a wall (module doc); the next turn is
            # the last one times that ratio
            r = min(max(_median(dh[1:] / dh[:-1]), 0.0), 1.0)
            decay = min(r, TURN_DECAY)
            turn = float(np.clip(dh[-1] * r, -MAX_TURN, MAX_TURN))
    return Motion(last, speed, float(h[-1]), turn, decay)


def first_aim(p: np.ndarray, target: np.ndarray, room: Room, step: float, radius: float,
              speed: float = PRIOR_SPEED, n: int = PRIOR_HEADINGS) -> np.ndarray:
    """Where to head before the target has been seen to move (the chaser's first move).

    The target's heading is not observed yet. Its goal is equally likely anywhere in the room,
    so a heading θ is likelier the more room lies that way: weight R(θ)², R the distance from
    the target to the room's walls along θ (the area of the room's sector that way). For each
    of ``n`` headings, the straight-line meeting point M(θ) of a target driving that way at
    ``speed`` × ``step`` (a slower target: one the chaser can catch) with a chaser at ``p``
    moving ``step`` per iteration (capture within ``radius``), capped where the target would
    reach the wall. The first step that loses least progress towards the meeting point in
    expectation points along the weighted mean of the unit vectors p → M(θ) (the loss of a
    step at angle φ off is step · (1 − cos φ)); returned is the point that far along it as
    the weighted mean distance p → M(θ), kept in the room. In the middle of a square room it
    points at the target (and lies beyond it); next to a wall it leans into the room. It
    knows no obstacles: the caller checks the point against what it knows.
    Measured on the random suite (map, 60 chases, after the turn-decay change): 28 chases at a
    capture ratio ≤ 1.01 instead of 26, mean 1.026 → 1.025, worst 1.32 → 1.29 (the median
    unchanged at 1.012); an assumed speed of 0.5 or 0.7 gave the same median and count and a
    mean within 0.0005 (not tuned further).
    """
    m, w = prior_meetings(p, target, room, step, radius, speed, n)
    p = np.asarray(p, dtype=float)
    if not len(w):
        return np.asarray(target, dtype=float).copy()
    dm = m - p
    u = weighted_heading(dm, w)
    if u is None:
        return np.asarray(target, dtype=float).copy()
    q = p + u * float((w * np.hypot(*dm.T)).sum() / w.sum())
    return np.array([min(max(q[0], room.xmin), room.xmax), min(max(q[1], room.ymin), room.ymax)])


def weighted_heading(d: np.ndarray, w: np.ndarray) -> np.ndarray | None:
    """The unit vector along Σ wᵢ dᵢ / |dᵢ| over the rows of ``d`` (n, 2) longer than 1e-12:
    the first step that loses least progress in expectation towards points that far and that
    way with weights ``w`` (:func:`first_aim`). ``None`` when no row is that long or they cancel."""
    dist = np.hypot(*d.T)
    ok = dist > 1e-12
    if not ok.any():
        return None
    mean = (w[ok, None] * d[ok] / dist[ok, None]).sum(axis=0)
    norm = float(np.hypot(*mean))
    if norm < 1e-12:
        return None
    return cast("np.ndarray", mean / norm)


def prior_meetings(p: np.ndarray, target: np.ndarray, room: Room, step: float, radius: float,
                   speed: float = PRIOR_SPEED, n: int = PRIOR_HEADINGS) -> tuple[np.ndarray, np.ndarray]:
    """:func:`first_aim`'s straight-line meeting points M(θ) for ``n`` headings of the target,
    (n, 2), and their weights R(θ)² (n,), 0 for a heading with no room ahead; both empty when
    no heading has room (or ``step`` is not positive)."""
    if not 0.0 < speed < 1.0:
        raise ValueError(f"speed: {speed} is not in (0, 1) (a fraction of the chaser's step)")
    p = np.asarray(p, dtype=float)
    t0 = np.asarray(target, dtype=float)
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    reach = room_exit(room, t0, u)
    w = reach * reach
    if not np.any(w > 0.0) or step <= 0.0:
        return np.zeros((0, 2)), np.zeros(0)
    v = speed * step
    # |t0 + u v t − p| = step · t + radius: a quadratic in t with a < 0 (the target is slower),
    # so exactly one root is ≥ 0 when the target is not yet captured
    d = t0 - p
    a = v * v - step * step
    b = 2.0 * v * (u @ d) - 2.0 * step * radius
    c = float(d @ d) - radius * radius
    t = (-b - np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))) / (2.0 * a)
    t = np.clip(t, 0.0, reach / v)
    return t0 + u * (v * t)[:, None], w


def room_exit(room: Room, a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """How far each ray from ``a`` (in the room) along the unit vectors ``u`` ((n, 2)) runs
    before it leaves the room, (n,)."""
    u = np.asarray(u, dtype=float).reshape(-1, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        rx = np.where(u[:, 0] > 1e-12, (room.xmax - a[0]) / u[:, 0],
                      np.where(u[:, 0] < -1e-12, (room.xmin - a[0]) / u[:, 0], np.inf))
        ry = np.where(u[:, 1] > 1e-12, (room.ymax - a[1]) / u[:, 1],
                      np.where(u[:, 1] < -1e-12, (room.ymin - a[1]) / u[:, 1], np.inf))
    return np.asarray(np.maximum(np.minimum(rx, ry), 0.0), dtype=float)


def static_edges(geoms: Sequence[object]) -> np.ndarray:
    """Every edge of the known static obstacles' rings, (n, 4) as x0, y0, x1, y1."""
    return pack(geoms)[2]


@njit(cache=True)
def _crosses(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float) -> bool:
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    return ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0))


@njit(cache=True)
def _clear(x: float, y: float, nx: float, ny: float, edges: np.ndarray, margin: float, m2: float,
           x0: float, y0: float, x1: float, y1: float) -> bool:
    """Whether the step (x, y) → (nx, ny) stays ``margin`` inside the room, crosses no edge and
    ends at least ``margin`` from every edge."""
    if nx < x0 + margin or nx > x1 - margin or ny < y0 + margin or ny > y1 - margin:
        return False
    for e in range(edges.shape[0]):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        # cheap box rejection before the exact tests
        if (min(ax, bx) > max(x, nx) + margin or max(ax, bx) < min(x, nx) - margin
                or min(ay, by) > max(y, ny) + margin or max(ay, by) < min(y, ny) - margin):
            continue
        if seg_dist2(nx, ny, ax, ay, bx, by) < m2 or _crosses(x, y, nx, ny, ax, ay, bx, by):
            return False
    return True


@njit(cache=True)
def _rollout(x: float, y: float, speed: float, heading: float, turn: float, horizon: int,
             edges: np.ndarray, margin: float, x0: float, y0: float, x1: float, y1: float,
             deflections: np.ndarray, decay: float, max_deflection: float, prefer: float,
             prefer_off: float, prefer_ahead: int, head_on: bool) -> np.ndarray:
    out = np.empty((horizon + 1, 2))
    out[0, 0], out[0, 1] = x, y
    m2 = margin * margin
    want = not math.isnan(prefer)
    for t in range(1, horizon + 1):
        heading += turn
        turn *= decay
        if want and math.cos(heading - prefer) < math.cos(prefer_off):
            # sliding along an obstacle away from the way it wants to go: it takes that way
            # again where the way is open (past the obstacle's end), as a wall follower does
            cx, cy, ok = x, y, True
            for _ in range(prefer_ahead):
                nx = cx + speed * math.cos(prefer)
                ny = cy + speed * math.sin(prefer)
                if not _clear(cx, cy, nx, ny, edges, margin, m2, x0, y0, x1, y1):
                    ok = False
                    break
                cx, cy = nx, ny
            if ok:
                heading, turn, want = prefer, 0.0, False
        moved = False
        for j in range(deflections.shape[0]):
            # the smallest turn that clears (towards the side it is already turning first)
            dj = deflections[j] if turn >= 0.0 else -deflections[j]
            h = heading + dj
            nx = x + speed * math.cos(h)
            ny = y + speed * math.sin(h)
            if _clear(x, y, nx, ny, edges, margin, m2, x0, y0, x1, y1):
                fork_here = abs(dj) > max_deflection + 1e-9
                if head_on and dj != 0.0 and not fork_here:
                    # blocked straight ahead, by a target seen not turning: when the mirrored
                    # turn clears as well, the wall is met head-on, a fork (module doc)
                    mx = x + speed * math.cos(heading - dj)
                    my = y + speed * math.sin(heading - dj)
                    fork_here = _clear(x, y, mx, my, edges, margin, m2, x0, y0, x1, y1)
                if not fork_here:
                    x, y, heading = nx, ny, h
                    moved = True
                break  # a bigger turn is a fork (module doc): stop here
        if not moved:
            # at a fork or boxed in, as far as the chaser knows: predicted to stop there
            out[t:, 0], out[t:, 1] = x, y
            break
        out[t, 0], out[t, 1] = x, y
    return out


def predict(motion: Motion, horizon: int, room: Room, edges: np.ndarray, margin: float, *,
            head_on_fork: bool = False) -> np.ndarray:
    """The target's predicted positions 0..horizon iterations ahead, (horizon + 1, 2).

    Each predicted step keeps ``margin`` from the known obstacles' ``edges`` and the room's
    walls, turning along them when the motion model would run into them (module doc).
    ``head_on_fork``: a wall met head-on by a target observed turning by at most
    ``HEAD_ON_TURN`` per iteration is a fork (false: the prediction slides off it the side the
    turn's sign picks).
    """
    p = motion.position
    if motion.speed <= 0.0 or horizon <= 0:
        return np.repeat(p[None, :], horizon + 1, axis=0)
    # the start itself may be closer than the margin to a wall (the target hugs it): never
    # demand more than the target has
    return _rollout(float(p[0]), float(p[1]), float(motion.speed), float(motion.heading), float(motion.turn),
                    int(horizon), np.ascontiguousarray(edges, dtype=np.float64), float(margin),
                    room.xmin, room.ymin, room.xmax, room.ymax, _DEFLECTIONS, float(motion.decay), MAX_DEFLECTION,
                    float(motion.prefer), PREFER_OFF, PREFER_AHEAD,
                    bool(head_on_fork) and abs(float(motion.turn)) <= HEAD_ON_TURN)


@njit(cache=True)
def _free_heading(track: np.ndarray, edges: np.ndarray, clearance: float, x0: float, y0: float, x1: float,
                  y1: float, back: int, run: int, straight: float) -> float:
    c2 = clearance * clearance
    n = track.shape[0]
    count, newest, last = 0, math.nan, math.nan
    for i in range(n - 1, max(n - 1 - back, 0), -1):
        ax, ay, bx, by = track[i - 1, 0], track[i - 1, 1], track[i, 0], track[i, 1]
        if ax == bx and ay == by:
            continue
        free = (min(ax, bx) - x0 >= clearance and x1 - max(ax, bx) >= clearance
                and min(ay, by) - y0 >= clearance and y1 - max(ay, by) >= clearance)
        if free:
            for e in range(edges.shape[0]):
                ex, ey, fx, fy = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
                if (min(ex, fx) > max(ax, bx) + clearance or max(ex, fx) < min(ax, bx) - clearance
                        or min(ey, fy) > max(ay, by) + clearance or max(ey, fy) < min(ay, by) - clearance):
                    continue
                if seg_dist2(ax, ay, ex, ey, fx, fy) < c2 or seg_dist2(bx, by, ex, ey, fx, fy) < c2:
                    free = False
                    break
        if not free:
            count = 0
            continue
        h = math.atan2(by - ay, bx - ax)
        if count > 0 and math.cos(h - last) < math.cos(straight):
            count, newest = 0, math.nan
        if count == 0:
            newest = h
        count += 1
        last = h
        if count >= run:
            return newest
    return math.nan


def free_heading(track: np.ndarray, edges: np.ndarray, room: Room, clearance: float, back: int = FREE_BACK,
                 run: int = FREE_RUN) -> float:
    """The heading of the newest of the target's last ``run`` observed steps in a row taken at
    least ``clearance`` from every known obstacle and wall (both ends of each), each turning by
    at most ``FREE_STRAIGHT``, among its last ``back`` steps; NaN when there are none.

    A target that drives to a goal goes straight for it in the open and slides along what is
    in its way: the heading it had in the open is the way it wants to go, which it takes again
    once past the obstacle's end (:func:`predict`)."""
    t = np.ascontiguousarray(np.asarray(track, dtype=np.float64).reshape(-1, 2))
    if len(t) < 2:
        return math.nan
    return float(_free_heading(t, np.ascontiguousarray(edges, dtype=np.float64).reshape(-1, 4), float(clearance),
                               room.xmin, room.ymin, room.xmax, room.ymax, int(back), int(run), FREE_STRAIGHT))


def fork(pts: np.ndarray) -> int | None:
    """The index where a moving prediction stopped at a fork (:func:`predict`: the first point
    the rollout did not leave), or None when it moves to its horizon."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return None
    still = np.all(pts[1:] == pts[:-1], axis=1)
    if not still.any():
        return None
    k = int(np.argmax(still))
    return k if k >= 1 else None


def branches(pts: np.ndarray, speed: float, room: Room, edges: np.ndarray, margin: float,
             turns: Sequence[float] = (math.pi / 2.0, -math.pi / 2.0), *, head_on_fork: bool = False) -> list[np.ndarray]:
    """The ways on from where the prediction ``pts`` stopped at a fork: for each of ``turns``
    off the heading it arrived with, the same rollout from the fork that way (it takes the
    smallest further turn, up to ``MAX_DEFLECTION``, that clears), appended to ``pts`` up to
    the fork; each (len(pts), 2). A way the rollout cannot take ``WAY_MIN_STEPS`` steps from the
    fork along is left out, as is
    one that runs within a step of another (the same corridor). Empty when ``pts`` does not
    stop at a fork."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    k = fork(pts)
    if k is None or speed <= 0.0:
        return []
    f, d = pts[k], pts[k] - pts[k - 1]
    heading = math.atan2(float(d[1]), float(d[0]))
    out: list[np.ndarray] = []
    rest = len(pts) - 1 - k
    for turn in turns:
        way = predict(Motion(f.copy(), speed, heading + float(turn), 0.0), rest, room, edges, margin,
                      head_on_fork=head_on_fork)
        # a way on goes somewhere: a sidestep that stops at once (a dead end's width) is not one
        if rest < 1 or float(np.max(np.hypot(*(way - f).T))) < WAY_MIN_STEPS * speed:
            continue
        if any(float(np.hypot(*(way[1] - o[k + 1]))) < speed for o in out):
            continue
        out.append(np.concatenate([pts[:k], way]))
    return out


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) the rollout kernel."""
    edges = np.array([[1.0, -1.0, 1.0, 1.0]])
    predict(Motion(np.zeros(2), 1.0, 0.0, 0.0, prefer=0.5), 2, Room(-5.0, -5.0, 5.0, 5.0), edges, 0.1)
    free_heading(np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]), edges, Room(-5.0, -5.0, 5.0, 5.0), 0.1)
