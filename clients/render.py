"""Pictures of a chase: a result document (docs/result.md) drawn as PNG, SVG, GIF, MP4 or HTML.

Everything here reads the result *document* (a dict, as parsed from JSON, or any object with
``model_dump``, such as ``planner_core.run(...)``'s result); it never imports ``planner_core``,
so a machine that only fetches results from a server can draw them. matplotlib and Pillow are
imported inside the functions that need them: importing this module stays light.

    >>> import planner_core, clients
    >>> result = planner_core.run(planner_core.suites.scenarios.get("paper"))
    >>> fig = clients.plot(result)                                    # a matplotlib Figure
    >>> from clients.render import render
    >>> render(result, "paper.png", panels=6)                         # Figure 15 (a)-(f)
    >>> render(result, "paper.gif", duration_s=6)                     # an animation
    >>> render(result, "paper.html")                                  # a self-contained replay

The drawn state at iteration k (docs/result.md): both trajectories up to index k, each dynamic obstacle
translated by its offset at k with its track (dashed) up to k, and the capture point once
k >= capture_iteration. Colours are Okabe-Ito (safe for colour-blind readers); shapes differ as
well (squares: starts, circles: current positions, star: the target's goal, ring: capture).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clients.colours import COLOURS

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text
    from PIL.Image import Image

__all__ = [
    "COLOURS",
    "RenderError",
    "SUFFIXES",
    "animation_plan",
    "check_options",
    "figure",
    "load_result",
    "panel_iterations",
    "plot",
    "render",
]

RESULT_SCHEMA = "pathchase.result/1"
SUFFIXES = (".png", ".svg", ".gif", ".mp4", ".html")

# Okabe-Ito. The paper draws dynamic obstacles red; red would be confused with the vermillion
# chaser (and is unsafe next to green for deuteranopes), so they are bluish green here.

MAX_PANELS = 24
MAX_FRAMES = 60  # about one frame per two iterations for the paper's chase; GIFs stay small
DEFAULT_FPS = 12.0
FINAL_HOLD_S = 1.0  # the last frame (the capture) stays up this long unless a duration is fixed
MIN_FRAME_S = 0.02  # browsers show GIF delays under 2 cs as 10 cs: never go below

SINGLE_SIZE_IN = (10.0, 6.4)  # 1000 x 640 px at DPI
ANIMATION_SIZE_IN = (8.0, 5.12)  # 800 x 512 px: even sides, as H.264 needs
DPI = 100


class RenderError(ValueError):
    """A picture cannot be made from this input: an invalid result document, an unknown output
    suffix, an iteration out of range, an option that does not apply to the format, or a missing
    drawing dependency (matplotlib, Pillow, ffmpeg). The message names the problem in one line."""


# --------------------------------------------------------------------------------------------
# Reading the result document
# --------------------------------------------------------------------------------------------

XY = tuple[float, float]


@dataclass(frozen=True)
class _Doc:
    """The parts of a result document that are drawn, checked and converted to floats once."""

    raw: dict[str, Any]
    name: str
    room: tuple[float, float, float, float]
    statics: tuple[dict[str, Any], ...]
    dynamics: tuple[dict[str, Any], ...]
    offsets: tuple[tuple[XY, ...], ...]
    target: tuple[XY, ...]
    chaser: tuple[XY, ...]
    goal: XY
    iterations: int
    capture_iteration: int | None
    outcome: str
    metrics: dict[str, Any]
    error: str | None


def _bad(where: str, what: str) -> RenderError:
    return RenderError(f"result document: {where}: {what}")


def _missing(v: Any, where: str) -> None:
    if v is None:
        raise _bad(where, "missing")


def _num(v: Any, where: str) -> float:
    _missing(v, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _bad(where, f"expected a finite number, got {v!r:.40}")
    return float(v)


def _xy(v: Any, where: str) -> XY:
    _missing(v, where)
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise _bad(where, f"expected a point [x, y], got {v!r:.40}")
    return (_num(v[0], f"{where}[0]"), _num(v[1], f"{where}[1]"))


def _obj(v: Any, where: str) -> dict[str, Any]:
    _missing(v, where)
    if not isinstance(v, Mapping):
        raise _bad(where, f"expected an object, got {type(v).__name__}")
    return dict(v)


def _list(v: Any, where: str) -> list[Any]:
    _missing(v, where)
    if not isinstance(v, (list, tuple)):
        raise _bad(where, f"expected a list, got {type(v).__name__}")
    return list(v)


def _shape(v: Any, where: str) -> dict[str, Any]:
    s = _obj(v, where)
    kind = s.get("type")
    if kind == "polygon":
        pts = [_xy(p, f"{where}.points[{i}]") for i, p in enumerate(_list(s.get("points"), f"{where}.points"))]
        if len(pts) < 3:
            raise _bad(f"{where}.points", "a polygon needs at least 3 points")
        return {"type": "polygon", "points": pts}
    if kind == "circle":
        r = _num(s.get("radius"), f"{where}.radius")
        if r <= 0:
            raise _bad(f"{where}.radius", "must be > 0")
        return {"type": "circle", "center": _xy(s.get("center"), f"{where}.center"), "radius": r}
    if kind == "rectangle":
        lo, hi = _xy(s.get("min"), f"{where}.min"), _xy(s.get("max"), f"{where}.max")
        if not (hi[0] > lo[0] and hi[1] > lo[1]):
            raise _bad(where, "max must exceed min in both coordinates")
        return {"type": "rectangle", "min": lo, "max": hi}
    raise _bad(f"{where}.type", f"unknown shape type {kind!r:.40} (polygon, circle or rectangle)")


def _track(v: Any, where: str, n: int) -> tuple[XY, ...]:
    pts = _list(v, where)
    if len(pts) != n:
        raise _bad(where, f"has {len(pts)} points, expected iterations + 1 = {n}")
    return tuple(_xy(p, f"{where}[{i}]") for i, p in enumerate(pts))


def load_result(result: Any) -> _Doc:
    """Check a result document (dict, or a model with ``model_dump``) and keep what is drawn.

    Raises :class:`RenderError` naming the first bad field (``trajectories.chaser[3]``)."""
    if hasattr(result, "model_dump") and not isinstance(result, Mapping):
        result = result.model_dump(mode="json")
    if isinstance(result, _Doc):
        return result
    doc = _obj(result, "document")
    schema = doc.get("schema", RESULT_SCHEMA)
    if isinstance(schema, str) and schema.startswith("pathchase.scenario/"):
        raise RenderError("this is a scenario document, not a result: run it first (`pathchase run FILE --out result.json`)")
    if schema != RESULT_SCHEMA:
        raise _bad("schema", f"expected {RESULT_SCHEMA!r}, got {schema!r:.60}")
    iterations = doc.get("iterations")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise _bad("iterations", f"expected an integer >= 0, got {iterations!r:.40}")
    sc = _obj(doc.get("scenario"), "scenario")
    room = _obj(sc.get("room"), "scenario.room")
    xmin, ymin, xmax, ymax = (_num(room.get(k), f"scenario.room.{k}") for k in ("xmin", "ymin", "xmax", "ymax"))
    if not (xmax > xmin and ymax > ymin):
        raise _bad("scenario.room", "xmax > xmin and ymax > ymin are required")
    statics = tuple(
        _shape(s, f"scenario.static_obstacles[{i}]") for i, s in enumerate(_list(sc.get("static_obstacles", []), "scenario.static_obstacles"))
    )
    dyn_docs = _list(sc.get("dynamic_obstacles", []), "scenario.dynamic_obstacles")
    dynamics = tuple(_shape(_obj(d, f"scenario.dynamic_obstacles[{i}]").get("shape"), f"scenario.dynamic_obstacles[{i}].shape") for i, d in enumerate(dyn_docs))
    n = iterations + 1
    offs_doc = _list(doc.get("dynamic_obstacle_offsets", []), "dynamic_obstacle_offsets")
    if len(offs_doc) != len(dynamics):
        raise _bad("dynamic_obstacle_offsets", f"has {len(offs_doc)} lists, expected one per dynamic obstacle ({len(dynamics)})")
    offsets = tuple(_track(o, f"dynamic_obstacle_offsets[{j}]", n) for j, o in enumerate(offs_doc))
    traj = _obj(doc.get("trajectories"), "trajectories")
    target = _track(traj.get("target"), "trajectories.target", n)
    chaser = _track(traj.get("chaser"), "trajectories.chaser", n)
    goal = _xy(_obj(sc.get("target"), "scenario.target").get("goal"), "scenario.target.goal")
    cap = doc.get("capture_iteration")
    if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or not 0 <= cap <= iterations):
        raise _bad("capture_iteration", f"expected null or an integer in 0..{iterations}, got {cap!r:.40}")
    outcome = doc.get("outcome")
    if not isinstance(outcome, str):
        raise _bad("outcome", f"expected a string, got {outcome!r:.40}")
    metrics = doc.get("metrics") or {}
    if not isinstance(metrics, Mapping):
        raise _bad("metrics", "expected an object")
    error = doc.get("error")
    name = sc.get("name", "unnamed")
    return _Doc(
        raw=doc,
        name=str(name),
        room=(xmin, ymin, xmax, ymax),
        statics=statics,
        dynamics=dynamics,
        offsets=offsets,
        target=target,
        chaser=chaser,
        goal=goal,
        iterations=iterations,
        capture_iteration=cap,
        outcome=outcome,
        metrics=dict(metrics),
        error=str(error) if error is not None else None,
    )


def _check_iteration(doc: _Doc, iteration: Any) -> int:
    if iteration is None:
        return doc.iterations
    if isinstance(iteration, bool) or not isinstance(iteration, int):
        raise RenderError(f"iteration must be an integer, got {iteration!r:.40}")
    if not 0 <= iteration <= doc.iterations:
        raise RenderError(f"iteration {iteration} is out of range: this result has iterations 0..{doc.iterations}")
    return iteration


def panel_iterations(last: int, panels: int) -> list[int]:
    """``panels`` evenly spaced iterations from 0 to ``last`` inclusive, like Figure 15 (a)-(f).

    A run shorter than the panels asked for gets one panel per distinct iteration."""
    if panels < 1:
        raise RenderError(f"panels must be at least 1, got {panels}")
    if panels == 1:
        return [last]
    return sorted({round(i * last / (panels - 1)) for i in range(panels)})


def animation_plan(last: int, duration_s: float | None = None, fps: float | None = None) -> tuple[list[int], list[float]]:
    """The iterations drawn as frames (0 .. ``last``, about evenly spaced, the last included) and
    each frame's display time in seconds.

    At most ``MAX_FRAMES`` frames, so a long chase gets one frame per few iterations; a chase of
    at least 10 iterations gets at least 10 frames. ``duration_s`` fixes the total (one loop);
    otherwise frames run at ``fps`` (default 12) and the last one stays up ``FINAL_HOLD_S``."""
    if duration_s is not None and fps is not None:
        raise RenderError("give a duration or an fps, not both")
    n = min(last + 1, MAX_FRAMES)
    if duration_s is not None:
        if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) or not math.isfinite(duration_s) or not 0 < duration_s <= 3600:
            raise RenderError(f"duration must be a number of seconds in (0, 3600], got {duration_s!r:.40}")
        # Keep every frame on screen at least MIN_FRAME_S, but never fewer than 10 frames.
        n = max(min(n, 10), min(n, int(duration_s / MIN_FRAME_S)))
    if fps is not None and (isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps) or not 1 <= fps <= 50):
        raise RenderError(f"fps must be in 1..50, got {fps!r:.40}")
    ks = panel_iterations(last, n)
    if duration_s is not None:
        # GIF delays are whole centiseconds: share the total out so that it adds up exactly.
        total_cs = max(len(ks), round(duration_s * 100))
        base, extra = divmod(total_cs, len(ks))
        times = [(base + (1 if i < extra else 0)) / 100 for i in range(len(ks))]
    else:
        dt = 1.0 / (fps or DEFAULT_FPS)
        times = [dt] * len(ks)
        times[-1] += FINAL_HOLD_S
    return ks, times


# --------------------------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------------------------


def _reference_point(shape: Mapping[str, Any]) -> XY:
    """Where a dynamic obstacle's track is drawn from: centre, or the polygon's area centroid."""
    if shape["type"] == "circle":
        return shape["center"]
    if shape["type"] == "rectangle":
        (x0, y0), (x1, y1) = shape["min"], shape["max"]
        return ((x0 + x1) / 2, (y0 + y1) / 2)
    pts = shape["points"]
    a = cx = cy = 0.0
    for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]):
        c = x0 * y1 - x1 * y0
        a += c
        cx += (x0 + x1) * c
        cy += (y0 + y1) * c
    if abs(a) < 1e-12:
        return (sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts))
    return (cx / (3 * a), cy / (3 * a))


def _patch(shape: Mapping[str, Any], **style: Any) -> Artist:
    from matplotlib.patches import Circle, Polygon, Rectangle

    if shape["type"] == "circle":
        return Circle(shape["center"], shape["radius"], **style)
    if shape["type"] == "rectangle":
        (x0, y0), (x1, y1) = shape["min"], shape["max"]
        return Rectangle((x0, y0), x1 - x0, y1 - y0, **style)
    return Polygon(shape["points"], closed=True, **style)


def _fmt(v: Any, spec: str) -> str:
    return "-" if not isinstance(v, (int, float)) or isinstance(v, bool) else format(v, spec)


def _metrics_text(doc: _Doc) -> str:
    head = {"captured": f"captured at iteration {doc.capture_iteration}"}.get(doc.outcome, f"{doc.outcome} after {doc.iterations} iterations")
    rows = [head, f"{'':14}{'chaser':>8}{'target':>8}"]
    m = {r: doc.metrics.get(r) if isinstance(doc.metrics.get(r), Mapping) else {} for r in ("chaser", "target")}
    for label, key, spec in (("path length", "path_length", ".1f"), ("min clearance", "min_clearance", ".2f"), ("collisions", "collisions", "d")):
        rows.append(f"{label:<14}{_fmt(m['chaser'].get(key), spec):>8}{_fmt(m['target'].get(key), spec):>8}")
    if doc.error:
        import textwrap

        rows += textwrap.wrap(" ".join(doc.error.split()), 30, max_lines=3, placeholder=" …")
    return "\n".join(rows)


def _legend_handles(doc: _Doc) -> list[Artist]:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c = COLOURS
    h: list[Artist] = [
        Line2D([], [], color=c["target"], lw=2, marker="o", ms=7, mec="black", mew=0.6, label="target (robot 1)"),
        Line2D([], [], color=c["chaser"], lw=2, marker="o", ms=7, mec="black", mew=0.6, label="chaser (robot 2)"),
        Line2D([], [], ls="none", marker="s", ms=7, mfc="white", mec="black", mew=1.2, label="starts"),
        Line2D([], [], ls="none", marker="*", ms=12, color=c["goal"], mec="black", mew=0.6, label="target's goal"),
    ]
    if doc.capture_iteration is not None:
        h.append(Line2D([], [], ls="none", marker="o", ms=12, mfc="none", mec=c["capture"], mew=1.8, label="capture point"))
    if doc.statics:
        h.append(Patch(fc=c["static"], ec="black", label="static obstacle"))
    if doc.dynamics:
        h.append(Patch(fc=c["dynamic"], ec="#00553d", label="moving obstacle"))
        h.append(Line2D([], [], color=c["dynamic"], lw=1.2, ls=(0, (4, 3)), label="its track"))
    return h


class _Scene:
    """One axes showing the chase; ``show(k)`` moves every time-dependent artist to iteration k
    (so an animation redraws a single figure instead of building one per frame)."""

    def __init__(self, ax: Axes, doc: _Doc, *, compact: bool = False) -> None:
        from matplotlib.patches import Rectangle
        from matplotlib.transforms import Affine2D

        self.ax, self.doc = ax, doc
        self.title: Text | None = None  # a figure-level title that follows the iteration
        c = COLOURS
        lw = 1.6 if compact else 2.0
        ms = 6 if compact else 8
        xmin, ymin, xmax, ymax = doc.room
        pad = 0.02 * max(xmax - xmin, ymax - ymin)
        ax.set_xlim(xmin - pad, xmax + pad)
        ax.set_ylim(ymin - pad, ymax + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_autoscale_on(False)
        ax.tick_params(labelsize=7 if compact else 8)
        ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, ec=c["room"], lw=1.5, zorder=1))
        for s in doc.statics:
            ax.add_patch(_patch(s, fc=c["static"], ec="black", lw=0.8, zorder=3))
        self._refs = [_reference_point(s) for s in doc.dynamics]
        self._moves: list[Affine2D] = []
        self._tracks = []
        for s, ref in zip(doc.dynamics, self._refs):
            move = Affine2D()
            p = _patch(s, fc=c["dynamic"], ec="#00553d", lw=0.8, zorder=4)
            p.set_transform(move + ax.transData)  # translate the scenario shape by its offset
            ax.add_patch(p)
            self._moves.append(move)
            (line,) = ax.plot([], [], color=c["dynamic"], lw=1.0, ls=(0, (4, 3)), zorder=2)
            self._tracks.append(line)
        (self._target_line,) = ax.plot([], [], color=c["target"], lw=lw, zorder=5, solid_capstyle="round")
        (self._chaser_line,) = ax.plot([], [], color=c["chaser"], lw=lw, zorder=6, solid_capstyle="round")
        for robot in ("target", "chaser"):
            x, y = getattr(doc, robot)[0]
            ax.plot([x], [y], ls="none", marker="s", ms=ms, mfc="white", mec=c[robot], mew=2, zorder=7)
        ax.plot([doc.goal[0]], [doc.goal[1]], ls="none", marker="*", ms=ms * 1.8, color=c["goal"], mec="black", mew=0.6, zorder=7)
        (self._target_dot,) = ax.plot([], [], ls="none", marker="o", ms=ms, color=c["target"], mec="black", mew=0.6, zorder=8)
        (self._chaser_dot,) = ax.plot([], [], ls="none", marker="o", ms=ms, color=c["chaser"], mec="black", mew=0.6, zorder=8)
        self._capture = None
        if doc.capture_iteration is not None:
            k = doc.capture_iteration
            (tx, ty), (cx, cy) = doc.target[k], doc.chaser[k]
            # The meeting point: between the two robots, which are within capture_radius there.
            (self._capture,) = ax.plot([(tx + cx) / 2], [(ty + cy) / 2], ls="none", marker="o", ms=ms * 1.9, mfc="none", mec=c["capture"], mew=1.8, zorder=9)

    def show(self, k: int) -> None:
        d = self.doc
        for move, line, (rx, ry), offs in zip(self._moves, self._tracks, self._refs, d.offsets):
            dx, dy = offs[k]
            move.clear().translate(dx, dy)
            line.set_data([rx + o[0] for o in offs[: k + 1]], [ry + o[1] for o in offs[: k + 1]])
        for robot, line, dot in (("target", self._target_line, self._target_dot), ("chaser", self._chaser_line, self._chaser_dot)):
            pts = getattr(d, robot)[: k + 1]
            line.set_data([p[0] for p in pts], [p[1] for p in pts])
            dot.set_data([pts[-1][0]], [pts[-1][1]])
        if self._capture is not None:
            self._capture.set_visible(d.capture_iteration is not None and k >= d.capture_iteration)


def _new_figure(size: tuple[float, float]) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # an optional extra: say how to get it
        raise RenderError("pictures need matplotlib and Pillow: pip install 'pathchase[render]'") from exc
    # A bare Figure, not pyplot: no GUI backend, no global state, and a notebook shows the
    # returned figure once (pyplot would show it a second time).
    return Figure(figsize=size, dpi=DPI, facecolor="white")


def _single(doc: _Doc, k: int, size: tuple[float, float] = SINGLE_SIZE_IN) -> tuple[Figure, _Scene]:
    fig = _new_figure(size)
    ax = fig.add_axes((0.06, 0.08, 0.60, 0.84), label="scene")
    ax.set_anchor("W")  # the room hugs the left edge, under the title, legend to its right
    scene = _Scene(ax, doc)
    scene.show(k)
    scene.title = fig.text(0.06, 0.955, "", fontsize=12, weight="bold", va="bottom")
    _set_single_title(scene, k)
    fig.legend(handles=_legend_handles(doc), loc="upper left", bbox_to_anchor=(0.69, 0.92), fontsize=9, frameon=False)
    fig.text(0.69, 0.08, _metrics_text(doc), family="monospace", fontsize=8.5, va="bottom",
             bbox={"boxstyle": "round,pad=0.6", "fc": "#f4f4f4", "ec": "#999999"})
    return fig, scene


def _set_single_title(scene: _Scene, k: int) -> None:
    if scene.title is not None:
        scene.title.set_text(f"{scene.doc.name}: iteration {k} of {scene.doc.iterations}")


def _panels(doc: _Doc, ks: Sequence[int]) -> Figure:
    n = len(ks)
    cols = n if n <= 3 else (2 if n == 4 else (3 if n <= 9 else math.ceil(math.sqrt(n))))
    rows = math.ceil(n / cols)
    panel_in = 3.8
    w, h = cols * panel_in + 0.4, rows * (panel_in + 0.25) + 1.5
    fig = _new_figure((w, h))
    bottom = 1.05 / h  # room for the legend and metrics under the panels
    gs = fig.add_gridspec(rows, cols, left=0.45 / w, right=1 - 0.1 / w, top=1 - 0.6 / h, bottom=bottom, wspace=0.15, hspace=0.16)
    for i, k in enumerate(ks):
        ax = fig.add_subplot(gs[i // cols, i % cols], label="scene")
        _Scene(ax, doc, compact=True).show(k)
        ax.set_title(f"({_letter(i)}) iteration {k}", fontsize=10, loc="left")
    fig.suptitle(f"{doc.name}: {n} snapshots of the chase", x=0.45 / w, y=1 - 0.15 / h, ha="left", va="top", fontsize=12, weight="bold")
    handles = _legend_handles(doc)
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.3 / w, 0.1 / h), ncol=3 if w < 10 else 4, fontsize=9, frameon=False)
    fig.text(1 - 0.15 / w, 0.12 / h, _metrics_text(doc), family="monospace", fontsize=8.5, ha="right", va="bottom", multialignment="left",
             bbox={"boxstyle": "round,pad=0.5", "fc": "#f4f4f4", "ec": "#999999"})
    return fig


def _letter(i: int) -> str:
    return chr(ord("a") + i) if i < 26 else str(i + 1)


def figure(result: Any, *, iteration: int | None = None, panels: int | None = None) -> Figure:
    """The still picture as a matplotlib Figure (what ``render`` saves as PNG or SVG).

    ``iteration``: the state drawn (default the last); with ``panels``, the last of the
    ``panels`` evenly spaced snapshots starting at iteration 0."""
    doc = load_result(result)
    k = _check_iteration(doc, iteration)
    if panels is not None:
        if isinstance(panels, bool) or not isinstance(panels, int) or not 1 <= panels <= MAX_PANELS:
            raise RenderError(f"panels must be an integer in 1..{MAX_PANELS}, got {panels!r:.40}")
        fig = _panels(doc, panel_iterations(k, panels))
    else:
        fig, _ = _single(doc, k)
    _attach_png_repr(fig)
    return fig


def plot(result: Any, iteration: int | None = None, ax: Axes | None = None, *, legend: bool = True, metrics: bool = True) -> Figure:
    """Draw a chase at ``iteration`` (default: the end) and return the matplotlib Figure.

    The notebook helper (``clients.plot(planner_core.run(scenario))``). With ``ax``, draws into
    that axes (legend and metrics inside it, ``legend=False`` / ``metrics=False`` to leave them
    out) and returns its figure; otherwise makes a new figure laid out like ``render``'s PNG."""
    if ax is None:
        return figure(result, iteration=iteration)
    doc = load_result(result)
    k = _check_iteration(doc, iteration)
    _Scene(ax, doc).show(k)
    ax.set_title(f"{doc.name}: iteration {k} of {doc.iterations}")
    if legend:
        ax.legend(handles=_legend_handles(doc), loc="best", fontsize="small", framealpha=0.85)
    if metrics:
        ax.text(0.01, 0.01, _metrics_text(doc), transform=ax.transAxes, family="monospace", fontsize=7, va="bottom",
                zorder=20, bbox={"boxstyle": "round", "fc": "white", "ec": "#999999", "alpha": 0.85})
    return ax.figure  # type: ignore[return-value]


