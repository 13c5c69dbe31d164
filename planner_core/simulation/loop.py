"""The chase loop (docs/scenario.md#words): dynamic obstacles move, then both robots plan and move.

Each robot is driven by the planner its settings name (:mod:`planner_core.planners.registry`; by
default the paper's PSO–BA + LS + ODA of :mod:`planner_core.paper.method`). Whatever proposes a move,
it is emitted only if :func:`~planner_core.paper.repair.valid_moves` holds on what the planner knows.

The loop owns the truth (:class:`~planner_core.world.truth.World`); planners never see it. Each robot
has an :class:`~planner_core.world.observer.Observer` that, every iteration, gives its planner's
:class:`~planner_core.world.view.View` only what docs/knowledge.md allows (its own positions, the
target's observed positions for the chaser, the static obstacles per ``planner.knowledge``, the
moving obstacles where they are now). The first observation is of iteration 0, so a planner
has two observations of every moving obstacle it sees from the start when it first moves. The
target's goal is its own: the current waypoint of its course (:class:`Course`: ``target.route``
in order, then ``target.goal``, round again with ``target.loop``), or, with ``target.track``,
no planner at all until the track's last point; the chaser's goal is the target's position at
the start of the iteration (both robots decide on the same state of the world). Every move is executed
as emitted and checked against the truth by the metrics: a collision is counted, never hidden.

The loop trusts no planner (docs/plugins.md, :func:`checked_move`): a move that is not a finite point,
is longer than the robot's step (beyond rounding) or outside the room, or an exception raised by
a planner (its constructor, ``warm_up`` or ``plan``), ends the run ``failed`` with a one-line
``error`` naming the robot, the planner, the iteration and the cause; the process lives on.
"""

from __future__ import annotations

import gc
import hashlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner_core.documents import Result, Scenario, parse_scenario
from planner_core.documents.shapes import Room
from planner_core.errors import Cancelled
from planner_core.planners.registry import check_scenario, make_planner, settings_as_run, warm_up
from planner_core.simulation.metrics import robot_metrics
from planner_core.world.observer import Observer
from planner_core.world.truth import World


@dataclass(frozen=True)
class Progress:
    """What a ``callback`` receives after every iteration."""

    iteration: int
    max_iterations: int
    target: tuple[float, float]
    chaser: tuple[float, float]
    modes: dict[str, str]
    offsets: list[list[float]]


#: A route's waypoint counts as reached within this fraction of the target's step. The paper's
#: planner lands on a goal exactly once it is within a step and the way is clear; the slack
#: lets a planner that stops near a point, or a target pushed aside by a moving obstacle, go on.
WAYPOINT_TOLERANCE = 0.5

#: The mode of a target's move taken from its recorded track.
TRACK = "track"


class Course:
    """The target's goals in turn: its route's waypoints, then its goal; with ``loop``, back to
    the first waypoint and round again, for ever. Without a route it is the goal alone."""

    def __init__(self, route: Sequence[Sequence[float]], goal: Sequence[float], loop: bool, step: float) -> None:
        """The course of a target with ``route``, ``goal``, ``loop`` and ``step`` (docs/scenario.md)."""
        self.points = [np.asarray(p, dtype=float) for p in route] + [np.asarray(goal, dtype=float)]
        self.loop = bool(loop) and len(self.points) > 1
        self.tolerance = WAYPOINT_TOLERANCE * float(step)
        self.index = 0

    @property
    def current(self) -> np.ndarray:
        """The point the target heads for now."""
        return self.points[self.index]

    def goal_at(self, p: np.ndarray) -> np.ndarray:
        """The goal to hand the target's planner at position ``p``: the first point of the course
        from the current one on that ``p`` has not reached (the last one is kept, unless looping)."""
        for _ in range(len(self.points)):  # every point within reach at once: stop after one round
            last = self.index == len(self.points) - 1
            if (last and not self.loop) or float(np.hypot(*(p - self.current))) > self.tolerance:
                break
            self.index = (self.index + 1) % len(self.points)
        return self.current


