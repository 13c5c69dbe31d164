"""The generated scenario families (``planner_core.suites.generators``): valid documents, deterministic,
solvable by construction (gaps checked here with independent shapely geometry)."""

from __future__ import annotations

import copy
import json
import math
import re

import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from planner_core.suites import generators
from planner_core.suites.generators import FAMILIES, generate, validate_case

SEEDS = (0, 7, 2024)
COUNT = 8


def _geom(shape: dict, grow: float = 0.0):
    """Exact-enough geometry of a shape dict, grown by ``grow`` (circles: a point + radius)."""
    t = shape["type"]
    if t == "circle":
        return Point(shape["center"]), float(shape["radius"]) + grow
    if t == "rectangle":
        g = box(*shape["min"], *shape["max"])
    else:
        g = Polygon(shape["points"])
    return g, grow


def _distance(a: dict | list, b: dict | list) -> float:
    ga, ra = _geom(a) if isinstance(a, dict) else (Point(a), 0.0)
    gb, rb = _geom(b) if isinstance(b, dict) else (Point(b), 0.0)
    return float(shapely.distance(ga, gb)) - ra - rb


def _bounds(shape: dict) -> tuple[float, float, float, float]:
    g, r = _geom(shape)
    x0, y0, x1, y1 = g.bounds
    return x0 - r, y0 - r, x1 + r, y1 + r


def _robot_points(doc: dict) -> dict[str, list]:
    """The starts, the goal and the route's waypoints (a track has no goal: its points are
    checked by the track tests)."""
    t = doc["target"]
    out = {"target.start": t["start"], "chaser.start": doc["chaser"]["start"]}
    if "goal" in t:
        out["target.goal"] = t["goal"]
    out.update({f"target.route[{i}]": w for i, w in enumerate(t.get("route", []))})
    return out


@pytest.fixture(scope="module", params=FAMILIES)
def family_docs(request) -> tuple[str, list[dict]]:
    return request.param, [d for s in SEEDS for d in generate(request.param, COUNT, s)]


# --------------------------------------------------------------------------- validity


def test_documents_parse_with_the_schema(family_docs, helpers):
    schema = helpers.require("documents")
    family, docs = family_docs
    for doc in docs:
        scn = schema.parse_scenario(copy.deepcopy(doc))
        assert scn.name == doc["name"]


def test_documents_are_plain_json(family_docs):
    _, docs = family_docs
    for doc in docs:
        assert json.loads(json.dumps(doc, allow_nan=False)) == doc
        assert doc["schema"] == "pathchase.scenario/1"


def test_names_and_seeds(family_docs):
    family, _ = family_docs
    docs = generate(family, COUNT, 3)
    assert [d["name"] for d in docs] == [f"{family}-{i:04d}" for i in range(COUNT)]
    assert all(re.fullmatch(rf"{family}-\d{{4}}", d["name"]) for d in docs)
    seeds = [d["seed"] for d in docs]
    assert len(set(seeds)) == len(seeds)
    assert all(isinstance(s, int) and 0 <= s < 2**31 for s in seeds)


def test_validate_case_passes(family_docs):
    _, docs = family_docs
    for doc in docs:
        validate_case(doc)


def test_gaps_and_free_starts(family_docs):
    """Static obstacles ≥ 6 from the walls, each other, the starts and the goal; starts and goal
    in the room and ≥ 3 from dynamic obstacles at iteration 0; dynamic shapes in the room."""
    _, docs = family_docs
    for doc in docs:
        room = doc["room"]
        w, h = room["xmax"] - room["xmin"], room["ymax"] - room["ymin"]
        assert 0 < w <= 300 and 0 < h <= 240, doc["name"]
        statics = doc["static_obstacles"]
        for i, s in enumerate(statics):
            x0, y0, x1, y1 = _bounds(s)
            assert (x0 - room["xmin"] >= 6 - 1e-9 and y0 - room["ymin"] >= 6 - 1e-9
                    and room["xmax"] - x1 >= 6 - 1e-9 and room["ymax"] - y1 >= 6 - 1e-9), \
                f"{doc['name']} static {i} too close to the walls"
            for j in range(i):
                assert _distance(s, statics[j]) >= 6 - 1e-9, f"{doc['name']} static {i}/{j}"
            if s["type"] == "polygon":
                poly = Polygon(s["points"])
                assert poly.is_valid and poly.exterior.is_simple and len(s["points"]) >= 3
        for d in doc["dynamic_obstacles"]:
            x0, y0, x1, y1 = _bounds(d["shape"])
            assert (x0 >= room["xmin"] and y0 >= room["ymin"] and x1 <= room["xmax"]
                    and y1 <= room["ymax"]), f"{doc['name']} dynamic outside the room"
            assert 0 < d["speed"] <= 0.8 * doc["target"]["step"] + 1e-12
        for name, p in _robot_points(doc).items():
            assert room["xmin"] <= p[0] <= room["xmax"] and room["ymin"] <= p[1] <= room["ymax"]
            for s in statics:
                assert _distance(p, s) >= 6 - 1e-9, f"{doc['name']} {name} near a static obstacle"
            for d in doc["dynamic_obstacles"]:
                assert _distance(p, d["shape"]) >= 3, f"{doc['name']} {name} near a dynamic one"
        assert doc["chaser"]["step"] >= 1.3 * doc["target"]["step"]
        assert doc["capture_radius"] == 2.0 and doc["max_iterations"] >= 1500


