"""The paper's fitness of a candidate waypoint, equations (1)–(6) with the §2.1.2 normalisation.

Every function is pure and vectorised over candidate points given as an array of shape
``(..., 2)`` (typically ``(n, 2)``); ``position`` and ``goal`` are single points ``(2,)``.
Higher fitness (6) is better.

The compiled kernel in :mod:`planner_core.paper.optimiser` evaluates the same formulas with the same
operation order, so the two agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "F2_ZERO_MOVE",
    "F2_PER_RADIAN",
    "goal_distance",
    "f1_distance",
    "f2_angle",
    "weighted_objective",
    "fitness_from_objective",
    "fitness",
]

#: (3) normalised by 90°, for a candidate that does not move: worse than any real heading
#: (the largest wrapped difference, 180°, gives 2.0), so "stay put" never wins by accident.
F2_ZERO_MOVE = 2.0

#: radians -> the "degrees / 90" of §2.1.2, folded into one constant (180/π/90 = 2/π).
F2_PER_RADIAN = 2.0 / math.pi


def _points(a: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-1:] != (2,):
        raise ValueError(f"expected points with a last axis of length 2, got shape {arr.shape}")
    return arr


def goal_distance(candidates: ArrayLike, goal: ArrayLike) -> NDArray[np.float64]:
    """Equation (1): the Euclidean distance d(p_i(t), p(N)) from each candidate to the goal."""
    c = _points(candidates)
    g = _points(goal)
    dx: NDArray[np.float64] = c[..., 0] - g[0]
    dy: NDArray[np.float64] = c[..., 1] - g[1]
    # sqrt of the sum of squares (not hypot): correctly rounded, identical in the kernel.
    return np.sqrt(dx * dx + dy * dy)


def f1_distance(
    candidates: ArrayLike, goal: ArrayLike, ref_distance: float, distance_floor: float = 0.3
) -> NDArray[np.float64]:
    """Objective f1, equation (1), normalised as in §2.1.2.

    ``distance_floor + (1 - distance_floor) * min(d / ref_distance, 1)``, in
    ``[distance_floor, 1]``. ``ref_distance`` is the paper's ST (start→goal distance). The floor
    (0.3 in the paper) keeps the distance term from vanishing near the goal, where the angle
    term would otherwise dominate and make the robot "vibrate" around the goal (§2.1.2).
    Beyond ``ref_distance`` the term saturates at 1.
    """
    if not (ref_distance > 0.0 and math.isfinite(ref_distance)):
        raise ValueError(f"ref_distance must be positive and finite, got {ref_distance!r}")
    d = goal_distance(candidates, goal)
    return distance_floor + (1.0 - distance_floor) * np.minimum(d / ref_distance, 1.0)


def f2_angle(candidates: ArrayLike, position: ArrayLike, goal: ArrayLike) -> NDArray[np.float64]:
    """Objective f2, equation (3) for one step, normalised as in §2.1.2.

    ``|θ(position→candidate) − θ(position→goal)|`` wrapped to ``[0°, 180°]``, divided by 90°,
    so in ``[0, 2]``. The wrapped difference is computed directly as
    ``atan2(|cross|, dot)`` of the two direction vectors (no subtraction of two angles, no
    branch cut at ±180°).

    Degenerate cases:
    - a candidate equal to the goal has angle 0 (it is the move towards the goal);
    - a zero-length move (candidate == position) gets :data:`F2_ZERO_MOVE` (2.0), unless the
      goal is at the position, where staying is the right move (0);
    - if the goal is at the position the reference line is undefined and every candidate gets
      0: the distance term (1) alone decides.
    """
    c = _points(candidates)
    p = _points(position)
    g = _points(goal)
    mx = c[..., 0] - p[0]
    my = c[..., 1] - p[1]
    gx = g[0] - p[0]
    gy = g[1] - p[1]
    cross = mx * gy - my * gx
    dot = mx * gx + my * gy
    # atan2(0, 0) = 0 covers "goal at position" for every candidate.
    angle = np.arctan2(np.abs(cross), dot) * F2_PER_RADIAN
    goal_at_position = gx == 0.0 and gy == 0.0
    zero_move = (mx == 0.0) & (my == 0.0)
    angle = np.where(zero_move, 0.0 if goal_at_position else F2_ZERO_MOVE, angle)
    at_goal = (c[..., 0] == g[0]) & (c[..., 1] == g[1])
    return np.where(at_goal, 0.0, angle)


def weighted_objective(
    f1: ArrayLike, f2: ArrayLike, w1: float = 0.5, w2: float = 0.5
) -> NDArray[np.float64]:
    """Equation (4), ``f = w1 f1 + w2 f2``, with the constraint (5) ``w1 + w2 = 1``."""
    if w1 < 0.0 or w2 < 0.0 or abs(w1 + w2 - 1.0) > 1e-9:
        raise ValueError(f"weights must be non-negative with w1 + w2 = 1 (5), got {w1}, {w2}")
    return w1 * np.asarray(f1, dtype=np.float64) + w2 * np.asarray(f2, dtype=np.float64)


def fitness_from_objective(f: ArrayLike, e: float = 0.001) -> NDArray[np.float64]:
    """Equation (6), ``fitness = 1 / (f + e)``; ``e > 0`` prevents a division by zero."""
    if not e > 0.0:
        raise ValueError(f"e must be positive (6), got {e!r}")
    return 1.0 / (np.asarray(f, dtype=np.float64) + e)


def fitness(
    candidates: ArrayLike,
    position: ArrayLike,
    goal: ArrayLike,
    ref_distance: float,
    *,
    w1: float = 0.5,
    w2: float = 0.5,
    e: float = 0.001,
    distance_floor: float = 0.3,
) -> NDArray[np.float64]:
    """The fitness (6) of each candidate: (1) and (3) normalised (§2.1.2), combined by (4)–(5).

    Returns an array of the candidates' leading shape (``(n,)`` for ``(n, 2)``). Higher is
    better; the best possible value is ``1 / (w1 * distance_floor + e)``, reached only at the
    goal itself.
    """
    f1 = f1_distance(candidates, goal, ref_distance, distance_floor)
    f2 = f2_angle(candidates, position, goal)
    return fitness_from_objective(weighted_objective(f1, f2, w1, w2), e)
