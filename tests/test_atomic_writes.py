"""Nothing is lost when a write fails: every file is written whole or not at all.

The library writes through :func:`resistgrid._atomic.atomic_write` (a
temporary ``.NAME.*.tmp`` file in the target's folder, fsync, rename).  These
tests show it three ways:

* in-process: an exception (or Ctrl-C) inside the block leaves the old file
  byte for byte and removes the temporary file, and so do hundreds of SIGINTs
  landing anywhere in a loop of writes (also while the temporary is created);
* statically and at run time: no module of the package opens a file for
  writing except through ``atomic_write`` (an AST scan of the source, and an
  audit hook watching every file a subprocess opens for writing while the
  CLI and the writers run);
* by killing: a subprocess writing a large file (a chunked write through
  ``atomic_write``, ``save_npy`` in a loop, ``resistgrid solve`` of a
  1000 x 1000 grid, the SPICE writer on a 600 x 600 grid) is SIGKILLed while
  its temporary file exists.  Afterwards the target holds exactly its old
  bytes (or a complete new version, never a part of one), and the only other
  entries in the folder are hidden ``.NAME.*.tmp`` leftovers, which a kill
  cannot clean up and which never carry the target's name.
"""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from resistgrid._atomic import atomic_write, save_npy

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "resistgrid"


def _env() -> dict:
    env = dict(os.environ)
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PYTHONWARNINGS", None)
    return env


def _tmp_pattern(name: str) -> re.Pattern:
    return re.compile(rf"^\.{re.escape(name)}\..+\.tmp$")


def _leftovers(folder: Path, keep: set[str], target: str) -> list[str]:
    """Entries of ``folder`` that are neither expected files nor hidden temporaries."""
    pat = _tmp_pattern(target)
    return sorted(p.name for p in folder.iterdir() if p.name not in keep and not pat.match(p.name))


# -- in-process behaviour --------------------------------------------------------------
def test_success_replaces_the_file_whole(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as fh:
        fh.write("new ")
        assert target.read_text() == "old"  # nothing visible until the block ends
        fh.write("content")
    assert target.read_text() == "new content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    assert oct(target.stat().st_mode & 0o777) == oct(0o644)


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_failure_inside_the_block_keeps_the_old_file(tmp_path, exc):
    target = tmp_path / "phi.npy"
    save_npy(target, np.arange(5.0))
    old = target.read_bytes()
    with pytest.raises(type(exc)), atomic_write(target, "wb") as fh:
        fh.write(b"\x93NUMPY partial")
        raise exc
    assert target.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["phi.npy"]


def test_temporary_file_lives_beside_the_target(tmp_path, monkeypatch):
    seen = []
    real_replace = os.replace

    def spy(src, dst):
        seen.append((Path(src), Path(dst)))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    sub = tmp_path / "sub"
    sub.mkdir()
    save_npy(sub / "a.npy", np.ones(3))
    monkeypatch.chdir(sub)
    save_npy("b.npy", np.ones(3))  # a bare name: the current folder
    (src1, dst1), (src2, _) = seen
    assert src1.parent == dst1.parent == sub
    assert _tmp_pattern("a.npy").match(src1.name)
    assert src2.resolve().parent == sub and _tmp_pattern("b.npy").match(src2.name)
    np.testing.assert_array_equal(np.load(sub / "b.npy"), np.ones(3))


#: A process writing through atomic_write in a loop, each SIGINT raising (once) where it
#: lands; it prints how many writes the signals interrupted.
_PESTERED = textwrap.dedent("""
    import signal, sys, time
    from resistgrid._atomic import atomic_write

    class Interrupted(BaseException):
        pass

    armed = [False]

    def handler(signum, frame):
        if armed[0]:
            armed[0] = False  # one raise per write: the clean-up itself runs undisturbed
            raise Interrupted

    signal.signal(signal.SIGINT, handler)
    print("ready", flush=True)
    caught, deadline = 0, time.monotonic() + 4.0
    while caught < 300 and time.monotonic() < deadline:
        try:
            armed[0] = True
            try:
                with atomic_write(sys.argv[1], "wb") as fh:
                    fh.write(b"whole")
            finally:
                armed[0] = False
        except Interrupted:
            caught += 1
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the signals still on their way
    print(caught, flush=True)
""")


def test_ctrl_c_at_any_moment_leaves_no_temporary_file(tmp_path):
    """SIGINT every few hundred microseconds, hundreds of times, landing anywhere in
    atomic_write (also while the temporary file is being created): no temporary file
    is ever left behind, and the target is whole."""
    target = tmp_path / "x.bin"
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-c", _PESTERED, str(target)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    rng = np.random.default_rng(0)
    while proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        time.sleep(float(rng.uniform(0, 5e-4)))
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert int(out) > 20, err
    assert [p.name for p in tmp_path.iterdir()] in ([], ["x.bin"])
    assert not target.exists() or target.read_bytes() == b"whole"


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs POSIX interval timers")
def test_ctrl_c_anywhere_in_save_npy_stays_an_interrupt(tmp_path):
    """A timer signal that raises KeyboardInterrupt, swept from 1 to 600 us into
    ``save_npy`` (which covers its whole run here): every write either finishes or
    stops with KeyboardInterrupt, never another error, and leaves no temporary
    file.  numpy's ``ndarray.tofile`` turned a signal arriving as it started into a
    TypeError (about 1 in 150 writes before save_npy stopped handing it the file)."""
    arr = np.random.default_rng(3).random(200_000)
    target = tmp_path / "a.npy"

    def handler(signum, frame):
        signal.setitimer(signal.ITIMER_REAL, 0)
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, handler)
    outcomes = {"finished": 0, "interrupted": 0}
    try:
        with warnings.catch_warnings():
            # a signal landing between open()'s return and the assignment drops the
            # new file object; the collector closes it (with a ResourceWarning) and
            # atomic_write removes the file -- what is asserted below
            warnings.simplefilter("ignore", ResourceWarning)
            for i in range(1800):
                try:
                    signal.setitimer(signal.ITIMER_REAL, 1e-6 * (i % 600 + 1))
                    save_npy(target, arr)
                    outcomes["finished"] += 1
                except KeyboardInterrupt:
                    outcomes["interrupted"] += 1
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        signal.signal(signal.SIGALRM, old)
    assert outcomes["interrupted"] > 100, outcomes  # the sweep did land inside the writes
    assert [p.name for p in tmp_path.iterdir()] in ([], ["a.npy"])
    if target.exists():
        np.testing.assert_array_equal(np.load(target), arr)


