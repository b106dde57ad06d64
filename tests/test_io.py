"""Map readers: MovingAI .map/.scen, ROS map_server yaml + image, images, .npy.

Expected values come from hand-written fixtures, from independent plain-Python
parses of the files, from a shortest-path search (scenario lengths) and from
the figures in ../shared/maps/SOURCES.md.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import yaml
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image
from scipy.sparse.csgraph import dijkstra

import resistgrid as rg
from resistgrid.exceptions import (
    GridError,
    MapFormatError,
    ParameterError,
    ProblemTooLargeError,
)
from resistgrid.io import cell_to_world, world_to_cell

DATA = Path(__file__).resolve().parent / "data" / "maps"
BLOCKED = "@OTW"
PASSABLE = ".GS"

# The 5 x 7 fixture, by hand: 1 = blocked.
SMALL_ROWS = [".......", ".@@T...", ".G.S.O.", ".W..@..", "......T"]
SMALL_LABELS = [
    [0, 0, 0, 0, 0, 0, 0],
    [0, 1, 1, 1, 0, 0, 0],
    [0, 0, 0, 0, 0, 1, 0],
    [0, 1, 0, 0, 1, 0, 0],
    [0, 0, 0, 0, 0, 0, 1],
]
# tiny.pgm (6 x 4): 254 free, 0/89 occupied, 205/90/128 unknown, 206 free.
TINY_UNKNOWN_OBSTACLE = [
    [0, 0, 0, 1, 1, 0],
    [0, 1, 0, 1, 1, 0],
    [0, 0, 1, 0, 0, 0],
    [1, 0, 0, 0, 0, 0],
]
TINY_UNKNOWN_FREE = [
    [0, 0, 0, 1, 1, 0],
    [0, 0, 0, 1, 0, 0],
    [0, 0, 0, 0, 0, 0],
    [1, 0, 0, 0, 0, 0],
]
ROS_KEYS = ("image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def write(path: Path, data: str | bytes) -> Path:
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def movingai_text(rows, *, height=None, width=None, nl="\n") -> str:
    h = len(rows) if height is None else height
    w = len(rows[0]) if width is None else width
    return nl.join(["type octile", f"height {h}", f"width {w}", "map", *rows]) + nl


def raises_at(exc_type, path: Path, line: int | None = None, match: str = ""):
    """pytest.raises whose message must name the file (and the line)."""
    where = re.escape(str(path)) + (rf": line {line}:" if line is not None else "")
    return pytest.raises(exc_type, match=where + ".*" + match)


# ---------------------------------------------------------------------------
# independent references
# ---------------------------------------------------------------------------
def plain_movingai(path: Path):
    """(height, width, rows) with nothing but str methods."""
    lines = path.read_bytes().decode("ascii").replace("\r\n", "\n").split("\n")
    assert lines[0].split() == ["type", "octile"]
    height = int(lines[1].split()[1])
    width = int(lines[2].split()[1])
    assert lines[3].strip() == "map"
    return height, width, lines[4:4 + height]


def plain_pgm(path: Path) -> np.ndarray:
    """A binary (P5) 8-bit PGM, parsed by hand."""
    data = path.read_bytes()
    assert data[:2] == b"P5"
    fields, pos = [], 2
    while len(fields) < 3:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(int(data[pos:end]))
        pos = end
    width, height, maxval = fields
    assert maxval == 255
    pos += 1  # the single whitespace byte after maxval
    return np.frombuffer(data[pos:pos + width * height], dtype=np.uint8).reshape(height, width)


def octile_distances(passable: np.ndarray, sources: list[tuple[int, int]]) -> np.ndarray:
    """8-connected shortest paths, diagonals sqrt(2), no corner cutting."""
    h, w = passable.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []

    def add(a_mask, a_idx, b_idx, weight):
        rows.append(a_idx[a_mask])
        cols.append(b_idx[a_mask])
        vals.append(np.full(int(a_mask.sum()), weight))

    p = passable
    add(p[:, :-1] & p[:, 1:], idx[:, :-1], idx[:, 1:], 1.0)
    add(p[:-1, :] & p[1:, :], idx[:-1, :], idx[1:, :], 1.0)
    block = p[:-1, :-1] & p[1:, 1:] & p[:-1, 1:] & p[1:, :-1]
    add(block, idx[:-1, :-1], idx[1:, 1:], math.sqrt(2))
    add(block, idx[:-1, 1:], idx[1:, :-1], math.sqrt(2))
    g = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(h * w, h * w))
    return dijkstra(g, directed=False, indices=[r * w + c for r, c in sources])


# ---------------------------------------------------------------------------
# MovingAI .map
# ---------------------------------------------------------------------------
def test_small_crlf_fixture_exact_labels():
    path = DATA / "small_crlf.map"
    assert b"\r\n" in path.read_bytes() and path.read_bytes().endswith(b"\r\n\r\n\r\n")
    g = rg.load_map(path)
    assert g.shape == (5, 7)
    assert g.labels.tolist() == SMALL_LABELS
    assert g.resolution is None and g.origin is None
    assert g.counts() == {"free": 28, "obstacle": 7, "goal": 0, "source": 0}


def test_line_endings_and_trailing_blank_lines_do_not_matter(tmp_path):
    base = rg.load_map(DATA / "small_crlf.map").labels
    for i, text in enumerate([
        movingai_text(SMALL_ROWS),
        movingai_text(SMALL_ROWS)[:-1],  # no final newline
        movingai_text(SMALL_ROWS) + "\n  \n\t\n",
        movingai_text(SMALL_ROWS, nl="\r\n") + "\r\n",
        "\ufeff" + movingai_text(SMALL_ROWS),  # UTF-8 byte order mark
        movingai_text(SMALL_ROWS).replace("height 5\nwidth 7", "width 7\nheight 5"),
    ]):
        f = write(tmp_path / f"v{i}.map", text)
        np.testing.assert_array_equal(rg.load_map(f).labels, base)


def test_committed_broken_map_names_file_and_line():
    path = DATA / "broken_short_row.map"
    with raises_at(MapFormatError, path, 7, "row 2 is too short: 5 characters, expected 7"):
        rg.load_map(path)


BROKEN_MAPS = [
    # (text, line, message fragment)
    ("type hex\nheight 1\nwidth 1\nmap\n.\n", 1, "type must be 'octile'"),
    ("height 1\nwidth 1\nmap\n.\n", 3, "no 'type' line"),
    ("type octile\nwidth 1\nmap\n.\n", 3, "no 'height' line"),
    ("type octile\nheight 1\nwidth 1\n.\n", 4, "expected a MovingAI header line"),
    ("type octile\nheight 1\nwidth 1\n", None, "before the 'map' line"),
    ("type octile\nheight x\nwidth 1\nmap\n.\n", 2, "height must be a positive integer; got 'x'"),
    ("type octile\nheight 0\nwidth 1\nmap\n\n", 2, "height must be a positive integer; got 0"),
    ("type octile\nheight 1\nwidth -3\nmap\n.\n", 3, "width must be a positive integer"),
    ("type octile\nheight 1\nwidth 2.5\nmap\n..\n", 3, "width must be a positive integer"),
    ("type octile\nheight 1\nheight 1\nwidth 1\nmap\n.\n", 3, "duplicate 'height'"),
    ("type octile\nheight 2 3\nwidth 1\nmap\n.\n.\n", 2, "expected a MovingAI header"),
    (movingai_text(["...", "..", "..."], width=3), 6, "row 1 is too short"),
    (movingai_text(["...", "....", "..."], width=3), 6, "row 1 is too long"),
    (movingai_text(["...", "...", "..."], height=4), 8, "expected 4 map rows.*only 3"),
    (movingai_text(["...", "...", "..."], height=2), 7, "more than 2 map rows"),
    (movingai_text(["...", "", "...", "..."], height=4), 6, "row 1 is too short: 0"),
    (movingai_text(["...", ".x.", "..."]), 6, "column 2: unknown map character 'x'"),
    (movingai_text(["...", "..t", "..."]), 6, "column 3: unknown map character 't'"),
    (movingai_text(["...", ". .", "..."]), 6, "column 2: unknown map character ' '"),
    ("type octile\nheight 1\nwidth 1\nmap\n", 5, "expected 1 map rows"),
]


@pytest.mark.parametrize("text, line, fragment", BROKEN_MAPS)
def test_malformed_movingai_maps(tmp_path, text, line, fragment):
    f = write(tmp_path / "broken.map", text)
    with raises_at(MapFormatError, f, line, fragment):
        rg.load_map(f)


@pytest.mark.parametrize("data, line", [
    (b"type octile\nheight 1\nwidth 3\nmap\n.\xe9.\n", 5),  # latin-1, not UTF-8
    (b"type octile\nheight 1\nwidth 4\nmap\n.\xc3\xa9.\n", 5),  # UTF-8 e-acute: 2 bytes
    (b"type octile\nheight 1\nwidth 3\nmap\n.\x00.\n", 5),
    (b"type octile\nheight 2\nwidth 3\nmap\n...\n.\x0c.\n", 6),  # form feed stays in its line
])
def test_non_ascii_and_control_bytes_are_reported_by_line(tmp_path, data, line):
    f = write(tmp_path / "bytes.map", data)
    with raises_at(MapFormatError, f, line, "unknown map character"):
        rg.load_map(f)


@pytest.mark.parametrize("data", [b"", b"\n\n", b"\x00" * 64, bytes(range(256)) * 4,
                                  b"\x89PNG\r\n\x1a\n"])
def test_garbage_with_map_extension(tmp_path, data):
    f = write(tmp_path / "garbage.map", data)
    with raises_at(MapFormatError, f):
        rg.load_map(f)


def test_huge_declared_map_is_refused_before_allocating(tmp_path):
    f = write(tmp_path / "huge.map", "type octile\nheight 1000000000\nwidth 1000000000\nmap\n.\n")
    with pytest.raises(ProblemTooLargeError, match=re.escape(str(f)) + ".*lines 2 and 3"):
        rg.load_map(f)
    assert issubclass(ProblemTooLargeError, ValueError)


# ---------------------------------------------------------------------------
# MovingAI .scen
# ---------------------------------------------------------------------------
def test_scenario_fixture_convention_and_optimal_lengths():
    grid = rg.load_map(DATA / "small_crlf.map")
    scens = rg.load_scenarios(DATA / "small_crlf.map.scen", grid=grid)
    assert [s.line for s in scens] == [2, 3]
    s = scens[0]
    assert (s.bucket, s.map_name, s.map_width, s.map_height) == (0, "small_crlf.map", 7, 5)
    assert s.start_xy == (0, 0) and s.goal_xy == (6, 3)
    assert s.start == (0, 0) and s.goal == (3, 6) and s.map_shape == (5, 7)
    assert scens[1].start == (2, 1) and scens[1].goal == (0, 5)
    assert isinstance(s, rg.io.Scenario)
    dist = octile_distances(grid.free, [sc.start for sc in scens])
    for k, sc in enumerate(scens):
        assert dist[k, sc.goal[0] * 7 + sc.goal[1]] == pytest.approx(sc.optimal_length, abs=1e-6)


def scen_text(*rows: str) -> str:
    return "version 1\n" + "".join(r + "\n" for r in rows)


ROW = "0\tm.map\t7\t5\t0\t0\t6\t3\t6.8"
BROKEN_SCENS = [
    ("0\tm.map\t7\t5\t0\t0\t6\t3\t6.8\n", 1, "expected a 'version 1' header"),
    ("version 2\n" + ROW + "\n", 1, "expected a 'version 1' header"),
    ("", 1, "empty file"),
    (scen_text(ROW, "0\tm.map\t7\t5\t0\t0\t6\t3"), 3, "expected 9 fields.*got 8"),
    (scen_text(ROW, ROW + "\t1"), 3, "expected 9 fields.*got 10"),
    (scen_text("x\tm.map\t7\t5\t0\t0\t6\t3\t6.8"), 2, "bucket must be a non-negative integer"),
    (scen_text("0\tm.map\t0\t5\t0\t0\t6\t3\t6.8"), 2, "map width must be a positive integer"),
    (scen_text("0\tm.map\t7\t5\t-1\t0\t6\t3\t6.8"), 2, "start x must be a non-negative"),
    (scen_text("0\tm.map\t7\t5\t0\t0\t6\t3\tnan"), 2, "optimal length must be a finite"),
    (scen_text("0\tm.map\t7\t5\t0\t0\t6\t3\t-1"), 2, "optimal length must be a finite"),
    (scen_text(ROW, "", "0\tm.map\t7\t5\t7\t0\t6\t3\t6.8"), 4, r"start \(x=7, y=0\) lies outside"),
    (scen_text("0\tm.map\t7\t5\t0\t0\t6\t5\t6.8"), 2, r"goal \(x=6, y=5\) lies outside"),
]


@pytest.mark.parametrize("text, line, fragment", BROKEN_SCENS)
def test_malformed_scenarios(tmp_path, text, line, fragment):
    f = write(tmp_path / "broken.scen", text)
    with raises_at(MapFormatError, f, line, fragment):
        rg.load_scenarios(f)


def test_scenarios_checked_against_their_grid(tmp_path):
    grid = rg.load_map(DATA / "small_crlf.map")
    on_wall = write(tmp_path / "wall.scen", scen_text(ROW, "0\tm.map\t7\t5\t1\t1\t6\t3\t6.8"))
    with raises_at(MapFormatError, on_wall, 3, r"start \(x=1, y=1\) lies on a blocked cell"):
        rg.load_scenarios(on_wall, grid=grid)
    assert len(rg.load_scenarios(on_wall)) == 2  # without the grid nothing to check
    wrong = write(tmp_path / "size.scen", scen_text("0\tm.map\t5\t7\t0\t0\t1\t1\t1.4"))
    with raises_at(MapFormatError, wrong, 2, "5 x 7 .*shape \\(5, 7\\)"):
        rg.load_scenarios(wrong, grid=grid)


def test_space_separated_scenarios_read_like_tab_separated(tmp_path):
    text = (DATA / "small_crlf.map.scen").read_text()
    spaced = write(tmp_path / "spaced.scen", text.replace("\t", "  "))
    assert rg.load_scenarios(spaced) == rg.load_scenarios(DATA / "small_crlf.map.scen")


def test_scenarios_with_spaces_crlf_and_non_utf8_names(tmp_path):
    f = write(tmp_path / "s.scen", b"version 1.0\r\n3 maps/a\xe9.map 7 5 6 4 0 0 7.6\r\n")
    (s,) = rg.load_scenarios(f)
    assert s.bucket == 3 and s.start == (4, 6) and s.goal == (0, 0)
    assert s.map_name == "maps/a\xe9.map" and s.optimal_length == 7.6
    f = write(tmp_path / "u.scen", "version 1\n0\tcarte-\u00e9t\u00e9.map\t7\t5\t0\t0\t1\t1\t1.4\n")
    assert rg.load_scenarios(f)[0].map_name == "carte-\u00e9t\u00e9.map"


# ---------------------------------------------------------------------------
# ROS map_server yaml + image
# ---------------------------------------------------------------------------
def test_tiny_ros_fixture_exact_labels():
    g = rg.load_map(DATA / "tiny.yaml")
    assert g.labels.tolist() == TINY_UNKNOWN_OBSTACLE
    assert g.resolution == 0.25 and g.origin == (-1.0, 0.5, 0.0)
    assert g.spacing == (1.0, 1.0)
    assert rg.load_map(DATA / "tiny.yaml", unknown="free").labels.tolist() == TINY_UNKNOWN_FREE


def test_image_path_is_relative_to_the_yaml_not_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert rg.load_map(DATA / "tiny.yaml").labels.tolist() == TINY_UNKNOWN_OBSTACLE
    sub = tmp_path / "maps"
    sub.mkdir()
    write(sub / "abs.yaml", ROS_KEYS.replace("m.pgm", str(DATA / "tiny.pgm")))
    assert rg.load_map(sub / "abs.yaml").labels.tolist() == TINY_UNKNOWN_OBSTACLE


def ros_pair(tmp_path: Path, pixels, *, yaml_text: str = ROS_KEYS, mode="L",
             name="m.pgm") -> Path:
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode=mode).save(tmp_path / name)
    return write(tmp_path / "m.yaml", yaml_text.replace("m.pgm", name))


def test_negate_inverts_pixels(tmp_path):
    f = ros_pair(tmp_path, [[0, 255, 205, 100]], yaml_text=ROS_KEYS.replace("negate: 0",
                                                                            "negate: 1"))
    # negate: p = v / 255 -> 0 free, 255 occupied, 205 (0.804) occupied, 100 (0.392) unknown
    assert rg.load_map(f).labels.tolist() == [[0, 1, 1, 1]]
    assert rg.load_map(f, unknown="free").labels.tolist() == [[0, 1, 1, 0]]
    assert rg.load_map(f, negate=False).labels.tolist() == [[1, 0, 1, 1]]


def test_thresholds_and_modes(tmp_path):
    f = ros_pair(tmp_path, [[0, 50, 100, 150, 200, 250]],
                 yaml_text=ROS_KEYS.replace("0.196", "0.3").replace("0.65", "0.5"))
    # p = 1, .804, .608, .412, .216, .0196: occupied > 0.5, free < 0.3
    assert rg.load_map(f, unknown="free").labels.tolist() == [[1, 1, 1, 0, 0, 0]]
    assert rg.load_map(f).labels.tolist() == [[1, 1, 1, 1, 0, 0]]
    assert rg.load_map(f, free_thresh=0.01, unknown="free").labels.tolist() == [[1, 1, 1, 0, 0, 0]]
    assert rg.load_map(f, free_thresh=0.01).labels.tolist() == [[1, 1, 1, 1, 1, 1]]
    assert rg.load_map(f, mode="scale").labels.tolist() == [[1, 1, 1, 1, 0, 0]]
    # raw: the pixel is the occupancy in percent (50 is between the thresholds: unknown);
    # 150, 200, 250 (> 100) are unknown
    assert rg.load_map(f, mode="raw", unknown="free").labels.tolist() == [[0, 0, 1, 0, 0, 0]]
    assert rg.load_map(f, mode="raw").labels.tolist() == [[0, 1, 1, 1, 1, 1]]


def test_colour_and_alpha_follow_map_server(tmp_path):
    rgba = np.array([[[255, 255, 255, 255],    # white opaque: free
                      [0, 0, 0, 255],          # black opaque: mean 63.75, p .75 occupied
                      [255, 255, 255, 0],      # white transparent: mean 191.25, unknown
                      [128, 128, 128, 255]]],  # grey: mean 159.75, p .37, unknown
                    dtype=np.uint8)
    f = ros_pair(tmp_path, rgba, mode="RGBA", name="m.png")
    assert rg.load_map(f, unknown="free").labels.tolist() == [[0, 1, 0, 0]]
    assert rg.load_map(f).labels.tolist() == [[0, 1, 1, 1]]
    # scale mode ignores alpha in the grey level but a transparent pixel is unknown
    assert rg.load_map(f, mode="scale", unknown="free").labels.tolist() == [[0, 1, 0, 0]]
    assert rg.load_map(f, mode="scale").labels.tolist() == [[0, 1, 1, 1]]
    rgb = np.array([[[255, 0, 0], [250, 250, 250], [10, 20, 30]]], dtype=np.uint8)
    # mean 85 -> p .667 occupied; 250 free; 20 occupied
    f2 = ros_pair(tmp_path, rgb, mode="RGB", name="c.png")
    assert rg.load_map(f2).labels.tolist() == [[1, 0, 1]]


def test_sixteen_bit_and_palette_and_bilevel_images(tmp_path):
    Image.fromarray(np.array([[0, 65535, 40000]], dtype=np.uint16)).save(tmp_path / "i16.png")
    # 40000 -> 155.6 on 0..255: p .39, unknown
    assert rg.load_map(tmp_path / "i16.png").labels.tolist() == [[1, 0, 1]]
    assert rg.load_map(tmp_path / "i16.png", unknown="free").labels.tolist() == [[1, 0, 0]]
    pal = Image.fromarray(np.array([[0, 1, 1, 0]], dtype=np.uint8), mode="P")
    pal.putpalette([0, 0, 0, 255, 255, 255] + [0] * 762)
    pal.save(tmp_path / "pal.png")
    assert rg.load_map(tmp_path / "pal.png").labels.tolist() == [[1, 0, 0, 1]]
    Image.fromarray(np.array([[True, False, True]])).save(tmp_path / "bw.pbm")
    assert rg.load_map(tmp_path / "bw.pbm").labels.tolist() == [[0, 1, 0]]


def test_bare_images_dark_is_obstacle_and_take_resolution(tmp_path):
    pixels = np.full((3, 4), 255, dtype=np.uint8)
    pixels[1, 2] = 0
    pixels[2, 0] = 30
    Image.fromarray(pixels).save(tmp_path / "a.png")
    Image.fromarray(pixels).save(tmp_path / "a.pgm")
    expect = (pixels < 128).astype(int).tolist()
    for name in ("a.png", "a.pgm"):
        g = rg.load_map(tmp_path / name)
        assert g.labels.tolist() == expect and g.resolution is None
    g = rg.load_map(tmp_path / "a.png", resolution=0.1, origin=(1.0, 2.0))
    assert g.resolution == 0.1 and g.origin == (1.0, 2.0, 0.0)
    np.testing.assert_allclose(cell_to_world(g, (2, 0)), [1.05, 2.05])
    assert rg.load_map(DATA / "tiny.pgm").labels.tolist() == TINY_UNKNOWN_OBSTACLE


def test_missing_image_names_yaml_line_and_path():
    f = DATA / "missing_image.yaml"
    with raises_at(MapFormatError, f, 1, "'no_such_image.pgm' does not exist .*looked for "
                   + re.escape(str(DATA / "no_such_image.pgm"))):
        rg.load_map(f)


def test_an_image_name_too_long_for_the_file_system_is_a_map_error(tmp_path):
    """The operating system refuses to look up a 5,000-character name
    (ENAMETOOLONG): the yaml's error names the line, shortened."""
    f = tmp_path / "long.yaml"
    f.write_text(f"image: {'m' * 5000}.pgm\n" + "".join(
        ln + "\n" for ln in ROS_KEYS.splitlines() if not ln.startswith("image:")))
    with raises_at(MapFormatError, f, 1, r"image 'm+\.\.\.' cannot be looked up") as info:
        rg.load_map(f)
    assert len(str(info.value)) < 400
    # and a map path of that length given directly
    with pytest.raises(MapFormatError, match="cannot be looked up as a map file") as info:
        rg.load_map(tmp_path / ("m" * 5000 + ".map"))
    assert len(str(info.value)) < 400


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "occupied_thresh",
                                 "free_thresh"])
