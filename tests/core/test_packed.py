"""The compiled clearance queries give shapely's numbers, bit for bit, and the compiled motion
gives the step-by-step reflection's."""

from __future__ import annotations

import numpy as np
import shapely

from planner_core.geometry.obstacles import Room, StaticIndex, reflect_one, reflect_step, reflect_steps, segments
from planner_core.geometry.packed import join, owner_distances, owner_minima, pack_entries, pair_distances, segment_distances


def _obstacles(rng: np.random.Generator) -> list[object]:
    """Discs, boxes, star-shaped polygons and frames with a hole clipped by a disc (several parts)."""
    out: list[object] = []
    for i in range(32):
        c = rng.uniform(0.0, 20.0, 2)
        r = float(rng.uniform(0.3, 3.0))
        kind = i % 4
        if kind == 0:
            g = shapely.Point(c).buffer(r, quad_segs=16)
        elif kind == 1:
            g = shapely.box(*(c - r), *(c + r * rng.uniform(0.5, 2.0, 2)))
        elif kind == 2:
            ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, 9))
            rad = r * rng.uniform(0.3, 1.0, 9)
            g = shapely.Polygon(np.c_[c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)]).buffer(0)
        else:
            frame = shapely.box(*(c - r), *(c + r)).difference(shapely.box(*(c - r / 2), *(c + r / 2)))
            g = frame.intersection(shapely.Point(c + rng.uniform(-r, r, 2)).buffer(1.2 * r, quad_segs=16))
        if not g.is_empty:
            out.append(g)
    return out


def test_segment_distances_are_shapely_distances() -> None:
    rng = np.random.default_rng(3)
    polys = _obstacles(rng)
    arr = np.asarray(polys, dtype=object)
    packed = pack_entries(polys)
    for trial in range(60):
        a = rng.uniform(-2.0, 22.0, (40, 2))
        length = [0.0, 0.01, 0.5, 3.0][trial % 4]  # points, short and long segments
        b = a + rng.normal(0.0, 1.0, (40, 2)) * length
        cap = [0.3, 1.0, 5.0][trial % 3]
        out = np.full(len(a), cap)
        segment_distances(a, b, packed, cap, out)
        expected = np.minimum(shapely.distance(segments(a, b)[:, None], arr[None, :]).min(axis=1), cap)
        np.testing.assert_array_equal(out, expected)
        d = owner_distances(a[0], b[0], packed, cap)
        exact = shapely.distance(segments(a[:1], b[:1])[0], arr)
        near = exact <= cap
        np.testing.assert_array_equal(d[near], exact[near])
        assert np.all(d[~near] > cap)
        which = rng.integers(0, len(polys), len(a))
        np.testing.assert_array_equal(pair_distances(a, b, packed, which), shapely.distance(segments(a, b), arr[which]))


def test_owner_minima_are_each_owners_least_shapely_distance() -> None:
    rng = np.random.default_rng(4)
    polys = _obstacles(rng)
    arr = np.asarray(polys, dtype=object)
    owners = rng.integers(0, 9, len(polys))  # several pieces per obstacle
    packed = pack_entries(polys)
    for trial in range(80):
        a = rng.uniform(-2.0, 22.0, 2)
        b = a + rng.normal(0.0, 1.0, 2) * [0.0, 0.5, 3.0][trial % 3]
        cap = [0.3, 1.0, 5.0, 30.0][trial % 4]
        ids, dists = owner_minima(a, b, packed, owners, cap)
        exact = shapely.distance(segments(a[None], b[None])[0], arr)
        want = {int(o): float(exact[owners == o].min()) for o in np.unique(owners[exact <= cap])}
        assert ids.tolist() == sorted(want)
        assert dists.tolist() == [want[int(o)] for o in ids]


def test_segment_inside_or_crossing_is_at_distance_zero() -> None:
    packed = pack_entries([shapely.box(0.0, 0.0, 4.0, 4.0).difference(shapely.box(1.0, 1.0, 3.0, 3.0))])
    a = np.array([[0.5, 0.5], [-1.0, 2.0], [2.0, 2.0], [2.0, 2.0]])
    b = np.array([[0.5, 0.5], [5.0, 2.0], [2.5, 2.5], [2.0, 2.0]])
    out = np.full(4, 9.0)
    segment_distances(a, b, packed, 9.0, out)
    # in the frame; across it; in the hole (0.5 from the hole's edge); a point in the hole (1.0)
    np.testing.assert_array_equal(out, [0.0, 0.0, 0.5, 1.0])


