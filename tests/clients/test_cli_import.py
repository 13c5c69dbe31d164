"""``pathchase scenarios --import FILE [--track CSV] [--target X,Y --goal X,Y --chaser X,Y]`` and
``--generate patrol|track`` (docs/cli.md), run as a user runs them: a subprocess."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.clients.test_cli_local import assert_bad_input, pathchase

PIL = pytest.importorskip("PIL.Image")


def _floor(tmp_path: Path) -> Path:
    occ = np.zeros((20, 30), dtype=bool)
    occ[5:15, 14:16] = True  # a wall in the middle
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(path)
    return path


def test_import_prints_a_valid_scenario_with_the_robots_where_given(tmp_path: Path) -> None:
    from planner_core import parse_scenario

    proc = pathchase("scenarios", "--import", str(_floor(tmp_path)), "--resolution", "0.5",
                     "--target", "2,2", "--goal", "13,8", "--chaser", "12,2")
    assert proc.returncode == 0, proc.stderr
    sc = parse_scenario(json.loads(proc.stdout))
    assert sc.target.start == (2.0, 2.0) and sc.target.goal == (13.0, 8.0) and sc.chaser.start == (12.0, 2.0)
    assert (sc.room.xmax, sc.room.ymax) == (15.0, 10.0)


def test_import_a_track_and_its_errors_name_the_csv_line(tmp_path: Path) -> None:
    floor = _floor(tmp_path)
    csv = tmp_path / "walk.csv"
    csv.write_text("x,y\n" + "".join(f"{2 + 0.5 * i},3\n" for i in range(10)))
    proc = pathchase("scenarios", "--import", str(floor), "--track", str(csv), "--target-step", "0.6")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["target"]["start"] == [2.0, 3.0] and len(doc["target"]["track"]) == 9 and "goal" not in doc["target"]
    # a step of 1.5 on line 6 (target.track[3]: the first row is the start)
    csv.write_text("x,y\n2,3\n2.5,3\n3,3\n3.5,3\n5,3\n5.5,3\n")
    proc = pathchase("scenarios", "--import", str(floor), "--track", str(csv), "--target-step", "0.6")
    assert_bad_input(proc, "target.track[3]")
    assert "walk.csv line 6" in proc.stderr
    csv.write_text("x,y\n2,3\n2.5,three\n")
    assert_bad_input(pathchase("scenarios", "--import", str(floor), "--track", str(csv)), "walk.csv line 3")


def test_import_a_track_from_a_wall_names_its_csv_line_and_the_chaser_starts_far_from_it(tmp_path: Path) -> None:
    import math

    floor = _floor(tmp_path)  # 15 x 10 at resolution 0.5, a wall at x in [7, 8], y in [2.5, 7.5]
    csv = tmp_path / "walk.csv"
    csv.write_text("x,y\n7.5,5\n7.5,5.2\n")
    assert_bad_input(pathchase("scenarios", "--import", str(floor), "--resolution", "0.5", "--track", str(csv)),
                     "--track walk.csv line 2 (the target's start) 7.5,5: the map's pixel")
    csv.write_text("x,y\n" + "".join(f"{1 + 0.2 * i},1\n" for i in range(10)))
    proc = pathchase("scenarios", "--import", str(floor), "--resolution", "0.5", "--track", str(csv))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["target"]["start"] == [1.0, 1.0]
    assert math.dist(doc["chaser"]["start"], (1.0, 1.0)) > 0.8 * math.hypot(15.0, 10.0)


@pytest.mark.parametrize(("name", "text", "words"), [
    ("zero.map", "type octile\nheight 0\nwidth 4\nmap\n", "height and width must be at least 1"),
    ("bad.world", "<sdf version='1.6'><world name='default'><model name='unit_cylinder_0'><pose>-1 7 0 0 0 0</pose>"
                  "<link name='l'><collision name='c'><geometry><cylinder><radius>-0.5</radius></cylinder></geometry>"
                  "</collision></link></model></world></sdf>", "<radius> '-0.5' must be a positive number"),
])
def test_import_a_map_with_impossible_sizes_exits_2(tmp_path: Path, name: str, text: str, words: str) -> None:
    (tmp_path / name).write_text(text)
    assert_bad_input(pathchase("scenarios", "--import", str(tmp_path / name)), words)


@pytest.mark.parametrize(("args", "words"), [
    # y = 10 is in image row 9 of 20 (row 0 at the top: y in [19, 20))
    (["--target", "15.2,10"], "pixel (row 9, column 15 from the top left) is occupied"),
    (["--chaser", "1;2"], "--chaser: expected X,Y"),
    (["--goal", "1,2", "--track", "nowhere.csv"], "--track: cannot read"),
])
def test_import_bad_input_exits_2_with_one_line(tmp_path: Path, args: list[str], words: str) -> None:
    assert_bad_input(pathchase("scenarios", "--import", str(_floor(tmp_path)), *args), words)


def test_import_options_need_import_and_the_format_is_checked(tmp_path: Path) -> None:
    assert_bad_input(pathchase("scenarios", "--target", "1,2"), "go with --import FILE")
    other = tmp_path / "map.bmp"
    other.write_bytes(b"BM")
    assert_bad_input(pathchase("scenarios", "--import", str(other)), "unknown map format '.bmp'")


@pytest.mark.parametrize("family", ["patrol", "track"])
def test_generate_patrol_and_track(tmp_path: Path, family: str) -> None:
    proc = pathchase("scenarios", "--generate", family, "--count", "2", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    docs = [json.loads(Path(p).read_text()) for p in proc.stdout.split()]
    key = "route" if family == "patrol" else "track"
    assert len(docs) == 2 and all(d["target"][key] for d in docs)