def test_missing_required_key(tmp_path, key):
    text = "".join(ln + "\n" for ln in ROS_KEYS.splitlines() if not ln.startswith(key + ":"))
    f = ros_pair(tmp_path, [[255]], yaml_text=text)
    with raises_at(MapFormatError, f, None, f"missing required key '{key}'"):
        rg.load_map(f)


BAD_VALUES = [
    ("resolution: 0.05", "resolution: -1", 2, "resolution must be a positive number"),
    ("resolution: 0.05", "resolution: zero", 2, "resolution must be a number; got 'zero'"),
    ("resolution: 0.05", "resolution: true", 2, "resolution must be a number; got True"),
    ("resolution: 0.05", "resolution: .nan", 2, "resolution must be a finite number"),
    ("resolution: 0.05", "resolution: [1]", 2, "resolution must be a number"),
    ("origin: [0.0, 0.0, 0.0]", "origin: [0.0]", 3, "origin must be a list"),
    ("origin: [0.0, 0.0, 0.0]", "origin: 5", 3, "origin must be a list"),
    ("origin: [0.0, 0.0, 0.0]", "origin: [a, 0, 0]", 3, r"origin\[0\] must be a number"),
    ("origin: [0.0, 0.0, 0.0]", "origin: [0, .inf, 0]", 3, r"origin\[1\] must be a finite"),
    ("negate: 0", "negate: 2", 4, "negate must be 0, 1, true or false"),
    ("negate: 0", "negate: maybe", 4, "negate must be"),
    ("occupied_thresh: 0.65", "occupied_thresh: 1.5", 5, r"occupied_thresh must lie in \[0, 1\]"),
    ("free_thresh: 0.196", "free_thresh: -0.1", 6, "free_thresh must lie in"),
    ("free_thresh: 0.196", "free_thresh: 0.9", None, "free_thresh .* must not exceed"),
    ("image: m.pgm", "image: 7", 1, "image must be the file name"),
    ("image: m.pgm", "image: ''", 1, "image must be the file name"),
    ("negate: 0", "negate: 0\nmode: fuzzy", 5, "mode must be one of 'trinary', 'scale', 'raw'"),
    ("negate: 0", "negate: 0\nnegate: 1", 5, "duplicate key 'negate' .*line 4"),
    ("negate: 0", "negate: [0", 5, "not valid YAML"),
    ("negate: 0", "negate: 0\n  bad: indentation", 5, "not valid YAML"),
]


