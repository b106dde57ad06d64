"""Fuzzing the MovingAI ``.map`` reader (``rg.load_map``) and ``resistgrid solve`` on it.

Seeds are the real maps in ``../shared/maps/movingai`` (read at test time) and
a few small generated ones; see ``tests/_fuzz.py`` for the mutations and the
contract every case must meet.
"""

from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _fuzz as fz

import resistgrid as rg

pytestmark = pytest.mark.maps

TARGET = fz.MOVINGAI


@pytest.fixture(scope="module")
def seeds(maps_dir):
    return fz.movingai_seeds(maps_dir)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_movingai")


@pytest.mark.slow
@settings(max_examples=fz.CI_CASES)
@given(data=st.data())
def test_mutated_maps(seeds, workdir, data):
    fz.draw_and_run(data, TARGET, seeds, workdir)


TEMPLATES = [
    b"type octile\nheight {}\nwidth {}\nmap\n....\n....\n",
    b"type {}\nheight 2\nwidth 2\nmap\n{}\n..\n",
    b"{} octile\n{} 2\nwidth 2\n{}\n..\n..\n",
    b"type octile\nheight 2\nwidth {}\nmap\n.{}\n..\n",
    b"type octile\nwidth 3\nheight {}\nmap\n...\n{}\n",
]


@settings(max_examples=150)
@given(blob=fz.garbage(TEMPLATES), cli=st.booleans())
def test_generated_garbage(workdir, blob, cli):
    fz.record(fz.run_case(TARGET, blob, workdir, cli=cli), TARGET.name).check()


@settings(max_examples=100)
@given(shape=st.tuples(st.integers(1, 40), st.integers(1, 40)), seed=st.integers(0, 2**32 - 1),
       eol=st.sampled_from([b"\n", b"\r\n"]), trailing=st.integers(0, 3))
def test_valid_maps_read_back_exactly(workdir, shape, seed, eol, trailing):
    """A map written from a known label array reads back as exactly that array."""
    rng = np.random.default_rng(seed)
    labels = (rng.random(shape) < rng.random()).astype(np.int8)
    text = fz.movingai_text(labels, rng).replace(b"\n", eol) + eol * trailing
    o = fz.run_case(TARGET, text, workdir)
    o.check()
    assert o.accepted
    np.testing.assert_array_equal(rg.load_map(workdir / "case.map").labels, labels)


@settings(max_examples=60)
@given(shape=st.tuples(st.integers(1, 12), st.integers(2, 12)), data=st.data())
def test_a_bad_row_is_named_by_its_line(workdir, shape, data):
    rng = np.random.default_rng(0)
    labels = (rng.random(shape) < 0.3).astype(np.int8)
    lines = fz.movingai_text(labels, rng).split(b"\n")
    r = data.draw(st.integers(0, shape[0] - 1), label="row")
    how = data.draw(st.sampled_from(["char", "short", "long"]), label="how")
    row = lines[4 + r]
    c = data.draw(st.integers(0, len(row) - 1), label="col")
    lines[4 + r] = {"char": row[:c] + b"x" + row[c + 1 :], "short": row[:-1],
                    "long": row + b"."}[how]
    o = fz.run_case(TARGET, b"\n".join(lines), workdir, expect_line=5 + r)
    o.check()


@pytest.mark.parametrize("height, width", [(10**9, 10**9), (2**40, 1), (1, 2**40),
                                           (10**30, 10**30)])
def test_huge_declared_size_is_refused_before_allocation(tmp_path, height, width):
    p = tmp_path / "huge.map"
    p.write_bytes(b"type octile\nheight %d\nwidth %d\nmap\n....\n" % (height, width))
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(rg.GridError) as exc:
            rg.load_map(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - t0 < fz.HANG_SECONDS
    assert isinstance(exc.value, (rg.ProblemTooLargeError, rg.MapFormatError))
    assert str(p) in str(exc.value) and "line" in str(exc.value)
    assert peak < 16 << 20  # nothing of the declared size was allocated


@pytest.mark.parametrize("path", fz.corpus("movingai"))
def test_regression_corpus(tmp_path, path):
    fz.run_case(TARGET, path.read_bytes(), tmp_path, cli=True).check()