def test_a_write_into_a_missing_folder_fails_cleanly(tmp_path):
    with pytest.raises(OSError):
        save_npy(tmp_path / "nope" / "a.npy", np.ones(2))
    assert list(tmp_path.iterdir()) == []


# -- no module writes a file any other way ---------------------------------------------
#: calls that write a file named by (or a handle given as) one of their arguments
_WRITERS = {"save": 0, "savez": 0, "savez_compressed": 0, "savetxt": 0, "tofile": 0,
            "savefig": 0, "imsave": 0, "dump": 1}


def _direct_writes(path: Path) -> list[str]:
    """Calls in one module that would write a file without ``atomic_write``.

    Flagged: ``open``/``io.open`` with a writing (or non-literal) mode,
    ``Path.open`` with a writing mode, ``os.open``, ``Path.write_text`` /
    ``write_bytes``, and ``np.save*``, ``tofile``, ``savefig``, ``imsave``,
    ``json``/``pickle``/``yaml.dump`` whose file argument is not a handle bound
    by ``with atomic_write(...) as name`` (or ``sys.stdout`` / ``sys.stderr``).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    atomic_names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.With, ast.AsyncWith)):
            for item in node.items:
                call = item.context_expr
                if (isinstance(call, ast.Call) and isinstance(item.optional_vars, ast.Name)
                        and ast.unparse(call.func).split(".")[-1] == "atomic_write"):
                    atomic_names.add(item.optional_vars.id)

    def is_handle(arg) -> bool:
        return (isinstance(arg, ast.Name) and arg.id in atomic_names) or (
            ast.unparse(arg) in ("sys.stdout", "sys.stderr"))

    def writing_mode(m) -> bool:
        return not isinstance(m, ast.Constant) or bool(set(str(m.value)) & set("wax+"))

    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        owner = ast.unparse(func.value) if isinstance(func, ast.Attribute) else None
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
        mode_kw = [k.value for k in node.keywords if k.arg == "mode"]
        bad = False
        if name == "open" and owner == "os":
            bad = True
        elif name == "open" and owner in (None, "io", "builtins"):
            bad = any(writing_mode(m) for m in node.args[1:2] + mode_kw)
        elif name == "open":  # Path(...).open(mode); Image.open(path) reads
            bad = any(isinstance(m, ast.Constant) and writing_mode(m)
                      for m in node.args[:1] + mode_kw)
        elif name in ("write_text", "write_bytes"):
            bad = True
        elif name in _WRITERS:
            if name.startswith("save") and name != "savefig" and owner not in ("np", "numpy"):
                continue  # Field.save(path) and the like are checked where they are defined
            k = _WRITERS[name]
            bad = len(node.args) > k and not is_handle(node.args[k])
        if bad:
            found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)[:90]}")
    return found


def _package_modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if p.name != "_atomic.py")


def test_no_module_writes_a_file_except_atomically():
    """An AST scan: every open-for-writing, np.save, savefig, json.dump ... in the
    package writes into a handle from ``atomic_write`` (or stdout/stderr)."""
    offenders = [w for p in _package_modules() for w in _direct_writes(p)]
    assert offenders == [], "non-atomic writes:\n" + "\n".join(offenders)


def test_the_scan_catches_direct_writes(tmp_path):
    """The scan itself is not vacuous: it flags the usual ways of writing a file."""
    src = tmp_path / "bad.py"
    src.write_text(textwrap.dedent("""
        import json, os, sys
        import numpy as np
        from pathlib import Path
        from resistgrid._atomic import atomic_write
        def f(path, arr, fig, mode):
            open(path, "w").write("x")
            np.save(path, arr)
            fig.savefig(path)
            Path(path).write_text("x")
            json.dump({}, open(path, mode="a"))
            Path(path).open("ab")
            os.open(path, os.O_WRONLY)
            open(path, mode)
            with atomic_write(path) as fh:
                np.save(fh, arr)
                fig.savefig(fh)
                json.dump({}, fh)
            with open(path) as fh, open(path, "rb") as fb:
                fh.read(), fb.read()
            json.dump({}, sys.stdout)
    """))
    found = _direct_writes(src)
    lines = sorted(int(w.split(":")[1]) for w in found)
    assert lines == [7, 8, 9, 10, 11, 11, 12, 13, 14], found  # nothing from line 15 on


_AUDIT = r"""
import json, os, sys, warnings
folder = os.path.realpath(sys.argv[1])
opened = []
def hook(event, args):
    if event != "open" or not args or not isinstance(args[0], (str, bytes, os.PathLike)):
        return
    path, mode, flags = (tuple(args) + (None, None))[:3]
    writes = (mode is not None and any(c in str(mode) for c in "wax+")) or (
        isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT))
    p = os.path.realpath(os.fsdecode(path))
    if writes and p.startswith(folder + os.sep):
        opened.append(os.path.relpath(p, folder))