def test_packed_index_grows_with_appends() -> None:
    index = StaticIndex([shapely.box(0.0, 0.0, 1.0, 1.0)], [0])
    _ = index.packed
    index.append([shapely.box(5.0, 0.0, 6.0, 1.0)], [1])
    out = np.full(1, 10.0)
    segment_distances(np.array([[4.0, 0.5]]), np.array([[4.0, 0.5]]), index.packed, 10.0, out)
    assert out[0] == 1.0  # the appended box, not only the first one
    np.testing.assert_array_equal(index.packed[1], [0, 4, 8])


def test_joined_packings_are_the_packing_of_both() -> None:
    # a view's merged index is packed by joining its memory's packing and its scan's
    rng = np.random.default_rng(5)
    polys = _obstacles(rng)
    for cut in (0, 1, 7, len(polys)):
        joined = join(pack_entries(polys[:cut]), pack_entries(polys[cut:]))
        whole = pack_entries(polys)
        for got, want in zip(joined, whole, strict=True):
            assert got.dtype == want.dtype
            np.testing.assert_array_equal(got, want)


def test_index_tree_is_built_on_first_query_and_covers_its_prefix() -> None:
    boxes = [shapely.box(float(i), 0.0, i + 0.5, 1.0) for i in range(12)]
    index = StaticIndex(boxes[:2], [0, 1])
    index.append(boxes[2:4], [2, 3])  # a tail of two, tested directly
    _, hits = index.query(shapely.box(-1.0, -1.0, 20.0, 2.0), "intersects")
    assert hits.tolist() == [0, 1, 2, 3]
    index.append(boxes[4:], list(range(4, 12)))  # past the tail limit: one tree over all
    _, hits = index.query(shapely.box(2.9, 0.2, 5.1, 0.4), "intersects")
    assert sorted(hits.tolist()) == [3, 4, 5]
    assert index.nearest_distance(np.array([[3.75, 0.5], [20.0, 0.5]])).tolist() == [0.25, 8.5]


def test_reflect_steps_is_reflect_step_repeated() -> None:
    rng = np.random.default_rng(1)
    room = Room(-3.0, 1.0, 17.0, 9.5)
    for trial in range(40):
        m = int(rng.integers(1, 12))
        lo = rng.uniform(-2.0, 0.0, (m, 2))
        hi = lo + rng.uniform(0.01, 12.0 if trial % 5 == 0 else 3.0, (m, 2))  # some wider than the room
        cur = rng.uniform(-1.0, 8.0, (m, 2))
        vel = rng.normal(0.0, 3.0 if trial % 3 else 0.3, (m, 2))
        n = int(rng.integers(1, 120))
        out, last = reflect_steps(cur, vel, lo, hi, room, n)
        c, v = cur, vel
        for i in range(n):
            c, v = reflect_step(c, v, lo, hi, room)
            np.testing.assert_array_equal(out[:, i], c)
        np.testing.assert_array_equal(last, v)


def test_reflect_one_is_reflect_step_for_one_obstacle() -> None:
    rng = np.random.default_rng(2)
    room = Room(-3.0, 1.0, 17.0, 9.5)
    bounced = 0
    for trial in range(2000):
        lo = rng.uniform(-2.0, 0.0, 2)
        hi = lo + rng.uniform(0.01, 12.0 if trial % 5 == 0 else 3.0, 2)  # some wider than the room
        cur = rng.uniform(-1.0, 8.0, 2)
        vel = rng.normal(0.0, 3.0 if trial % 3 else 0.3, 2)
        if trial % 7 == 0:
            vel[trial % 2] = 0.0
        want, want_v = reflect_step(cur[None, :], vel[None, :], lo[None, :], hi[None, :], room)
        got, got_v = reflect_one(cur, vel, lo, hi, room)
        # the same numbers, bit for bit (the sign of a zero included)
        assert np.array(got).tobytes() == want[0].tobytes() and np.array(got_v).tobytes() == want_v[0].tobytes()
        bounced += int(np.any(want_v[0] != vel))
    assert bounced > 200  # the walls were met often enough to test the reflection


def test_an_index_growing_piece_by_piece_packs_as_one_packing_of_all() -> None:
    # a view's memory grows by a few pieces per iteration; its packing grows in place
    rng = np.random.default_rng(8)
    polys = _obstacles(rng)
    index = StaticIndex(polys[:1], [0])
    _ = index.packed
    at = 1
    while at < len(polys):
        chunk = polys[at : at + int(rng.integers(1, 4))]
        index.append(chunk, list(range(at, at + len(chunk))))
        at += len(chunk)
        for got, want in zip(index.packed, pack_entries(polys[:at]), strict=True):
            assert got.dtype == want.dtype and got.flags.c_contiguous and got.flags.writeable
            np.testing.assert_array_equal(got, want)
    assert index.owners.tolist() == list(range(len(polys)))
