"""Importers for public path-planning benchmarks: Moving AI grid maps and BARN worlds.

Every function takes file *contents* (``str`` / ``bytes``) or a path the caller gives; nothing
here knows where the data lives. The output is a scenario document (``pathchase.scenario/1``)
with a static target (``target.start == target.goal``) plus the reference numbers the bench
scores against.

**Moving AI** (Sturtevant 2012; ``.map`` / ``.scen``, see the data's SOURCE.md):

* a ``.map`` has the header ``type octile`` / ``height H`` / ``width W`` / ``map`` and H rows of
  W characters; ``.``, ``G`` and ``S`` are passable, ``@``, ``O``, ``T`` and ``W`` blocked. CRLF
  line ends and blanks at the end of a row are accepted; another letter, a row of another
  length or more rows than the header's height are errors naming the line;
* blocked cell (column c, row r) is the closed unit square [c, c+1] × [r, r+1] (x = column,
  y = row, as in the files: the picture is mirrored top to bottom, the geometry is not
  affected); the squares are united (shapely), collinear vertices dropped, and the union is cut
  at integer coordinates into simple polygons without holes of at most
  :data:`MAX_POLYGON_VERTICES` vertices, so it is a valid scenario. Plain boxes become
  ``rectangle`` obstacles;
* a ``.scen`` line ``bucket map width height sx sy gx gy optimal`` becomes a chase with the
  chaser at (sx + ½, sy + ½) and a static target at (gx + ½, gy + ½); ``optimal`` is the octile
  length (8-connected, no corner cutting), the reference of ``median_path_ratio``;
* big maps are cut to a *window*: the bounding box of start and goal plus a margin, grown
  until an octile A* inside the window (:func:`octile_distance`) reproduces the file's
  ``optimal``, so the window changes nothing about the reference. The window is the room.

**BARN** (Perille et al. 2020; Gazebo ``.world`` and ``path_N.npy``):

* every ``unit_cylinder_N`` model (counted once: each appears again in the world's
  ``<state>``) is a circle obstacle with the cylinder's radius at its pose;
* the room is x ∈ [−4.5, 0] (the two cylinder walls of the U sit on its edges, so nothing can
  drive round the outside, as in the real world) and y ∈ [0, 14];
* start (−2.25, 3), goal (−2.25, 13) as in the challenge's ``run.py``; the reference path's
  (row, col) points map to x = 0.15·row − 4.575, y = 0.15·col + 5.075 and its reference length
  is |start − p0| + Σ segments + |p_last − goal|.

The robots' sizes follow the map: the step is given in the map's units and every length
setting of the planner (``ds``, ``ls_scale``, ``sensing_range``, ``wall_distance``,
``memory_radius``, ``hard_margin``, ``apf_influence``, ``visibility_margin``) is its default
scaled by ``step / 1.5`` (1.5 is the paper's chaser step): :func:`scaled_planner`.
"""

from __future__ import annotations

import heapq
import io
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely

__all__ = [
    "BARN_GOAL",
    "BARN_ROOM",
    "BARN_START",
    "GridMap",
    "ScenLine",
    "barn_reference_length",
    "barn_scenario",
    "blocked_polygons",
    "movingai_scenario",
    "octile_distance",
    "parse_barn_path",
    "parse_barn_world",
    "parse_map",
    "parse_scen",
    "read_text",
    "scaled_planner",
]

PASSABLE = frozenset(".GS")
TERRAIN = ".GS@OTW"  #: every letter of the format: the passable ones, then the blocked ones
MAX_POLYGON_VERTICES = 500  # below the schema's 1000 per polygon
PAPER_CHASER_STEP = 1.5
#: The built-in planners' length settings and their defaults (at the paper's scale).
LENGTH_SETTINGS: dict[str, float] = {"ds": 0.5, "ls_scale": 1.0, "sensing_range": 10.0, "wall_distance": 1.5,
                                     "memory_radius": 1.0, "hard_margin": 0.05, "apf_influence": 5.0,
                                     "visibility_margin": 0.5}

BARN_START = (-2.25, 3.0)
BARN_GOAL = (-2.25, 13.0)
BARN_ROOM = {"xmin": -4.5, "ymin": 0.0, "xmax": 0.0, "ymax": 14.0}