@pytest.mark.parametrize("old, new, line, fragment", BAD_VALUES)
def test_bad_yaml_values(tmp_path, old, new, line, fragment):
    assert old in ROS_KEYS
    f = ros_pair(tmp_path, [[255]], yaml_text=ROS_KEYS.replace(old, new))
    with raises_at(MapFormatError, f, line, fragment):
        rg.load_map(f)


def test_yaml_numbers_written_as_strings_are_accepted(tmp_path):
    # YAML 1.1 reads 5e-2 as a string; map_server (yaml-cpp) reads it as a number
    f = ros_pair(tmp_path, [[255]], yaml_text=ROS_KEYS.replace("0.05", "5e-2")
                 .replace("negate: 0", "negate: false") + "mode: Trinary\nextra: ignored\n")
    g = rg.load_map(f)
    assert g.resolution == 0.05 and g.labels.tolist() == [[0]]


@pytest.mark.parametrize("data, line, fragment", [
    (b"image: m.pgm\nresolution: 0.05\n# caf\xe9\n", 3, "not UTF-8 text .*0xe9"),
    (b"- image\n- m.pgm\n", 1, "expected a mapping .*got a list"),
    (b"", 1, "got an empty file"),
    (b"just a string\n", 1, "got a str"),
    (b"image: m.pgm\n\x00\x01\x02", None, "not valid YAML"),
    (b"a: &x [*x]\n", None, "missing required keys"),
    (b"image: m.pgm\nresolution: !!float abc\n", 2, "not valid YAML: a value cannot be read"),
    (b"a: 1\nb: !!timestamp 2001-13-45\n", 2, "not valid YAML: a value cannot be read"),
    (b"a: !!python/object:os.system x\n", 1, "not valid YAML"),
    (b"image: a\n---\nimage: b\n", 2, "not valid YAML: but found another document"),
    (b"[" * 3000, None, "not valid YAML"),
])
def test_malformed_yaml_files(tmp_path, data, line, fragment):
    f = write(tmp_path / "m.yaml", data)
    with raises_at(MapFormatError, f, line, fragment):
        rg.load_map(f)