def _rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The target's and the chaser's random streams, each seeded by a one-way hash (SHA-256) of
    the scenario's seed and the robot's role. A planner's generator holds only its own hash
    words (spec §9): unlike spawned children of one SeedSequence (whose entropy is the seed and
    whose sibling is one spawn key away), neither robot can rebuild the other's stream from
    what it is given."""
    out = []
    for robot in ("target", "chaser"):
        digest = hashlib.sha256(f"pathchase.rng/{robot}/{int(seed)}".encode()).digest()
        # the eight little-endian 32-bit words as a uint32 array: the entropy SeedSequence makes
        # of a list of those eight ints, without its per-int conversion
        words = np.frombuffer(digest, dtype="<u4").astype(np.uint32)
        out.append(np.random.default_rng(np.random.SeedSequence(words)))
    return out[0], out[1]


#: How far beyond its step a move may be, relative to the step: rounding, not a longer move.
STEP_ROUNDING = 1e-9


class PlannerFault(Exception):
    """A planner broke the contract of docs/plugins.md: the run ends ``failed`` with this message."""


def _raised(name: str, exc: BaseException) -> str:
    """What a planner's exception ends the run with: who, and what it raised, on one line."""
    return f"{name}: raised {type(exc).__name__}: {' '.join(str(exc).split())}"


def _a(kind: str) -> str:
    """``kind`` with its indefinite article: "an int", "an ndarray" (said en-dee), "a tuple"."""
    return f"{'an' if kind[:1] in 'aeiou' or kind == 'ndarray' else 'a'} {kind}"


def _what(answer: Any) -> str:
    """A planner's answer, described in a few words for an error message."""
    if isinstance(answer, (tuple, list)):
        return f"{_a(type(answer).__name__)} of {len(answer)}"
    shape = getattr(answer, "shape", None)
    return _a(type(answer).__name__) + (f" of shape {tuple(shape)}" if shape is not None else "")


