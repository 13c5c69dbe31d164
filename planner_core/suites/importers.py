"""A user's own map as a scenario document (``pathchase scenarios --import FILE``).

Formats, told apart by the file's extension:

* ``.yaml`` / ``.yml``: a ROS ``map_server`` map: ``image`` (a PGM or PNG beside the YAML),
  ``resolution`` (length per pixel), ``origin`` ``[x, y, yaw]`` (the world position of the
  image's lower-left corner; yaw must be 0), ``negate``, ``occupied_thresh``, ``free_thresh``
  and ``mode`` (``trinary``, the default, ``scale`` or ``raw``), as map_server reads them: a
  pixel's occupancy is ``(1 - grey)`` (``grey`` with ``negate: 1``; in ``raw`` mode the value
  0–100 itself), occupied above ``occupied_thresh``, free below ``free_thresh``, unknown in
  between. Unknown pixels are treated as occupied (a robot never plans through space nobody
  has seen);
  The opacity of a PNG with transparency is read as nav2's map_server reads it: averaged in with
  the three colour channels in ``trinary`` mode, a pixel not fully opaque is unknown in
  ``scale`` mode, ignored in ``raw`` mode;
* ``.png`` / ``.pgm``: an occupancy image on its own: dark pixels (grey below one half) are
  occupied, the image laid over white (transparent pixels are free); ``resolution`` and
  ``origin`` come from the caller (default 1 and (0, 0));
* ``.map``: a Moving AI grid map (:func:`planner_core.suites.benchmarks.parse_map`): cell
  (column c, row r) is the unit square [c, c+1] × [r, r+1], as in the bench's suite, so the
  ``.scen`` files' coordinates apply unchanged;
* ``.world``: a BARN Gazebo world (:func:`planner_core.suites.benchmarks.parse_barn_world`): its
  cylinders as circles in the BARN room.

Grid maps: occupied cells are merged into polygons (runs of cells per row, united, collinear
vertices dropped, cut into simple pieces without holes of at most 500 vertices). The free
space's largest connected region (cells sharing an edge) is kept and everything else, the
smaller free pockets included, becomes obstacle, so every free point of the scenario can be
reached from every other. The room is the map's extent.

Robots: ``target``, ``goal`` and ``chaser`` (world coordinates) where given; otherwise, among
the free points at least :data:`CLEARANCE` × the chaser's step from every obstacle (cell
centres for grids; a lattice for BARN), the target starts at one end and the chaser at the
other of the pair farthest apart (two farthest-point sweeps); when one of them is given, the
other starts at the point farthest from it; the goal is the point farthest from both. BARN worlds default to the challenge's start (chaser) and goal (target, a
static one). A ``track`` (x, y rows) replaces the goal; without ``target`` the track's first
row is the target's start and the rest its track. The steps: ``target_step`` (default the
room's longer side / 300, at least a quarter cell; with a track, at least its longest step),
the chaser's 1.5 × that, capture radius 2 × the target's step, every length setting of both
planners scaled to the step (:func:`~planner_core.suites.benchmarks.scaled_planner`).

Errors raise :class:`ImportProblem` naming the file and the line (YAML, map header, CSV), the
pixel region, or the robot position that is wrong.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from planner_core.documents.limits import LIMITS
from planner_core.suites import benchmarks as B
from planner_core.suites.images import ImageError, read_image_alpha

__all__ = ["CLEARANCE", "FORMATS", "Grid", "ImportProblem", "import_map", "read_track_csv", "read_ros_yaml"]

FORMATS = {".yaml": "ros", ".yml": "ros", ".png": "image", ".pgm": "image", ".map": "movingai", ".world": "barn"}
CLEARANCE = 2.0  #: default robot positions keep this many chaser steps from every obstacle
_MAX_CANDIDATES = 20_000


class ImportProblem(ValueError):
    """A map, track or placement that cannot be imported; the message says where."""


@dataclass(frozen=True)
class Grid:
    """An occupancy grid: ``blocked[r, c]`` with row 0 at the *bottom* (y grows with r), each cell
    ``resolution`` wide, cell (0, 0)'s lower-left corner at ``origin``."""

    blocked: np.ndarray
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    image: bool = True  # an image (its first row is the top one) or a Moving AI map (row = y)
    #: where the resolution and the origin were given, for messages (a ROS YAML's lines, the
    #: command line's options for a bare image)
    names: tuple[str, str] = ("resolution", "origin")

    def pixel(self, r: int, c: int) -> str:
        """Cell (r, c) as the file numbers it."""
        if self.image:
            return f"pixel (row {self.blocked.shape[0] - 1 - r}, column {c} from the top left)"
        return f"cell (column {c}, row {r})"

    def to_world(self, xy: np.ndarray) -> np.ndarray:
        """Cell coordinates (column, row units) to world coordinates."""
        return np.asarray(self.origin, dtype=float) + self.resolution * np.asarray(xy, dtype=float)

    def to_cell(self, p: Sequence[float]) -> tuple[int, int]:
        """(row, column) of the cell holding world point ``p`` (may be outside the grid)."""
        g = (np.asarray(p, dtype=float) - np.asarray(self.origin)) / self.resolution
        return int(math.floor(g[1])), int(math.floor(g[0]))


