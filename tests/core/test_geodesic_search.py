"""The compiled A* of :meth:`Geodesic.shortest_path` against a plain-Python A* over the same
reduced visibility graph (the search as first written, with ``heapq``): equal paths, to the bit,
on generated maps and random queries, bounded and not."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from planner_core import parse_scenario
from planner_core.geometry.geodesic import Geodesic
from planner_core.suites.generators import generate
from planner_core.world.truth import World


def _reference_path(g: Geodesic, a: np.ndarray, b: np.ndarray, bound: float) -> np.ndarray | None:
    """A* with the Euclidean heuristic; an edge is tried only from a closed node to an open vertex
    it could improve within the bound, tangent at both ends, and visible (Geodesic.visible)."""
    if not g.free(np.stack([a, b])).all():
        return None
    if g.visible(a, b)[0]:
        return np.stack([a, b])
    V, A, B = g.V, g._A, g._B
    n = len(V)

    def tangent(i: int, x: np.ndarray) -> bool:  # both ring neighbours of vertex i on one side of x→V[i]
        d = V[i] - x
        s1 = d[0] * (A[i, 1] - V[i, 1]) - d[1] * (A[i, 0] - V[i, 0])
        s2 = d[0] * (B[i, 1] - V[i, 1]) - d[1] * (B[i, 0] - V[i, 0])
        return bool(s1 * s2 >= 0.0)

    goal, start = n, n + 1
    pos = np.concatenate([V, b[None, :], a[None, :]])
    h = np.hypot(*(pos - b).T)
    dist_g = np.full(n + 2, math.inf)
    parent = np.full(n + 2, -1)
    closed = np.zeros(n + 2, dtype=bool)
    dist_g[start] = 0.0
    heap = [(float(h[start]), start)]
    limit = bound * (1.0 + 1e-12) + 1e-12
    while heap:
        f, x = heapq.heappop(heap)
        if closed[x] or f > dist_g[x] + h[x] + 1e-12:
            continue
        if x == goal:
            break
        closed[x] = True
        gx = dist_g[x]
        reach = min(limit, dist_g[goal])
        targets: list[tuple[int, float]] = []
        for j in range(n):
            d = math.hypot(V[j, 0] - pos[x, 0], V[j, 1] - pos[x, 1])
            if closed[j] or not (gx + d < dist_g[j] - 1e-12 and gx + d + h[j] <= reach):
                continue
            if tangent(j, pos[x]) and (x >= n or tangent(x, V[j])):
                targets.append((j, d))
        to_goal = gx + h[x]
        if to_goal < dist_g[goal] - 1e-12 and to_goal <= limit and (x >= n or tangent(x, b)):
            targets.append((goal, float(h[x])))
        for w, dw in targets:
            if not g.visible(pos[x], pos[w])[0]:
                continue
            if gx + dw < dist_g[w]:
                dist_g[w] = gx + dw
                parent[w] = x
                heapq.heappush(heap, (float(gx + dw + h[w]), w))
    if not math.isfinite(dist_g[goal]):
        return None
    out = [goal]
    while out[-1] != start:
        out.append(int(parent[out[-1]]))
    return pos[out[::-1]]


@pytest.mark.parametrize("family", ["trap", "maze", "patrol"])
def test_the_compiled_search_finds_the_reference_paths(family: str) -> None:
    rng = np.random.default_rng(11)
    found = 0
    for doc in generate(family, 3, 7):
        sc = parse_scenario(doc)
        room = (sc.room.xmin, sc.room.ymin, sc.room.xmax, sc.room.ymax)
        world = World.from_scenario(sc)
        for inflate in (0.0, 0.6):
            g = Geodesic(list(world.static), room, inflate=inflate)
            for q in range(12):
                a = rng.uniform(room[:2], room[2:])
                b = rng.uniform(room[:2], room[2:])
                bound = math.inf if q % 3 else float(np.hypot(*(b - a))) * float(rng.uniform(1.0, 1.5))
                want = _reference_path(g, a, b, bound)
                got = g.shortest_path(a, b, bound=bound)
                assert (want is None) == (got is None), (family, a.tolist(), b.tolist(), bound)
                if want is not None:
                    assert np.array_equal(want, got), (family, a.tolist(), b.tolist(), bound)
                    found += len(want) > 2  # a path that bends: the search itself ran
    assert found >= 10
