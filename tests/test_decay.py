"""The geometric estimate of the depth of ln u, and the route it picks."""

from __future__ import annotations

import warnings
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import resistgrid as rg
from resistgrid.network import build_network
from resistgrid.precision import (
    MG_SHALLOW_MIN,
    SHALLOW_SHARE,
    decay_depth,
    shallow_route,
    shallow_share,
)
from resistgrid.precision._decay import _clearance, leaking_cells
from resistgrid.precision._field import goal_conductance
from resistgrid.solvers.nested_dissection import goal_depth_nd, goal_order


def _seeds(net):
    return goal_conductance(net).reshape(net.shape) > 0


def _neighbours(net, c):
    """The cells next to ``c`` (wrapping on periodic axes)."""
    for a in range(net.ndim):
        for s in (-1, 1):
            e = list(c)
            e[a] += s
            if not 0 <= e[a] < net.shape[a]:
                if not net.periodic[a]:
                    continue
                e[a] %= net.shape[a]
            yield tuple(e)


def _reference_depth(net, seeds):
    """Breadth-first layers in Python; a cell's depth the cheapest over its
    neighbours of the layer before, pi / (4 c) at either end of a step."""
    sinks = leaking_cells(net)
    clear = ndimage.distance_transform_cdt(~sinks, metric="taxicab").astype(float) + 1
    if not sinks.any():
        clear[:] = np.inf
    half = np.pi / (4 * clear)
    unk = net.unknown
    hops = np.full(net.shape, -1)
    depth = np.full(net.shape, np.inf)
    q = deque()
    for c in map(tuple, np.argwhere(seeds & unk)):
        hops[c], depth[c] = 0, half[c]
        q.append(c)
    order = []
    while q:
        c = q.popleft()
        order.append(c)
        for e in _neighbours(net, c):
            if unk[e] and hops[e] < 0:
                hops[e] = hops[c] + 1
                q.append(e)
    for c in order:
        if hops[c] > 0:
            depth[c] = min(depth[e] + half[e] + half[c] for e in _neighbours(net, c)
                           if hops[e] == hops[c] - 1)
    return depth


def _goal_near_centre(g):
    """``g`` with its goal at the free cell of its largest region nearest its centre."""
    lab, _ = ndimage.label(g.free)
    big = np.bincount(lab[lab > 0]).argmax()
    cells = np.argwhere(lab == big)
    centre = (np.array(g.shape) - 1) / 2
    return g.with_goals([tuple(cells[np.argmin(((cells - centre) ** 2).sum(axis=1))])])


def _agrees_with_the_dissection(f, g):
    nd = rg.solve_robust(g, factorization="nested-dissection")
    fin = np.isfinite(nd.log_u)
    np.testing.assert_array_equal(np.isfinite(f.log_u), fin)
    # relative agreement of ln u at every goal-connected cell, however small u
    np.testing.assert_allclose(f.log_u[fin], nd.log_u[fin], rtol=1e-6, atol=1e-9)


def test_a_one_cell_corridor_decays_pi_over_two_a_cell():
    net = build_network(rg.gallery.corridor(40))
    d = decay_depth(net, _seeds(net))
    row = d[1, 2:41]
    np.testing.assert_allclose(np.diff(row), np.pi / 2, rtol=1e-13)     # a running sum
    assert row[0] == pytest.approx(np.pi / 4)
    assert np.isinf(d[0]).all() and np.isinf(d[2]).all()     # walls


def test_wider_channels_decay_more_slowly():
    rates = []
    for width in (1, 3, 5):
        g = rg.gallery.corridor(60, width=width)
        net = build_network(g)
        d = decay_depth(net, _seeds(net))
        mid = 1 + width // 2
        rates.append(d[mid, 40] - d[mid, 39])
    assert rates[0] > rates[1] > rates[2] > 0
    assert rates[1] == pytest.approx(np.pi / 4)             # centre of a 3-wide channel: c = 2