@pytest.mark.parametrize("content, exc_type, fragment", [
    (b"", MapFormatError, "not a readable image"),
    (b"P5\n6 4\n255\n\x00\x01", MapFormatError, "truncated"),
    (b"not an image", MapFormatError, "not a readable image"),
    (b"\x89PNG\r\n\x1a\n\x00", MapFormatError, "not a readable image"),
    (b"P5\n99999999 99999999\n255\n", ProblemTooLargeError, "declares more than"),
])
def test_unreadable_image_named_by_yaml(tmp_path, content, exc_type, fragment):
    img = write(tmp_path / "m.pgm", content)
    f = write(tmp_path / "m.yaml", ROS_KEYS)
    with pytest.raises(exc_type, match=re.escape(str(img)) + f": .*{fragment}.*"
                       + re.escape(f"(the image named on line 1 of {f})")):
        rg.load_map(f)


def test_image_named_by_yaml_is_a_directory(tmp_path):
    (tmp_path / "m.pgm").mkdir()
    f = write(tmp_path / "m.yaml", ROS_KEYS)
    with raises_at(MapFormatError, f, 1, "is not a regular file"):
        rg.load_map(f)


def test_huge_image_header_is_refused(tmp_path):
    f = write(tmp_path / "huge.pgm", b"P5\n2000000 2000000\n255\n\x00")
    with pytest.raises((ProblemTooLargeError, MapFormatError), match=re.escape(str(f))):
        rg.load_map(f)


