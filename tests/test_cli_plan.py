"""``resistgrid plan`` end to end: JSON, exit status, errors, plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from resistgrid.cli import main

CORRIDOR = """type octile
height 5
width 12
map
@@@@@@@@@@@@
@..........@
@@@@@@@@@@.@
@..........@
@@@@@@@@@@@@
"""


@pytest.fixture
def corridor_map(tmp_path):
    p = tmp_path / "corridor.map"
    p.write_text(CORRIDOR)
    return p


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize("extra", [[], ["--bc", "neumann"], ["--k", "0.5"],
                                   ["--follow", "current"], ["--start-source", "yes"]])
def test_plan_json_reaches_the_goal_along_the_corridor(capsys, corridor_map, extra):
    rc, out, _ = _run(capsys, "plan", corridor_map, "--start", "1,3", "--goal", "1,1",
                      "--json", *extra)
    assert rc == 0
    res = json.loads(out)
    assert res["status"] == "reached" and res["goal"] == [1, 1] and res["start"] == [1, 3]
    path = np.array(res["path"])
    np.testing.assert_allclose(path[0], [1, 3])
    np.testing.assert_allclose(path[-1], [1, 1])
    # along the 1-cell corridor: right 9 cells, up 2 through (10, 2), left 9 cells
    assert res["length"] == pytest.approx(20.0, abs=1.5)
    assert res["solve_time_s"] >= 0 and res["plan_time_s"] >= 0
    dirichlet = not extra or extra[0] in ("--follow", "--start-source")
    assert res["representation"] == ("log_u" if dirichlet else "phi")
    assert (path[:, 1] >= 0.5).all() and (path[:, 1] <= 3.5).all()


def test_plan_text_output_and_several_goals(capsys, corridor_map):
    rc, out, _ = _run(capsys, "plan", corridor_map, "--start", "8,3", "--goal", "1,1",
                      "--goal", "2,3")
    assert rc == 0 and out.startswith("reached at goal 2,3")


def test_plan_no_path_exits_1(capsys, tmp_path):
    p = tmp_path / "split.map"
    p.write_text("type octile\nheight 3\nwidth 7\nmap\n...@...\n...@...\n...@...\n")
    rc, out, _ = _run(capsys, "plan", p, "--start", "5,1", "--goal", "1,1", "--json")
    res = json.loads(out)
    assert rc == 1 and res["status"] == "no_path" and res["goal"] is None
    assert res["path"] == [[5.0, 1.0]]


@pytest.mark.parametrize("argv, match", [
    (["--start", "0,0", "--goal", "1,1"], "--start 0,0 lies inside an obstacle"),
    (["--start", "1,1", "--goal", "0,2"], "--goal 0,2 lies inside an obstacle"),
    (["--start", "30,1", "--goal", "1,1"], "--start 30,1 lies outside the map"),
    (["--start", "1,1", "--goal", "1,1", "--k", "1.5"], "k must be a number in"),
])
def test_plan_refuses_bad_cells_with_their_coordinates(capsys, corridor_map, argv, match):
    rc, _, err = _run(capsys, "plan", corridor_map, *argv)
    assert rc == 2 and match in err and err.count("\n") == 1


def test_plan_without_goals_is_refused(capsys, corridor_map):
    rc, _, err = _run(capsys, "plan", corridor_map, "--start", "1,1")
    assert rc == 2 and "goal" in err


def test_plan_writes_a_png(capsys, corridor_map, tmp_path):
    png = tmp_path / "path.png"
    rc, _, _ = _run(capsys, "plan", corridor_map, "--start", "1,3", "--goal", "1,1",
                    "--plot", png)
    assert rc == 0 and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.maps
def test_plan_on_a_shared_maze_and_a_ros_map(capsys, maps_dir):
    rc, out, _ = _run(capsys, "plan", maps_dir / "movingai" / "maze-32-32-2.map",
                      "--start", "31,31", "--goal", "1,4", "--json")
    res = json.loads(out)
    assert rc == 0 and res["status"] == "reached" and res["length"] > 100
    rc, out, _ = _run(capsys, "plan", maps_dir / "ros" / "lse_arena" / "lse_arena.yaml",
                      "--start", "10,10", "--goal", "70,50", "--json")
    res = json.loads(out)
    assert rc in (0, 1)
    if rc == 0:
        assert res["length_m"] == pytest.approx(0.05 * res["length"])
