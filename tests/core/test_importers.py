"""A user's own map as a scenario (``planner_core.suites.importers``): ROS map_server YAML with a
PGM or PNG, a bare PNG / PGM, a Moving AI ``.map``, a BARN ``.world``; the track CSV.

Every file is made here. The expected obstacles are computed from the pixel array with plain
shapely (one box per occupied pixel, in world coordinates), independently of the importer's
merging; PNGs are written by pillow, so the decoder is checked against another implementation.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from planner_core import parse_scenario
from planner_core.suites.images import ImageError, read_image, read_pgm, read_png, read_png_alpha
from planner_core.suites.importers import CLEARANCE, ImportProblem, import_map, read_ros_yaml, read_track_csv

PIL = pytest.importorskip("PIL.Image")


def _occupancy() -> np.ndarray:
    """30 x 40 pixels (True = occupied, row 0 at the top): a border wall, an L-shaped wall, a
    closed 4 x 4 pocket of free pixels (walled in) and a single occupied pixel."""
    occ = np.zeros((30, 40), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[8:22, 12:14] = True
    occ[20:22, 12:30] = True
    occ[3:9, 28:34] = True  # the pocket's walls ...
    occ[4:8, 29:33] = False  # ... and its free inside, cut off from the rest
    occ[14, 5] = True
    return occ


def _pixel_boxes(occ: np.ndarray, res: float, origin: tuple[float, float]) -> object:
    h = occ.shape[0]
    boxes = [shapely.box(origin[0] + c * res, origin[1] + (h - 1 - r) * res,
                         origin[0] + (c + 1) * res, origin[1] + (h - r) * res)
             for r, c in zip(*np.nonzero(occ), strict=True)]
    return shapely.union_all(boxes)


def _obstacles(doc: dict) -> object:
    sc = parse_scenario(doc)
    return shapely.union_all([s.polygon() for s in sc.static_obstacles])


def _pgm(occ: np.ndarray, binary: bool = True) -> bytes:
    grey = np.where(occ, 0, 254).astype(np.uint8)  # map_saver: 0 occupied, 254 free
    h, w = occ.shape
    if binary:
        return f"P5\n# a comment\n{w} {h}\n255\n".encode() + grey.tobytes()
    rows = "\n".join(" ".join(str(v) for v in row) for row in grey)
    return f"P2\n{w} {h}\n255\n{rows}\n".encode()


def _write_ros(tmp_path: Path, image: str, res: float = 0.05, origin=(-1.0, 2.0), extra: str = "") -> Path:
    yaml = tmp_path / "map.yaml"
    yaml.write_text(f"image: {image}\nresolution: {res}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
                    f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196  # map_saver's\n{extra}")
    return yaml


# ------------------------------------------------------------------ ROS map_server


@pytest.mark.parametrize("binary", [True, False])
def test_ros_pgm_map_obstacles_cover_exactly_the_occupied_pixels_and_the_cut_off_pocket(tmp_path: Path, binary: bool) -> None:
    occ = _occupancy()
    (tmp_path / "map.pgm").write_bytes(_pgm(occ, binary))
    doc = import_map(_write_ros(tmp_path, "map.pgm"))
    res, origin = 0.05, (-1.0, 2.0)
    assert doc["room"] == pytest.approx({"xmin": -1.0, "ymin": 2.0, "xmax": -1.0 + 40 * res, "ymax": 2.0 + 30 * res})
    pocket = occ.copy()
    pocket[4:8, 29:33] = True  # the largest free region is kept: the pocket is filled
    expected = _pixel_boxes(pocket, res, origin)
    got = _obstacles(doc)
    assert shapely.symmetric_difference(expected, got).area < 1e-9
    # merged: far fewer polygons than occupied pixels, each simple
    assert len(doc["static_obstacles"]) < 20 < int(occ.sum())


def test_ros_thresholds_negate_and_unknown_pixels(tmp_path: Path) -> None:
    grey = np.full((10, 12), 254, dtype=np.uint8)
    grey[2, 3] = 0  # occupied
    grey[5, 5] = 205  # map_saver's unknown (occupancy 0.196, not below free_thresh): occupied
    grey[7, 8] = 180  # occupancy 0.29: unknown under free_thresh 0.196, free under 0.3
    (tmp_path / "map.pgm").write_bytes(b"P5 12 10 255\n" + grey.tobytes())
    doc = import_map(_write_ros(tmp_path, "map.pgm", res=1.0, origin=(0.0, 0.0)),
                     target=(1.5, 1.5), goal=(10.5, 1.5), chaser=(10.5, 8.5))
    cells = {(int(s["min"][0]), int(s["min"][1])) for s in doc["static_obstacles"] if s["type"] == "rectangle"}
    assert cells == {(3, 7), (5, 4), (8, 2)}  # (column, row from the bottom)
    yaml = _write_ros(tmp_path, "map.pgm", res=1.0, origin=(0.0, 0.0), extra="")
    yaml.write_text(yaml.read_text().replace("free_thresh: 0.196", "free_thresh: 0.3"))
    doc = import_map(yaml, target=(1.5, 1.5), goal=(10.5, 1.5), chaser=(10.5, 8.5))
    assert [s["min"] for s in doc["static_obstacles"]] == [[3.0, 7.0]]  # the others are free now
    # negate: white is occupied
    yaml.write_text(yaml.read_text().replace("negate: 0", "negate: 1"))
    with pytest.raises(ImportProblem, match="pixel"):
        import_map(yaml, target=(1.5, 1.5), goal=(10.5, 1.5), chaser=(10.5, 8.5))


def test_ros_yaml_errors_name_the_line(tmp_path: Path) -> None:
    (tmp_path / "map.pgm").write_bytes(_pgm(_occupancy()))
    yaml = tmp_path / "map.yaml"
    yaml.write_text("image: map.pgm\nresolution: fine\norigin: [0, 0, 0]\n")
    with pytest.raises(ImportProblem, match=r"map.yaml line 2 \(resolution\)"):
        import_map(yaml)
    yaml.write_text("image: map.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n")
    with pytest.raises(ImportProblem, match=r"line 3 \(origin\).*yaw"):
        import_map(yaml)
    yaml.write_text("image: map.pgm\nresolution 0.1\n")
    with pytest.raises(ImportProblem, match="line 2: expected 'key: value'"):
        import_map(yaml)
    yaml.write_text("image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(ImportProblem, match="line 1 .*not found"):
        import_map(yaml)
    assert read_ros_yaml("mode: trinary\norigin: [1, 2, 0]\n", "m")["origin"] == [1.0, 2.0, 0.0]
    head = "image: map.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
    for extra, match in (("negate: 2\n", r"line 4 \(negate\): must be 0 or 1 .*got 2"),
                         ("negate: 0.5\n", r"line 4 \(negate\): must be 0 or 1"),
                         ("occupied_thresh: 1.5\n", r"line 4 \(occupied_thresh\): must be between 0 and 1, got 1.5"),
                         ("free_thresh: -0.1\n", r"line 4 \(free_thresh\): must be between 0 and 1"),
                         ("occupied_thresh: 0.1\n", r"line 4 \(occupied_thresh\): free_thresh 0.196 is over occupied_thresh 0.1"),
                         ("free_thresh: 0.5\noccupied_thresh: 0.4\n",
                          r"line 4 \(free_thresh\) and map.yaml line 5 \(occupied_thresh\): free_thresh 0.5 is over"),
                         ("free_thresh: 0.9\n", r"line 4 \(free_thresh\): free_thresh 0.9 is over occupied_thresh 0.65")):
        yaml.write_text(head + extra)
        with pytest.raises(ImportProblem, match=match):
            import_map(yaml)


def test_a_resolution_or_origin_out_of_a_documents_range_names_its_key(tmp_path: Path) -> None:
    (tmp_path / "map.pgm").write_bytes(_pgm(_occupancy()))  # 40 x 30 pixels
    yaml = tmp_path / "map.yaml"
    for res, origin, match in (
            ("1e300", "0, 0, 0", r"line 2 \(resolution\): the map's corners would be 4e\+301 from 0, over the limit"),
            ("1e10", "0, 0, 0", r"line 2 \(resolution\): the map's corners would be 4e\+11 from 0"),
            ("1e-300", "0, 0, 0", r"line 2 \(resolution\): 1e-300 per cell is too fine"),
            ("0.05", "1e308, 0, 0", r"line 3 \(origin\): the map's corners would be 1e\+308 from 0")):
        yaml.write_text(f"image: map.pgm\nresolution: {res}\norigin: [{origin}]\n")
        with pytest.raises(ImportProblem, match=match):
            import_map(yaml)
    with pytest.raises(ImportProblem, match=r"^--resolution: the map's corners would be 4e\+11"):
        import_map(tmp_path / "map.pgm", resolution=1e10)
    with pytest.raises(ImportProblem, match=r"^--origin: the map's corners would be 2e\+07"):
        import_map(tmp_path / "map.pgm", origin=(-2e7, 0.0))
    with pytest.raises(ImportProblem, match=r"^--origin: must be finite numbers"):
        import_map(tmp_path / "map.pgm", origin=(0.0, math.nan))
    # a corner pushed over the limit by both: both named, to seven digits
    with pytest.raises(ImportProblem, match=r"^--resolution and --origin: the map's corners would be 1000003 from 0"):
        import_map(tmp_path / "map.pgm", resolution=0.1, origin=(999999.0, 0.0))


def test_pgm_cut_short_names_the_missing_rows() -> None:
    data = b"P5\n4 3\n255\n" + bytes(6)
    with pytest.raises(ImageError, match="row 1 of 3"):
        read_pgm(data, "m.pgm")
    with pytest.raises(ImageError, match="not a PNG or PGM"):
        read_image(b"GIF89a", "m.gif")


# ------------------------------------------------------------------ PNG


@pytest.mark.parametrize("mode", ["L", "RGB", "RGBA", "P", "1", "LA", "I;16"])
def test_png_decoder_agrees_with_pillow(tmp_path: Path, mode: str) -> None:
    rng = np.random.default_rng(4)
    grey = rng.integers(0, 256, size=(17, 23)).astype(np.uint8)
    grey[:, :5] = 0
    img = PIL.fromarray(grey, "L")
    img = img.convert("1").convert(mode) if mode == "1" else img.convert(mode)
    path = tmp_path / "a.png"
    img.save(path)  # pillow picks the filters (Sub, Up, Average, Paeth) per row
    got = read_png(path.read_bytes(), path.name)
    want = np.asarray(PIL.open(path).convert("RGB"), dtype=float).mean(axis=2) / 255.0
    if mode == "I;16":
        want = np.asarray(PIL.open(path), dtype=float) / 65535.0
    np.testing.assert_allclose(got, want, atol=1.0 / 255.0 + 1e-9)


def test_a_damaged_or_cut_png_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "a.png"
    PIL.fromarray(np.full((6, 8), 200, dtype=np.uint8), "L").save(path)
    data = path.read_bytes()
    read_png(data, "a.png")  # as saved: fine
    # a bit flipped in IHDR's checksum (8 signature bytes, 4 length, 4 type, 13 data, then the CRC)
    bad = bytearray(data)
    bad[8 + 8 + 13] ^= 0x01
    with pytest.raises(ImageError, match="a.png: PNG chunk IHDR is damaged"):
        read_png(bytes(bad), "a.png")
    # a flipped bit in the header's width, its CRC left as it was: a different image, refused
    wide = bytearray(data)
    wide[8 + 8 + 3] ^= 0x02
    with pytest.raises(ImageError, match="IHDR is damaged"):
        read_png(bytes(wide), "a.png")
    with pytest.raises(ImageError, match="without its IEND chunk"):
        read_png(data[:-12], "a.png")


def test_bare_png_dark_is_occupied_with_resolution_and_origin(tmp_path: Path) -> None:
    occ = _occupancy()
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 30, 220).astype(np.uint8), "L").save(path)
    doc = import_map(path, resolution=0.5, origin=(10.0, -5.0))
    pocket = occ.copy()
    pocket[4:8, 29:33] = True
    assert shapely.symmetric_difference(_pixel_boxes(pocket, 0.5, (10.0, -5.0)), _obstacles(doc)).area < 1e-9
    # default robots: in the free space kept, clear of every obstacle, far apart
    sc = parse_scenario(doc)
    obstacles = _obstacles(doc)
    for p in (sc.target.start, sc.target.goal, sc.chaser.start):
        assert shapely.Point(p).distance(obstacles) >= CLEARANCE * sc.chaser.step - 1e-9
    room_diag = math.hypot(20.0, 15.0)
    assert math.dist(sc.target.start, sc.chaser.start) > 0.6 * room_diag
    assert min(math.dist(sc.target.goal, sc.target.start), math.dist(sc.target.goal, sc.chaser.start)) > 0.2 * room_diag


def test_a_robot_in_an_occupied_or_cut_off_pixel_names_the_pixel(tmp_path: Path) -> None:
    occ = _occupancy()
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(path)
    with pytest.raises(ImportProblem, match=r"--target 5.5,15.5: .*pixel \(row 14, column 5 from the top left\) is occupied"):
        import_map(path, target=(5.5, 15.5))
    with pytest.raises(ImportProblem, match=r"--chaser 30.5,24.5: .*pixel \(row 5, column 30.*cut off"):
        import_map(path, chaser=(30.5, 24.5))
    with pytest.raises(ImportProblem, match="--goal 99,1: outside the map"):
        import_map(path, goal=(99.0, 1.0))
    with pytest.raises(ImportProblem, match="--resolution"):
        import_map(tmp_path / "floor.png", resolution=-1.0)


# ------------------------------------------------------------------ Moving AI and BARN


def test_movingai_map_cells_are_unit_squares_x_column_y_row(tmp_path: Path) -> None:
    rows = ["@@@@@@@@@@", "@........@", "@..@@....@", "@..@@..T.@", "@........@", "@@@@@@@@@@"]
    path = tmp_path / "tiny.map"
    path.write_text("type octile\nheight 6\nwidth 10\nmap\n" + "\n".join(rows) + "\n")
    doc = import_map(path, target=(1.5, 1.5), goal=(8.5, 4.5), chaser=(8.5, 1.5))
    blocked = [shapely.box(c, r, c + 1, r + 1) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch not in ".GS"]
    assert shapely.symmetric_difference(shapely.union_all(blocked), _obstacles(doc)).area < 1e-9
    assert doc["room"] == {"xmin": 0.0, "ymin": 0.0, "xmax": 10.0, "ymax": 6.0}
    path.write_text("type octile\nheight six\nwidth 10\nmap\n" + "\n".join(rows) + "\n")
    with pytest.raises(ImportProblem, match="tiny.map: line 2: 'height' needs a whole number"):
        import_map(path)


def test_barn_world_cylinders_and_the_challenge_defaults(tmp_path: Path) -> None:
    models = "".join(
        f"<model name='unit_cylinder_{i}'><pose>{x} {y} 0 0 0 0</pose><link name='link'><collision name='c'>"
        f"<geometry><cylinder><radius>0.075</radius><length>1</length></cylinder></geometry></collision></link></model>"
        for i, (x, y) in enumerate([(-1.0, 6.0), (-3.0, 8.0), (-2.0, 10.0)]))
    path = tmp_path / "world_1.world"
    path.write_text(f"<?xml version='1.0'?><sdf version='1.6'><world name='default'>{models}</world></sdf>")
    doc = import_map(path)
    circles = [s for s in doc["static_obstacles"] if s["type"] == "circle"]
    assert sorted(tuple(c["center"]) for c in circles) == [(-3.0, 8.0), (-2.0, 10.0), (-1.0, 6.0)]
    assert doc["chaser"]["start"] == [-2.25, 3.0] and doc["target"]["start"] == doc["target"]["goal"] == [-2.25, 13.0]
    parse_scenario(doc)


def test_a_barn_world_blocking_a_default_position_says_to_give_it(tmp_path: Path) -> None:
    # a cylinder on the challenge's goal, where the target stands by default
    model = ("<model name='unit_cylinder_0'><pose>-2.25 13 0 0 0 0</pose><link name='link'><collision name='c'>"
             "<geometry><cylinder><radius>0.075</radius><length>1</length></cylinder></geometry></collision></link></model>")
    path = tmp_path / "blocked.world"
    path.write_text(f"<?xml version='1.0'?><sdf version='1.6'><world name='default'>{model}</world></sdf>")
    with pytest.raises(ImportProblem, match=r"^--target \(not given: the BARN default\) -2.25,13: not in the free space"):
        import_map(path)
    assert import_map(path, target=(-2.25, 11.0))["target"]["start"] == [-2.25, 11.0]


# ------------------------------------------------------------------ tracks


def test_track_csv_header_optional_and_errors_name_the_line(tmp_path: Path) -> None:
    assert read_track_csv("x,y\n1,2\n\n# pause\n1.5,2\n", "t.csv") == ([(1.0, 2.0), (1.5, 2.0)], [2, 5])
    assert read_track_csv("t,y,x\n0,2,1\n", "t.csv")[0] == [(1.0, 2.0)]
    assert read_track_csv("1;2\n", "t.csv")[0] == [(1.0, 2.0)]
    with pytest.raises(ImportProblem, match="t.csv line 3: 'abc' is not a number"):
        read_track_csv("x,y\n1,2\n1,abc\n", "t.csv")
    with pytest.raises(ImportProblem, match=r"t.csv line 2: expected 2 columns \(x,y\), got 1: '3'"):
        read_track_csv("1,2\n3\n", "t.csv")
    # a column too many is refused, not dropped: a t,x,y file without its header would
    # otherwise have t read as x
    with pytest.raises(ImportProblem, match=r"t.csv line 1: expected 2 columns \(x,y\), got 3: '0,1,3'"):
        read_track_csv("0,1,3\n1,2,3\n", "t.csv")
    with pytest.raises(ImportProblem, match=r"t.csv line 3: expected 2 columns \(x,y\), got 3"):
        read_track_csv("1,3\n1.1,3\n-1.7,3,5\n", "t.csv")
    with pytest.raises(ImportProblem, match=r"t.csv line 3: expected 3 columns \(the header, line 1, names 3\), got 2"):
        read_track_csv("t,x,y\n0,1,2\n1,2\n", "t.csv")
    # a spreadsheet's trailing separators are not columns; a header's trailing column may be empty
    assert read_track_csv("1,2,\n1.5,2;\n", "t.csv")[0] == [(1.0, 2.0), (1.5, 2.0)]
    assert read_track_csv("x,y,\n1,2\n1.5,2,\n", "t.csv")[0] == [(1.0, 2.0), (1.5, 2.0)]
    assert read_track_csv("x,y,note\n1,2,start\n1.5,2,\n", "t.csv")[0] == [(1.0, 2.0), (1.5, 2.0)]
    with pytest.raises(ImportProblem, match="line 1: a header must name columns x and y"):
        read_track_csv("a,b\n1,2\n", "t.csv")


def test_a_track_sets_the_target_without_a_goal(tmp_path: Path) -> None:
    occ = _occupancy()
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(path)
    track = [(3.5 + 0.5 * i, 3.5) for i in range(12)]
    doc = import_map(path, track=track)
    assert doc["target"]["start"] == [3.5, 3.5] and "goal" not in doc["target"]
    assert doc["target"]["track"] == [list(p) for p in track[1:]]
    sc = parse_scenario(doc)
    assert sc.target.goal == track[-1] and sc.target.step >= 0.5
    with pytest.raises(ImportProblem, match="--goal: a track replaces the goal"):
        import_map(path, track=track, goal=(5.5, 5.5))


def test_an_image_with_no_free_pixel_names_the_file_and_its_size(tmp_path: Path) -> None:
    PIL.fromarray(np.zeros((30, 40), dtype=np.uint8)).save(tmp_path / "black.png")
    with pytest.raises(ImportProblem) as e:
        import_map(tmp_path / "black.png")
    assert str(e.value) == ("black.png: the map has no free pixel: every one of its 30 rows x 40 columns is "
                            "occupied or unknown")


@pytest.mark.parametrize(("rows", "words"), [
    ("........\n.....\n", "but line 6 has 5"),  # a short row, by its line of the file
    ("........\n", "but the file ends at line 5"),  # rows missing (the final newline starts no line)
])
def test_a_movingai_map_cut_short_names_the_line(tmp_path: Path, rows: str, words: str) -> None:
    path = tmp_path / "cut.map"
    path.write_text("type octile\nheight 3\nwidth 8\nmap\n" + rows)
    with pytest.raises(ImportProblem) as e:
        import_map(path)
    assert str(e.value).startswith("cut.map: map: expected 3 rows of 8 characters") and words in str(e.value)


def test_every_movingai_terrain_letter_passable_or_blocked_as_the_format_says(tmp_path: Path) -> None:
    # the format: . G S passable (S is swamp), @ O out of bounds, T trees, W water: blocked
    rows = ["........", ".G.@.O..", "........", ".T.S.W..", "........"]
    path = tmp_path / "letters.map"
    path.write_text("type octile\nheight 5\nwidth 8\nmap\n" + "\n".join(rows) + "\n")
    doc = import_map(path, target=(0.5, 0.5), goal=(7.5, 4.5), chaser=(7.5, 0.5))
    want = shapely.union_all([shapely.box(c, r, c + 1, r + 1) for r, c in [(1, 3), (1, 5), (3, 1), (3, 5)]])
    assert shapely.symmetric_difference(want, _obstacles(doc)).area < 1e-9


@pytest.mark.parametrize(("header", "rows", "words"), [
    ("height 0\nwidth 8", "", "height and width must be at least 1, got height 0, width 8"),
    ("height -2\nwidth 8", "........\n", "line 2: 'height' needs a whole number, got '-2'"),
    ("height 2\nwidth 8", "........\n.........\n", "expected 2 rows of 8 characters after the 'map' line, but line 6 has 9"),
    ("height 2\nwidth 8", "........\n........\n........\n", "but line 7 holds one more (does the header's height match?)"),
    ("height 2\nwidth 8", "........\n...X....\n", "line 6, column 4: 'X' is not a terrain letter (. G S @ O T W)"),
])
def test_a_movingai_map_that_disagrees_with_its_header_names_the_line(tmp_path: Path, header: str, rows: str,
                                                                       words: str) -> None:
    path = tmp_path / "bad.map"
    path.write_text(f"type octile\n{header}\nmap\n{rows}")
    with pytest.raises(ImportProblem) as e:
        import_map(path)
    assert str(e.value).startswith("bad.map: ") and words in str(e.value)


def test_a_movingai_row_may_end_in_blanks_and_the_file_in_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "blanks.map"
    path.write_text("type octile\nheight 2\nwidth 4\nmap\n.@..  \n....\t\n\n\n")
    doc = import_map(path, target=(0.5, 0.5), goal=(3.5, 0.5), chaser=(3.5, 1.5))
    assert doc["static_obstacles"] == [{"type": "rectangle", "min": [1.0, 0.0], "max": [2.0, 1.0]}]


@pytest.mark.parametrize(("pose", "radius", "words"), [
    ("-1 7 0 0 0 0", "-0.5", "model 'unit_cylinder_0': <radius> '-0.5' must be a positive number"),
    ("-1 7 0 0 0 0", "0", "<radius> '0' must be a positive number"),
    ("-1 7 0 0 0 0", "big", "<radius> 'big' is not a number"),
    ("nan 7 0 0 0 0", "0.075", "<pose> 'nan 7 0 0 0 0' is not finite"),
    ("abc 7 0 0 0 0", "0.075", "<pose> 'abc 7 0 0 0 0' does not start with two numbers x y"),
    ("-1", "0.075", "<pose> '-1' does not start with two numbers x y"),
])
def test_a_barn_cylinder_with_a_bad_pose_or_radius_is_named(tmp_path: Path, pose: str, radius: str, words: str) -> None:
    model = (f"<model name='unit_cylinder_0'><pose>{pose}</pose><link name='link'><collision name='c'><geometry>"
             f"<cylinder><radius>{radius}</radius><length>1</length></cylinder></geometry></collision></link></model>")
    path = tmp_path / "bad.world"
    path.write_text(f"<?xml version='1.0'?><sdf version='1.6'><world name='default'>{model}</world></sdf>")
    with pytest.raises(ImportProblem) as e:
        import_map(path)
    assert str(e.value).startswith("bad.world: ") and words in str(e.value)


def _clear_cell_centres(occ: np.ndarray, clearance: float) -> np.ndarray:
    """Centres of the free pixels (1 length each, origin 0) at least ``clearance`` from every
    occupied pixel and from the image's border: where a default robot may stand."""
    h, w = occ.shape
    walls = shapely.union_all([_pixel_boxes(occ, 1.0, (0.0, 0.0)), shapely.box(0, 0, w, h).exterior])
    rr, cc = np.nonzero(~occ)
    pts = np.column_stack([cc + 0.5, h - rr - 0.5])
    return pts[shapely.distance(shapely.points(pts), walls) >= clearance - 1e-9]