# ---------------------------------------------------------------------------
# .npy label arrays
# ---------------------------------------------------------------------------
def test_npy_label_arrays_any_dimension(tmp_path):
    labels = np.zeros((3, 4, 2), dtype=np.int16)
    labels[1, 2, 0] = rg.OBSTACLE
    labels[0, 0, 1] = rg.GOAL
    labels[2, 3, 1] = rg.SOURCE
    np.save(tmp_path / "l.npy", labels)
    g = rg.load_map(tmp_path / "l.npy")
    np.testing.assert_array_equal(g.labels, labels)
    np.save(tmp_path / "b.npy", np.array([[True, False]]))
    assert rg.load_map(tmp_path / "b.npy").labels.tolist() == [[1, 0]]


def test_bad_npy_files(tmp_path):
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with raises_at(MapFormatError, tmp_path / "obj.npy", None, "Python objects"):
        rg.load_map(tmp_path / "obj.npy")
    np.save(tmp_path / "seven.npy", np.array([[0, 7]]))
    with raises_at(MapFormatError, tmp_path / "seven.npy", None, "labels must take values"):
        rg.load_map(tmp_path / "seven.npy")
    np.save(tmp_path / "nan.npy", np.array([[0.0, np.nan]]))
    with raises_at(MapFormatError, tmp_path / "nan.npy", None, "NaN"):
        rg.load_map(tmp_path / "nan.npy")
    data = (tmp_path / "seven.npy").read_bytes()
    write(tmp_path / "cut.npy", data[:-4])
    with raises_at(MapFormatError, tmp_path / "cut.npy", None, "truncated"):
        rg.load_map(tmp_path / "cut.npy")
    write(tmp_path / "junk.npy", b"\x93NUMPY\x01\x00garbage")
    with raises_at(MapFormatError, tmp_path / "junk.npy", None, "not a valid .npy"):
        rg.load_map(tmp_path / "junk.npy")
    write(tmp_path / "text.npy", "type octile\n")
    with raises_at(MapFormatError, tmp_path / "text.npy", None, "not a valid .npy"):
        rg.load_map(tmp_path / "text.npy")