# ============================================================================ readers


def _number(value: str, where: str) -> float:
    try:
        v = float(value)
    except ValueError:
        raise ImportProblem(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ImportProblem(f"{where}: {value!r} is not a finite number")
    return v


def read_ros_yaml(text: str, name: str) -> dict[str, Any]:
    """The keys of a map_server YAML (flat ``key: value`` lines; numbers, ``true`` / ``false``,
    ``[a, b, c]`` lists and strings; a ``---`` / ``...`` document marker and a UTF-8 byte order
    mark are skipped), each error naming its line."""
    out: dict[str, Any] = {}
    lines: dict[str, int] = {}
    for n, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip() or line in ("---", "..."):
            continue
        key, sep, value = line.partition(":")
        if not sep or not re.fullmatch(r"[A-Za-z_][\w.-]*", key.rstrip()):
            raise ImportProblem(f"{name} line {n}: expected 'key: value' (one per line, a list in [ ] on the same "
                                f"line), got {raw.strip()!r}")
        key, value = key.strip(), value.strip()
        where = f"{name} line {n} ({key})"
        if key in lines:
            raise ImportProblem(f"{where}: given twice (first on line {lines[key]})")
        if value.startswith("["):
            if not value.endswith("]"):
                raise ImportProblem(f"{where}: a list must end with ']' on the same line")
            out[key] = [_number(v.strip(), where) for v in value[1:-1].split(",") if v.strip()]
        elif re.fullmatch(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?", value):
            out[key] = float(value)
        elif value.lower() in ("true", "false"):  # nav2 reads negate as an integer or a boolean
            out[key] = 1.0 if value.lower() == "true" else 0.0
        else:
            out[key] = value.strip("'\"")
        lines[key] = n
    out["__lines__"] = lines
    return out


def _ros_grid(path: Path) -> Grid:
    meta = read_ros_yaml(path.read_text(encoding="utf-8", errors="replace"), path.name)
    lines: dict[str, int] = meta.pop("__lines__")

    def where(key: str) -> str:
        return f"{path.name} line {lines[key]} ({key})" if key in lines else f"{path.name}: {key}"

    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ImportProblem(f"{path.name}: the map needs '{key}:'")
    if not isinstance(meta["image"], str) or not meta["image"]:
        raise ImportProblem(f"{where('image')}: expected the image's file name")
    res = meta["resolution"]
    if not isinstance(res, float) or not res > 0.0:
        raise ImportProblem(f"{where('resolution')}: must be a positive number")
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) not in (2, 3):
        raise ImportProblem(f"{where('origin')}: expected [x, y, yaw]")
    if len(origin) == 3 and origin[2] != 0.0:
        raise ImportProblem(f"{where('origin')}: yaw {origin[2]} is not supported (the room is axis-aligned): use 0")
    numbers = {}
    for key, default in (("negate", 0.0), ("occupied_thresh", 0.65), ("free_thresh", 0.196)):
        v = meta.get(key, default)
        if not isinstance(v, float):
            raise ImportProblem(f"{where(key)}: must be a number")
        numbers[key] = v
    if numbers["negate"] not in (0.0, 1.0):
        raise ImportProblem(f"{where('negate')}: must be 0 or 1 (false or true), got {numbers['negate']:g}")
    for key in ("occupied_thresh", "free_thresh"):
        if not 0.0 <= numbers[key] <= 1.0:
            raise ImportProblem(f"{where(key)}: must be between 0 and 1, got {numbers[key]:g}")
    if numbers["free_thresh"] > numbers["occupied_thresh"]:
        # name the lines the user wrote (either key may be left at its default)
        given = [where(k) for k in ("free_thresh", "occupied_thresh") if k in lines] or [where("free_thresh")]
        raise ImportProblem(f"{' and '.join(given)}: free_thresh {numbers['free_thresh']:g} is over occupied_thresh "
                            f"{numbers['occupied_thresh']:g}; need free_thresh <= occupied_thresh")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise ImportProblem(f"{where('mode')}: {mode!r}: expected trinary, scale or raw")
    image = path.parent / meta["image"]
    if not image.is_file():
        raise ImportProblem(f"{where('image')}: {meta['image']} not found beside the YAML")
    try:
        grey, alpha = read_image_alpha(image.read_bytes(), image.name)
    except ImageError as e:
        raise ImportProblem(str(e)) from None
    known = np.ones_like(grey, dtype=bool)
    # transparency as nav2's map_server reads it: averaged in with the three colour channels in
    # trinary mode (so a transparent pixel is darker), unknown in scale mode, ignored in raw mode
    if alpha is not None and mode == "trinary":
        grey = (3.0 * grey + alpha) / 4.0
    elif alpha is not None and mode == "scale":
        known = alpha >= 1.0
    if mode == "raw":
        value = np.rint(grey * 255.0)
        occ = value / 100.0
        known = value <= 100.0
    else:
        occ = grey if numbers["negate"] else 1.0 - grey
    free = known & (occ < numbers["free_thresh"])
    # unknown (between the thresholds, or over 100 in raw mode) counts as occupied
    return Grid(~free[::-1], float(res), (float(origin[0]), float(origin[1])),
                names=(where("resolution"), where("origin")))


def _image_grid(path: Path, resolution: float, origin: tuple[float, float]) -> Grid:
    try:
        grey, alpha = read_image_alpha(path.read_bytes(), path.name)
    except ImageError as e:
        raise ImportProblem(str(e)) from None
    if alpha is not None:  # laid over white: what is not drawn is free
        grey = alpha * grey + (1.0 - alpha)
    return Grid(grey[::-1] < 0.5, float(resolution), origin, names=("--resolution", "--origin"))


def _movingai_grid(path: Path) -> Grid:
    try:
        grid = B.parse_map(path)
    except ValueError as e:
        raise ImportProblem(f"{path.name}: {_map_error_line(path, str(e))}") from None
    return Grid(grid.blocked, 1.0, (0.0, 0.0), image=False)


def _map_error_line(path: Path, message: str) -> str:
    """The Moving AI reader's message with the header line that is wrong, where one is."""
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    for n, line in enumerate(lines, start=1):
        key, _, value = line.strip().partition(" ")
        if key in ("height", "width") and not value.strip().isdigit():
            return f"line {n}: '{key}' needs a whole number, got {value.strip()!r}"
        if line.strip() == "map":
            break
    return message


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def read_track_csv(text: str, name: str) -> tuple[list[tuple[float, float]], list[int]]:
    """Rows ``x,y`` (separated by commas, semicolons, tabs or else blanks; a header line optional;
    columns named x and y picked from a wider header; ``#`` comments, blank lines and a UTF-8
    byte order mark skipped), and the line number of each; each error names its line."""
    rows: list[tuple[float, float]] = []
    numbers: list[int] = []
    cols = (0, 1)
    width, header = 2, ""  # the cells of every row: two without a header, else as many as it names
    first = True
    for n, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in re.split(r"[,;\t]" if re.search(r"[,;\t]", line) else r"\s+", line)]
        while len(cells) > 1 and not cells[-1]:
            cells.pop()  # a spreadsheet's trailing separators are not columns
        if first:
            first = False
            lower = [c.lower().strip("'\"") for c in cells]
            # a header names columns: a line whose first two cells hold no number (nan is one)
            if not any(_is_number(c) for c in cells[:2]):
                if "x" in lower and "y" in lower:
                    cols = (lower.index("x"), lower.index("y"))
                    width, header = len(cells), f" (the header, line {n}, names {len(cells)})"
                    continue
                raise ImportProblem(f"{name} line {n}: a header must name columns x and y, got {line!r}")
        if len(cells) > width or len(cells) <= max(cols) or (not header and len(cells) != 2):
            # a row with a column too many is not read as x,y: a t,x,y file without a header
            # would have its t read as x (with a header, trailing columns it names may be empty)
            raise ImportProblem(f"{name} line {n}: expected {width} columns{header or ' (x,y)'}, "
                                f"got {len(cells)}: {line!r}")
        rows.append((_number(cells[cols[0]], f"{name} line {n}"), _number(cells[cols[1]], f"{name} line {n}")))
        numbers.append(n)
    if not rows:
        raise ImportProblem(f"{name}: no x,y rows")
    return rows, numbers