def _attach_png_repr(fig: Figure) -> None:
    """Let IPython show a bare Figure even when pyplot's inline backend was never loaded."""

    def _repr_png_() -> bytes:
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        return buf.getvalue()

    fig._repr_png_ = _repr_png_  # type: ignore[attr-defined]


# --------------------------------------------------------------------------------------------
# Output formats
# --------------------------------------------------------------------------------------------


def _frames(doc: _Doc, ks: Sequence[int]) -> list[Image]:
    """Each iteration in ``ks`` drawn on one reused figure, as RGB images."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from PIL import Image as PILImage
    except ImportError as exc:
        raise RenderError("animations need matplotlib and Pillow: pip install 'pathchase[render]'") from exc
    fig, scene = _single(doc, ks[0], ANIMATION_SIZE_IN)
    canvas = FigureCanvasAgg(fig)
    out = []
    for k in ks:
        scene.show(k)
        _set_single_title(scene, k)
        canvas.draw()
        out.append(PILImage.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1).convert("RGB"))
    return out


def _gif_palette() -> list[int]:
    """A fixed palette: the drawing's colours exactly, their blends with white and black (the
    antialiased edges) and a grey ramp (text). An adaptive palette merges small areas such as
    the goal's star into grey, and would differ from frame to frame."""

    def rgb(h: str) -> tuple[int, int, int]:
        return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16))

    bases = [rgb(c) for c in COLOURS.values()] + [rgb("#00553d"), rgb("#f4f4f4"), rgb("#999999")]
    cols: list[tuple[int, int, int]] = [(round(255 * i / 31),) * 3 for i in range(32)]  # type: ignore[misc]
    for b in bases:
        for t in (0.0, 0.2, 0.4, 0.6, 0.8):
            cols.append(tuple(round(v + (255 - v) * t) for v in b))  # type: ignore[arg-type]
            cols.append(tuple(round(v * (1 - t / 2)) for v in b))  # type: ignore[arg-type]
    uniq = list(dict.fromkeys(cols))[:256]
    uniq += [uniq[-1]] * (256 - len(uniq))
    return [v for c in uniq for v in c]