def test_huge_npy_header_is_refused_before_allocating(tmp_path):
    header = {"descr": "<i8", "fortran_order": False, "shape": (10**7, 10**7)}
    with open(tmp_path / "huge.npy", "wb") as fh:
        np.lib.format.write_array_header_1_0(fh, header)
        fh.write(b"\x00" * 64)
    with pytest.raises(ProblemTooLargeError, match=re.escape(str(tmp_path / "huge.npy"))):
        rg.load_map(tmp_path / "huge.npy")


# ---------------------------------------------------------------------------
# dispatch and arguments
# ---------------------------------------------------------------------------
def test_format_detected_from_content_without_a_known_extension(tmp_path):
    write(tmp_path / "map.txt", movingai_text(SMALL_ROWS))
    assert rg.load_map(tmp_path / "map.txt").labels.tolist() == SMALL_LABELS
    with open(tmp_path / "labels", "wb") as fh:
        np.save(fh, np.array(SMALL_LABELS, dtype=np.int8))
    assert rg.load_map(tmp_path / "labels").labels.tolist() == SMALL_LABELS
    write(tmp_path / "ros.cfg", (DATA / "tiny.yaml").read_text()
          .replace("tiny.pgm", str(DATA / "tiny.pgm")))
    assert rg.load_map(tmp_path / "ros.cfg").labels.tolist() == TINY_UNKNOWN_OBSTACLE
    write(tmp_path / "img.dat", (DATA / "tiny.pgm").read_bytes())
    assert rg.load_map(tmp_path / "img.dat").labels.tolist() == TINY_UNKNOWN_OBSTACLE
    write(tmp_path / "forced.yaml", movingai_text(SMALL_ROWS))
    assert rg.load_map(tmp_path / "forced.yaml", format="movingai").labels.tolist() == SMALL_LABELS
    write(tmp_path / "what.xyz", b"\x01\x02 nothing here")
    with raises_at(MapFormatError, tmp_path / "what.xyz", None, "unrecognised map format"):
        rg.load_map(tmp_path / "what.xyz")


def test_bad_arguments_and_paths(tmp_path):
    with raises_at(MapFormatError, tmp_path / "nope.map", None, "no such map file"):
        rg.load_map(tmp_path / "nope.map")
    with raises_at(MapFormatError, tmp_path, None, "not a regular file"):
        rg.load_map(tmp_path)
    with raises_at(MapFormatError, DATA / "small_crlf.map.scen", None, "load_scenarios"):
        rg.load_map(DATA / "small_crlf.map.scen")
    with pytest.raises(ParameterError,
                       match="unknown must be one of 'obstacle', 'free'; got 'grey'"):
        rg.load_map(DATA / "tiny.yaml", unknown="grey")
    with pytest.raises(ParameterError, match=r"format must be one of .*'npy'; got 'gif'"):
        rg.load_map(DATA / "tiny.yaml", format="gif")
    with pytest.raises(ParameterError, match="resolution must be a positive"):
        rg.load_map(DATA / "tiny.pgm", resolution=0)
    with pytest.raises(ParameterError, match=r"origin\[1\] must be a number; got 'north'"):
        rg.load_map(DATA / "tiny.pgm", origin=(0.0, "north"))
    with pytest.raises(ParameterError, match=r"path must be a str or os\.PathLike"):
        rg.load_map(3.5)
    with pytest.raises(ParameterError, match="grid must be a 2-D Grid"):
        rg.load_scenarios(DATA / "small_crlf.map.scen", grid=np.zeros((2, 2)))
    with raises_at(MapFormatError, tmp_path / "nope.scen", None, "no such scenario file"):
        rg.load_scenarios(tmp_path / "nope.scen")