def test_a_robot_placed_by_default_is_the_farthest_from_those_placed_by_hand(tmp_path: Path) -> None:
    occ = _occupancy()
    occ[3:9, 28:34] = occ[4:8, 29:33] = True  # no pocket: every free pixel is reachable
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(path)
    alone = parse_scenario(import_map(path))

    def farthest(*fixed: tuple[float, float], step: float = alone.chaser.step) -> float:
        clear = _clear_cell_centres(occ, CLEARANCE * step)
        return float(np.max(np.min([np.hypot(*(clear - np.asarray(f)).T) for f in fixed], axis=0)))

    # the target where the chaser stands by default: the chaser goes to the other end of the room
    near = alone.chaser.start
    sc = parse_scenario(import_map(path, target=near))
    assert sc.target.start == near
    assert math.dist(sc.chaser.start, near) == pytest.approx(farthest(near))
    assert math.dist(sc.chaser.start, near) > 0.6 * math.hypot(40.0, 30.0)
    sc = parse_scenario(import_map(path, chaser=alone.target.start))
    assert math.dist(sc.target.start, alone.target.start) == pytest.approx(farthest(alone.target.start))
    # both given: the goal is the clear point farthest from the two
    t, c = (3.5, 3.5), (5.5, 26.5)
    sc = parse_scenario(import_map(path, target=t, chaser=c))
    assert min(math.dist(sc.target.goal, t), math.dist(sc.target.goal, c)) == pytest.approx(farthest(t, c))
    # a track's first point is the target's start: the chaser starts far from it
    inward = np.subtract((20.0, 15.0), near) / math.dist((20.0, 15.0), near)  # toward the middle of the room
    track = [(near[0] + 0.45 * i * inward[0], near[1] + 0.45 * i * inward[1]) for i in range(6)]
    sc = parse_scenario(import_map(path, track=track))
    assert sc.target.start == near
    assert math.dist(sc.chaser.start, near) == pytest.approx(farthest(near, step=sc.chaser.step))