def _to_palette(frame: Image, palette: list[int]) -> Image:
    """Map every pixel to its nearest palette colour exactly (Pillow's own mapping is
    approximate: white came out as a light grey)."""
    import numpy as np
    from PIL import Image as PILImage

    pal = np.asarray(palette, dtype=np.int32).reshape(-1, 3)
    rgb = np.asarray(frame, dtype=np.int32)
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    colours, inverse = np.unique(packed.ravel(), return_inverse=True)  # a few thousand at most
    cols = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255], axis=1)
    nearest = ((cols[:, None, :] - pal[None, :, :]) ** 2).sum(axis=2).argmin(axis=1).astype(np.uint8)
    h, w = packed.shape
    out = PILImage.frombytes("P", (w, h), nearest[inverse].tobytes())
    out.putpalette(palette)
    return out


def _write_gif(doc: _Doc, out: Path, last: int, duration_s: float | None, fps: float | None) -> None:
    from PIL import Image as PILImage

    ks, times = animation_plan(last, duration_s, fps)
    frames = _frames(doc, ks)
    palette = _gif_palette()
    images = [_to_palette(f, palette) for f in frames]
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:], duration=[round(t * 1000) for t in times], loop=0, disposal=1)


def _write_mp4(doc: _Doc, out: Path, last: int, duration_s: float | None, fps: float | None) -> None:
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise RenderError(".mp4 needs ffmpeg on PATH (or write a .gif)")
    ks, times = animation_plan(last, duration_s, fps)
    frames = _frames(doc, ks)
    rate = fps or DEFAULT_FPS
    if duration_s is not None:
        rate = len(ks) / duration_s
    # A constant frame rate: repeat frames to honour each one's display time (the final hold).
    repeats = [max(1, round(t * rate)) for t in times]
    w, h = frames[0].size
    cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-framerate", f"{rate:.6g}", "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p",
           "-movflags", "+faststart", str(out)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdin is not None
    try:
        for frame, r in zip(frames, repeats):
            data = frame.tobytes()
            for _ in range(r):
                proc.stdin.write(data)
        proc.stdin.close()
    except BrokenPipeError:
        pass
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.wait() != 0:
        raise RenderError(f"ffmpeg failed: {' '.join(err.split())[:200] or 'exit ' + str(proc.returncode)}")