def test_free_space_connects_the_robots(family_docs):
    """Solvable by construction: with the static obstacles grown by 2, the starts and the goal
    are still in one connected piece of free space."""
    _, docs = family_docs
    for doc in docs:
        r = doc["room"]
        grown = []
        for s in doc["static_obstacles"]:
            g, rad = _geom(s, 2.0)
            grown.append(g.buffer(rad, quad_segs=32) if rad else g.buffer(2.0, join_style="mitre"))
        free = box(r["xmin"], r["ymin"], r["xmax"], r["ymax"]).difference(shapely.union_all(grown))
        parts = list(getattr(free, "geoms", [free]))
        owner = {name: next(i for i, part in enumerate(parts) if part.covers(Point(p)))
                 for name, p in _robot_points(doc).items()}
        assert len(set(owner.values())) == 1, f"{doc['name']}: free space split {owner}"


# --------------------------------------------------------------------------- families


def test_open_family():
    docs = [d for s in SEEDS for d in generate("open", COUNT, s)]
    kinds = set()
    for doc in docs:
        assert 4 <= len(doc["static_obstacles"]) <= 15
        assert 1 <= len(doc["dynamic_obstacles"]) <= 4
        kinds |= {s["type"] for s in doc["static_obstacles"]}
        for s in doc["static_obstacles"]:
            g, _ = _geom(s)
            if s["type"] == "polygon":
                assert g.area == pytest.approx(g.convex_hull.area), "open polygons are convex"
    assert kinds == {"polygon", "circle", "rectangle"}


def test_trap_family_u_around_the_chaser_opening_away_from_the_target():
    for doc in [d for s in SEEDS for d in generate("trap", COUNT, s)]:
        u = doc["static_obstacles"][0]
        assert u["type"] == "polygon"
        poly = Polygon(u["points"])
        assert poly.is_valid and poly.exterior.is_simple
        assert poly.area < 0.8 * poly.convex_hull.area, "the U is non-convex"
        shrunk = poly.buffer(-1.49, join_style="mitre")
        assert isinstance(shrunk, Polygon) and not shrunk.is_empty, "U walls at least 3 thick"
        chaser = Point(doc["chaser"]["start"])
        target = Point(doc["target"]["start"])
        assert poly.convex_hull.contains(chaser) and not poly.intersects(chaser)
        assert not poly.convex_hull.buffer(1.0).contains(target)
        # the target is behind the U's bottom: the straight line to it crosses the U
        assert poly.intersects(shapely.LineString([chaser, target]))
        # the opening points away from the target: the U's axis (from its pocket's centre to its
        # mouth, where the pocket meets the convex hull's boundary) points away from the target
        hull = poly.convex_hull
        pocket = max(getattr(d := hull.difference(poly), "geoms", [d]), key=lambda g: g.area)
        assert pocket.covers(chaser), "the chaser is in the U's pocket"
        mouth = pocket.boundary.intersection(hull.boundary.buffer(1e-6)).centroid
        centre = pocket.centroid
        out = (mouth.x - centre.x, mouth.y - centre.y)
        to_target = (target.x - centre.x, target.y - centre.y)
        cos = (out[0] * to_target[0] + out[1] * to_target[1]) / (math.hypot(*out) * math.hypot(*to_target))
        assert cos < -0.5, f"{doc['name']}: the U opens towards the target (cos {cos:.2f})"


def test_busy_family():
    for doc in [d for s in SEEDS for d in generate("busy", COUNT, s)]:
        assert 10 <= len(doc["dynamic_obstacles"]) <= 25
        assert len(doc["static_obstacles"]) <= 4
        assert {d["shape"]["type"] for d in doc["dynamic_obstacles"]} <= {"circle", "rectangle"}
        assert max(d["speed"] for d in doc["dynamic_obstacles"]) <= 0.8 * doc["target"]["step"]


def test_maze_family_corridors():
    for doc in [d for s in SEEDS for d in generate("maze", COUNT, s)]:
        walls = doc["static_obstacles"]
        assert len(walls) >= 2 and all(w["type"] == "rectangle" for w in walls)
        sides = [sorted((w["max"][0] - w["min"][0], w["max"][1] - w["min"][1])) for w in walls]
        assert all(lo >= 3 for lo, _ in sides)
        assert max(hi / lo for lo, hi in sides) >= 10, "long walls"
        for i in range(len(walls)):
            for j in range(i):
                assert _distance(walls[i], walls[j]) >= 12 - 1e-9, "corridors and openings ≥ 12"


