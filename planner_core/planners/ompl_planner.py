"""``planner.algorithm = "ompl"``: OMPL's RRTConnect + path simplification as a peer baseline.

The Open Motion Planning Library (https://ompl.kavrakilab.org, the ``ompl`` wheel, installed
with the optional extra ``pathchase[peers]``) is what motion-planning researchers compare
against. This planner hands OMPL the robot's point in the room (a 2-D real vector space bounded
by the room's walls) and asks for a path to the goal with ``RRTConnect``, then shortens it with
OMPL's ``PathSimplifier.simplifyMax``. ``ompl`` is imported lazily, inside this module's
functions, so ``planner_core`` imports without it; :func:`available` says whether it is there
(the schema rejects ``"ompl"`` with a :class:`~planner_core.errors.ScenarioError` naming
``planner.algorithm`` when it is not).

What it plans on (docs/knowledge.md): only the static obstacles its :class:`~planner_core.world.view.View`
knows (OMPL's validity checks are the view's own exact clearance queries, static obstacles
only), inflated by ``visibility_margin`` (the same margin as the ``visibility`` planner, so the
two compare on the same footing; the walls too), and, when that leaves no path, by
2 × ``hard_margin``. Everything it has not sensed is free to OMPL. Moving obstacles are not
planned around: like ``visibility``, it sidesteps them (headings turned by up to ±90°) and falls
back to :func:`~planner_core.paper.avoidance.escape` (mode ``"oda"``). Every emitted move passes
:func:`~planner_core.paper.repair.valid_moves` on the view.

Each iteration:

1. the last plan, from where the robot is now, its remaining vertices, and the goal where it
   is now, is kept when it is still free (re-checked on what the robot knows now: it may have
   sensed an obstacle across it);
2. if that kept plan is the straight segment to the goal, nothing can be shorter: no search.
   Otherwise OMPL plans anew (the straight segment, when free, is taken without a search: it
   is what the simplification reduces any path to when it is free, and it is optimal);
3. the new plan replaces the kept one only when it is shorter (so RRT's randomness does not
   make the robot dither between equivalent plans); one step is taken along the result.

Determinism (docs/result.md). The budget of one search is a number of RRTConnect iterations
(``ompl_iterations``, counted by the ``PlannerTerminationCondition``, which RRTConnect
evaluates once per iteration), never wall time, and the simplification runs to its own fixed
point (``simplifyMax``). OMPL's random numbers come from a process-global seed generator from
which every OMPL ``RNG`` takes its seed when it is created; each search draws a seed from the
run's numpy ``Generator``, calls ``ompl.util.RNG.setSeed`` with it and only then creates the
space, the planner and the simplifier (so every RNG they own is seeded from it). The same
seed therefore gives the same search, bit for bit, in the same process or another one. This
holds as long as no other thread creates OMPL objects in the same process while a search is
set up (the library, the CLI and the service's work-horses run one chase per thread).
OMPL logs an error when the seed changes after random numbers were drawn ("will not lead to
deterministic sampling": true of RNGs that already exist, which we never reuse); its log is
silenced during our calls and restored afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Annotated, Any

import numpy as np
import shapely
from pydantic import Field, Strict

from planner_core.documents.fields import PositiveLength
from planner_core.errors import ScenarioError
from planner_core.paper.avoidance import escape
from planner_core.paper.method import ODA
from planner_core.planners.moves import first_safe, head_for_goal, route_move
from planner_core.planners.params import OdaParams, oda_config
from planner_core.world.view import View

__all__ = ["OmplParams", "OmplPlanner", "available", "missing_message", "solve"]

_SEED_MAX = 2**31 - 1  # OMPL seeds are uint_fast32 and must be > 0


def available() -> bool:
    """Whether the ``ompl`` Python bindings can be imported (the ``peers`` extra)."""
    try:
        import ompl.base
        import ompl.geometric
        import ompl.util  # noqa: F401
    except ImportError:
        return False
    return True


def missing_message() -> str:
    """What a user without the ``ompl`` bindings is told to install."""
    return ('"ompl" needs the ompl Python package, which is not installed here: '
            "pip install 'pathchase[peers]' (or pip install ompl)")


@contextmanager
def _quiet(ou: Any) -> Iterator[None]:
    # OMPL logs every search at INFO (and the reseeding at ERROR, see the module docstring);
    # silence it for our calls only, leaving the process's own level as it was.
    prev = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        yield
    finally:
        ou.setLogLevel(prev)


def _length(path: np.ndarray) -> float:
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def _free(view: View, path: np.ndarray, k: int, margin: float) -> bool:
    """Whether every segment of ``path`` keeps ``margin`` from the known static obstacles and
    the walls (moving obstacles are not planned around: they are sidestepped)."""
    if not view.room.inside(path, margin).all():
        return False
    clear = view.segment_clearance(path[:-1], path[1:], k, margin, dynamic=False)
    return bool((clear >= margin).all())


def solve(view: View, p: np.ndarray, goal: np.ndarray, k: int, margin: float, iterations: int,
          seed: int) -> np.ndarray | None:
    """One OMPL search: RRTConnect from ``p`` to ``goal`` on the static obstacles ``view``
    knows, inflated by ``margin``, for at most ``iterations`` RRTConnect iterations, seeded by
    ``seed``; then simplified. The path as an (n, 2) array, or ``None`` (no exact solution
    within the budget, or start or goal not free)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    room = view.room
    # OMPL calls back once per state and per motion, thousands of times a search: query one
    # tree over exactly the static pieces the view knows (view.static_geometries(): memory
    # and current scan, the same pieces its own queries use) with bare shapely calls.
    geoms = view.static_geometries()
    tree = shapely.STRtree(np.asarray(geoms, dtype=object)) if geoms else None
    x0, y0, x1, y1 = room.xmin + margin, room.ymin + margin, room.xmax - margin, room.ymax - margin

    def inside(x: float, y: float) -> bool:
        return x0 <= x <= x1 and y0 <= y <= y1

    def free(x: float, y: float) -> bool:
        return inside(x, y) and (tree is None or tree.query(shapely.Point(x, y), "dwithin", margin).size == 0)

    def state_valid(s: Any) -> bool:
        return free(s[0], s[1])

    # A start or goal that is not free has no solution, and OMPL's RRTConnect would wait for a
    # valid goal sample (sleeping between tries) without consulting our iteration budget: a
    # hang, not a failed search. An intercept point predicted inside a known obstacle is such
    # a goal.
    if not (free(float(p[0]), float(p[1])) and free(float(goal[0]), float(goal[1]))):
        return None

    class Motion(ob.MotionValidator):  # type: ignore[misc]  # ompl ships no type information: its classes are Any; exact: the segment's clearance, not sampled states
        def checkMotion(self, *args: Any) -> bool:
            # The bindings expose checkMotion(s1, s2) only; the C++ overload with a
            # last-valid-state output is not used by RRTConnect or the simplifier. The room is
            # convex, so a segment between two points inside it is inside it.
            a, b = args[0], args[1]
            if not (inside(a[0], a[1]) and inside(b[0], b[1])):
                return False
            if tree is None:
                return True
            seg = shapely.LineString([(a[0], a[1]), (b[0], b[1])])
            return tree.query(seg, "dwithin", margin).size == 0

    budget = int(iterations)
    calls = [0]

    def stop() -> bool:
        # Called once per RRTConnect iteration (and while it samples the goal): a fixed number
        # of iterations, so the budget does not depend on the machine's speed.
        calls[0] += 1
        return calls[0] > budget

    with _quiet(ou):
        # Seed first, then create every OMPL object: each RNG they own takes its seed from the
        # generator reseeded here (see the module docstring).
        ou.RNG.setSeed(int(seed))
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, room.xmin)
        bounds.setHigh(0, room.xmax)
        bounds.setLow(1, room.ymin)
        bounds.setHigh(1, room.ymax)
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(state_valid)
        motion = Motion(si)
        si.setMotionValidator(motion)
        si.setup()
        start, end = space.allocState(), space.allocState()
        start[0], start[1] = float(p[0]), float(p[1])
        end[0], end[1] = float(goal[0]), float(goal[1])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, end)
        planner = og.RRTConnect(si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(ob.PlannerTerminationCondition(stop))
        if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
            return None
        path = pdef.getSolutionPath()
        og.PathSimplifier(si).simplifyMax(path)
        out = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    # The ends are ours exactly (OMPL copies them, but a float round trip must not move them).
    out[0], out[-1] = p, goal
    return out


class OmplParams(OdaParams):
    """``"ompl"``'s settings: the inflation it plans around, RRTConnect's budget, and the LS +
    ODA constants (its safety checks and escape)."""

    visibility_margin: PositiveLength = Field(
        0.5, description="Inflation of the static obstacles around which the path is planned (at least 2 x hard_margin is used). Ours."
    )
    ompl_iterations: Annotated[int, Strict(), Field(ge=1, le=100_000)] = Field(
        2000, description="RRTConnect iterations per search (the budget of one replanning; a count, never wall time, so runs are deterministic). Ours."
    )


class OmplPlanner:
    """OMPL's RRTConnect + path simplification on the known static obstacles (a peer baseline;
    needs the ``peers`` extra).

    The last plan is kept when it is still free and no longer than a new one; moving obstacles
    are sidestepped, then the escape move.
    """

    Params = OmplParams
    mode = "ompl"

    @staticmethod
    def unavailable() -> str | None:
        """Why this planner cannot run here (the ``ompl`` bindings are missing), or ``None``."""
        return None if available() else missing_message()

    def __init__(self, params: OmplParams | None, *, step: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator, sensing_range: float, hard_margin: float, **more: Any) -> None:
        """One robot's OMPL planner; refuses to build without the ``ompl`` bindings."""
        if not available():
            raise ScenarioError("algorithm", missing_message())
        settings = params if params is not None else OmplParams()
        self.step = float(step)
        self.cfg = oda_config(settings, sensing_range=sensing_range, hard_margin=hard_margin)
        self.margins = (max(float(settings.visibility_margin), 2.0 * self.cfg.hard_margin), 2.0 * self.cfg.hard_margin)
        self.iterations = int(settings.ompl_iterations)
        self.rng = rng
        self._rest: np.ndarray | None = None  # the last plan's vertices ahead of the robot (goal last)
        self._margin = self.margins[0]  # the inflation the last plan was made with
        self.searches = 0  # OMPL searches run (diagnostics)
        self.solver: Callable[..., np.ndarray | None] = solve

    def _kept(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, float] | None:
        if self._rest is None:
            return None
        path = np.concatenate([p[None, :], self._rest[:-1], goal[None, :]])
        # Drop vertices the robot already stands on (zero-length links).
        keep = np.concatenate([[True], np.any(np.diff(path, axis=0) != 0.0, axis=1)])
        path = path[keep]
        if len(path) < 2:
            path = np.stack([p, goal])
        if _free(view, path, k, self._margin):
            return path, self._margin
        return None

    def _plan_path(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray, float] | None:
        kept = self._kept(view, p, goal, k)
        if kept is not None and len(kept[0]) == 2:
            return kept  # the straight segment to the goal, still free: nothing is shorter
        for margin in self.margins:
            if kept is not None and margin < kept[1]:
                break  # the kept plan keeps a larger margin than any search from here
            line = np.stack([p, goal])
            if _free(view, line, k, margin):
                return line, margin
            self.searches += 1
            # One seed per search, drawn from the run's Generator: same seed, same searches.
            new = self.solver(view, p, goal, k, margin, self.iterations, int(self.rng.integers(1, _SEED_MAX)))
            if new is not None:
                if kept is not None and _length(kept[0]) <= _length(new):
                    return kept
                return new, margin
        return kept

    def plan(self, view: View, p: np.ndarray, goal: np.ndarray, k: int) -> tuple[np.ndarray | None, str]:
        """The next position at iteration k (``None``: boxed in), one step along the plan."""
        goal = np.asarray(goal, dtype=float)
        p = np.asarray(p, dtype=float)
        cfg = self.cfg
        planned = self._plan_path(view, p, goal, k)
        self._rest = None
        if planned is None:
            # No free path on what it knows at either margin (robot or goal within the
            # inflation, or the budget ran out): head for the goal, as "visibility" does.
            return head_for_goal(view, p, goal, k, self.step, cfg, self.mode)
        path, margin = planned
        self._margin = margin
        move = route_move(view, p, path, k, self.step, cfg, 0.5 * self.margins[0])
        if move is not None:
            q, i = move
            self._rest = path[i:].copy()
            return q, self.mode
        # A moving obstacle is in the way (the plan is free of static ones): sidestep, and keep
        # the plan's vertices so the next iteration can rejoin it if the link is free.
        self._rest = path[1:].copy()
        d = path[1] - p
        dist = float(np.hypot(*d))
        if dist > 1e-12:
            side = first_safe(view, p, math.atan2(d[1], d[0]), min(self.step, _length(path)), k, cfg)
            if side is not None:
                return side, self.mode
        return escape(view, p, goal, k, self.step, cfg), ODA