def _check_suffix(out: Path) -> str:
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise RenderError(f"{out.name}: unknown picture format {suffix or '(no suffix)'!r} (use .png, .svg, .gif, .mp4 or .html)")
    return suffix


def check_options(result: Any, out_path: str | Path, *, iteration: int | None = None, panels: int | None = None,
                  duration_s: float | None = None, fps: float | None = None) -> _Doc:
    """Every check ``render`` makes before drawing (so a CLI can fail fast, before importing
    matplotlib). Returns the checked document."""
    doc = load_result(result)
    suffix = _check_suffix(Path(out_path))
    k = _check_iteration(doc, iteration)
    if panels is not None:
        if suffix not in (".png", ".svg"):
            raise RenderError("panels apply to .png and .svg only")
        if isinstance(panels, bool) or not isinstance(panels, int) or not 1 <= panels <= MAX_PANELS:
            raise RenderError(f"panels must be an integer in 1..{MAX_PANELS}, got {panels!r:.40}")
    if (duration_s is not None or fps is not None) and suffix not in (".gif", ".mp4", ".html"):
        raise RenderError("a duration or fps applies to .gif, .mp4 and .html only")
    if suffix == ".html" and fps is not None:
        raise RenderError("fps does not apply to .html (the page replays at the browser's frame rate); give a duration")
    if suffix in (".gif", ".mp4"):
        animation_plan(k, duration_s, fps)
    elif duration_s is not None:
        animation_plan(k, duration_s, None)  # the same range check
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise RenderError(".mp4 needs ffmpeg on PATH (or write a .gif)")
    return doc


