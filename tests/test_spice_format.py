"""The compiled float formatter of the netlist writer writes exactly ``repr``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.spice._format import FAST_RANGE, format_floats


def _reference(values) -> list[bytes]:
    return [repr(float(v)).encode("ascii") for v in np.ravel(values).tolist()]


EDGE_CASES = [
    1.0, 0.1, 0.5, 2.0, 10.0, 100.0, 1e-4, 1e-5, 9.9999e-5, 1 / 3, 2 / 3,
    0.30000000000000004, 1.0000000000000002, 0.9999999999999999, 4.35, 123456.0,
    1234567890123456.7, 999999999999999.9, 9.999999999999999e14, 1e14, 1e15,
    2.0**-30, 2.0**40, 2.0**49, 2.0**-900, 1e-280, 1.0000000000000001e-280,
    27495293012307.3125, 2019070906686.90625,  # exact ties at 17 digits: half to even
    1e16, 1e17, 2.5e20, 1e300, 1.7976931348623157e308, 5e-324, 2.2250738585072014e-308,
    0.0, -0.0, -1.5, np.inf, -np.inf, np.nan,
]


def test_edge_cases_match_repr():
    assert format_floats(EDGE_CASES).tolist() == _reference(EDGE_CASES)


def test_random_bit_patterns_match_repr():
    rng = np.random.default_rng(7)
    v = rng.integers(0, 2**63, size=200_000, dtype=np.uint64).view(np.float64)
    v = v[np.isfinite(v)]
    fast = v[(v >= FAST_RANGE[0]) & (v < FAST_RANGE[1])]
    assert fast.size > 50_000  # most of the sample exercises the compiled path
    assert format_floats(v).tolist() == _reference(v)


def test_tolerance_resistors_match_repr_and_round_trip():
    rng = np.random.default_rng(3)
    r = 1.0 / rng.uniform(0.95, 1.05, size=50_000)
    out = format_floats(r)
    assert out.tolist() == _reference(r)
    np.testing.assert_array_equal(out.astype(np.float64), r)


@settings(max_examples=2000, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_matches_repr(x):
    assert format_floats([x]).tolist() == _reference([x])


@settings(max_examples=500, deadline=None)
@given(st.floats(min_value=1e-12, max_value=1e12), st.integers(min_value=-6, max_value=6))
def test_decimal_like_values(x, digits):
    # values typed by people (a few decimals) take the short forms
    v = round(x, digits) if digits >= 0 else round(x, digits) or x
    assert format_floats([v]).tolist() == _reference([v])


def test_shape_and_dtype():
    out = format_floats(np.full((3, 4), 0.25))
    assert out.shape == (12,)
    assert out.dtype == np.dtype("S24")
    assert format_floats([]).shape == (0,)


def test_netlist_with_distinct_resistors_is_exact(tmp_path):
    grid = rg.gallery.room(12)
    rng = np.random.default_rng(11)
    cond = tuple(rng.uniform(0.9, 1.1, size=grid.pair_shape(a)) for a in range(2))
    net = rg.build_network(grid, conductances=cond)
    path = tmp_path / "tol.cir"
    rg.spice.write_netlist(net, path)
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.startswith("R0_")]
    assert len(lines) > 100
    for name, _a, _b, value in lines:
        i, j = (int(t) for t in name[3:].split("_"))
        g = net.g[0][i, j]
        assert value == repr(float(1.0 / g))
        assert 1.0 / float(value) == pytest.approx(g, rel=1e-15)
