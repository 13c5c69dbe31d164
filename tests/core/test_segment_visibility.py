"""The compiled segment tests against shapely's exact predicates (``intersects & ~touches``).

Where the geometry is exactly representable (integer coordinates: every vertex, crossing and
midpoint the tests meet is exact) the kernel must agree with shapely on every segment,
including those through vertices and along edges, which is what a visibility graph asks.
On random floating-point geometry they must agree too (grazes within the tolerance do not
happen by chance); the tolerance itself is pinned by a segment dipping into a corner.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely

from planner_core.geometry import segment_visibility as sv

TOL = sv.tolerance(10.0)


def _shapely_enters(polys: list[shapely.Polygon], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(len(a), dtype=bool)
    for i in range(len(a)):
        seg = shapely.points(a[i]) if np.array_equal(a[i], b[i]) else shapely.linestrings([a[i], b[i]])
        out[i] = any(shapely.intersects(seg, p) and not shapely.touches(seg, p) for p in polys)
    return out


def _integer_world() -> list[shapely.Polygon]:
    u = shapely.Polygon([(1, 1), (6, 1), (6, 5), (5, 5), (5, 2), (2, 2), (2, 5), (1, 5)])  # a U
    ring = shapely.box(7, 1, 10, 4).difference(shapely.box(8, 2, 9, 3))  # a square with a hole
    return [u, ring, shapely.box(3, 6, 4, 9), shapely.Polygon([(6, 6), (9, 6), (6, 9)])]


def test_integer_geometry_agrees_on_every_segment_between_lattice_points() -> None:
    polys = _integer_world()
    packed = sv.pack(polys)
    pts = np.array(list(itertools.product(range(0, 11), range(0, 10))), dtype=float)
    i, j = np.triu_indices(len(pts), 0)  # includes a == b: the point tests
    a, b = pts[i], pts[j]
    got = ~sv.visible(a, b, packed, TOL)
    want = _shapely_enters(polys, a, b)
    assert got.sum() > 1000 and (~got).sum() > 1000  # both answers are well represented
    bad = np.nonzero(got != want)[0]
    assert not bad.size, [(a[k].tolist(), b[k].tolist(), bool(got[k])) for k in bad[:5]]


@pytest.mark.parametrize("shift", [1e-12, -1e-12, 3e-10, -3e-10])
def test_a_rounding_error_off_the_lattice_changes_nothing(shift: float) -> None:
    """Every lattice segment moved sideways by much less than the tolerance gets the exact
    answer of the segment it came from: running a hair inside an edge and on past a reflex
    vertex into the wall is blocked, grazing a hair inside a corner is not."""
    polys = _integer_world()
    packed = sv.pack(polys)
    pts = np.array(list(itertools.product(range(0, 11), range(0, 10))), dtype=float)
    i, j = np.triu_indices(len(pts), 1)
    a, b = pts[i], pts[j]
    d = b - a
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.hypot(*d.T)[:, None]
    got = ~sv.visible(a + shift * n, b + shift * n, packed, TOL)
    want = _shapely_enters(polys, a, b)
    bad = np.nonzero(got != want)[0]
    assert not bad.size, [(a[k].tolist(), b[k].tolist(), bool(got[k])) for k in bad[:5]]


def test_hairline_cases_the_review_found() -> None:
    # along an edge a hair inside, then past the reflex vertex (3, 0) deep into the polygon
    step = shapely.Polygon([(0, 0), (3, 0), (3, -1), (4, -1), (4, 1), (0, 1)])
    assert ~sv.visible(np.array([[-1.0, 1e-10]]), np.array([[5.0, 1e-10]]), sv.pack([step]), TOL)[0]
    # the same along a hole's edge
    holed = shapely.Polygon(shapely.box(0, 0, 10, 10).exterior.coords, [shapely.box(2, 2, 6, 4).exterior.coords])
    assert ~sv.visible(np.array([[2.0, 2 - 1e-10]]), np.array([[7.0, 2 - 1e-10]]), sv.pack([holed]), TOL)[0]
    # a notch whose tip is a hair off the segment's middle: four units of it are inside
    notch = shapely.Polygon([(0, 0), (4, 0), (4, 4), (2.5, 4), (2, 2 + 1e-10), (1.5, 4), (0, 4)])
    assert ~sv.visible(np.array([[-1.0, 2.0]]), np.array([[5.0, 2.0]]), sv.pack([notch]), TOL)[0]
    # a segment shorter than the tolerance, deep inside
    assert ~sv.visible(np.array([[0.5, 0.5]]), np.array([[0.5, 0.5 + 1e-10]]), sv.pack([shapely.box(0, 0, 1, 1)]), TOL)[0]
    # a multi-part obstacle blocks with every part
    two = shapely.MultiPolygon([shapely.box(0, 0, 1, 1), shapely.box(2, 0, 3, 1)])
    assert ~sv.visible(np.array([[1.5, -1.0]]), np.array([[2.5, 0.5]]), sv.pack([two]), TOL)[0]


def test_random_geometry_agrees() -> None:
    rng = np.random.default_rng(7)
    polys = [shapely.Point(rng.uniform(0, 10, 2)).buffer(rng.uniform(0.3, 1.5), quad_segs=int(rng.integers(1, 8)))
             for _ in range(6)]
    polys.append(shapely.Polygon(rng.uniform(0, 10, (3, 2))))
    polys.append(shapely.box(2.1, 2.2, 7.3, 7.4).difference(shapely.box(3.3, 3.2, 6.1, 6.3)))
    polys = [p for p in polys if p.is_valid and p.area > 0]
    packed = sv.pack(polys)
    a, b = rng.uniform(-1, 11, (3000, 2)), rng.uniform(-1, 11, (3000, 2))
    b[:200] = a[:200] + rng.normal(0, 0.05, (200, 2))  # short ones, many wholly inside or outside
    got = ~sv.visible(a, b, packed, TOL)
    assert np.array_equal(got, _shapely_enters(polys, a, b))
    # segments between the polygons' own vertices (tangent edges, chords, edges themselves)
    v = shapely.get_coordinates(np.asarray(polys, dtype=object))
    i, j = np.triu_indices(len(v), 1)
    got = ~sv.visible(v[i], v[j], packed, TOL)
    want = _shapely_enters(polys, v[i], v[j])
    # shapely's exact answer may block a chord that only rounds into a polygon (the
    # tolerance's point); never the other way, and only for a handful of such chords, each
    # of which misses every polygon shrunk by a millionth
    assert not np.any(got & ~want)
    graze = np.nonzero(want & ~got)[0]
    assert len(graze) <= 0.002 * len(i)
    shrunk = [p.buffer(-1e-6) for p in polys]
    for k in graze:
        seg = shapely.LineString([v[i[k]], v[j[k]]])
        assert not any(seg.intersects(p) for p in shrunk), (v[i[k]].tolist(), v[j[k]].tolist())


def test_points_agree_with_contains_properly() -> None:
    polys = _integer_world()
    packed = sv.pack(polys)
    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(0, 11, (2000, 2)),
                          np.array(list(itertools.product(np.arange(0, 11, 0.5), np.arange(0, 10, 0.5))))])
    want = np.array([any(shapely.contains_properly(p, shapely.points(q)) for p in polys) for q in pts])
    assert np.array_equal(~sv.visible(pts, pts, packed, TOL), want)


def test_the_room_and_one_point_against_many() -> None:
    packed = sv.pack([shapely.box(4.0, 4.0, 6.0, 6.0)])
    room = np.array([0.0, 0.0, 10.0, 10.0])
    a = np.array([[1.0, 5.0]])
    b = np.array([[9.0, 5.0], [1.0, 9.0], [1.0, 11.0], [1.0, 10.0]])  # through the box, clear, out, on the wall
    assert sv.visible(a, b, packed, TOL, room).tolist() == [False, True, False, True]
    assert sv.visible(b, a, packed, TOL, room).tolist() == [False, True, False, True]
    assert sv.visible(a, b[2:3], packed, TOL).tolist() == [True]  # no room: only the obstacles
    with pytest.raises(ValueError, match="a and b"):
        sv.visible(np.zeros((2, 2)), np.zeros((3, 2)), packed, TOL)


@pytest.mark.parametrize(("dip", "blocked"), [(1e-12, False), (1e-3, True)])
def test_the_tolerance_is_how_deep_a_segment_may_graze(dip: float, blocked: bool) -> None:
    packed = sv.pack([shapely.box(0.0, 0.0, 1.0, 1.0)])
    # a segment across the corner (1, 1), passing ``dip`` inside it (perpendicular depth)
    d = dip * np.sqrt(2.0)
    a, b = np.array([[2.0 - d, 0.0]]), np.array([[0.0, 2.0 - d]])
    assert ~sv.visible(a, b, packed, TOL)[0] == blocked


def test_no_polygons_blocks_nothing() -> None:
    packed = sv.pack([])
    assert sv.visible(np.zeros((3, 2)), np.ones((3, 2)), packed, TOL).all()
