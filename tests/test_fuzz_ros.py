"""Fuzzing the ROS map_server reader (``rg.load_map`` on a ``.yaml`` and its image).

Seeds are the real yaml files in ``../shared/maps/ros`` with their images
(linked, never copied, into a scratch folder at test time) and two written
here; every yaml is mutated, its image left intact (the image reader has its
own fuzz test).  Accepted files are compared with an independent reading:
PyYAML for the keys, Pillow for the pixels and map_server's rule.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _fuzz as fz

import resistgrid as rg

pytestmark = pytest.mark.maps

TARGET = fz.ROS


@pytest.fixture(scope="module")
def seeds(maps_dir):
    return fz.ros_seeds(maps_dir)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, seeds):
    d = tmp_path_factory.mktemp("fuzz_ros")
    fz.prepare_ros_folder(d)
    return d


@pytest.mark.slow
@settings(max_examples=fz.CI_CASES)
@given(data=st.data())
def test_mutated_yaml(seeds, workdir, data):
    fz.draw_and_run(data, TARGET, seeds, workdir)


TEMPLATES = [
    b"image: lse_arena.pgm\nresolution: {}\norigin: [{}, {}, {}]\nnegate: {}\n"
    b"occupied_thresh: {}\nfree_thresh: {}\n",
    b"image: {}\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n",
    b"image: lse_arena.pgm\nmode: {}\nresolution: 0.05\norigin: {}\noccupied_thresh: 0.65\n"
    b"free_thresh: 0.2\n",
    b"{}: lse_arena.pgm\nresolution: 0.05\norigin: [0, 0]\noccupied_thresh: 0.65\n"
    b"free_thresh: 0.2\n{}: {}\n",
    b"a: &x [1, 2]\nb: [*x, *x, *x]\nc: [*b, *b, *b]\nimage: {}\n",
    b"image: !!binary {}\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.6\n"
    b"free_thresh: 0.2\n",
]


@settings(max_examples=150)
@given(blob=fz.garbage(TEMPLATES), cli=st.booleans())
def test_generated_garbage(workdir, blob, cli):
    fz.record(fz.run_case(TARGET, blob, workdir, cli=cli), TARGET.name).check()


@settings(max_examples=80)
@given(res=st.floats(1e-4, 10), occ=st.floats(0, 1), free=st.floats(0, 1),
       negate=st.sampled_from([0, 1, "false", "true"]),
       mode=st.sampled_from(["trinary", "scale", "raw", None]),
       origin=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=3),
       image=st.sampled_from(["lse_arena.pgm", "map.pgm", "depot.pgm"]))
def test_valid_yaml_follows_map_servers_rule(workdir, res, occ, free, negate, mode, origin,
                                             image):
    free, occ = min(free, occ), max(free, occ)
    lines = [f"image: {image}", f"resolution: {res!r}", f"origin: {origin!r}",
             f"negate: {negate}", f"occupied_thresh: {occ!r}", f"free_thresh: {free!r}"]
    if mode is not None:
        lines.insert(1, f"mode: {mode}")
    o = fz.run_case(TARGET, ("\n".join(lines) + "\n").encode(), workdir)
    o.check()
    assert o.accepted


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "occupied_thresh",
                                 "free_thresh", "negate", "mode"])
@pytest.mark.parametrize("value", ["nan", "-1", "[1, 2, 3, 4]", "{a: 1}", "''", "~", "1e999",
                                   "[.inf, 0, 0]", "no_such.pgm", "'0.5'"])
def test_a_bad_value_names_its_line(workdir, key, value):
    lines = ["image: lse_arena.pgm", "mode: trinary", "resolution: 0.05",
             "origin: [0.0, 0.0, 0.0]", "negate: 0", "occupied_thresh: 0.65",
             "free_thresh: 0.196"]
    k = next(i for i, ln in enumerate(lines) if ln.startswith(key + ":"))
    lines[k] = f"{key}: {value}"
    data = ("\n".join(lines) + "\n").encode()
    o = fz.run_case(TARGET, data, workdir)
    o.check()
    if not o.accepted and key != "image" and "free_thresh (" not in o.message:
        assert f"line {k + 1}" in o.message, o.message


@pytest.mark.parametrize("path", fz.corpus("ros"))
def test_regression_corpus(workdir, path):
    fz.run_case(TARGET, path.read_bytes(), workdir, cli=True).check()


def test_the_real_maps_read(maps_dir):
    for y in sorted((maps_dir / "ros").glob("*/*.yaml")):
        g = rg.load_map(y)
        assert g.ndim == 2 and g.resolution > 0 and len(g.origin) == 3


@pytest.mark.parametrize("char", ["\x00", "\x08", "\x0e", "\x1a", "\x1f"])
def test_a_control_character_names_its_line(workdir, char):
    """A regression found by fuzzing: PyYAML's reader error carries a character
    position, not a line, and the message used to give no line."""
    data = (f"image: lse_arena.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
            f"occupied_thresh: 0.65{char}\nfree_thresh: 0.196\n").encode()
    o = fz.run_case(TARGET, data, workdir, expect_line=5, cli=True)
    o.check()
    assert f"#x{ord(char):04x}" in o.message


@pytest.mark.parametrize("eol, line", [(b"\r\n", 3), (b"\r", 3)])
def test_a_control_character_line_counts_line_breaks_as_yaml_does(workdir, eol, line):
    """CRLF is one line break and a lone CR another, as in PyYAML's other errors."""
    data = eol.join([b"image: lse_arena.pgm", b"resolution: 0.05", b"origin: [0, 0\x00]"])
    o = fz.run_case(TARGET, data, workdir, expect_line=line)
    o.check()
