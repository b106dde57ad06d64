"""Fuzzing the MovingAI scenario reader (``rg.load_scenarios``).

Seeds are the real ``.scen`` files in ``../shared/maps/movingai`` (read at
test time) and two small ones; see ``tests/_fuzz.py`` for the contract.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _fuzz as fz

import resistgrid as rg

pytestmark = pytest.mark.maps

TARGET = fz.SCEN


@pytest.fixture(scope="module")
def seeds(maps_dir):
    # the CI run mutates the real files of moderate size; benchmarks/fuzz_long.py takes all
    return [s for s in fz.scen_seeds(maps_dir) if len(s) < 60_000]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_scen")


@pytest.mark.slow
@settings(max_examples=fz.CI_CASES)
@given(data=st.data())
def test_mutated_scenarios(seeds, workdir, data):
    fz.draw_and_run(data, TARGET, seeds, workdir)


TEMPLATES = [
    b"version {}\n0\tm.map\t3\t2\t0\t1\t2\t0\t2.4\n",
    b"version 1\n{}\tm.map\t{}\t{}\t{}\t{}\t{}\t{}\t{}\n",
    b"version 1\n0\t{}\t3\t2\t0\t1\t2\t0\t2.4\n0 m.map 3 2 0 1 2 0 {}\n",
    b"version 1\n0\tm.map\t3\t2\t0\t1\t2\t0\t2.4\t{}\n",
]


@settings(max_examples=150)
@given(blob=fz.garbage(TEMPLATES))
def test_generated_garbage(workdir, blob):
    fz.record(fz.run_case(TARGET, blob, workdir), TARGET.name).check()


@settings(max_examples=100)
@given(rows=st.lists(st.tuples(st.integers(0, 99), st.integers(1, 600), st.integers(1, 600),
                               st.floats(0, 1), st.floats(0, 1), st.floats(0, 1),
                               st.floats(0, 1), st.floats(0, 1e4)), max_size=20),
       crlf=st.booleans())
def test_valid_scenarios_read_back_exactly(workdir, rows, crlf):
    lines, want = ["version 1"], []
    for k, (b, w, h, sx, sy, gx, gy, opt) in enumerate(rows):
        s = (int(sx * (w - 1)), int(sy * (h - 1)))
        g = (int(gx * (w - 1)), int(gy * (h - 1)))
        length = float(f"{opt:.5f}")
        lines.append(f"{b}\tmaps/x{k}.map\t{w}\t{h}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t{length:.5f}")
        want.append((b, f"maps/x{k}.map", w, h, s, g, length, k + 2))
    text = ("\r\n" if crlf else "\n").join(lines) + "\n"
    o = fz.run_case(TARGET, text.encode(), workdir)
    o.check()
    got = rg.load_scenarios(workdir / "case.scen")
    assert [(s.bucket, s.map_name, s.map_width, s.map_height, s.start_xy, s.goal_xy,
             s.optimal_length, s.line) for s in got] == want
    assert all(s.start == (s.start_xy[1], s.start_xy[0]) for s in got)


@settings(max_examples=60)
@given(n=st.integers(1, 30), data=st.data())
def test_a_bad_row_is_named_by_its_line(workdir, n, data):
    lines = ["version 1"] + [f"0\tm.map\t8\t8\t{k % 8}\t1\t2\t3\t4.5" for k in range(n)]
    r = data.draw(st.integers(1, n), label="row")
    field = data.draw(st.integers(0, 8), label="field")
    bad = data.draw(st.sampled_from(["x", "-1", "nan", "", "99", "1e999"]), label="value")
    parts = lines[r].split("\t")
    if field in (2, 3) and bad == "99":
        bad = "0"  # a width or height of 99 is legal
    if field == 1:
        parts.insert(1, "extra")  # ten fields
    else:
        parts[field] = bad
    lines[r] = "\t".join(parts)
    if field in (0, 8) and bad == "99":
        return  # a bucket or a length of 99 is legal
    o = fz.run_case(TARGET, ("\n".join(lines) + "\n").encode(), workdir, expect_line=r + 1)
    o.check()


def test_scenarios_checked_against_their_map(maps_dir):
    grid = rg.load_map(maps_dir / "movingai" / "arena.map")
    scen = rg.load_scenarios(maps_dir / "movingai" / "arena.map.scen", grid=grid)
    assert len(scen) > 100
    assert all(grid.labels[s.start] == rg.FREE and grid.labels[s.goal] == rg.FREE
               for s in scen)
    other = rg.Grid(np.zeros((10, 10), np.int8))
    with pytest.raises(rg.MapFormatError, match=r"arena\.map\.scen: line 2: .*shape"):
        rg.load_scenarios(maps_dir / "movingai" / "arena.map.scen", grid=other)