def read_text(source: str | bytes | os.PathLike[str]) -> str:
    """File contents: a path (``Path``) is read, ``bytes`` decoded, a ``str`` taken as is."""
    if isinstance(source, os.PathLike):
        return Path(source).read_text(encoding="utf-8", errors="strict")
    if isinstance(source, bytes):
        return source.decode("utf-8")
    return source


def scaled_planner(step: float, algorithm: str = "pso-ba", **extra: Any) -> dict[str, Any]:
    """A ``planner`` document with every length setting of any built-in planner scaled by
    ``step / 1.5`` (the defaults times that): the same for every planner the bench runs on the
    case, each taking those it has (``planner_core.planners.registry.fit_settings``)."""
    f = float(step) / PAPER_CHASER_STEP
    out: dict[str, Any] = {"algorithm": algorithm}
    for name, default in LENGTH_SETTINGS.items():
        out[name] = default * f
    out.update(extra)
    return out


# ============================================================================ Moving AI


@dataclass(frozen=True)
class GridMap:
    """A Moving AI map: ``blocked[r, c]`` is True for a blocked cell (row r from the top)."""

    name: str
    blocked: np.ndarray = field(repr=False)

    @property
    def height(self) -> int:
        """Rows."""
        return int(self.blocked.shape[0])

    @property
    def width(self) -> int:
        """Columns."""
        return int(self.blocked.shape[1])