def render(result: Any, out_path: str | Path, *, iteration: int | None = None, panels: int | None = None,
           duration_s: float | None = None, fps: float | None = None) -> Path:
    """Write a picture of the chase; the suffix of ``out_path`` picks the format.

    - ``.png`` / ``.svg``: the state at ``iteration`` (default the last); ``panels=N`` draws N
      snapshots at evenly spaced iterations from 0 to ``iteration``, each titled.
    - ``.gif`` (Pillow) / ``.mp4`` (ffmpeg on PATH): an animation from iteration 0 to
      ``iteration``; ``duration_s`` fixes one loop's length, or ``fps`` the frame rate.
    - ``.html``: one self-contained page (no external reference of any kind) that replays the
      chase with play/pause and a slider; it starts at ``iteration``, and ``duration_s`` sets how
      long a full replay takes.

    Raises :class:`RenderError` for bad input, ``OSError`` when the file cannot be written."""
    out = Path(out_path)
    doc = check_options(result, out, iteration=iteration, panels=panels, duration_s=duration_s, fps=fps)
    k = _check_iteration(doc, iteration)
    suffix = out.suffix.lower()
    if suffix in (".png", ".svg"):
        fig = figure(doc, iteration=k, panels=panels)
        if suffix == ".png":
            fig.savefig(out, format="png", dpi=DPI, metadata={"Software": "pathchase"})
        else:
            import matplotlib

            # Fonts as paths and fixed ids and no date: the SVG is self-contained and reproducible.
            with matplotlib.rc_context({"svg.fonttype": "path", "svg.hashsalt": "pathchase"}):
                fig.savefig(out, format="svg", dpi=DPI, metadata={"Date": None})
    elif suffix == ".gif":
        _write_gif(doc, out, k, duration_s, fps)
    elif suffix == ".mp4":
        _write_mp4(doc, out, k, duration_s, fps)
    else:
        from clients.render_html import html_document

        out.write_text(html_document(doc.raw, iteration=k, duration_s=duration_s), encoding="utf-8")
    return out