@pytest.mark.parametrize(("where", "state"), [
    ((40.0, 15.5), "on the border of the free space"),  # the image's right edge
    ((14.0, 15.5), "on the border of the free space"),  # the L-wall's right edge (columns 12-13)
    ((13.9, 15.5), "pixel (row 14, column 13 from the top left) is occupied"),
])
def test_a_robot_on_a_border_is_told_so(tmp_path: Path, where: tuple[float, float], state: str) -> None:
    occ = _occupancy()
    occ[:, -1] = False  # free pixels up to the image's right edge
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(path)
    with pytest.raises(ImportProblem) as e:
        import_map(path, goal=where)
    assert str(e.value).startswith(f"--goal {where[0]:g},{where[1]:g}: ") and state in str(e.value)


def test_a_track_starting_in_an_obstacle_names_the_track_not_target(tmp_path: Path) -> None:
    path = tmp_path / "floor.png"
    PIL.fromarray(np.where(_occupancy(), 0, 255).astype(np.uint8), "L").save(path)
    with pytest.raises(ImportProblem, match=r"^walk.csv line 2 \(the target's start\) 12.5,15.5: .*is occupied"):
        import_map(path, track=[(12.5, 15.5), (11.5, 15.5)], track_start="walk.csv line 2")


@pytest.mark.parametrize("mode", ["RGBA", "LA", "P", "L", "RGB"])
def test_png_opacity_agrees_with_pillow(tmp_path: Path, mode: str) -> None:
    rng = np.random.default_rng(5)
    rgba = rng.integers(0, 256, size=(13, 19, 4)).astype(np.uint8)
    rgba[:, :4, 3] = 0  # a transparent band
    path = tmp_path / "t.png"
    if mode in ("RGBA", "LA"):
        PIL.fromarray(rgba, "RGBA").convert(mode).save(path)
    elif mode == "P":
        img = PIL.fromarray(rgba[:, :, :3], "RGB").quantize(16)
        img.save(path, transparency=int(np.asarray(img)[0, 0]))  # a tRNS chunk: that entry transparent
    else:
        img = PIL.fromarray(rgba[:, :, :3], "RGB").convert(mode)
        key = np.asarray(img)[0, 0]
        img.save(path, transparency=int(key) if mode == "L" else tuple(int(v) for v in key))
    grey, alpha = read_png_alpha(path.read_bytes(), path.name)
    want = np.asarray(PIL.open(path).convert("RGBA"), dtype=float)[:, :, 3] / 255.0
    assert alpha is not None and (want < 1.0).any()
    np.testing.assert_allclose(alpha, want, atol=1e-9)
    np.testing.assert_allclose(grey, read_png(path.read_bytes(), path.name))


