"""The paper's method for one robot: PSO–BA + LS + ODA (§4–§5).

PSO–BA proposes the next waypoint within the robot's step, LS repairs it when infeasible, ODA
wall following takes over when a static obstacle is sensed on the way to the goal, and
:func:`~planner_core.paper.avoidance.escape` is the last resort. Whatever proposes a move, it is
emitted only if :func:`~planner_core.paper.repair.valid_moves` holds, so no emitted move collides.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

from planner_core.geometry.obstacles import Obstacles
from planner_core.paper.avoidance import (
    OdaConfig,
    WallFollowing,
    blocking_obstacle,
    choose_side,
    comfortable,
    escape,
    leave_ok,
    wall_follow,
)
from planner_core.paper.optimiser import PsoBaConfig, PsoBaPicker
from planner_core.paper.repair import feasible, repair, valid_moves
from planner_core.world.view import View

PSO_BA = "pso-ba"
ODA = "oda"
_SLOW_DOWN = np.array([1.0, 0.75, 0.5, 0.25, 0.0])  # fractions of a proposed move to try, in order
_HOLD = np.array([1.0, 0.0])  # while evading: the whole move, or wait
_COMFORT = 3  # iterations ahead a move must keep ds from the moving obstacles

#: A waypoint proposer: (position, goal, step, ref_distance, rng) -> point within the step.
Proposer = Callable[[np.ndarray, np.ndarray, float, float, np.random.Generator], np.ndarray]


def pso_ba_proposer(config: PsoBaConfig, step_completion: bool = True) -> Proposer:
    """Algorithm 1's pick with this optimiser configuration (one robot's: it owns its draw buffer)."""
    picker = PsoBaPicker(config)

    def propose(p: np.ndarray, goal: np.ndarray, step: float, ref: float, rng: np.random.Generator) -> np.ndarray:
        q, _ = picker.pick(p, goal, step, ref, rng, step_completion=step_completion)
        return q

    return propose


class RobotPlanner:
    """Waypoint proposer + LS + ODA for one robot; with PSO–BA it is the paper's method.

    ``mode`` names the moves the proposer makes (``"pso-ba"`` for the paper's method).
    """

    def __init__(self, oda: OdaConfig, step: float, start: np.ndarray, first_goal: np.ndarray,
                 rng: np.random.Generator, proposer: Proposer, mode: str = PSO_BA) -> None:
        """A planner for a robot of ``step`` going from ``start`` towards ``first_goal``
        (which sets ST, §2.1.2), with the LS and ODA constants ``oda``, proposing with
        ``proposer`` (Algorithm 1's PSO–BA pick for the paper's method) and drawing from ``rng``."""
        self.step = float(step)
        self.rng = rng
        self.propose = proposer
        self.mode = mode
        self.oda = oda
        self.last_move: np.ndarray | None = None
        self.evading = False  # the last move was an escape from a moving obstacle
        # ST of §2.1.2: the distance from the start to the destination.
        self.st0 = max(float(np.hypot(*(first_goal - start))), self.step)
        self.following: WallFollowing | None = None

    def _pso_ba_move(self, view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray | None:
        ref = max(self.st0, float(np.hypot(*(goal - p))) + self.step)
        q = self.propose(p, goal, self.step, ref, self.rng)
        moving = float(np.hypot(*(q - p))) > 1e-9  # holding still at the goal needs no LS
        if moving and not feasible(view, p, q, k, self.oda.ls_scale)[0]:
            repaired = repair(view, p, q, k, self.oda.ls_scale, self.oda.ds)  # LS (21)–(22)
            if repaired is None:
                return None
            q = repaired
        # A moving obstacle about to cross the way: slow down along the same heading (the
        # spirit of (22): shorten the move, keep its direction) rather than swerve.
        # After an escape, hold still until the full move is clear for longer (hysteresis):
        # creeping forward into the path of the obstacle just backed away from would chatter.
        fractions, horizon = (_HOLD, 2 * _COMFORT) if self.evading else (_SLOW_DOWN, _COMFORT)
        qs = p + (q - p) * fractions[:, None]
        ok = valid_moves(view, p, qs, k, self.oda.hard_margin) & comfortable(view, qs, k, self.oda, horizon)
        if not ok.any():
            return None
        if ok[0]:
            self.evading = False
        return cast("np.ndarray", qs[int(np.argmax(ok))])

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The robot's next position at iteration k (``None``: no collision-free move exists)."""
        # Every query of one move stays within a few steps of the robot (the escape rollout
        # reaches furthest: _ESCAPE_HORIZON + 1 steps plus its cap).
        reach = 12.0 * self.step + 2.0 * (self.oda.ls_scale + self.oda.ds)
        with view.focus(p, reach, k, k + 8):
            q, mode = self._plan(view, p, goal, k)
        if q is not None and float(np.hypot(*(q - p))) > 1e-12:
            self.last_move = q - p
        return q, mode

    def _plan(self, view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        f = self.following
        if f is not None:
            if leave_ok(view, p, goal, k, f, self.oda):
                self.following = None
            else:
                # Bug2: once closer to the goal than where this episode began, an obstacle other
                # than the followed one in the way starts a new episode on that obstacle (each
                # new hit point is closer, so this cannot cycle).
                blocker = blocking_obstacle(view, p, goal, k, self.oda)
                closer = float(np.hypot(*(goal - p))) < float(np.hypot(*(goal - f.hit_point))) - 1e-9
                if blocker is not None and blocker != f.obstacle and (closer or f.looped):
                    side = choose_side(view, p, goal, k, self.oda)
                    self.following = WallFollowing(side=side, hit_point=p.copy(), obstacle=blocker)
        if self.following is None:
            blocker = blocking_obstacle(view, p, goal, k, self.oda)
            if blocker is None:
                q = self._pso_ba_move(view, p, goal, k)
                if q is not None:
                    return q, self.mode
                # LS could not make the pick safe: follow the nearest static wall if one is
                # close, else (a moving obstacle is in the way) sidestep it.
                near = view.nearest_obstacle_point(p, k, self.oda.sensing_range, dynamic=False)
                blocker = near[2] if near is not None and near[0] < 2.0 * self.oda.wall_distance else None
            if blocker is not None:
                side = choose_side(view, p, goal, k, self.oda)
                self.following = WallFollowing(side=side, hit_point=p.copy(), obstacle=blocker)
        if self.following is None:
            return self._escape(view, p, goal, k)
        q = wall_follow(view, p, k, self.following, self.step, self.oda)
        if self.following.lost:
            self.following = None
        if q is not None and comfortable(view, q, k, self.oda)[0]:
            return q, ODA
        return self._escape(view, p, goal, k)

    def _escape(self, view: Obstacles, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        self.evading = True
        return escape(view, p, goal, k, self.step, self.oda, self.last_move), ODA
