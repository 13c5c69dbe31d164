"""A Bug-2 chaser for pathchase (an example of a planner plugin)."""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field

__all__ = ["Bug2"]


class Bug2:
    """Bug-2: straight at the goal; round an obstacle in the way along its boundary, until the
    straight way is free from a point closer to the goal than where the obstacle was met.

    The classical Bug-2 (Lumelsky and Stepanov, 1987) leaves the boundary where it meets the
    line from the start to the goal; the goal here is the target, which moves, so it leaves
    where the straight move is free again and the robot is closer to the goal than at the hit
    point (the same rule for a goal that stands still). The room's walls cannot be gone round:
    a boundary followed into one is followed the other way round from there, once per obstacle
    met; so is a boundary followed for longer than ``give_up`` iterations.
    """

    class Params(BaseModel):
        """Bug-2's settings."""

        clearance: float = Field(0.5, gt=0.0, le=100.0,
                                 description="Distance every move keeps from the obstacles it knows (at least hard_margin is kept).")
        side: Literal["left", "right"] = Field("left", description="The side the followed boundary is kept on.")
        turn_deg: float = Field(5.0, gt=0.0, le=45.0, description="Heading resolution of the search for a free move, degrees.")
        give_up: int = Field(600, ge=10, le=100_000,
                             description="Iterations of following one boundary before following it the other way.")

    def __init__(self, params: Bug2.Params | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, hard_margin: float = 0.05, sensing_range: float = 10.0, **more: Any) -> None:
        """One robot's Bug-2 (pathchase's keywords; the others are ignored)."""
        p = params if params is not None else Bug2.Params()
        self.step = float(step)
        self.want = max(float(p.clearance), 2.0 * float(hard_margin))
        self.hard = float(hard_margin)
        self.turn = math.radians(float(p.turn_deg))
        self.sign = 1.0 if p.side == "left" else -1.0
        self.give_up = int(p.give_up)
        self.reach = float(sensing_range)
        self.hit: float | None = None  # distance to the goal where the followed obstacle was met
        self.following = 0  # iterations of following the current boundary
        self.bounced = False  # turned back at the room's wall while following this boundary

    def _free(self, view: Any, p: np.ndarray, qs: np.ndarray, k: int) -> np.ndarray:
        """Which moves p -> qs[i] keep the clearance (or, nearer than that now, 0.9 of what the
        robot has) from every known obstacle now and where the moving ones are heading, and stay
        in the room."""
        here = float(view.point_clearance(p[None, :], k, self.want)[0])
        need = max(min(self.want, 0.9 * here), self.hard)
        a = np.broadcast_to(p, qs.shape)
        ok = view.segment_clearance(a, qs, [k, k + 1, k + 2], self.want) >= need
        ok &= view.room.wall_distance(qs) >= need
        return np.asarray(ok, dtype=bool)

    def _move(self, p: np.ndarray, heading: float, length: float) -> np.ndarray:
        return p + length * np.array([math.cos(heading), math.sin(heading)])

    def plan(self, view: Any, position: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The next position: straight at the goal, or along the boundary in the way."""
        p = np.asarray(position, dtype=float)
        d = np.asarray(goal, dtype=float) - p
        dist = float(np.hypot(*d))
        if dist <= 1e-12:
            return p.copy(), "bug2-go"
        to_goal = math.atan2(d[1], d[0])
        length = min(self.step, dist)
        straight = self._move(p, to_goal, length)
        straight_free = bool(self._free(view, p, straight[None, :], k)[0])
        if self.hit is not None and straight_free and dist < self.hit - 1e-9:
            self.hit, self.following = None, 0  # leave the boundary: closer than where it began
        if self.hit is None:
            if straight_free:
                return straight, "bug2-go"
            self.hit, self.following, self.bounced = dist, 0, False
        self.following += 1
        if self.following > self.give_up:
            self.sign, self.following, self.hit = -self.sign, 0, dist
        if not self.bounced and float(view.room.wall_distance(p[None, :])[0]) <= 2.0 * self.want:
            self.sign, self.bounced = -self.sign, True  # the room's wall: go round the other way
        near = view.nearest_obstacle_point(p, k, self.reach)
        if near is None:
            # the boundary is out of reach (a moving obstacle passed): head for the goal again
            self.hit = None
            return (straight, "bug2-go") if straight_free else (p.copy(), "bug2-wait")
        wall = math.atan2(near[1][1] - p[1], near[1][0] - p[0])
        # From the direction of the boundary, turn away from it until the move is free: the first
        # free heading runs along the boundary, which stays on the chosen side.
        n = int(math.ceil(2.0 * math.pi / self.turn))
        headings = wall - self.sign * self.turn * np.arange(1, n + 1)
        for f in (1.0, 0.5):
            qs = p + f * self.step * np.stack([np.cos(headings), np.sin(headings)], axis=1)
            ok = self._free(view, p, qs, k)
            if ok.any():
                return np.array(qs[int(np.argmax(ok))], dtype=float), "bug2-follow"
        return p.copy(), "bug2-wait"