def test_unreadable_file(tmp_path, monkeypatch):
    f = write(tmp_path / "locked.map", movingai_text(SMALL_ROWS))

    def denied(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", denied)
    with raises_at(MapFormatError, f, None, r"cannot read the file \(Permission denied\)"):
        rg.load_map(f)


# ---------------------------------------------------------------------------
# world <-> cell
# ---------------------------------------------------------------------------
def test_world_cell_known_values_on_tiny_map():
    g = rg.load_map(DATA / "tiny.yaml")  # 4 rows x 6 cols, 0.25 m, origin (-1, 0.5)
    np.testing.assert_allclose(cell_to_world(g, (3, 0)), [-0.875, 0.625])  # lower left
    np.testing.assert_allclose(cell_to_world(g, (0, 5)), [0.375, 1.375])  # upper right
    np.testing.assert_allclose(cell_to_world(g, (3.5, -0.5)), [-1.0, 0.5])  # the origin
    assert world_to_cell(g, -1.0, 0.5) == (3, 0)
    assert world_to_cell(g, 0.49, 1.49) == (0, 5)
    assert world_to_cell(g, -0.76, 0.76) == (2, 0)  # one cell up from the lower left
    got = world_to_cell(g, [[-1.0, 0.49]], [[0.5, 1.49]])
    assert got.shape == (1, 2, 2) and got.tolist() == [[[3, 0], [0, 5]]]
    pts = cell_to_world(g, np.array([[0, 0], [1, 2], [3, 5]]))
    assert pts.shape == (3, 2)


def test_world_to_cell_refuses_points_off_the_map():
    g = rg.load_map(DATA / "tiny.yaml")
    for x, y in [(-1.01, 0.6), (0.5, 0.6), (0.0, 0.49), (0.0, 1.5), (np.nan, 1.0)]:
        with pytest.raises(GridError, match=r"world point \(x=.*\) lies outside the map"):
            world_to_cell(g, x, y)
    assert world_to_cell(g, 0.5, 0.6, check=False) == (3, 6)
    assert world_to_cell(g, -1.1, 1.6, check=False) == (-1, -1)


def test_world_helpers_need_a_2d_map_with_resolution():
    with pytest.raises(GridError, match=r"grid\.resolution is None"):
        cell_to_world(rg.load_map(DATA / "small_crlf.map"), (0, 0))
    with pytest.raises(GridError, match="2-D maps"):
        world_to_cell(rg.Grid(np.zeros((2, 2, 2), int), resolution=1.0), 0, 0)
    with pytest.raises(ParameterError, match="shape"):
        cell_to_world(rg.load_map(DATA / "tiny.yaml"), (1, 2, 3))
    with pytest.raises(ParameterError, match="grid must be a resistgrid Grid"):
        cell_to_world(np.zeros((2, 2)), (0, 0))
    with pytest.raises(ParameterError, match="x and y must be numbers"):
        world_to_cell(rg.load_map(DATA / "tiny.yaml"), "east", 0.0)


@given(
    h=st.integers(1, 50), w=st.integers(1, 50),
    res=st.floats(0.01, 2.0), x0=st.floats(-100, 100), y0=st.floats(-100, 100),
    yaw=st.floats(-math.pi, math.pi), data=st.data(),
)
def test_world_cell_round_trips(h, w, res, x0, y0, yaw, data):
    g = rg.Grid(np.zeros((h, w), np.int8), resolution=res, origin=(x0, y0, yaw))
    r = data.draw(st.integers(0, h - 1))
    c = data.draw(st.integers(0, w - 1))
    x, y = cell_to_world(g, (r, c))
    assert world_to_cell(g, x, y) == (r, c)
    # any point inside that cell maps back to it: offsets within +-0.49 of a cell
    du, dv = data.draw(st.floats(-0.49, 0.49)), data.draw(st.floats(-0.49, 0.49))
    px, py = cell_to_world(g, (r - dv, c + du))
    assert world_to_cell(g, px, py) == (r, c)
    # rotating by yaw: the cell to the right is one resolution along (cos yaw, sin yaw)
    if c + 1 < w:
        step = cell_to_world(g, (r, c + 1)) - cell_to_world(g, (r, c))
        np.testing.assert_allclose(step, [res * math.cos(yaw), res * math.sin(yaw)],
                                   atol=1e-9 * (1 + res))
    if r + 1 < h:  # one row down is one resolution along -y of the map frame
        step = cell_to_world(g, (r + 1, c)) - cell_to_world(g, (r, c))
        np.testing.assert_allclose(step, [res * math.sin(yaw), -res * math.cos(yaw)],
                                   atol=1e-9 * (1 + res))


# ---------------------------------------------------------------------------
# the real maps in ../shared/maps (figures from SOURCES.md)
# ---------------------------------------------------------------------------
MOVINGAI_FIGURES = {  # name: (width, height, fraction of '.'/'G' cells)
    "8room_000": (512, 512, 0.788), "AR0011SR": (512, 512, 0.460),
    "Berlin_1_256": (256, 256, 0.725), "Boston_0_256": (256, 256, 0.729),
    "arena": (49, 49, 0.855), "den011d": (247, 167, 0.352), "den312d": (65, 81, 0.464),
    "maze-32-32-2": (32, 32, 0.650), "maze512-4-0": (512, 512, 0.798),
    "random-32-32-10": (32, 32, 0.900), "random512-10-0": (512, 512, 0.900),
    "room-32-32-4": (32, 32, 0.666), "room-64-64-8": (64, 64, 0.789),
    "warehouse-10-20-10-2-1": (161, 63, 0.562),
}
SCEN_ROWS = {
    "AR0011SR.map.scen": 1280, "den011d.map.scen": 780, "8room_000.map.scen": 1940,
    "maze512-4-0.map.scen": 9730, "random512-10-0.map.scen": 1670, "arena.map.scen": 160,
    "den312d.map.scen": 290, "Boston_0_256.map.scen": 950,
    "random-32-32-10-random-1.scen": 461,
}
ROS_FIGURES = {  # yaml: (width, height, free, occupied, unknown fractions)
    "turtlebot3_world/map.yaml": (384, 384, 0.054, 0.005, 0.941),
    "turtlebot3_house/turtlebot3_house.yaml": (384, 384, 0.256, 0.022, 0.723),
    "nav2_depot/depot.yaml": (604, 307, 0.968, 0.032, 0.000),
    "nav2_warehouse/warehouse.yaml": (1006, 1674, 0.845, 0.018, 0.137),
    "willow_garage/willow-full.yaml": (584, 526, 0.439, 0.023, 0.539),
    "lse_arena/lse_arena.yaml": (80, 60, 0.928, 0.072, 0.000),
}


@pytest.mark.maps
def test_every_shared_movingai_map(maps_dir):
    files = sorted((maps_dir / "movingai").glob("*.map"))
    assert {f.stem for f in files} >= set(MOVINGAI_FIGURES)
    for f in files:
        g = rg.load_map(f)
        height, width, rows = plain_movingai(f)
        assert g.shape == (height, width), f.name
        blocked = sum(row.count(ch) for row in rows for ch in BLOCKED)
        assert int(g.obstacles.sum()) == blocked, f.name
        assert int(g.free.sum()) == sum(row.count(ch) for row in rows for ch in PASSABLE)
        expect = np.array([[ch in BLOCKED for ch in row] for row in rows])
        np.testing.assert_array_equal(g.obstacles, expect, err_msg=f.name)
        if f.stem in MOVINGAI_FIGURES:
            w, h, frac = MOVINGAI_FIGURES[f.stem]
            assert (g.shape[1], g.shape[0]) == (w, h), f.name
            n_dot_g = sum(row.count(".") + row.count("G") for row in rows)
            assert n_dot_g / g.size == pytest.approx(frac, abs=5e-4), f.name


@pytest.mark.maps
def test_boston_crlf_map(maps_dir):
    f = maps_dir / "movingai" / "Boston_0_256.map"
    assert b"\r\n" in f.read_bytes()[:40]
    assert rg.load_map(f).shape == (256, 256)


@pytest.mark.maps
def test_every_shared_scenario_file(maps_dir):
    files = sorted((maps_dir / "movingai").glob("*.scen"))
    assert {f.name for f in files} >= set(SCEN_ROWS)
    for f in files:
        scens = rg.load_scenarios(f)
        lines = [ln for ln in f.read_text().splitlines() if ln.strip()]
        assert len(scens) == len(lines) - 1, f.name
        assert len(scens) == SCEN_ROWS.get(f.name, len(scens)), f.name
        last = lines[-1].split()
        assert scens[-1].start_xy == (int(last[4]), int(last[5])), f.name
        assert scens[-1].goal == (int(last[7]), int(last[6])), f.name
        assert scens[-1].optimal_length == float(last[8]), f.name
        map_names = {Path(s.map_name).name for s in scens}
        assert len(map_names) == 1, f.name
        grid = rg.load_map(maps_dir / "movingai" / map_names.pop())
        assert rg.load_scenarios(f, grid=grid) == scens
        starts = np.array([s.start for s in scens])
        goals = np.array([s.goal for s in scens])
        assert all(s.map_shape == grid.shape for s in scens), f.name
        assert grid.free[starts[:, 0], starts[:, 1]].all(), f.name
        assert grid.free[goals[:, 0], goals[:, 1]].all(), f.name


@pytest.mark.maps
@pytest.mark.parametrize("scen, count", [("arena.map.scen", None), ("den312d.map.scen", None),
                                         ("random-32-32-10-random-1.scen", None),
                                         ("den011d.map.scen", 40)])
def test_scenario_lengths_agree_with_a_shortest_path_search(maps_dir, scen, count):
    scens = rg.load_scenarios(maps_dir / "movingai" / scen)[:count]
    grid = rg.load_map(maps_dir / "movingai" / Path(scens[0].map_name).name)
    starts = sorted({s.start for s in scens})
    dist = octile_distances(grid.free, starts)
    row_of = {cell: i for i, cell in enumerate(starts)}
    w = grid.shape[1]
    got = np.array([dist[row_of[s.start], s.goal[0] * w + s.goal[1]] for s in scens])
    want = np.array([s.optimal_length for s in scens])
    np.testing.assert_allclose(got, want, atol=6e-3, rtol=1e-5)


@pytest.mark.maps
def test_every_shared_ros_map(maps_dir):
    files = sorted((maps_dir / "ros").glob("*/*.yaml"))
    assert {str(f.relative_to(maps_dir / "ros")) for f in files} >= set(ROS_FIGURES)
    for f in files:
        meta = yaml.safe_load(f.read_text())
        pixels = plain_pgm(f.parent / meta["image"]).astype(np.float64)
        if meta.get("negate", 0):
            pixels = 255.0 - pixels
        p = (255.0 - pixels) / 255.0
        occupied = p > meta["occupied_thresh"]
        free = p < meta["free_thresh"]
        g = rg.load_map(f)
        assert g.shape == pixels.shape, f.name
        assert g.resolution == meta["resolution"], f.name
        assert g.origin == tuple(float(v) for v in meta["origin"]), f.name
        np.testing.assert_array_equal(g.free, free, err_msg=f.name)
        g_free = rg.load_map(f, unknown="free")
        np.testing.assert_array_equal(g_free.obstacles, occupied, err_msg=f.name)
        key = str(f.relative_to(maps_dir / "ros"))
        if key in ROS_FIGURES:
            w, h, f_free, f_occ, f_unk = ROS_FIGURES[key]
            assert g.shape == (h, w), key
            n = g.size
            assert g.free.sum() / n == pytest.approx(f_free, abs=5e-4), key
            assert g_free.obstacles.sum() / n == pytest.approx(f_occ, abs=5e-4), key
            unknown = g.obstacles.sum() - g_free.obstacles.sum()
            assert unknown / n == pytest.approx(f_unk, abs=5e-4), key


@pytest.mark.maps
def test_ros_world_frame_on_a_real_map(maps_dir):
    g = rg.load_map(maps_dir / "ros" / "turtlebot3_world" / "map.yaml")
    # 384 x 384 at 0.05 m from (-10, -10): world (0, 0) is 200 cells right and up
    assert world_to_cell(g, 0.0, 0.0) == (383 - 200, 200)
    assert world_to_cell(g, -10.0, -10.0) == (383, 0)
    assert world_to_cell(g, 9.199, 9.199) == (0, 383)
    np.testing.assert_allclose(cell_to_world(g, (383, 0)), [-9.975, -9.975])
    rng = np.random.default_rng(7)
    cells = np.stack([rng.integers(0, 384, 200), rng.integers(0, 384, 200)], axis=-1)
    xy = cell_to_world(g, cells)
    np.testing.assert_array_equal(world_to_cell(g, xy[:, 0], xy[:, 1]), cells)
    w = rg.load_map(maps_dir / "ros" / "nav2_warehouse" / "warehouse.yaml")
    # 1006 x 1674 at 0.03 m from (-15.1, -25): the top-right corner is at (15.08, 25.22)
    np.testing.assert_allclose(cell_to_world(w, (-0.5, 1005.5)), [15.08, 25.22], atol=1e-9)


def test_npy_header_numpy_parses_the_python_2_way_reads_without_a_warning(tmp_path):
    """A line break inside the header's padding (found by the .npy fuzzer) makes
    numpy parse the header the Python 2 way, with a UserWarning; load_map keeps
    that note to itself and reads the same array."""
    import warnings

    head = b"{'descr': '|b1', 'fortran_order': False, 'shape': (6, 7), }".ljust(117) + b"\n"
    data = (np.arange(42) % 3 == 0).astype(np.uint8).tobytes()
    full = b"\x93NUMPY\x01\x00v\x00" + head + data
    k = len(full) // 2
    path = tmp_path / "py2.npy"
    path.write_bytes(full[:k] + b"\n" + full[k:])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        np.load(path, allow_pickle=False)
    assert any("Python 2" in str(w.message) for w in caught)  # numpy's own note
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grid = rg.load_map(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        np.testing.assert_array_equal(grid.labels, np.load(path, allow_pickle=False))