def checked_move(who: str, algorithm: str, k: int, planner: Any, view: Any, p: np.ndarray, goal: np.ndarray,
                 step: float, room: Room,
                 passed: tuple[type[BaseException], ...] = (KeyboardInterrupt,)) -> tuple[np.ndarray | None, str]:
    """The planner's answer at iteration ``k``, trusted only once checked: a finite point of
    shape (2,) within ``step`` of ``p`` (beyond rounding) and inside the room, or ``None``.
    Anything else, or an exception, is a :class:`PlannerFault` naming planner, iteration and cause
    (except ``passed``, not the planner's doing, which are raised as they are)."""
    name = f'{who} planner "{algorithm}" at iteration {k}'
    try:
        # copies: the simulation's own arrays (the target's true position is the chaser's goal)
        # are never the planner's to change in place
        answer = planner.plan(view, p.copy(), goal.copy(), k)
    except passed:
        raise
    except BaseException as exc:  # a planner (a plugin's) may raise anything, sys.exit() too; the run, not the process, ends
        raise PlannerFault(_raised(name, exc)) from exc
    if not (isinstance(answer, (tuple, list)) and len(answer) == 2):
        raise PlannerFault(f"{name}: plan returned {_what(answer)}, not a (move, mode) pair")
    q, mode = answer
    if q is None:
        return None, str(mode)
    try:
        # a copy: the path keeps this point though the planner may reuse (and refill) its array
        move = np.array(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlannerFault(f"{name}: the move is not a point ({type(exc).__name__}: {exc})") from None
    if move.shape != (2,):
        raise PlannerFault(f"{name}: the move has shape {move.shape}, not (2,)")
    if not np.all(np.isfinite(move)):
        raise PlannerFault(f"{name}: the move {move.tolist()} is not finite")
    length = float(np.hypot(*(move - p)))
    if length > step * (1.0 + STEP_ROUNDING):
        raise PlannerFault(f"{name}: the move is {length:.6g} long, longer than the step {step:g}")
    if not (room.xmin <= move[0] <= room.xmax and room.ymin <= move[1] <= room.ymax):
        raise PlannerFault(f"{name}: the move {move.tolist()} is outside the room")
    if not isinstance(mode, str):
        raise PlannerFault(f"{name}: the mode is {_a(type(mode).__name__)}, not a string")
    return move, mode


def run(
    scenario: Scenario | Mapping[str, Any] | str | bytes,
    *,
    callback: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    interrupts: tuple[type[BaseException], ...] = (),
) -> Result:
    """Run one chase and return the ``pathchase.result/1`` document as a :class:`Result`.

    Deterministic: the same scenario and seed give the same result, bit for bit (apart from
    ``elapsed_s``).

    Args:
        scenario: a validated :class:`Scenario`, or a ``pathchase.scenario/1`` document (a
            mapping, or its JSON text) to validate first.
        callback: called after every iteration with a :class:`Progress` (the iteration, both
            robots' positions and modes, the moving obstacles' offsets).
        should_stop: polled before every iteration; when it returns true the run stops.
        interrupts: exceptions that are not a planner's fault although they may be raised
            while a planner's code runs (a host's time limit, raised from a signal handler):
            they leave ``run`` as they are instead of ending the run ``failed``.

    Returns:
        The result document: ``outcome`` ``"captured"``, ``"timeout"`` (``max_iterations``
        reached) or ``"failed"`` (a robot had no collision-free move, or its planner broke the
        contract of docs/plugins.md; ``error`` says which),
        the trajectories, modes and metrics.

    Raises:
        ScenarioError: the document is invalid (every offending field named).
        Cancelled: ``should_stop`` returned true.
        BaseException: one of ``interrupts``.
    """
    sc = scenario if isinstance(scenario, Scenario) else parse_scenario(scenario)
    c_params, t_params = check_scenario(sc)  # the planners' own settings (bad input raises ScenarioError)
    passed: tuple[type[BaseException], ...] = (KeyboardInterrupt, *interrupts)  # not the planner's doing
    fault: str | None = None
    for who, algorithm in (("target", sc.target_planner.algorithm), ("chaser", sc.planner.algorithm)):
        try:
            warm_up({algorithm})  # JIT: once per process, not run time
        except passed:
            raise
        except BaseException as exc:  # a planner's own warm_up is a planner's code too
            fault = fault or _raised(f'{who} planner "{algorithm}" at iteration 0', exc)
    t0 = time.perf_counter()
    world = World.from_scenario(sc)
    t_rng, c_rng = _rngs(int(sc.seed))
    tp = np.asarray(sc.target.start, dtype=float)
    cp = np.asarray(sc.chaser.start, dtype=float)
    course = Course(sc.target.route, sc.target.goal, sc.target.loop, sc.target.step)
    track = np.asarray(sc.target.track, dtype=float).reshape(-1, 2)
    echo = sc.model_copy(update={"planner": settings_as_run(sc.planner, c_params),
                                 "target_planner": settings_as_run(sc.target_planner, t_params)})
    room = sc.room
    t_step, c_step = float(sc.target.step), float(sc.chaser.step)
    t_alg, c_alg = sc.target_planner.algorithm, sc.planner.algorithm
    t_path, c_path = [tp], [cp]
    t_modes: list[str] = []
    c_modes: list[str] = []
    outcome, error, capture = "timeout", None, None
    if fault is not None:
        return _failed(echo, world, t_path, c_path, t_modes, c_modes, t0, fault)
    try:
        target = make_planner(sc.target_planner, t_step, tp.copy(), course.current.copy(), t_rng, params=t_params)
    except passed:
        raise
    except BaseException as exc:  # a planner's constructor is a planner's code too
        return _failed(echo, world, t_path, c_path, t_modes, c_modes, t0,
                       _raised(f'target planner "{t_alg}" at iteration 0', exc))
    try:
        chaser = make_planner(sc.planner, c_step, cp.copy(), tp.copy(), c_rng, chaser=True,
                              capture_radius=float(sc.capture_radius), params=c_params)
    except passed:
        raise
    except BaseException as exc:
        return _failed(echo, world, t_path, c_path, t_modes, c_modes, t0,
                       _raised(f'chaser planner "{c_alg}" at iteration 0', exc))
    t_obs = Observer(world, sc.target_planner.knowledge, sc.target_planner.sensing_range)
    c_obs = Observer(world, sc.planner.knowledge, sc.planner.sensing_range, chaser=True)
    t_obs.observe(0, tp)
    c_obs.observe(0, cp, tp)
    radius = float(sc.capture_radius)
    if np.hypot(*(cp - tp)) <= radius:
        outcome, capture = "captured", 0
    k = 0
    while outcome == "timeout" and k < sc.max_iterations:
        if should_stop is not None and should_stop():
            raise Cancelled(f"run cancelled before iteration {k + 1}")
        k += 1
        t_view = t_obs.observe(k, tp)  # observed even along a track: its planner takes over at the end
        try:
            if k <= len(track):
                tq, tm = track[k - 1].copy(), TRACK
            else:
                tq, tm = checked_move("target", t_alg, k, target, t_view, tp, course.goal_at(tp), t_step, room, passed)
            cq, cm = checked_move("chaser", c_alg, k, chaser, c_obs.observe(k, cp, tp), cp, tp, c_step, room, passed)
        except PlannerFault as fault:
            outcome, error = "failed", str(fault)
            k -= 1
            break
        if tq is None or cq is None:
            who = "target" if tq is None else "chaser"
            outcome = "failed"
            error = f"{who}: no collision-free move at iteration {k} (boxed in by obstacles)"
            k -= 1
            break
        tp, cp = tq, cq
        t_path.append(tp)
        c_path.append(cp)
        t_modes.append(tm)
        c_modes.append(cm)
        if np.hypot(*(cp - tp)) <= radius:
            outcome, capture = "captured", k
        if callback is not None:
            callback(
                Progress(
                    iteration=k,
                    max_iterations=int(sc.max_iterations),
                    target=(float(tp[0]), float(tp[1])),
                    chaser=(float(cp[0]), float(cp[1])),
                    modes={"target": tm, "chaser": cm},
                    offsets=world.offset(k).tolist(),
                )
            )
    return _result(echo, world, k, outcome, capture, error, t_path, c_path, t_modes, c_modes, t0)


def _failed(sc: Scenario, world: World, t_path: list[np.ndarray], c_path: list[np.ndarray], t_modes: list[str],
            c_modes: list[str], t0: float, error: str) -> Result:
    return _result(sc, world, 0, "failed", None, error, t_path, c_path, t_modes, c_modes, t0)


@contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector held off for the block. A result is one burst of new lists
    and tuples of floats (a point each, per robot and per moving obstacle and iteration), none
    of which can be in a cycle; each few hundred of them would otherwise set off a collection,
    and the older ones walk the whole heap (with 400 moving obstacles they cost more than the
    rest of the result)."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def _result(sc: Scenario, world: World, iterations: int, outcome: str, capture: int | None, error: str | None,
            t_path: list[np.ndarray], c_path: list[np.ndarray], t_modes: list[str], c_modes: list[str],
            t0: float) -> Result:
    with _collector_paused():
        return _build_result(sc, world, iterations, outcome, capture, error, t_path, c_path, t_modes, c_modes, t0)


def _build_result(sc: Scenario, world: World, iterations: int, outcome: str, capture: int | None,
                  error: str | None, t_path: list[np.ndarray], c_path: list[np.ndarray], t_modes: list[str],
                  c_modes: list[str], t0: float) -> Result:
    t_arr, c_arr = np.asarray(t_path), np.asarray(c_path)
    offsets = world.offsets_until(iterations)
    metrics = {
        "target": robot_metrics(world, t_arr),
        "chaser": robot_metrics(world, c_arr),
    }
    elapsed = time.perf_counter() - t0
    return Result(
        scenario=sc,
        outcome=outcome,
        iterations=iterations,
        capture_iteration=capture,
        trajectories={"target": t_arr.tolist(), "chaser": c_arr.tolist()},
        dynamic_obstacle_offsets=offsets.tolist(),
        modes={"target": t_modes, "chaser": c_modes},
        metrics=metrics,
        elapsed_s=elapsed,
        error=error,
    )