def test_a_bare_png_is_laid_over_white_so_a_transparent_background_is_free(tmp_path: Path) -> None:
    occ = _occupancy()
    rgba = np.zeros(occ.shape + (4,), dtype=np.uint8)  # transparent black, as drawing programs save it
    rgba[occ] = (0, 0, 0, 255)
    PIL.fromarray(rgba, "RGBA").save(tmp_path / "plan.png")
    palette = PIL.fromarray(occ.astype(np.uint8), "P")
    palette.putpalette([0, 0, 0, 0, 0, 0])  # both entries black; entry 0 transparent
    palette.save(tmp_path / "plan_p.png", transparency=0)
    pocket = occ.copy()
    pocket[4:8, 29:33] = True
    for name in ("plan.png", "plan_p.png"):
        doc = import_map(tmp_path / name)
        assert shapely.symmetric_difference(_pixel_boxes(pocket, 1.0, (0.0, 0.0)), _obstacles(doc)).area < 1e-9


def test_ros_transparency_as_map_server_reads_it(tmp_path: Path) -> None:
    # nav2's map_server: in trinary mode the opacity is a fourth channel of the mean,
    # (R + G + B + A) / 4; in scale mode a pixel not fully opaque is unknown
    rgba = np.zeros((6, 8, 4), dtype=np.uint8)
    rgba[:, :] = (254, 254, 254, 255)  # free
    rgba[1, 1] = (0, 0, 0, 255)  # occupied
    rgba[3, 2] = (254, 254, 254, 230)  # trinary: occupancy 1 - (3 x 254 + 230) / 1020 = 0.027, free
    rgba[4, 5] = (255, 255, 255, 0)  # trinary: occupancy 0.25, unknown (free_thresh 0.196)
    PIL.fromarray(rgba, "RGBA").save(tmp_path / "map.png")
    robots = {"target": (0.5, 0.5), "goal": (7.5, 0.5), "chaser": (7.5, 5.5)}

    def occupied(mode: str) -> set[tuple[int, int]]:
        doc = import_map(_write_ros(tmp_path, "map.png", res=1.0, origin=(0.0, 0.0), extra=f"mode: {mode}\n"), **robots)
        return {(int(o["min"][0]), 5 - int(o["min"][1])) for o in doc["static_obstacles"]}  # (column, image row)

    assert occupied("trinary") == {(1, 1), (5, 4)}
    assert occupied("scale") == {(1, 1), (2, 3), (5, 4)}


