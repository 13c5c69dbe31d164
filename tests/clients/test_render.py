"""Pictures of a chase (``clients.render``, ``pathchase render``): checked by looking at pixels.

The input is one real run of the paper's scenario. Pixel positions of data points come from the
same figure layout that ``render`` saves (``clients.render.figure``), drawn once so that the
equal-aspect axes have their final place; the PNG written by ``render`` or the CLI is then read
and the colours at those places compared.
"""

from __future__ import annotations

import copy
import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("PIL")

from PIL import Image  # noqa: E402

from clients import render as R  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def rgb(h: str) -> tuple[int, int, int]:
    return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16))


CHASER = rgb(R.COLOURS["chaser"])
TARGET = rgb(R.COLOURS["target"])
STATIC = rgb(R.COLOURS["static"])
DYNAMIC = rgb(R.COLOURS["dynamic"])


@pytest.fixture(scope="module")
def model() -> Any:
    import planner_core

    return planner_core.run(planner_core.suites.scenarios.get("paper"))


@pytest.fixture(scope="module")
def result(model: Any) -> dict[str, Any]:
    doc = model.model_dump(mode="json")
    assert doc["outcome"] == "captured" and doc["iterations"] >= 60  # the pictures below need a real chase
    return doc


@pytest.fixture(scope="module")
def result_file(result: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("render") / "paper.json"
    p.write_text(json.dumps(result), encoding="utf-8")
    return p


def pathchase(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="200")
    env.pop("PATHCHASE_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "clients.cli", *args], capture_output=True, text=True, cwd=REPO, env=env, timeout=120)


# --- pixels ------------------------------------------------------------------------------------


def scene_axes(fig: Any) -> list[Any]:
    return [ax for ax in fig.axes if ax.get_label() == "scene"]


def layout(result: dict[str, Any], **kw: Any) -> tuple[Any, tuple[int, int]]:
    """The figure ``render`` saves, drawn (so the axes have their final place), and its size."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = R.figure(result, **kw)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return fig, canvas.get_width_height()


def to_px(ax: Any, height: int, pts: Any) -> list[tuple[int, int]]:
    """Data points to (column, row) of the saved image (display y grows upwards, rows down)."""
    disp = ax.transData.transform(np.asarray(pts, dtype=float).reshape(-1, 2))
    return [(int(round(x)), int(round(height - y))) for x, y in disp]


def load(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=int)


def near(img: np.ndarray, cr: tuple[int, int], colour: tuple[int, int, int], r: int = 3, tol: int = 40) -> bool:
    """Some pixel within r of (column, row) has this colour (within tol per channel)."""
    c, row = cr
    win = img[max(0, row - r): row + r + 1, max(0, c - r): c + r + 1]
    return bool((np.abs(win - np.asarray(colour)).max(axis=2) <= tol).any())


def solid(img: np.ndarray, cr: tuple[int, int], colour: tuple[int, int, int], r: int = 1, tol: int = 12) -> bool:
    """Every pixel within r of (column, row) has this colour: a filled area, not an outline."""
    c, row = cr
    win = img[row - r: row + r + 1, c - r: c + r + 1]
    return bool((np.abs(win - np.asarray(colour)).max(axis=2) <= tol).all())


def interior_points(result: dict[str, Any]) -> list[tuple[float, float]]:
    """A point well inside each static obstacle (an L-shape's centroid can lie outside it)."""
    from shapely.geometry import Point, Polygon, box

    pts = []
    for s in result["scenario"]["static_obstacles"]:
        if s["type"] == "circle":
            geom = Point(s["center"]).buffer(s["radius"])
        elif s["type"] == "rectangle":
            geom = box(*s["min"], *s["max"])
        else:
            geom = Polygon(s["points"])
        inner = geom.buffer(-1.5)  # away from the antialiased outline
        p = (inner if not inner.is_empty else geom).representative_point()
        pts.append((p.x, p.y))
    return pts


# --- still pictures ----------------------------------------------------------------------------


def test_png_size_and_each_robot_colour_along_its_trajectory(result: dict[str, Any], tmp_path: Path) -> None:
    out = R.render(result, tmp_path / "chase.png")
    img = load(out)
    fig, (w, h) = layout(result)
    assert img.shape[1] >= 600 and img.shape[0] >= 400
    assert (img.shape[1], img.shape[0]) == (w, h)  # the layout measured is the one saved
    (ax,) = scene_axes(fig)
    n = result["iterations"]
    idx = [round(n * f) for f in (0.05, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9)]
    chaser = to_px(ax, h, [result["trajectories"]["chaser"][i] for i in idx])
    assert all(near(img, p, CHASER) for p in chaser), "chaser's colour missing along its trajectory"
    target = to_px(ax, h, [result["trajectories"]["target"][i] for i in idx[:-1]])
    assert sum(near(img, p, TARGET) for p in target) >= len(target) - 1
    # and not everywhere: a corner of the room far from both paths has no chaser colour
    assert not near(img, to_px(ax, h, [[195, 195]])[0], CHASER, r=5)


def test_obstacles_are_filled(result: dict[str, Any], tmp_path: Path) -> None:
    img = load(R.render(result, tmp_path / "chase.png"))
    fig, (_, h) = layout(result)
    (ax,) = scene_axes(fig)
    for p in to_px(ax, h, interior_points(result)):
        assert solid(img, p, STATIC), f"static obstacle not filled at pixel {p}"
    sc, k = result["scenario"], result["iterations"]
    refs = [R._reference_point(R._shape(d["shape"], "d")) for d in sc["dynamic_obstacles"]]
    here = [(rx + o[k][0], ry + o[k][1]) for (rx, ry), o in zip(refs, result["dynamic_obstacle_offsets"])]
    assert here and all(solid(img, p, DYNAMIC) for p in to_px(ax, h, here)), "moving obstacles not filled at their last position"


def test_iteration_k_shows_the_state_at_k_and_not_the_later_trail(result: dict[str, Any], result_file: Path, tmp_path: Path) -> None:
    k = 40
    out = tmp_path / "k.png"
    proc = pathchase("render", str(result_file), "-o", str(out), "--iteration", str(k))
    assert proc.returncode == 0, proc.stderr
    img = load(out)
    fig, (_, h) = layout(result, iteration=k)
    (ax,) = scene_axes(fig)
    traj = np.asarray(result["trajectories"]["chaser"])
    assert near(img, to_px(ax, h, traj[k])[0], CHASER, r=2), "chaser not drawn at iteration k"
    assert all(near(img, p, CHASER) for p in to_px(ax, h, traj[5:k:7]))
    # later points far (in the room) from everything drawn in the chaser's colour up to k
    later = [p for p in traj[k + 15: -10: 5] if np.min(np.hypot(*(traj[: k + 1] - p).T)) > 8]
    assert len(later) >= 3
    assert not any(near(img, p, CHASER) for p in to_px(ax, h, later)), "the later trail is drawn"
    # the dynamic obstacles are where they were at k, not at the end
    sc = result["scenario"]
    d0 = sc["dynamic_obstacles"][0]["shape"]
    ref = R._reference_point(R._shape(d0, "d"))
    off_k, off_end = result["dynamic_obstacle_offsets"][0][k], result["dynamic_obstacle_offsets"][0][-1]
    assert solid(img, to_px(ax, h, [ref[0] + off_k[0], ref[1] + off_k[1]])[0], DYNAMIC)
    assert not near(img, to_px(ax, h, [ref[0] + off_end[0], ref[1] + off_end[1]])[0], DYNAMIC, r=1, tol=12)


def test_panels_six_titled_snapshots(result: dict[str, Any], result_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "p6.png"
    proc = pathchase("render", str(result_file), "-o", str(out), "--panels", "6")
    assert proc.returncode == 0, proc.stderr
    img = load(out)
    fig, (w, h) = layout(result, panels=6)
    assert img.shape[:2] == (h, w)
    axes = scene_axes(fig)
    ks = R.panel_iterations(result["iterations"], 6)
    assert len(axes) == 6 and ks[0] == 0 and ks[-1] == result["iterations"] and ks == sorted(ks)
    titles = [ax.get_title(loc="left") for ax in axes]
    assert titles == [f"({letter}) iteration {k}" for letter, k in zip("abcdef", ks)]
    for ax, k in zip(axes, ks):
        assert all(solid(img, p, STATIC) for p in to_px(ax, h, interior_points(result)))
        assert near(img, to_px(ax, h, result["trajectories"]["chaser"][k])[0], CHASER, r=2)


def test_svg_parses_as_xml(result: dict[str, Any], tmp_path: Path) -> None:
    out = R.render(result, tmp_path / "chase.svg", iteration=30)
    root = ET.parse(out).getroot()
    assert root.tag.endswith("svg")
    text = out.read_text(encoding="utf-8")
    assert "<image" not in text and "@import" not in text  # vectors and text as paths only
    assert R.render(result, tmp_path / "again.svg", iteration=30).read_bytes() == out.read_bytes()  # reproducible


# --- animations --------------------------------------------------------------------------------


def test_gif_has_at_least_10_frames_and_the_fixed_duration(result: dict[str, Any], tmp_path: Path) -> None:
    out = R.render(result, tmp_path / "chase.gif", duration_s=3)
    im = Image.open(out)
    assert im.format == "GIF" and im.n_frames >= 10
    assert im.size[0] >= 600 and im.size[1] >= 400
    durations = []
    for i in range(im.n_frames):
        im.seek(i)
        durations.append(im.info["duration"])
    assert sum(durations) == 3000 and min(durations) >= 20
    im.seek(0)
    first = np.asarray(im.convert("RGB"), dtype=int)
    im.seek(im.n_frames - 1)
    last = np.asarray(im.convert("RGB"), dtype=int)
    assert (first != last).any(axis=2).sum() > 500  # the chase moves
    assert (np.abs(last - np.asarray(CHASER)).max(axis=2) <= 10).sum() > 200  # its trail, in its colour


@pytest.mark.parametrize(("last", "expect"), [(0, 1), (9, 10), (10, 11), (111, R.MAX_FRAMES), (5000, R.MAX_FRAMES)])
def test_animation_plan(last: int, expect: int) -> None:
    ks, times = R.animation_plan(last)
    assert len(ks) == expect and ks[0] == 0 and ks[-1] == last and ks == sorted(set(ks))
    assert len(times) == len(ks)
    ks, times = R.animation_plan(last, duration_s=2.5)
    assert round(sum(times), 6) == 2.5 and ks[-1] == last and (last < 10 or len(ks) >= 10)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="no ffmpeg on PATH")
def test_mp4_when_ffmpeg_is_present(result: dict[str, Any], tmp_path: Path) -> None:
    out = R.render(result, tmp_path / "chase.mp4", iteration=20, duration_s=2)
    data = out.read_bytes()
    assert len(data) > 1000 and data[4:8] == b"ftyp"


# --- HTML --------------------------------------------------------------------------------------


def embedded(text: str) -> Any:
    m = re.search(r'<script type="application/json" id="pathchase-result">(.*?)</script>', text, re.S)
    assert m, "no embedded result"
    return json.loads(m.group(1))


def test_html_is_self_contained_and_embeds_the_data(result: dict[str, Any], tmp_path: Path) -> None:
    doc = copy.deepcopy(result)
    doc["scenario"]["name"] = 'paper </script><script>alert(1)</script> https://example.org "quoted"'
    out = R.render(doc, tmp_path / "chase.html", duration_s=5)
    text = out.read_text(encoding="utf-8")
    low = text.lower()
    for bad in ("http://", "https://", "<link", "@import", "url(", "src=", "//example"):
        assert bad not in low, f"external reference {bad!r} in the page"
    assert low.count("<script") == low.count("</script>") == 3  # options, data, code: nothing broke out
    data = embedded(text)
    assert data["trajectories"] == doc["trajectories"] and data["scenario"]["name"] == doc["scenario"]["name"]
    assert data["dynamic_obstacle_offsets"] == doc["dynamic_obstacle_offsets"]
    assert 'id="play"' in text and 'type="range"' in text and f'max="{doc["iterations"]}"' in text
    for colour in (R.COLOURS["target"], R.COLOURS["chaser"]):
        assert colour in text  # the still pictures' colours
    assert "id=\"legend\"" in text


@pytest.mark.skipif(shutil.which("node") is None, reason="no node to check the page's script")
def test_html_script_is_valid_javascript(result: dict[str, Any], tmp_path: Path) -> None:
    text = R.render(result, tmp_path / "chase.html").read_text(encoding="utf-8")
    code = re.findall(r"<script>(.*?)</script>", text, re.S)
    assert len(code) == 1
    js = tmp_path / "page.js"
    js.write_text(code[0], encoding="utf-8")
    proc = subprocess.run(["node", "--check", str(js)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


# --- library helpers ---------------------------------------------------------------------------


def test_plot_notebook_helper(model: Any, result: dict[str, Any]) -> None:
    import clients
    from matplotlib.figure import Figure

    fig = clients.plot(model)  # the planner_core.Result model itself, as a notebook has it
    assert isinstance(fig, Figure) and len(scene_axes(fig)) == 1
    assert fig._repr_png_().startswith(b"\x89PNG")
    user = Figure()
    ax = user.add_subplot()
    assert clients.plot(result, iteration=10, ax=ax) is user
    assert ax.get_title().endswith(f"iteration 10 of {result['iterations']}")


def test_import_stays_light() -> None:
    code = (
        "import sys, clients, clients.render, clients.render_html, clients.cli\n"
        "heavy = [m for m in ('matplotlib', 'numpy', 'PIL', 'planner_core', 'shapely') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "assert callable(clients.plot) and 'matplotlib' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["trajectories"]["chaser"].pop(), "trajectories.chaser"),
        (lambda d: d["trajectories"]["target"][3].append(1), "trajectories.target[3]"),
        (lambda d: d["dynamic_obstacle_offsets"].pop(), "dynamic_obstacle_offsets"),
        (lambda d: d["scenario"]["static_obstacles"][0].update(type="blob"), "scenario.static_obstacles[0].type"),
        (lambda d: d.update(capture_iteration=10**6), "capture_iteration"),
        (lambda d: d.update(schema="pathchase.result/9"), "schema"),
        (lambda d: d.pop("trajectories"), "trajectories"),
    ],
)
def test_invalid_result_names_the_field(result: dict[str, Any], mutate: Any, field: str) -> None:
    doc = copy.deepcopy(result)
    mutate(doc)
    with pytest.raises(R.RenderError, match=re.escape(f"result document: {field}:")):
        R.load_result(doc)


# --- the command line --------------------------------------------------------------------------


def test_cli_writes_each_format(result_file: Path, tmp_path: Path) -> None:
    for name in ("a.png", "a.svg", "a.html"):
        proc = pathchase("render", str(result_file), "-o", str(tmp_path / name))
        assert proc.returncode == 0 and proc.stdout == "", proc.stderr
        assert (tmp_path / name).stat().st_size > 1000


@pytest.mark.parametrize(
    ("case", "args", "needle"),
    [
        ("missing file", ["{dir}/nope.json", "-o", "{dir}/x.png"], "cannot read"),
        ("not JSON", ["{dir}/bad.json", "-o", "{dir}/x.png"], "not valid JSON"),
        ("a scenario, not a result", ["{dir}/scenario.json", "-o", "{dir}/x.png"], "scenario document"),
        ("invalid result", ["{dir}/broken.json", "-o", "{dir}/x.png"], "trajectories.chaser"),
        ("unknown suffix", ["{result}", "-o", "{dir}/x.bmp"], "unknown picture format"),
        ("iteration too large", ["{result}", "-o", "{dir}/x.png", "--iteration", "100000"], "out of range"),
        ("iteration negative", ["{result}", "-o", "{dir}/x.png", "--iteration", "-1"], "out of range"),
        ("panels on a gif", ["{result}", "-o", "{dir}/x.gif", "--panels", "6"], "panels"),
        ("too many panels", ["{result}", "-o", "{dir}/x.png", "--panels", "99"], "panels"),
        ("bad duration", ["{result}", "-o", "{dir}/x.gif", "--duration", "0"], "duration"),
        ("no such directory", ["{result}", "-o", "{dir}/no/such/x.png"], "does not exist"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(result: dict[str, Any], result_file: Path, tmp_path: Path, case: str, args: list[str], needle: str) -> None:
    (tmp_path / "bad.json").write_text("{not json", encoding="utf-8")
    (tmp_path / "scenario.json").write_text(json.dumps(result["scenario"]), encoding="utf-8")
    broken = copy.deepcopy(result)
    broken["trajectories"]["chaser"] = broken["trajectories"]["chaser"][:5]
    (tmp_path / "broken.json").write_text(json.dumps(broken), encoding="utf-8")
    proc = pathchase("render", *[a.format(dir=tmp_path, result=result_file) for a in args])
    assert proc.returncode == 2, (case, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], (case, proc.stderr)
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not list(tmp_path.glob("x.*")), "nothing is written on bad input"


def test_cli_usage_error_exits_2(result_file: Path) -> None:
    proc = pathchase("render", str(result_file))  # no -o
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