# --------------------------------------------------------------------------- determinism


@pytest.mark.parametrize("family", FAMILIES)
def test_deterministic_for_a_seed_and_different_for_another(family):
    a = generate(family, 5, 11)
    assert a == generate(family, 5, 11)
    assert generate(family, 3, 11) == a[:3], "case i does not depend on count"
    b = generate(family, 5, 12)
    assert all(x != y for x, y in zip(a, b))
    strip = lambda d: {k: v for k, v in d.items() if k not in ("seed", "name")}  # noqa: E731
    assert all(strip(x) != strip(y) for x, y in zip(a, b))
    assert len({json.dumps(strip(d), sort_keys=True) for d in a}) == len(a)


def test_no_global_random_state():
    import random

    import numpy as np

    np.random.seed(1)
    random.seed(1)
    a = generate("open", 2, 5)
    np.random.seed(2)
    random.seed(2)
    assert generate("open", 2, 5) == a
    state = np.random.get_state()[1].copy()
    generate("busy", 2, 5)
    assert (np.random.get_state()[1] == state).all(), "the global numpy state was used"


def test_bad_arguments_and_bad_cases():
    with pytest.raises(ValueError, match="unknown family"):
        generate("forest", 1, 0)
    with pytest.raises(ValueError):
        generate("open", -1, 0)
    assert generate("open", 0, 0) == []
    doc = generate("open", 1, 0)[0]
    bad = copy.deepcopy(doc)
    s = bad["static_obstacles"][0]
    bad["chaser"]["start"] = list(map(float, s.get("center") or s.get("min") or s["points"][0]))
    with pytest.raises(ValueError, match="chaser.start"):
        validate_case(bad)
    bad = copy.deepcopy(doc)
    bad["chaser"]["step"] = 1.1
    with pytest.raises(ValueError, match="chaser.step"):
        validate_case(bad)
    assert math.isclose(generators.GAP, 6.0)


# --------------------------------------------------------------------------- targets that turn back


def test_patrol_family_routes_turn_back_for_ever():
    docs = [d for s in SEEDS for d in generate("patrol", COUNT, s)]
    for doc in docs:
        t = doc["target"]
        assert t["loop"] is True and 1 <= len(t["route"]) <= 2, doc["name"]
        course = [t["start"], *t["route"], t["goal"], t["route"][0]]
        # every leg is a real drive (not a waypoint on top of the last one) ...
        legs = [math.dist(a, b) for a, b in zip(course[:-1], course[1:])]
        assert min(legs[1:]) >= 25.0, (doc["name"], legs)
        # ... and round the loop the target heads back the way it came at least once: some pair
        # of consecutive legs turns by more than 90 degrees
        loop = [*t["route"], t["goal"]]
        loop = loop + loop[:2]
        turns = []
        for a, b, c in zip(loop[:-2], loop[1:-1], loop[2:]):
            u = (b[0] - a[0], b[1] - a[1])
            v = (c[0] - b[0], c[1] - b[1])
            cos = (u[0] * v[0] + u[1] * v[1]) / (math.hypot(*u) * math.hypot(*v))
            turns.append(math.degrees(math.acos(max(-1.0, min(1.0, cos)))))
        assert max(turns) > 90.0, (doc["name"], turns)


def test_track_family_steps_clearance_and_pauses():
    docs = [d for s in SEEDS[:2] for d in generate("track", COUNT // 2, s)]
    for doc in docs:
        t = doc["target"]
        assert "goal" not in t and "route" not in t, doc["name"]
        pts = [t["start"], *t["track"]]
        steps = [math.dist(a, b) for a, b in zip(pts[:-1], pts[1:])]
        assert max(steps) <= t["step"] + 1e-9, doc["name"]
        statics = shapely.union_all([_geom(s)[0].buffer(_geom(s)[1]) if _geom(s)[1] else _geom(s)[0]
                                     for s in doc["static_obstacles"]] or [Point()])
        clear = shapely.distance(shapely.points(t["track"]), statics) if not statics.is_empty else None
        if clear is not None:
            assert clear.min() >= generators.TRACK_MARGIN - 0.02, doc["name"]  # circles: buffer's chords
        r = doc["room"]
        assert min(min(x - r["xmin"], r["xmax"] - x, y - r["ymin"], r["ymax"] - y) for x, y in t["track"]) \
            >= generators.TRACK_MARGIN - 1e-9
        # it stops (a run of at least 5 zero steps) and starts again after
        still = [s == 0.0 for s in steps]
        runs = [i for i in range(len(still) - 5) if all(still[i:i + 5]) and any(not z for z in still[i + 5:])]
        assert runs, doc["name"]
        assert doc["max_iterations"] > len(t["track"])