def test_ros_yaml_as_editors_and_nav2_write_it(tmp_path: Path) -> None:
    occ = _occupancy()
    (tmp_path / "map.pgm").write_bytes(_pgm(occ))
    want = _obstacles(import_map(_write_ros(tmp_path, "map.pgm")))
    plain = (tmp_path / "map.yaml").read_text()
    # a byte order mark (Windows editors), YAML's document markers: the same map
    for text in ("\ufeff" + plain, "---\n" + plain + "...\n"):
        (tmp_path / "map.yaml").write_text(text, encoding="utf-8")
        assert shapely.symmetric_difference(want, _obstacles(import_map(tmp_path / "map.yaml"))).area < 1e-12
    # nav2 reads negate as an integer or a boolean
    for word, number in (("true", "1"), ("False", "0")):
        as_bool = plain.replace("negate: 0", f"negate: {word}")
        assert read_ros_yaml(as_bool, "m")["negate"] == read_ros_yaml(plain.replace("negate: 0", f"negate: {number}"),
                                                                      "m")["negate"]
    with pytest.raises(ImportProblem, match=r"^map.yaml line 7 \(resolution\): given twice \(first on line 2\)$"):
        read_ros_yaml(plain + "resolution: 2\n", "map.yaml")
    with pytest.raises(ImportProblem, match=r"^map.yaml line 1: expected 'key: value' \(one per line"):
        read_ros_yaml("{image: map.pgm, resolution: 0.05}\n", "map.yaml")