def test_without_a_leaking_cell_the_estimate_is_zero():
    g = rg.Grid(np.zeros((30, 40), dtype=np.int8)).with_goals([(15, 20)])
    with pytest.warns(rg.FlatFieldWarning):       # u = 1 everywhere
        net = build_network(g, bc="neumann", wall="open")
    assert not leaking_cells(net).any()
    d = decay_depth(net, _seeds(net))
    assert (d[net.unknown] == 0).all()
    assert shallow_share(net, _seeds(net)) == (1.0, 34)


def test_no_seed_reaches_nothing():
    net = build_network(rg.gallery.corridor(10))
    share, far = shallow_share(net, np.zeros(net.shape, bool))
    assert (share, far) == (1.0, -1)
    assert np.isinf(decay_depth(net, np.zeros(net.shape, bool))).all()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1),
       st.sampled_from([(1, 40), (7, 9), (12, 12), (5, 6, 7), (3, 4, 5, 3)]),
       st.floats(0.0, 0.4))
def test_clearance_is_the_city_block_distance(seed, shape, density):
    rng = np.random.default_rng(seed)
    sinks = rng.random(shape) < density
    d = _clearance(sinks.ravel(), np.asarray(shape, np.int64)).reshape(shape)
    if sinks.any():
        ref = ndimage.distance_transform_cdt(~sinks, metric="taxicab") + 1
        np.testing.assert_array_equal(d, ref)
    else:
        assert (d == sinks.size + 1).all()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([(9, 13), (16, 16), (5, 6, 7)]),
       st.floats(0.0, 0.35), st.sampled_from(["dirichlet", "neumann"]),
       st.booleans())
def test_matches_a_slow_reference_and_the_breadth_first_depth(seed, shape, density, bc, wrap):
    rng = np.random.default_rng(seed)
    labels = np.where(rng.random(shape) < density, rg.OBSTACLE, rg.FREE).astype(np.int8)
    labels[tuple(rng.integers(0, n) for n in shape)] = rg.GOAL
    periodic = (wrap,) + (False,) * (len(shape) - 1)
    g = rg.Grid(labels, periodic=periodic)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)      # Neumann pockets
        net = build_network(g, bc=bc)
    seeds = _seeds(net)
    d = decay_depth(net, seeds)
    ref = _reference_depth(net, seeds)
    np.testing.assert_array_equal(np.isinf(d), np.isinf(ref))
    np.testing.assert_allclose(d[np.isfinite(d)], ref[np.isfinite(ref)], rtol=1e-12)
    share, far = shallow_share(net, seeds, decades=3.0)
    assert far == goal_depth_nd(net.unknown, seeds, net.periodic)
    reached = np.isfinite(d)
    if reached.any():
        assert share == pytest.approx((d[reached] < 3 * np.log(10)).mean())
    # the one-pass route decision, which stops once it is certain, says the same
    # (at the share itself, and one cell's share either side of it)
    search = goal_order(net.unknown, seeds, net.periodic)
    assert shallow_share(net, seeds, decades=3.0, search=search) == (share, far)
    step = 0.5 / max(int(reached.sum()), 1)
    for at in (share, share - step, share + step, 0.5, 0.05, 1.0):
        if not 0 < at <= 1:
            continue
        shallow, steps, found = shallow_route(net, seeds, share=at, decades=3.0)
        assert shallow == (share >= at)
        if not shallow:
            assert steps == far
            np.testing.assert_array_equal(found[0], search[0])
            np.testing.assert_array_equal(found[1], search[1])
        else:
            assert (steps, found) == (-1, None)


def test_auto_takes_the_multigrid_levels_on_a_large_shallow_map_and_agrees():
    # one open hall, a few pillars: one multigrid level resolves it almost whole
    g = rg.gallery.boxes((300, 300), fraction=0.03, box=12, seed=1)
    assert int(g.free.sum()) >= MG_SHALLOW_MIN
    net = build_network(g)
    share, _ = shallow_share(net, _seeds(net))
    assert share >= SHALLOW_SHARE
    auto = rg.solve_robust(g)
    assert auto.info["factorization"].startswith("multigrid")
    _agrees_with_the_dissection(auto, g)
    # the level scheme asked for by name stays the direct one
    assert rg.solve_robust(g, scheme="levels").info["factorization"] == "nested-dissection"


