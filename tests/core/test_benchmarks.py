"""Moving AI and BARN importers (planner_core.suites.benchmarks) on inline data and the packaged files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from planner_core.data import benchmarks_dir
from planner_core.documents import PlannerSettings, parse_scenario
from planner_core.suites import benchmarks as B

DATA = benchmarks_dir()

TINY = "type octile\r\nheight 3\r\nwidth 4\r\nmap\r\n.@..\r\n.@T.\r\n....\r\n"


def test_parse_map_inline_crlf_and_blocked_letters() -> None:
    g = B.parse_map(TINY, "tiny.map")
    assert (g.width, g.height) == (4, 3)
    assert g.blocked.tolist() == [[False, True, False, False], [False, True, True, False], [False] * 4]


def test_octile_no_corner_cutting_by_hand() -> None:
    g = B.parse_map(TINY)
    # (0,0) down the left column, along the bottom row, up the right column: 7 straight moves;
    # the diagonals past the blocked cells would cut corners
    assert B.octile_distance(g.blocked, (0, 0), (3, 0)) == pytest.approx(7.0)
    assert B.octile_distance(g.blocked, (0, 0), (2, 2)) == pytest.approx(4.0)  # (0,1)->(1,2) cuts (1,1)
    open_grid = np.zeros((3, 3), dtype=bool)
    assert B.octile_distance(open_grid, (0, 0), (2, 1)) == pytest.approx(1 + math.sqrt(2))
    assert B.octile_distance(g.blocked, (0, 0), (1, 0)) == math.inf  # a blocked goal


def test_blocked_polygons_cover_exactly_the_blocked_cells() -> None:
    rng = np.random.default_rng(3)
    grid = rng.random((40, 50)) < 0.3
    grid[10:30, 10] = grid[10, 10:40] = grid[29, 10:40] = grid[10:30, 39] = True  # a room wall: a hole
    polys = B.blocked_polygons(grid)
    assert sum(p.area for p in polys) == pytest.approx(grid.sum())
    for p in polys:
        assert p.is_valid and not p.interiors and p.exterior.is_simple
        assert len(p.exterior.coords) - 1 <= B.MAX_POLYGON_VERTICES
    union = shapely.union_all(polys)
    r, c = np.mgrid[0:40, 0:50]
    inside = shapely.contains_xy(union, c.ravel() + 0.5, r.ravel() + 0.5).reshape(grid.shape)
    assert (inside == grid).all()
    small = B.blocked_polygons(grid, limit=8)
    assert sum(p.area for p in small) == pytest.approx(grid.sum())
    assert all(len(p.exterior.coords) - 1 <= 8 for p in small)


def test_parse_scen_both_release_styles() -> None:
    text = ("version 1\n"
            "5\troom-32-32-4.map\t32\t32\t21\t14\t9\t0\t23.65685425\n"
            "1\tmaps/rooms/32room_000.map\t512\t512\t479\t146\t477\t142\t4.82843\n")
    a, b = B.parse_scen(text)
    assert (a.bucket, a.map_name, a.start, a.goal, a.optimal, a.index) == (5, "room-32-32-4.map", (21, 14), (9, 0), 23.65685425, 0)
    assert (b.map_name, b.width, b.optimal, b.index) == ("32room_000.map", 512, 4.82843, 1)


def test_scaled_planner() -> None:
    d = B.scaled_planner(0.15, "apf")
    assert d["algorithm"] == "apf"
    assert d["ds"] == pytest.approx(0.05) and d["hard_margin"] == pytest.approx(0.005)
    assert d["sensing_range"] == pytest.approx(1.0) and d["apf_influence"] == pytest.approx(0.5)
    PlannerSettings(**d)  # still consistent


def test_movingai_map_cells_and_a_scen_line_reproduced() -> None:
    folder = DATA / "movingai"
    g = B.parse_map(folder / "room-32-32-4.map")
    assert int((~g.blocked).sum()) == 682  # SOURCE.md: passable cells
    berlin = B.parse_map(folder / "Berlin_0_512.map")  # CRLF
    assert berlin.blocked.shape == (512, 512) and int((~berlin.blocked).sum()) == 196667
    lines = B.parse_scen(folder / "room-32-32-4-random-1.scen")
    assert len(lines) == 341
    ln = lines[0]
    assert B.octile_distance(g.blocked, ln.start, ln.goal) == pytest.approx(ln.optimal, abs=1e-6)
    polys = B.blocked_polygons(g.blocked)
    assert sum(p.area for p in polys) == pytest.approx(1024 - 682)


def test_movingai_scenario_window_keeps_the_optimum() -> None:
    folder = DATA / "movingai"
    g = B.parse_map(folder / "random512-10-0.map")
    ln = B.pick_lines(B.parse_scen(folder / "random512-10-0.map.scen"), 1, 60.0)[0]
    doc, meta = B.movingai_scenario(g, ln, step=0.25, capture_radius=0.125)
    sc = parse_scenario(doc)
    assert sc.chaser.start == (ln.start[0] + 0.5, ln.start[1] + 0.5)
    assert sc.target.start == sc.target.goal == (ln.goal[0] + 0.5, ln.goal[1] + 0.5)
    c0, r0, c1, r1 = meta["window"]
    assert (c1 - c0) * (r1 - r0) < 512 * 512 / 4
    sub = g.blocked[r0:r1, c0:c1]
    d = B.octile_distance(sub, (ln.start[0] - c0, ln.start[1] - r0), (ln.goal[0] - c0, ln.goal[1] - r0))
    assert d == pytest.approx(ln.optimal, abs=1e-6)
    assert sum(shapely.area(s.polygon()) for s in sc.static_obstacles) == pytest.approx(sub.sum())
    assert sc.planner.ds == pytest.approx(0.5 * 0.25 / 1.5)


def test_barn_world_and_reference_length() -> None:
    folder = DATA / "barn"
    cyl = B.parse_barn_world(folder / "worlds" / "world_20.world")
    assert len(cyl) == 181 and {r for _, _, r in cyl} == {0.075}
    path = B.parse_barn_path(folder / "path_files" / "path_20.npy")
    assert len(path) == 33
    assert B.barn_reference_length(path) == pytest.approx(11.2285, abs=1e-4)  # SOURCE.md's table
    doc, meta = B.barn_scenario(cyl, path, name="barn-20")
    sc = parse_scenario(doc)
    assert len(sc.static_obstacles) == 181 and sc.target.goal == B.BARN_GOAL == sc.target.start
    assert meta["reference_length"] == pytest.approx(11.2285, abs=1e-4)
