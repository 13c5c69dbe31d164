"""Several weighted hypotheses of the target's future, built from its observed positions only.

The predictive planner's single prediction (:mod:`planner_core.planners.prediction`) bets
that the target goes on as it has been going. A target that patrols, or one that finds its
way blocked in a maze, turns back instead, and a target that pauses stands still. This module
keeps three hypotheses of what the target does next and how much each is believed:

* ``"continue"``: the prediction's rollout (along the known obstacles, stopping at a fork);
* ``"back"``: it turns back along the way it came (its observed track, reversed, at its
  estimated speed), and stays where it was first seen once it has retraced the whole track;
* ``"stop"``: it stays where it is;
* the ways on from a fork: where the prediction stops at a fork (a corridor's end, a
  junction), the rollout taken on from there turning left and turning right
  (:func:`planner_core.planners.prediction.branches`), each way that goes somewhere. These
  share the continue hypothesis's past, so the filter cannot tell them apart before the
  target reaches the fork; the continue weight is split (:func:`fork_weights`): half stays
  on the fork itself, the ways share the other half.

**Weights** (:class:`Belief`): a hidden-mode filter. Each iteration a hypothesis predicted the
target's next position; the observed one has the likelihood exp(−e² / 2σ²) under it, e the
distance between the two and σ = ``SIGMA_SHARE`` × the target's speed (at least
``SIGMA_FLOOR`` × the chaser's step: a standing target is not told apart by rounding). Before
the update the target may switch mode: the weights are mixed with the base weights
``BASE`` by ``SWITCH`` (a hypothesis refuted once can come back when the target does it).

**How long the target keeps going on**: the filter tells what the target does *now*; a
meeting point t iterations away also bets that it goes on for t more iterations. The
target's own history says how often it turns back: a reversal is a heading change of more
than 120° between displacements over ``REVERSAL_WINDOW`` iterations, counted once per
``REVERSAL_WINDOW`` iterations; the rate λ = reversals / (iterations observed +
``REVERSAL_PRIOR``) (:func:`reversal_rate`: none believed before one is seen). The chance it
has turned back before the continue hypothesis's meeting time t is 1 − e^(−λt); that much of
the continue weight goes to ``"back"`` for the aim, and of the rest 1 − e^(−``DRIFT`` t), the
chance it has by then gone any other way, goes to ``"stop"``: heading for where the target is
now (:func:`decision_weights`).

**The aim** (:func:`choose`): each hypothesis has its meeting point and the direction of the
first leg of the shortest route to it. A step at angle φ off the direction a hypothesis wants
loses step · (1 − cos φ) under it (to first order), so the candidate whose direction loses
least in expectation over the weights is headed for (``"expected"``), or the one whose worst
loss over the hypotheses with weight at least ``MINIMAX_FLOOR`` is least (``"minimax"``).
Only a way that parts from the continue hypothesis's (cos < 0: round the other side of an
obstacle) is another aim: a direction near it is the same way, and its meeting point, which
the single prediction measured best, is kept.
**Stability**: the hypothesis headed for last time is kept unless another one's loss is lower
by ``HYSTERESIS`` (so weights that drift round a tie do not flip the aim every iteration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["BASE", "HYPOTHESES", "Belief", "back_track", "choose", "decision_weights", "fork_weights", "reversal_rate",
           "reversals", "step_likelihood"]

HYPOTHESES: tuple[str, ...] = ("continue", "back", "stop")
#: the weights a target switching mode switches to (mostly: it goes on)
BASE = np.array([0.8, 0.1, 0.1])
SWITCH = 0.05  # the chance per iteration the target switches mode (mixed towards BASE)
SIGMA_SHARE = 0.35  # the likelihood's σ as a share of the target's speed
SIGMA_FLOOR = 0.02  # ... and at least this share of the chaser's step
WEIGHT_FLOOR = 1e-4  # no hypothesis is ever ruled out for good
REVERSAL_WINDOW = 3  # iterations a displacement is measured over to count reversals
REVERSAL_PRIOR = 50.0  # iterations of no reversal believed before the track (a prior against a high rate)
DRIFT = 0.005  # the rate per iteration at which the target is believed to go some other way
HYSTERESIS = 0.15  # how much lower (in expected 1 − cos) another aim's loss must be to switch
MINIMAX_FLOOR = 0.15  # the weight from which a hypothesis counts for the minimax aim


def back_track(track: np.ndarray, speed: float, horizon: int) -> np.ndarray:
    """The target's positions 0..horizon iterations ahead if it turns back now: along its
    observed track reversed, ``speed`` per iteration (by arc length), then staying at the
    first observed position; (horizon + 1, 2)."""
    track = np.asarray(track, dtype=float).reshape(-1, 2)
    rev = track[::-1]
    seg = np.hypot(*np.diff(rev, axis=0).T) if len(rev) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if speed <= 0.0 or s[-1] <= 0.0:
        return np.repeat(rev[:1], horizon + 1, axis=0)
    want = np.minimum(np.arange(horizon + 1, dtype=float) * speed, s[-1])
    # s is non-decreasing; repeated points (pauses) make flat stretches that interp skips
    keep = np.concatenate([[True], seg > 1e-12])
    return np.stack([np.interp(want, s[keep], rev[keep, 0]), np.interp(want, s[keep], rev[keep, 1])], axis=1)


def step_likelihood(observed: np.ndarray, predicted: np.ndarray, sigma: float) -> np.ndarray:
    """exp(−|observed − predicted_h|² / 2σ²) for each row of ``predicted`` (n, 2)."""
    e2 = np.sum((np.asarray(predicted, dtype=float) - np.asarray(observed, dtype=float)) ** 2, axis=1)
    return np.asarray(np.exp(-e2 / (2.0 * sigma * sigma)), dtype=float)


def reversals(track: np.ndarray, window: int = REVERSAL_WINDOW) -> int:
    """How many times the observed track turns back (module doc): heading changes over 120°
    between successive ``window``-iteration displacements, at most one per ``window``."""
    track = np.asarray(track, dtype=float).reshape(-1, 2)
    if len(track) < 2 * window + 1:
        return 0
    d = track[window:] - track[:-window]
    a, b = d[window:], d[:-window]
    na, nb = np.hypot(*a.T), np.hypot(*b.T)
    ok = (na > 1e-9) & (nb > 1e-9)
    cos = np.where(ok, np.sum(a * b, axis=1) / np.maximum(na * nb, 1e-18), 1.0)
    count, last = 0, -window - 1
    for i in np.nonzero(cos < -0.5)[0]:
        if i - last > window:
            count += 1
            last = int(i)
    return count


def reversal_rate(track: np.ndarray) -> float:
    """The target's reversals per iteration, from its observed track (module doc)."""
    return reversals(track) / (len(track) + REVERSAL_PRIOR)


