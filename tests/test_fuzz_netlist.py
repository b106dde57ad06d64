"""Fuzzing the SPICE netlist reader (``rg.spice.read_netlist`` and the solve after it).

Seeds are the example netlists in ``netlists/``, the reader's own fixtures in
``tests/data/spice/`` and two written here.  Every accepted netlist must solve
to voltages that satisfy Kirchhoff's laws for the elements as parsed; random
circuits written here must solve to an independent dense nodal analysis.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _fuzz as fz

import resistgrid as rg

ROOT = Path(__file__).resolve().parents[1]
TARGET = fz.NETLIST
STRICT = fz.Target(**{**vars(TARGET), "known": ()})


@pytest.fixture(scope="module")
def seeds():
    return fz.netlist_seeds(ROOT)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_netlist")


@pytest.mark.slow
@settings(max_examples=fz.CI_CASES)
@given(data=st.data())
def test_mutated_netlists(seeds, workdir, data):
    fz.draw_and_run(data, TARGET, seeds, workdir)


TEMPLATES = [
    b"t\nR1 {} {} {}\nV1 {} 0 {}\n",
    b"t\n{} a 0 1\nV1 a 0 1\n",
    b"t\nV1 a 0 DC {}\nR1 a 0 {}\nI1 0 a {}\n.end\n",
    b"t\nR1 a 0 1\n+ {}\nV1 a 0 1\n",
    b"t\n.{}\nR1 a 0 1\nV1 a 0 1\n",
    b"t\nV1 a 0 1\nR1 a b 1\nR2 b {} 1\nR3 c d {}\n",
    b"t\nV1 a 0 1\nV2 a {} 2\nR1 a 0 1\n",
    b"t\nV1 a 0 1\nR1 a 0 1\nR1 a 0 {}\n",
]


@settings(max_examples=150)
@given(blob=fz.garbage(TEMPLATES))
def test_generated_garbage(workdir, blob):
    fz.record(fz.run_case(TARGET, blob, workdir), TARGET.name).check()


@settings(max_examples=100)
@given(n=st.integers(2, 25), extra=st.integers(0, 40), seed=st.integers(0, 2**32 - 1))
def test_random_circuits_solve_exactly(workdir, n, extra, seed):
    text, want = fz.random_circuit(np.random.default_rng(seed), n, extra)
    o = fz.run_case(TARGET, text.encode(), workdir)
    o.check()
    assert o.accepted
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.ResistGridWarning)
        got = rg.spice.read_netlist(workdir / "case.cir").solve()
    assert set(got) >= set(want)
    scale = max(1.0, max(abs(v) for v in want.values()))
    for node, v in want.items():
        assert abs(got[node] - v) <= 1e-9 * scale, (node, got[node], v)


BAD_LINES = ["C1 a 0 1u", "Rx a 0 -5", "Rx a 0 0", "Rx a 0 nan", "Rx a 0 abc", "Rx a 0",
             "Vx a", "X1 a b sub", ".include other.cir", ".subckt s a b", "R1 b 0 2",
             "Qx a b c npn", "Rx a 0 1 extra", "Vx a 0 {v}", "Rx a 0 1e-320", "Rx a 0 1e999"]


@settings(max_examples=80)
@given(n=st.integers(1, 12), data=st.data())
def test_a_bad_statement_is_named_by_its_line(workdir, n, data):
    """A circuit of ``n`` good statements with one bad one inserted: the error gives
    the bad statement's line (comments and blank lines in between count)."""
    good = ["V1 in 0 DC 1", "R1 in 0 1k"] + [f"R{k} in n{k} {k}k" for k in range(2, n + 2)]
    body = []
    for ln in good:
        body.append(ln)
        if data.draw(st.booleans(), label="padding"):
            body.append(data.draw(st.sampled_from(["* a comment", "", "   ", "R9z n9 0 1 ; r"])))
    bad = data.draw(st.sampled_from(BAD_LINES), label="bad")
    first = body.index("R1 in 0 1k") + 1 if bad.startswith("R1 ") else 0  # after the first R1
    k = data.draw(st.integers(first, len(body)), label="where")
    lines = ["a title", *body[:k], bad, *body[k:], ".end"]
    o = fz.run_case(STRICT, ("\n".join(lines) + "\n").encode(), workdir, expect_line=k + 2)
    o.check()


# -- bugs found by fuzzing, kept until the reader is fixed ------------------------------
@pytest.mark.xfail(strict=True, reason="spice/_parser.py splits lines with str.splitlines, "
                   "so a form feed (or \\x0b, \\x1c-\\x1e, \\x85, U+2028) inside a line starts "
                   "a new one: line numbers shift and the rest of a comment is parsed")
@pytest.mark.parametrize("sep", ["\x0c", "\x0b", "\x1c", "\x85", "\u2028"])
def test_line_numbers_count_newlines_only(workdir, sep):
    text = f"t\nV1 a 0 1\n* page{sep}break\nR1 a 0 1 ; end{sep}\nRbad a 0 q\n"
    fz.run_case(STRICT, text.encode(), workdir, expect_line=5).check()


@pytest.mark.xfail(strict=True, reason="spice/_parser.py accepts an infinite source value; "
                   "the solve then returns an infinite voltage (and a numpy RuntimeWarning)")
@pytest.mark.parametrize("value", ["1e999", "-1e999", "1e400meg"])
def test_an_infinite_source_value_names_its_line(workdir, value):
    text = f"t\nR1 a 0 1\nV1 a 0 DC {value}\nI1 0 a 1m\n"
    fz.run_case(STRICT, text.encode(), workdir, expect_line=3).check()


def test_a_resistance_too_small_to_invert_names_its_line(workdir):
    """Once accepted, with the solve then blaming 'a cut of current sources'."""
    text = "t\nV1 a 0 1\nR1 a b 1e-320\nR2 b 0 1\n"
    fz.run_case(STRICT, text.encode(), workdir, expect_line=3).check()


@pytest.mark.xfail(strict=True, reason="spice/_parser.py echoes a bad token whole: a 5000-"
                   "character value gives a 5000-character message")
def test_an_overlong_token_gives_a_short_message(workdir):
    text = "t\nV1 a 0 1\nR1 a 0 1" + "." * 5000 + "\n"
    fz.run_case(STRICT, text.encode(), workdir, expect_line=3).check()


@pytest.mark.xfail(strict=True, reason="spice/_parser.py reads any path whole: a device like "
                   "/dev/zero is read until memory runs out instead of being refused")
def test_a_device_is_refused_not_read_forever():
    code = textwrap.dedent("""
        import resource, resistgrid as rg, resistgrid.spice
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        try:
            rg.spice.read_netlist("/dev/zero")
        except rg.NetlistError as e:
            print("NetlistError", e)
        except MemoryError:
            print("MemoryError")
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, env={"OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin",
                                          "PYTHONPATH": str(ROOT)})
    assert res.stdout.startswith("NetlistError /dev/zero"), res.stdout + res.stderr


CORPUS_XFAIL = {
    "infinite_source.cir": "spice/_parser.py: an infinite source value gives infinite voltages",
    "overlong_token.cir": "spice/_parser.py: a 5000-character token is echoed whole",
}


@pytest.mark.parametrize("path", fz.corpus("netlist", CORPUS_XFAIL))
def test_regression_corpus(tmp_path, path):
    fz.run_case(TARGET, path.read_bytes(), tmp_path).check()