sys.addaudithook(hook)
import numpy as np
import resistgrid as rg
from resistgrid.cli import main
os.chdir(folder)
g = rg.gallery.u_trap(24)
np.save("u.npy", g.labels); opened.clear()      # the input itself is not checked
outputs = []
assert main(["solve", "u.npy", "--method", "direct", "--out", "phi.npy", "--plot", "phi.png"]) == 0
outputs += ["phi.npy", "phi.png"]
f = rg.solve(g, method="direct")
f.save("field.npy"); outputs.append("field.npy")
from resistgrid.plotting import save_figure
save_figure(f.plot(), "field.png"); outputs.append("field.png")
if hasattr(rg.spice, "write_netlist"):
    rg.spice.write_netlist(g, "grid.cir"); outputs.append("grid.cir")
from resistgrid.cli import build_parser
commands = build_parser()._subparsers._group_actions[0].choices
runs = {
    "netlist": (["netlist", "u.npy", "--goal", "12,21", "--out", "cli.cir"], ["cli.cir"]),
    "plan": (["plan", "u.npy", "--start", "2,2", "--goal", "12,21", "--plot", "plan.png"],
             ["plan.png"]),
    "study": (["study", "sweep", "u.npy", "--trials", "1", "--starts", "3", "--results",
               "study.csv", "--param", "tolerance=0,0.05", "--plot", "tolerance", "--png",
               "study.png"], ["study.csv", "study.png"]),
}
for name, (argv, outs) in runs.items():
    if name in commands:
        assert main(argv) in (0, 1), argv  # plan exits 1 when no path is found
        outputs += outs