# ============================================================================ geometry


def _free_region(grid: Grid) -> tuple[shapely.Geometry, list[shapely.Polygon]]:
    """(the largest free region, the obstacle polygons covering the rest of the room), in cell units."""
    h, w = grid.blocked.shape
    room = shapely.box(0, 0, w, h)
    blocked = B.blocked_polygons(grid.blocked)
    free = shapely.difference(room, shapely.union_all(blocked)) if blocked else room
    parts = [g for g in getattr(free, "geoms", [free]) if isinstance(g, shapely.Polygon) and not g.is_empty]
    if not parts:
        what = "pixel" if grid.image else "cell"
        raise ImportProblem(f"the map has no free {what}: every one of its {h} rows x {w} columns is occupied"
                            f"{' or unknown' if grid.image else ''}")
    largest = max(parts, key=lambda g: g.area)
    rest = shapely.simplify(shapely.difference(room, largest), 0.0)
    obstacles: list[shapely.Polygon] = []
    for g in getattr(rest, "geoms", [rest]):
        if isinstance(g, shapely.Polygon) and g.area > 0.0:
            obstacles.extend(B._split(g, B.MAX_POLYGON_VERTICES))
    return largest, obstacles


def _world_polygon(poly: shapely.Polygon, grid: Grid) -> dict[str, Any]:
    world = shapely.transform(poly, lambda xy: grid.to_world(xy))
    return B._shape_doc(world)