def test_auto_keeps_the_nested_dissection_on_a_large_deep_map():
    rng = np.random.default_rng(5)
    labels = np.where(rng.random((300, 300)) < 0.12, rg.OBSTACLE, rg.FREE).astype(np.int8)
    labels[150, 150] = rg.GOAL
    g = rg.Grid(labels)
    net = build_network(g)
    share, _ = shallow_share(net, _seeds(net))
    assert share < SHALLOW_SHARE
    assert rg.solve_robust(g).info["factorization"] == "nested-dissection"


def test_the_shared_depot_map_takes_the_multigrid_levels(maps_dir):
    g = _goal_near_centre(rg.load_map(maps_dir / "ros" / "nav2_depot" / "depot.yaml"))
    auto = rg.solve_robust(g)
    assert auto.info["factorization"].startswith("multigrid")
    _agrees_with_the_dissection(auto, g)         # min log10 u is about -179


def test_the_shared_warehouse_takes_the_multigrid_levels_however_far_its_cells(maps_dir):
    """1006 x 1674 cells, its farthest cell 2,455 steps from the goal: past
    the dissection's depth limit, where SuperLU's factors of so much open
    floor took 7 s; the multigrid levels take about 1.3 s here."""
    g = _goal_near_centre(rg.load_map(maps_dir / "ros" / "nav2_warehouse" / "warehouse.yaml"))
    net = build_network(g)
    share, far = shallow_share(net, _seeds(net))
    assert far > rg.precision.ND_DEPTH_LIMIT and share >= SHALLOW_SHARE
    f = rg.solve_robust(g, network=net)
    assert f.info["factorization"].startswith("multigrid")
    # Kirchhoff's law in the log domain, to the levels' documented ~1e-6 (MG_THRESHOLD)
    assert f.relative_residual < 1e-5
    starts = np.argwhere(np.isfinite(f.log_u) & (f.grid.labels == rg.FREE))
    pick = starts[np.random.default_rng(0).choice(len(starts), 100, replace=False)]
    assert rg.paths.valid_cells(f, pick, robust=True).all()


@pytest.mark.parametrize("fn", ["decay_depth", "shallow_share", "shallow_route",
                                "corridor_order"])
def test_a_malformed_seed_mask_is_a_parameter_error(fn):
    f = getattr(rg.precision, fn)
    net = build_network(rg.gallery.corridor(30))
    for bad in (np.ones((3, 3), bool), np.ones(net.shape), "x"):
        with pytest.raises(rg.ParameterError, match=r"seeds must be a boolean mask .* \(3, 32\)"):
            f(net, bad)


def test_shallow_share_wants_positive_decades():
    net = build_network(rg.gallery.corridor(30))
    seeds = net.unknown & (goal_conductance(net).reshape(net.shape) > 0)
    for bad in (0, -1, float("nan")):
        with pytest.raises(rg.ParameterError, match="decades"):
            shallow_share(net, seeds, decades=bad)


def test_shallow_route_wants_a_share_in_0_1():
    net = build_network(rg.gallery.corridor(30))
    seeds = net.unknown & (goal_conductance(net).reshape(net.shape) > 0)
    for bad in (0, -0.1, 1.5, float("nan"), "x"):
        with pytest.raises(rg.ParameterError, match=r"share must be a number in \(0, 1\]"):
            shallow_route(net, seeds, share=bad)


def test_goal_order_names_a_mismatched_argument():
    from resistgrid.solvers.nested_dissection import goal_order

    unk = np.ones((2, 5), bool)
    with pytest.raises(rg.ParameterError, match=r"seeds must have the shape of unk, \(2, 5\)"):
        goal_order(unk, np.ones((3, 3), bool))
    with pytest.raises(rg.ParameterError, match="periodic"):
        goal_order(unk, unk, (True,))
