"""``resistgrid solve MAP --goal X,Y --out phi.npy`` for every map format."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import resistgrid as rg
from resistgrid.cli import main

DATA = Path(__file__).resolve().parent / "data" / "maps"


def solve_cli(src: Path, goal_xy: tuple[int, int], out: Path, *extra: str) -> np.ndarray:
    x, y = goal_xy
    assert main(["solve", str(src), "--goal", f"{x},{y}", "--method", "direct",
                 "--out", str(out), *extra]) == 0
    return np.load(out)


def check_against_library(phi: np.ndarray, src: Path, goal_xy: tuple[int, int], **load):
    grid = rg.load_map(src, **load)
    goal = (goal_xy[1], goal_xy[0])  # X,Y on the command line is column,row
    assert phi.shape == grid.shape and phi.dtype == np.float64
    assert phi[goal] == 0.0
    assert (phi[grid.obstacles] == 1.0).all()
    assert ((phi >= 0.0) & (phi <= 1.0)).all()
    np.testing.assert_array_equal(phi, rg.solve(grid.with_goals([goal]), method="direct").phi)


def test_movingai_map(tmp_path):
    phi = solve_cli(DATA / "small_crlf.map", (6, 0), tmp_path / "phi.npy")
    check_against_library(phi, DATA / "small_crlf.map", (6, 0))
    # the goal is at column 6, row 0: the cell below it is closer in potential than the
    # far corner
    assert phi[1, 6] < phi[4, 0]


def test_ros_yaml(tmp_path):
    phi = solve_cli(DATA / "tiny.yaml", (5, 3), tmp_path / "phi.npy")
    check_against_library(phi, DATA / "tiny.yaml", (5, 3))
    # unknown cells are obstacles: the 205 pixel at row 1, column 1
    assert phi[1, 1] == 1.0


@pytest.mark.parametrize("name", ["a.png", "a.pgm"])
def test_images(tmp_path, name):
    pixels = np.full((6, 8), 255, dtype=np.uint8)
    pixels[2:4, 3] = 0
    Image.fromarray(pixels).save(tmp_path / name)
    phi = solve_cli(tmp_path / name, (7, 5), tmp_path / "phi.npy")
    check_against_library(phi, tmp_path / name, (7, 5))
    assert phi[2, 3] == phi[3, 3] == 1.0


def test_npy_labels(tmp_path):
    labels = np.zeros((5, 6), dtype=np.int8)
    labels[1:4, 2] = rg.OBSTACLE
    np.save(tmp_path / "l.npy", labels)
    phi = solve_cli(tmp_path / "l.npy", (0, 0), tmp_path / "phi.npy")
    check_against_library(phi, tmp_path / "l.npy", (0, 0))


@pytest.mark.maps
@pytest.mark.parametrize("rel, goal_xy", [("movingai/arena.map", (24, 24)),
                                          ("ros/lse_arena/lse_arena.yaml", (40, 30))])
def test_real_maps(maps_dir, tmp_path, rel, goal_xy):
    src = maps_dir / rel
    grid = rg.load_map(src)
    assert grid.free[goal_xy[1], goal_xy[0]]
    phi = solve_cli(src, goal_xy, tmp_path / "phi.npy")
    check_against_library(phi, src, goal_xy)


@pytest.mark.parametrize("src, fragment", [
    (DATA / "broken_short_row.map", "broken_short_row.map: line 7: map row 2 is too short"),
    (DATA / "missing_image.yaml", "missing_image.yaml: line 1: image 'no_such_image.pgm'"),
    (DATA / "nowhere.map", "nowhere.map: no such map file"),
    (DATA / "small_crlf.map.scen", "a MovingAI scenario file, not a map"),
])
def test_bad_map_files_exit_2_with_one_line(tmp_path, capsys, src, fragment):
    assert main(["solve", str(src), "--goal", "0,0", "--out", str(tmp_path / "o.npy")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("resistgrid: error: ") and fragment in err
    assert err.count("\n") == 1
    assert not list(tmp_path.iterdir())


def test_goal_on_an_obstacle_is_refused(tmp_path, capsys):
    # column 1, row 1 of the fixture is '@'
    assert main(["solve", str(DATA / "small_crlf.map"), "--goal", "1,1",
                 "--out", str(tmp_path / "o.npy")]) == 2
    assert "inside an obstacle" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_console_entry_point_prints_no_traceback(tmp_path):
    garbage = tmp_path / "garbage.map"
    garbage.write_bytes(b"type octile\nheight 2\nwidth 2\nmap\n.\xff\n..\n")
    proc = subprocess.run(
        [sys.executable, "-m", "resistgrid", "solve", str(garbage), "--goal", "0,0",
         "--out", str(tmp_path / "o.npy")],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == (
        f"resistgrid: error: {garbage}: line 5: column 2: unknown map character '\\xff' "
        "(1 unknown in all); expected one of '.GS' (passable) or '@OTW' (blocked)"
    )