def decision_weights(w: np.ndarray, t_continue: int, rate: float, drift: float = 0.0) -> np.ndarray:
    """The weights the aim uses: the filter's ``w``, with the chance the target turns back
    before the continue hypothesis's meeting time moved from ``"continue"`` to ``"back"``,
    and the chance (rate ``drift``) it has gone anywhere else by then to ``"stop"``."""
    out = np.asarray(w, dtype=float).copy()
    t = max(t_continue, 0)
    turned = out[0] * (1.0 - math.exp(-max(rate, 0.0) * t))
    other = (out[0] - turned) * (1.0 - math.exp(-max(drift, 0.0) * t))
    out[0] -= turned + other
    out[1] += turned
    out[2] += other
    return out


def fork_weights(w: np.ndarray, ways: int, share: float = 0.5) -> np.ndarray:
    """The decision weights with ``ways`` fork hypotheses appended: the continue weight (the
    prediction stopping at the fork) keeps ``share`` and the ways on from it split the rest."""
    w = np.asarray(w, dtype=float)
    if ways <= 0:
        return w.copy()
    out = np.concatenate([w, np.full(ways, w[0] * (1.0 - share) / ways)])
    out[0] = w[0] * share
    return out


def choose(dirs: np.ndarray, weights: np.ndarray, previous: int | None, rule: str = "expected",
           hysteresis: float = HYSTERESIS, conflict: float = 0.0) -> int:
    """The index of the hypothesis whose first direction to head along (module doc).

    ``dirs``: (n, 2) unit vectors (a zero row: that hypothesis's meeting point is here, any
    step loses a full step under it, cos 0); ``weights`` (n,), summing to 1.
    """
    e = np.asarray(dirs, dtype=float).reshape(-1, 2)
    w = np.asarray(weights, dtype=float)
    cos = e @ e.T  # cos[c, h]: heading along c's direction, as h wants
    loss = 1.0 - cos
    if rule == "minimax":
        counted = w >= min(MINIMAX_FLOOR, float(w.max()))
        score = np.max(np.where(counted[None, :], loss, -np.inf), axis=1)
    elif rule == "expected":
        score = loss @ w
    else:
        raise ValueError(f"rule: {rule!r} is not 'expected' or 'minimax'")
    # a candidate with (almost) no weight and no direction of its own is not headed for
    score = np.where((w > WEIGHT_FLOOR * 10.0) & (np.hypot(*e.T) > 0.5), score, np.inf)
    # only a way that parts from the first hypothesis's (round the other side of an obstacle)
    # is a different aim; a nearby direction is the same way, the first one's meeting point
    score[1:] = np.where(cos[1:, 0] < conflict, score[1:], np.inf)
    best = int(np.argmin(score))
    if not math.isfinite(score[best]):
        return int(np.argmax(w))
    if previous is not None and 0 <= previous < len(w) and math.isfinite(score[previous]) \
            and score[previous] - score[best] < hysteresis:
        return previous
    return best


@dataclass
class Belief:
    """The hypotheses' weights, updated from each new observation (module doc)."""

    weights: np.ndarray = field(default_factory=lambda: BASE.copy())
    #: each hypothesis's prediction of the next observation, and the observation count it was made at
    predicted: np.ndarray | None = None
    at: int = -1

    def update(self, track: np.ndarray, speed: float, step: float) -> np.ndarray:
        """Fold in the newest observation of ``track`` if the predictions were made one
        observation before it; the weights."""
        n = len(track)
        if self.predicted is not None and self.at == n - 1:
            sigma = max(SIGMA_SHARE * speed, SIGMA_FLOOR * step, 1e-9)
            like = step_likelihood(track[-1], self.predicted, sigma)
            prior = (1.0 - SWITCH) * self.weights + SWITCH * BASE
            post = prior * like
            total = float(post.sum())
            # every hypothesis far off (a jump, or a target pushed aside): keep the prior
            w = post / total if total > 1e-300 else prior
            w = np.maximum(w, WEIGHT_FLOOR)
            self.weights = w / w.sum()
        self.predicted = None
        return self.weights

    def expect(self, n: int, next_positions: np.ndarray) -> None:
        """Remember each hypothesis's predicted next position, made at observation count ``n``."""
        self.predicted = np.asarray(next_positions, dtype=float).reshape(len(HYPOTHESES), 2).copy()
        self.at = n
