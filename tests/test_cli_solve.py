"""``resistgrid solve`` and ``resistgrid demo`` on .npy label arrays."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

import resistgrid as rg
from resistgrid.cli import main


@pytest.mark.parametrize("shape", [(9,), (12, 10), (6, 5, 4)])
@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_solve_writes_the_potential(tmp_path, shape, bc):
    g = rg.gallery.boxes(shape, seed=3, box=2)
    g = g.with_sources([tuple(np.argwhere(g.labels == rg.FREE)[-1])])
    src = tmp_path / "labels.npy"
    np.save(src, g.labels.astype(np.int64))
    out = tmp_path / "phi.npy"
    assert main(["solve", str(src), "--bc", bc, "--method", "direct", "--out", str(out)]) == 0
    phi = np.load(out)
    assert phi.dtype == np.float64 and phi.shape == shape
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)  # isolated 1-D segments
        ref = rg.solve(g, bc=bc, method="direct").phi
    np.testing.assert_array_equal(phi, ref)
    # no temporary files are left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["labels.npy", "phi.npy"]


def test_solve_iterative_and_plot(tmp_path, capsys):
    g = rg.gallery.u_trap(20)
    src = tmp_path / "u.npy"
    np.save(src, g.labels)
    out, png = tmp_path / "phi.npy", tmp_path / "phi.png"
    assert main(["solve", str(src), "--method", "sor", "--tol", "1e-12", "--out", str(out),
                 "--plot", str(png)]) == 0
    np.testing.assert_allclose(np.load(out), rg.solve(g, method="direct").phi, atol=1e-9)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "sor" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--method", "nope"], "invalid choice"),
    (["--bc", "robin"], "invalid choice"),
])
def test_bad_choices_exit_2(tmp_path, args, message, capsys):
    src = tmp_path / "a.npy"
    np.save(src, rg.gallery.room(4).labels)
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(src), "--out", str(tmp_path / "o.npy"), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("payload, message", [
    (np.zeros((3, 3), dtype=int), "at least one GOAL"),
    (np.full((3, 3), 9), "values in"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, payload, message, capsys):
    src = tmp_path / "bad.npy"
    np.save(src, payload)
    out = tmp_path / "phi.npy"
    assert main(["solve", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert not out.exists()


def test_warnings_are_one_line(tmp_path, capsys):
    src = tmp_path / "room.npy"
    np.save(src, rg.gallery.room(5).labels)
    out = tmp_path / "phi.npy"
    assert main(["solve", str(src), "--bc", "neumann", "--wall", "open", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("resistgrid: warning:") and "flat" in err and err.count("\n") == 1
    assert np.all(np.load(out) == 0.0)


def test_missing_and_garbage_files(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "none.npy"), "--out", str(tmp_path / "o.npy")]) == 2
    assert "none.npy" in capsys.readouterr().err
    junk = tmp_path / "junk.npy"
    junk.write_bytes(b"\x00\x01not an array")
    assert main(["solve", str(junk), "--out", str(tmp_path / "o.npy")]) == 2
    assert "junk.npy" in capsys.readouterr().err


def test_console_script_help():
    res = subprocess.run([sys.executable, "-m", "resistgrid", "solve", "--help"],
                         capture_output=True, text=True, check=True)
    for word in ("--bc", "--method", "--tol", "--out", "--plot", "INPUT"):
        assert word in res.stdout


def test_goal_errors_use_command_line_coordinates(tmp_path, capsys):
    labels = rg.gallery.room(6).labels.copy()
    labels[1, 4] = rg.OBSTACLE  # row 1, column 4 -> X,Y = 4,1
    src = tmp_path / "room.npy"
    np.save(src, labels)
    out = str(tmp_path / "phi.npy")
    assert main(["solve", str(src), "--goal", "4,1", "--out", out]) == 2
    assert "--goal 4,1 lies inside an obstacle" in capsys.readouterr().err
    assert main(["solve", str(src), "--goal", "6,0", "--out", out]) == 2
    assert "--goal 6,0 lies outside the map (6x6 cells, X by Y)" in capsys.readouterr().err
    assert main(["solve", str(src), "--goal", "4,2", "--out", out]) == 0
    assert np.load(out)[2, 4] == 0.0


def test_workers_option(tmp_path, capsys):
    src = tmp_path / "boxes.npy"
    g = rg.gallery.boxes((200, 200), seed=4)
    np.save(src, g.labels)
    out1, out2 = tmp_path / "one.npy", tmp_path / "two.npy"
    assert main(["solve", str(src), "--method", "multigrid", "--workers", "1", "--out",
                 str(out1)]) == 0
    assert main(["solve", str(src), "--method", "multigrid", "--workers", "2", "--out",
                 str(out2)]) == 0
    np.testing.assert_allclose(np.load(out2), np.load(out1), rtol=0, atol=1e-12)
    capsys.readouterr()
    assert main(["solve", str(src), "--workers", "0", "--out", str(tmp_path / "o.npy")]) == 2
    assert "workers must be a positive integer or None; got 0" in capsys.readouterr().err