json.dump({"opened": opened, "outputs": outputs}, sys.stdout)
"""


@pytest.mark.slow
def test_every_file_written_at_run_time_goes_through_a_temporary(tmp_path):
    """An audit hook sees every file opened for writing while the CLI and the
    writers run: each is a hidden temporary beside an output, renamed onto it."""
    res = subprocess.run([sys.executable, "-c", _AUDIT, str(tmp_path)], capture_output=True,
                         text=True, env=_env(), timeout=300)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout.strip().splitlines()[-1])
    assert report["opened"], "the hook saw no writes at all"
    for rel in report["opened"]:
        name = Path(rel).name
        assert any(_tmp_pattern(out).match(name) for out in report["outputs"]), (
            f"{rel} was opened for writing directly")
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"u.npy", *report["outputs"]}


# -- SIGKILL while writing ----------------------------------------------------------------
def _spawn(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=cwd, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)


def _kill_while_temporary_exists(proc: subprocess.Popen, folder: Path, target: str, *,
                                 min_size: int = 0, timeout: float = 120.0) -> int | None:
    """Busy-wait for the target's temporary file (at least ``min_size`` bytes), then
    SIGKILL the writer.  Returns the temporary's size at the kill, None if the
    process ended first."""
    pat = _tmp_pattern(target)
    t_end = time.monotonic() + timeout
    try:
        while time.monotonic() < t_end:
            if proc.poll() is not None:
                return None
            with os.scandir(folder) as it:
                for e in it:
                    if pat.match(e.name):
                        try:
                            size = e.stat().st_size
                        except FileNotFoundError:
                            continue
                        if size >= min_size:
                            os.kill(proc.pid, signal.SIGKILL)
                            return size
        pytest.fail(f"no temporary file for {target} appeared within {timeout} s")
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()


def _kill_mid_write(make_proc, folder: Path, target: str, *, min_size=0, tries=4) -> int:
    for _ in range(tries):
        proc = make_proc()
        size = _kill_while_temporary_exists(proc, folder, target, min_size=min_size)
        if size is not None:
            assert proc.returncode == -signal.SIGKILL
            return size
    pytest.fail(f"the writer of {target} finished {tries} times before it could be killed")


_CHUNKED = r"""
import sys, time
from resistgrid._atomic import atomic_write
with atomic_write(sys.argv[1], "wb") as fh:
    for i in range(10_000):
        fh.write(bytes([i % 251]) * 65536)
        fh.flush()
        time.sleep(0.002)
"""


def test_sigkill_during_a_chunked_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "data.bin"
    old = b"the old, complete content\n" * 1000
    target.write_bytes(old)
    size = _kill_mid_write(lambda: _spawn([sys.executable, "-c", _CHUNKED, target.name],
                                          tmp_path),
                           tmp_path, target.name, min_size=4 * 65536)
    assert size >= 4 * 65536  # killed with part of the new content on disk
    assert target.read_bytes() == old
    assert _leftovers(tmp_path, {"data.bin"}, "data.bin") == []


_NPY_LOOP = r"""
import sys
import numpy as np
from resistgrid._atomic import save_npy
for k in range(1, 10_000):
    save_npy(sys.argv[1], np.full((1024, 1024, 4), float(k)))
"""


def test_sigkill_during_save_npy_in_a_loop(tmp_path):
    """The target is always one whole array: the old one or one of the new ones."""
    target = tmp_path / "phi.npy"
    save_npy(target, np.zeros((1024, 1024, 4)))
    for _ in range(3):
        _kill_mid_write(lambda: _spawn([sys.executable, "-c", _NPY_LOOP, target.name], tmp_path),
                        tmp_path, target.name, min_size=1)
        arr = np.load(target)  # a complete, readable array
        assert arr.shape == (1024, 1024, 4) and np.all(arr == arr.flat[0])
        assert _leftovers(tmp_path, {"phi.npy"}, "phi.npy") == []


@pytest.mark.slow
def test_sigkill_during_cli_solve_keeps_the_old_potential(tmp_path):
    labels = np.zeros((1000, 1000), np.int8)
    labels[10, 10] = 2
    np.save(tmp_path / "big.npy", labels)
    target = tmp_path / "phi.npy"
    save_npy(target, np.arange(7.0))
    old = target.read_bytes()
    cmd = [sys.executable, "-m", "resistgrid", "solve", "big.npy", "--method", "jacobi",
           "--maxiter", "1", "--out", "phi.npy"]
    _kill_mid_write(lambda: _spawn(cmd, tmp_path), tmp_path, "phi.npy")
    assert target.read_bytes() == old
    assert _leftovers(tmp_path, {"big.npy", "phi.npy"}, "phi.npy") == []


_NETLIST = r"""
import sys
import numpy as np
import resistgrid as rg
labels = np.zeros((600, 600), np.int8)
labels[5, 5] = rg.GOAL
rg.spice.write_netlist(rg.Grid(labels), sys.argv[1])
"""


@pytest.mark.slow
def test_sigkill_during_the_netlist_writer_keeps_the_old_netlist(tmp_path):

    target = tmp_path / "grid.cir"
    old = b"* old netlist\nR1 a 0 1\nV1 a 0 1\n.op\n.end\n"
    target.write_bytes(old)
    size = _kill_mid_write(lambda: _spawn([sys.executable, "-c", _NETLIST, target.name],
                                          tmp_path),
                           tmp_path, target.name, min_size=1 << 20)
    assert size >= 1 << 20
    assert target.read_bytes() == old
    assert _leftovers(tmp_path, {"grid.cir"}, "grid.cir") == []