def _candidates(region: Any, points: np.ndarray, clearance: float) -> np.ndarray:
    """The ``points`` inside ``region`` at least ``clearance`` from its boundary (if fewer than two
    are that far: the hundredth farthest from it, at least two)."""
    inside = points[shapely.contains_xy(region, points[:, 0], points[:, 1])]
    if not len(inside):
        return inside
    if len(inside) > _MAX_CANDIDATES:  # an even subsample: the defaults need no more
        inside = inside[:: int(math.ceil(len(inside) / _MAX_CANDIDATES))]
    d = shapely.distance(shapely.points(inside), region.boundary)
    keep = inside[d >= clearance]
    if len(keep) >= 2:
        return keep
    out: np.ndarray = inside[np.argsort(-d, kind="stable")[: max(2, len(inside) // 100)]]
    return out


def _spread(points: np.ndarray, a_given: Sequence[float] | None = None,
            b_given: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, c): a and b nearly the farthest pair (two farthest-point sweeps from the centroid),
    c the point farthest from both. A given a (or b) stays, and the other is the point farthest
    from it: a robot placed by default is never put beside one placed by hand."""

    def farthest(*fixed: np.ndarray) -> np.ndarray:
        d = np.min([np.hypot(*(points - f).T) for f in fixed], axis=0)
        out: np.ndarray = points[int(np.argmax(d))]
        return out

    if a_given is None and b_given is None:
        b = farthest(farthest(points.mean(axis=0)))
        a = farthest(b)
    elif a_given is None:
        b = np.asarray(b_given, dtype=float)
        a = farthest(b)
    else:
        a = np.asarray(a_given, dtype=float)
        b = farthest(a) if b_given is None else np.asarray(b_given, dtype=float)
    return a, b, farthest(a, b)


# ============================================================================ the document


#: the smallest cell a map may have, as a share of the largest coordinate a document may hold:
#: below it, cells' corners are no longer distinct in floating point
_MIN_CELL_SHARE = 1e-9


def _check_scale(room: dict[str, float], cell: float, resolution: str, origin: str) -> None:
    """That a map's resolution and origin (named ``resolution`` and ``origin`` in messages) give a
    room a scenario document can hold (every coordinate within the documents' limit), with cells
    its geometry can tell apart."""
    if not all(math.isfinite(room[k]) for k in ("xmin", "ymin")):
        raise ImportProblem(f"{origin}: must be finite numbers")
    corner = max(abs(room["xmin"]), abs(room["ymin"]))  # where the origin puts the map
    far = max(abs(v) for v in room.values())
    if not math.isfinite(far) or far > LIMITS.coordinate:
        # the origin alone, the resolution alone, or both together put it there
        who = (origin if corner > LIMITS.coordinate else f"{resolution} and {origin}" if corner > 0.5 * LIMITS.coordinate
               else resolution)
        raise ImportProblem(f"{who}: the map's corners would be {far:.7g} from 0, over the limit of "
                            f"{LIMITS.coordinate:g} for a coordinate")
    least = _MIN_CELL_SHARE * max(far, 1.0)
    if cell < least:
        raise ImportProblem(f"{resolution}: {cell:.3g} per cell is too fine to tell the cells apart at coordinates "
                            f"up to {max(far, 1.0):.3g} (at least {least:.3g})")


def import_map(
    path: str | Path,
    *,
    target: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    chaser: Sequence[float] | None = None,
    track: Sequence[Sequence[float]] | None = None,
    resolution: float | None = None,
    origin: Sequence[float] | None = None,
    target_step: float | None = None,
    name: str | None = None,
    track_start: str = "the track's first point",
) -> dict[str, Any]:
    """The scenario document (``pathchase.scenario/1``) of the map at ``path`` (see the module
    docstring for the formats and defaults). ``resolution`` and ``origin`` apply to a bare
    PNG / PGM image only (a ROS YAML gives its own). ``track_start`` names the track's first
    point in messages when it is the target's start (the CLI: its CSV line)."""
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise ImportProblem(f"{path.name}: unknown map format {path.suffix or '(no extension)'!r}; expected "
                            f"{', '.join(sorted(FORMATS))}")
    if not path.is_file():
        raise ImportProblem(f"{path}: no such file")
    if resolution is not None and not (math.isfinite(resolution) and resolution > 0.0):
        raise ImportProblem("--resolution: must be a positive number")
    if (resolution is not None or origin is not None) and kind != "image":
        raise ImportProblem("--resolution / --origin: only for a bare PNG or PGM image (a map file gives its own)")
    track_pts = [(float(p[0]), float(p[1])) for p in track] if track else []
    if track_pts and goal is not None:
        raise ImportProblem("--goal: a track replaces the goal (the target stays at the track's last point)")
    target_label = "--target"
    if track_pts and target is None:
        target, track_pts = track_pts[0], track_pts[1:]
        target_label = f"{track_start} (the target's start)"
        if not track_pts:
            raise ImportProblem("--track: one row is only a start; a track needs at least two rows")

    room: dict[str, float]
    statics: list[dict[str, Any]]
    if kind == "barn":
        try:
            cylinders = B.parse_barn_world(path)
        except (ValueError, SyntaxError) as e:
            raise ImportProblem(f"{path.name}: {e}") from None
        room = dict(B.BARN_ROOM)
        statics, region = _barn_obstacles(cylinders, room)
        cell = 0.15  # the BARN grid's cell
        lattice = _lattice(room, cell / 2)
        grid = None
    else:
        if kind == "ros":
            grid = _ros_grid(path)
        elif kind == "image":
            o = (0.0, 0.0) if origin is None else (float(origin[0]), float(origin[1]))
            grid = _image_grid(path, 1.0 if resolution is None else resolution, o)
        else:
            grid = _movingai_grid(path)
        h, w = grid.blocked.shape
        x0, y0 = grid.origin
        room = {"xmin": x0, "ymin": y0, "xmax": x0 + w * grid.resolution, "ymax": y0 + h * grid.resolution}
        _check_scale(room, grid.resolution, *grid.names)
        try:
            largest, polys = _free_region(grid)
        except ImportProblem as e:
            raise ImportProblem(f"{path.name}: {e}") from None
        region = shapely.transform(largest, grid.to_world)
        statics = [_world_polygon(p, grid) for p in polys]
        if len(statics) > LIMITS.static_obstacles:  # told before the robots are placed on it
            raise ImportProblem(f"{path.name}: the occupied cells merge into {len(statics)} obstacles, over the limit "
                                f"of {LIMITS.static_obstacles} (static_obstacles): use a coarser map")
        cell = grid.resolution
        rr, cc = np.nonzero(~grid.blocked)
        lattice = grid.to_world(np.column_stack([cc + 0.5, rr + 0.5]))

    longest = max(room["xmax"] - room["xmin"], room["ymax"] - room["ymin"])
    longest_track_step = _longest_step(target, track_pts)
    t_step = float(target_step) if target_step is not None else max(longest / 300.0, 0.25 * cell, longest_track_step)
    if not (math.isfinite(t_step) and t_step > 0.0):
        raise ImportProblem("--target-step: must be a positive number")
    c_step = 1.5 * t_step

    for label, p in ((target_label, target), ("--goal", goal), ("--chaser", chaser)):
        if p is not None:
            _check_placed(label, p, room, region, grid)
    if target is None or chaser is None or (goal is None and not track_pts):
        if kind == "barn":
            defaults = (np.asarray(B.BARN_GOAL), np.asarray(B.BARN_START), np.asarray(B.BARN_GOAL))
            # the challenge's positions are clear in its own worlds; a user's world may block them
            for label, given, p in (("--target", target, B.BARN_GOAL), ("--chaser", chaser, B.BARN_START)):
                if given is None:
                    _check_placed(f"{label} (not given: the BARN default)", p, room, region, grid)
        else:
            cand = _candidates(region, lattice, CLEARANCE * c_step)
            if len(cand) < (1 if target is not None and chaser is not None else 2):
                raise ImportProblem("the free space is too small to place the robots: give --target and --chaser")
            defaults = _spread(cand, target, chaser)
        target = target if target is not None else defaults[0].tolist()
        chaser = chaser if chaser is not None else defaults[1].tolist()
        if goal is None and not track_pts:
            goal = target if kind == "barn" else defaults[2].tolist()

    tgt: dict[str, Any] = {"start": [float(target[0]), float(target[1])], "step": t_step}
    if track_pts:
        tgt["track"] = [list(p) for p in track_pts]
    else:
        assert goal is not None
        tgt["goal"] = [float(goal[0]), float(goal[1])]
    diagonal = math.hypot(room["xmax"] - room["xmin"], room["ymax"] - room["ymin"])
    iterations = min(100_000, max(1000, int(math.ceil(8.0 * diagonal / c_step)), len(track_pts) + 1000))
    from planner_core.planners.registry import fit_settings  # the planners' layer, asked only here

    return {
        "schema": "pathchase.scenario/1",
        "name": name if name is not None else path.stem,
        "room": room,
        "static_obstacles": statics,
        "dynamic_obstacles": [],
        "target": tgt,
        "chaser": {"start": [float(chaser[0]), float(chaser[1])], "step": c_step},
        "capture_radius": 2.0 * t_step,
        "max_iterations": iterations,
        "seed": 0,
        # the paper's method's own lengths only: a document a user edits names no other planner's
        "planner": fit_settings(B.scaled_planner(c_step)),
        "target_planner": fit_settings(B.scaled_planner(t_step)),
    }


def _longest_step(start: Sequence[float] | None, track: Sequence[tuple[float, float]]) -> float:
    if not track or start is None:
        return 0.0
    pts = np.asarray([tuple(start)] + list(track), dtype=float)
    return float(np.hypot(*np.diff(pts, axis=0).T).max())


def _lattice(room: dict[str, float], spacing: float) -> np.ndarray:
    xs = np.arange(room["xmin"] + spacing, room["xmax"], spacing)
    ys = np.arange(room["ymin"] + spacing, room["ymax"], spacing)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _barn_obstacles(cylinders: Sequence[tuple[float, float, float]],
                    room: dict[str, float]) -> tuple[list[dict[str, Any]], shapely.Geometry]:
    """The cylinders as circles, plus polygons filling the free pockets other than the largest."""
    from planner_core.documents import CircleShape

    circles = [{"type": "circle", "center": [x, y], "radius": r} for x, y, r in cylinders]
    box = shapely.box(room["xmin"], room["ymin"], room["xmax"], room["ymax"])
    polys = [CircleShape(type="circle", center=(x, y), radius=r).polygon() for x, y, r in cylinders]
    free = shapely.difference(box, shapely.union_all(polys)) if polys else box
    parts = sorted((g for g in getattr(free, "geoms", [free]) if isinstance(g, shapely.Polygon)),
                   key=lambda g: g.area, reverse=True)
    if not parts:
        raise ImportProblem("the world has no free space")
    for pocket in parts[1:]:
        shell = shapely.Polygon(pocket.exterior.coords)
        circles.append(B._shape_doc(shapely.simplify(shell, 0.0)))
    return circles, parts[0]


def _check_placed(label: str, p: Sequence[float], room: dict[str, float], region: shapely.Geometry,
                  grid: Grid | None) -> None:
    """A robot position given by the user: in the room and in the free space kept."""
    x, y = float(p[0]), float(p[1])
    if not (room["xmin"] <= x <= room["xmax"] and room["ymin"] <= y <= room["ymax"]):
        raise ImportProblem(f"{label} {x:g},{y:g}: outside the map ({room['xmin']:g}..{room['xmax']:g} x "
                            f"{room['ymin']:g}..{room['ymax']:g})")
    if not shapely.contains_xy(region, x, y):
        if shapely.intersects_xy(region, x, y):  # on the border: a collision (docs/scenario.md#words)
            raise ImportProblem(f"{label} {x:g},{y:g}: on the border of the free space (an obstacle's edge or the "
                                f"map's): move it inside")
        if grid is None:
            raise ImportProblem(f"{label} {x:g},{y:g}: not in the free space kept (inside a cylinder or a pocket cut off)")
        h, w = grid.blocked.shape
        r, c = grid.to_cell((x, y))
        r, c = min(max(r, 0), h - 1), min(max(c, 0), w - 1)  # a point on the room's far edge
        state = "occupied" if grid.blocked[r, c] else "free but cut off from the largest free region (filled)"
        raise ImportProblem(f"{label} {x:g},{y:g}: the map's {grid.pixel(r, c)} is {state}")