@dataclass(frozen=True)
class ScenLine:
    """One problem of a Moving AI ``.scen`` file: a start and a goal cell on a map, with the
    optimal (octile) path length."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]  # (column, row)
    goal: tuple[int, int]
    optimal: float
    index: int = 0  # line number among the problems (0-based)


def parse_map(source: str | bytes | os.PathLike[str], name: str = "") -> GridMap:
    """Parse a ``.map`` file (contents or a ``Path``)."""
    if isinstance(source, os.PathLike) and not name:
        name = Path(source).name
    lines = read_text(source).replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if lines[-1] == "":
        lines.pop()  # the final newline ends the last line; it starts none
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if line == "map":
            break
        if line:
            key, _, value = line.partition(" ")
            header[key] = value.strip()
    else:
        raise ValueError("map: no 'map' line")
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise ValueError("map: header needs 'height H' and 'width W'") from None
    if h < 1 or w < 1:
        raise ValueError(f"map: height and width must be at least 1, got height {h}, width {w}")
    # trailing blanks end a row (some editors leave them); anything else must be a cell
    rows = [r.rstrip(" \t") for r in lines[i : i + h]]
    expected = f"expected {h} rows of {w} characters after the 'map' line"
    if len(rows) < h or any(len(r) != w for r in rows):
        # name the first row that is missing or of the wrong length by its line of the file (1-based)
        bad = next((n for n, r in enumerate(rows) if len(r) != w), len(rows))
        got = f"line {i + bad + 1} has {len(rows[bad])}" if bad < len(rows) else f"the file ends at line {i + bad}"
        raise ValueError(f"map: {expected}, but {got}")
    extra = next((n for n in range(i + h, len(lines)) if lines[n].strip()), None)
    if extra is not None:
        raise ValueError(f"map: {expected}, but line {extra + 1} holds one more (does the header's height match?)")
    for n, r in enumerate(rows):
        bad_col = next((c for c, ch in enumerate(r) if ch not in TERRAIN), None)
        if bad_col is not None:
            raise ValueError(f"map: line {i + n + 1}, column {bad_col + 1}: {r[bad_col]!r} is not a terrain letter "
                             f"({' '.join(TERRAIN)})")
    grid = np.array([[ch not in PASSABLE for ch in r] for r in rows], dtype=bool)
    return GridMap(name=name, blocked=grid)


def parse_scen(source: str | bytes | os.PathLike[str]) -> list[ScenLine]:
    """Parse a ``.scen`` file (``version 1`` then 9 tab-separated fields per problem)."""
    out: list[ScenLine] = []
    for raw in read_text(source).replace("\r", "").split("\n"):
        if not raw.strip() or raw.startswith("version"):
            continue
        parts = raw.split("\t")
        if len(parts) != 9:
            parts = raw.split()
        if len(parts) != 9:
            raise ValueError(f"scen: expected 9 fields, got {raw!r}")
        b, m, w, h, sx, sy, gx, gy, opt = parts
        out.append(ScenLine(int(b), os.path.basename(m), int(w), int(h), (int(sx), int(sy)),
                            (int(gx), int(gy)), float(opt), len(out)))
    return out


_MOVES = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
          (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2)), (-1, 1, math.sqrt(2)), (-1, -1, math.sqrt(2))]


def octile_distance(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """Octile A* (8-connected, diagonal √2, no corner cutting) from (col, row) to (col, row).

    ``blocked[r, c]``; cells outside the array are blocked. ``inf`` when unreachable.
    """
    h, w = blocked.shape
    (sc, sr), (gc, gr) = start, goal
    if blocked[sr, sc] or blocked[gr, gc]:
        return math.inf
    s2 = math.sqrt(2) - 2.0

    def heur(c: int, r: int) -> float:
        dx, dy = abs(c - gc), abs(r - gr)
        return dx + dy + s2 * min(dx, dy)

    g = {(sc, sr): 0.0}
    heap = [(heur(sc, sr), 0.0, sc, sr)]
    done: set[tuple[int, int]] = set()
    while heap:
        _, gv, c, r = heapq.heappop(heap)
        if (c, r) in done:
            continue
        if (c, r) == (gc, gr):
            return gv
        done.add((c, r))
        for dc, dr, cost in _MOVES:
            nc, nr = c + dc, r + dr
            if not (0 <= nc < w and 0 <= nr < h) or blocked[nr, nc]:
                continue
            if dc and dr and (blocked[r, nc] or blocked[nr, c]):
                continue  # no corner cutting
            ng = gv + cost
            if ng < g.get((nc, nr), math.inf) - 1e-12:
                g[(nc, nr)] = ng
                heapq.heappush(heap, (ng + heur(nc, nr), ng, nc, nr))
    return math.inf


def _split(poly: shapely.Polygon, limit: int) -> list[shapely.Polygon]:
    """Cut a grid polygon at integer coordinates until each piece is simple, holeless, small."""
    n = len(poly.exterior.coords) - 1
    if not poly.interiors and n <= limit and poly.exterior.is_simple:
        return [poly]
    x0, y0, x1, y1 = poly.bounds
    cut: float
    if x1 - x0 >= y1 - y0:
        cut = math.floor((x0 + x1) / 2)
        if cut <= x0:
            cut = x0 + 1
        halves = [shapely.box(x0 - 1, y0 - 1, cut, y1 + 1), shapely.box(cut, y0 - 1, x1 + 1, y1 + 1)]
    else:
        cut = math.floor((y0 + y1) / 2)
        if cut <= y0:
            cut = y0 + 1
        halves = [shapely.box(x0 - 1, y0 - 1, x1 + 1, cut), shapely.box(x0 - 1, cut, x1 + 1, y1 + 1)]
    out: list[shapely.Polygon] = []
    for half in halves:
        part = shapely.simplify(shapely.intersection(poly, half), 0.0)
        for g in getattr(part, "geoms", [part]):
            if isinstance(g, shapely.Polygon) and g.area > 0.5:
                out.extend(_split(g, limit))
    return out


def blocked_polygons(
    blocked: np.ndarray, window: tuple[int, int, int, int] | None = None, limit: int = MAX_POLYGON_VERTICES
) -> list[shapely.Polygon]:
    """The blocked cells (inside ``window`` = (c0, r0, c1, r1), exclusive ends) as polygons.

    Unit squares merged row by row into runs, united, and cut into simple polygons without
    holes; their union covers exactly the blocked cells.
    """
    h, w = blocked.shape
    c0, r0, c1, r1 = window if window is not None else (0, 0, w, h)
    boxes = []
    for r in range(r0, r1):
        row = blocked[r, c0:c1]
        if not row.any():
            continue
        padded = np.concatenate([[False], row, [False]])
        edges = np.flatnonzero(padded[1:] != padded[:-1])
        for a, b in zip(edges[::2], edges[1::2], strict=True):  # the padded row starts and ends free
            boxes.append(shapely.box(c0 + a, r, c0 + b, r + 1))
    if not boxes:
        return []
    united = shapely.simplify(shapely.union_all(np.asarray(boxes, dtype=object)), 0.0)
    out: list[shapely.Polygon] = []
    for g in getattr(united, "geoms", [united]):
        if isinstance(g, shapely.Polygon) and not g.is_empty:
            out.extend(_split(g, limit))
    return out


def _shape_doc(poly: shapely.Polygon) -> dict[str, Any]:
    c = np.asarray(poly.exterior.coords)[:-1]
    x0, y0, x1, y1 = poly.bounds
    if len(c) == 4 and math.isclose(poly.area, (x1 - x0) * (y1 - y0)):
        return {"type": "rectangle", "min": [x0, y0], "max": [x1, y1]}
    return {"type": "polygon", "points": [[float(x), float(y)] for x, y in c]}


def _window(grid: GridMap, line: ScenLine, margin: int, full_below: int) -> tuple[int, int, int, int]:
    if grid.width * grid.height <= full_below:
        return 0, 0, grid.width, grid.height
    (sc, sr), (gc, gr) = line.start, line.goal
    tol = max(1e-6, 1e-5 * line.optimal)  # the older hog2 files have 6 significant digits
    m = margin
    while True:
        win = (max(0, min(sc, gc) - m), max(0, min(sr, gr) - m),
               min(grid.width, max(sc, gc) + m + 1), min(grid.height, max(sr, gr) + m + 1))
        if win == (0, 0, grid.width, grid.height):
            return win
        c0, r0, c1, r1 = win
        d = octile_distance(grid.blocked[r0:r1, c0:c1], (sc - c0, sr - r0), (gc - c0, gr - r0))
        if abs(d - line.optimal) <= tol:
            return win
        m *= 2


def movingai_scenario(
    grid: GridMap,
    line: ScenLine,
    *,
    step: float = 0.5,
    capture_radius: float = 0.25,
    margin: int = 8,
    full_below: int = 64 * 64,
    seed: int = 0,
    algorithm: str = "pso-ba",
) -> tuple[dict[str, Any], dict[str, Any]]:
    """One scen line as a scenario document, and its reference data.

    Maps of at most ``full_below`` cells are used whole; bigger ones are cut to a window (see
    the module docstring). ``max_iterations`` is 4 × the optimal length in steps, plus 100.
    The reference data: ``optimal`` (octile length), ``goal``, ``window``, ``blocked_cells``.
    """
    c0, r0, c1, r1 = _window(grid, line, margin, full_below)
    polys = blocked_polygons(grid.blocked, (c0, r0, c1, r1))
    start = [line.start[0] + 0.5, line.start[1] + 0.5]
    goal = [line.goal[0] + 0.5, line.goal[1] + 0.5]
    name = f"{os.path.splitext(grid.name)[0] or line.map_name}#{line.index}"
    doc = {
        "schema": "pathchase.scenario/1",
        "name": name[:200],
        "room": {"xmin": float(c0), "ymin": float(r0), "xmax": float(c1), "ymax": float(r1)},
        "static_obstacles": [_shape_doc(p) for p in polys],
        "dynamic_obstacles": [],
        "target": {"start": goal, "goal": goal, "step": float(step)},
        "chaser": {"start": start, "step": float(step)},
        "capture_radius": float(capture_radius),
        "max_iterations": int(min(100_000, math.ceil(4.0 * line.optimal / step) + 100)),
        "seed": int(seed),
        "planner": scaled_planner(step, algorithm),
        "target_planner": scaled_planner(step),
    }
    meta = {
        "optimal": float(line.optimal),
        "goal": goal,
        "window": [c0, r0, c1, r1],
        "blocked_cells": int(grid.blocked[r0:r1, c0:c1].sum()),
        "bucket": line.bucket,
    }
    return doc, meta


def pick_lines(lines: Sequence[ScenLine], count: int, max_optimal: float | None = None) -> list[ScenLine]:
    """``count`` problems spread evenly over the file's range of optimal lengths (deterministic).

    Sorted by (optimal, line number), the lines at evenly spaced ranks are taken, after dropping
    the trivial ones (optimal < 4) and, with ``max_optimal``, the longer ones.
    """
    pool = sorted((ln for ln in lines if ln.optimal >= 4.0 and (max_optimal is None or ln.optimal <= max_optimal)),
                  key=lambda ln: (ln.optimal, ln.index))
    if count <= 0 or not pool:
        return []
    if count >= len(pool):
        return pool
    ranks = np.linspace(0, len(pool) - 1, count + 2)[1:-1] if count > 1 else [len(pool) // 2]
    return [pool[int(round(r))] for r in ranks]


# ============================================================================ BARN


def parse_barn_world(source: str | bytes | os.PathLike[str]) -> list[tuple[float, float, float]]:
    """The cylinders (x, y, radius) of a BARN ``.world``, each ``unit_cylinder_N`` once."""
    root = ET.fromstring(read_text(source))
    world = root.find("world")
    if world is None:
        raise ValueError("world: no <world> element")
    out: dict[str, tuple[float, float, float]] = {}
    for model in world.iter("model"):
        name = model.get("name", "")
        if not name.startswith("unit_cylinder") or name in out:
            continue
        radius = model.find("link/collision/geometry/cylinder/radius")
        if radius is None:
            radius = model.find(".//cylinder/radius")
        pose = model.find("pose")
        if radius is None or pose is None:
            continue  # the <state> copy: no geometry, already counted
        if pose.text is None or radius.text is None:
            raise ValueError(f"world: model {name!r} has an empty <pose> or <radius>")
        try:
            x, y = (float(v) for v in pose.text.split()[:2])
        except ValueError:
            raise ValueError(f"world: model {name!r}: <pose> {pose.text.strip()!r} does not start with two numbers x y") from None
        try:
            r = float(radius.text)
        except ValueError:
            raise ValueError(f"world: model {name!r}: <radius> {radius.text.strip()!r} is not a number") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"world: model {name!r}: <pose> {pose.text.strip()!r} is not finite")
        if not (math.isfinite(r) and r > 0.0):
            raise ValueError(f"world: model {name!r}: <radius> {radius.text.strip()!r} must be a positive number")
        out[name] = (x, y, r)
    return list(out.values())


def parse_barn_path(source: bytes | os.PathLike[str] | np.ndarray) -> np.ndarray:
    """A BARN ``path_N.npy`` ((row, col) grid points) as (n, 2) world coordinates."""
    if isinstance(source, np.ndarray):
        rc = source
    elif isinstance(source, bytes):
        rc = np.load(io.BytesIO(source), allow_pickle=False)
    else:
        rc = np.load(Path(source), allow_pickle=False)
    rc = np.asarray(rc, dtype=float).reshape(-1, 2)
    return np.stack([0.15 * rc[:, 0] - 4.575, 0.15 * rc[:, 1] + 5.075], axis=1)


def barn_reference_length(path_xy: np.ndarray, start: Sequence[float] = BARN_START,
                          goal: Sequence[float] = BARN_GOAL) -> float:
    """|start − p0| + Σ segments + |p_last − goal| (the challenge's reference length)."""
    pts = np.concatenate([np.asarray([start], float), np.asarray(path_xy, float), np.asarray([goal], float)])
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def barn_scenario(
    cylinders: Sequence[tuple[float, float, float]],
    path_xy: np.ndarray | None = None,
    *,
    name: str = "barn",
    step: float = 0.05,
    capture_radius: float = 0.1,
    seed: int = 0,
    algorithm: str = "pso-ba",
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A BARN world as a scenario document (circles, static target at the goal) and its
    reference data (``reference_length`` when ``path_xy`` is given, ``goal``, ``cylinders``)."""
    ref = barn_reference_length(path_xy) if path_xy is not None else None
    doc = {
        "schema": "pathchase.scenario/1",
        "name": name,
        "room": dict(BARN_ROOM),
        "static_obstacles": [{"type": "circle", "center": [x, y], "radius": r} for x, y, r in cylinders],
        "dynamic_obstacles": [],
        "target": {"start": list(BARN_GOAL), "goal": list(BARN_GOAL), "step": float(step)},
        "chaser": {"start": list(BARN_START), "step": float(step)},
        "capture_radius": float(capture_radius),
        "max_iterations": int(math.ceil(4.0 * (ref or 12.0) / step) + 100),
        "seed": int(seed),
        "planner": scaled_planner(step, algorithm),
        "target_planner": scaled_planner(step),
    }
    meta = {"reference_length": ref, "goal": list(BARN_GOAL), "cylinders": len(cylinders)}
    return doc, meta