def test_track_csv_as_spreadsheets_and_loggers_write_it() -> None:
    want = ([(1.0, 2.0), (1.5, 2.0)], [2, 3])
    assert read_track_csv("\ufeffx,y\n1,2\n1.5,2\n", "t.csv") == want  # a spreadsheet's "CSV UTF-8"
    assert read_track_csv("x y\n1 2\n1.5   2\n", "t.csv") == want  # blank-separated
    with pytest.raises(ImportProblem, match="^t.csv line 1: 'nan' is not a finite number$"):
        read_track_csv("nan,2\n1,2\n", "t.csv")  # a number, not a header
    with pytest.raises(ImportProblem, match="^t.csv line 1: 'one' is not a number$"):
        read_track_csv("one,2\n1,2\n", "t.csv")


def test_too_many_obstacles_is_told_before_anything_else(tmp_path: Path) -> None:
    occ = np.zeros((150, 150), dtype=bool)
    occ[1::2, 1::2] = True  # 5625 single pixels, none touching another
    PIL.fromarray(np.where(occ, 0, 255).astype(np.uint8), "L").save(tmp_path / "dots.png")
    with pytest.raises(ImportProblem, match=r"^dots.png: the occupied cells merge into 5625 obstacles, over the limit "
                                            r"of 5000 \(static_obstacles\): use a coarser map$"):
        import_map(tmp_path / "dots.png")


def test_with_no_point_clear_enough_the_robots_take_the_most_open_ones(tmp_path: Path) -> None:
    # 11 x 11 free pixels, a chaser step of 4.5: no pixel centre is 9 from the border; the most
    # open one is the middle (5.5 from it), then its eight neighbours (4.5)
    PIL.fromarray(np.full((11, 11), 255, dtype=np.uint8), "L").save(tmp_path / "open.png")
    sc = parse_scenario(import_map(tmp_path / "open.png", target_step=3.0))
    assert (5.5, 5.5) in (sc.target.start, sc.chaser.start)
    assert 1.0 <= math.dist(sc.target.start, sc.chaser.start) <= math.sqrt(2.0) + 1e-9
