"""The compiled connectivity and anchoring of a grid network against the
sparse-graph reference (``csgraph.connected_components`` and bincounts)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

import resistgrid as rg
from resistgrid._gridgraph import grid3, grid_components
from resistgrid.paths import _goal_connected_sparse, goal_connected


def _reference_components(net):
    i, j, _ = net._free_edges()
    n = net.size
    adj = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    return connected_components(adj, directed=False)


def _same_partition(a, b) -> bool:
    """Two labellings define the same partition of the cells."""
    pairs = np.unique(np.stack([a, b]), axis=1)
    return pairs.shape[1] == np.unique(a).size == np.unique(b).size


grids = st.integers(1, 3).flatmap(
    lambda nd: st.tuples(
        st.lists(st.integers(1, 7), min_size=nd, max_size=nd),
        st.lists(st.booleans(), min_size=nd, max_size=nd),
        st.integers(0, 2**32 - 1),
        st.sampled_from(["dirichlet", "neumann"]),
        st.sampled_from(["fixed", "open"]),
    )
)


def _network(shape, periodic, seed, bc, wall, *, cut=True):
    rng = np.random.default_rng(seed)
    labels = rng.choice([0, 0, 0, 1, 2, 3], size=shape).astype(np.int8)
    labels.flat[rng.integers(labels.size)] = rg.GOAL
    grid = rg.Grid(labels, periodic=tuple(periodic))
    cond = None
    if cut:  # some open edges and uneven values, as a tolerance study would have
        base = rg.circuit_conductances(grid, bc=bc)
        cond = tuple(np.where(rng.random(g.shape) < 0.15, 0.0, g * rng.uniform(0.5, 2.0, g.shape))
                     for g in base)
    return rg.build_network(grid, bc=bc, wall=wall, conductances=cond, warn_flat=False)


@settings(max_examples=300, deadline=None)
@given(grids, st.booleans())
def test_kernels_match_sparse_reference(args, cut):
    net = _network(*args, cut=cut)
    ncomp, comp = _reference_components(net)
    shape3, per, gs = grid3(net.shape, net.periodic, net.g)
    k_ncomp, k_comp = grid_components(net.fixed.reshape(shape3), *gs, *per)
    assert k_ncomp == ncomp
    assert _same_partition(k_comp, comp)
    # the network's own anchors (compiled kernels + wall) against the bincount path
    gsum, inj, vmin, vmax = net._anchors()
    _, net_comp, anchored, k_gsum, k_inj, k_vmin, k_vmax = net._components
    np.testing.assert_allclose(k_gsum, gsum, rtol=1e-13, atol=0)
    np.testing.assert_allclose(k_inj, inj, rtol=1e-13, atol=1e-300)
    np.testing.assert_array_equal(k_vmin, vmin)
    np.testing.assert_array_equal(k_vmax, vmax)
    ref_anchored = np.bincount(comp, weights=gsum, minlength=ncomp) > 0
    np.testing.assert_array_equal(anchored[net_comp], ref_anchored[comp])
    np.testing.assert_array_equal(~ref_anchored[comp] & ~net.fixed.ravel(), net.floating.ravel())
    np.testing.assert_array_equal(goal_connected(net), _goal_connected_sparse(net))


def test_two_cell_periodic_ring_counts_both_resistors():
    # on a periodic axis of length 2 the cells are joined twice (pair and wrap)
    grid = rg.Grid(np.array([2, 0], dtype=np.int8), periodic=(True,))
    net = rg.build_network(grid, warn_flat=False)
    gsum = net._components[3]
    assert gsum.tolist() == [0.0, 2.0]


def test_large_grid_components_are_the_free_regions():
    # a wall splits a room: two components of free cells, one of them floating
    labels = np.zeros((200, 300), dtype=np.int8)
    labels[:, 150] = rg.OBSTACLE
    labels[100, 20] = rg.GOAL
    net = rg.build_network(rg.Grid(labels), bc="neumann", wall="open", warn_flat=False)
    assert net.floating[:, 151:].all()
    assert not net.floating[:, :150].any()
    conn = goal_connected(net)
    assert conn[:, :150].sum() == 200 * 150 - 1
    assert not conn[:, 151:].any()


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 8), st.integers(1, 400))
def test_component_extrema_match_numpy(seed, ncomp, n):
    from resistgrid._gridgraph import component_extrema

    rng = np.random.default_rng(seed)
    comp = rng.integers(0, ncomp, n)
    mask = rng.random(n) < 0.7
    vmin = np.where(rng.random(n) < 0.3, np.inf, rng.choice([0.0, 0.5, 1.0], n))
    vmax = np.where(rng.random(n) < 0.3, -np.inf, rng.choice([0.0, 0.5, 1.0], n))
    cmin, cmax, sizes = component_extrema(comp, mask, vmin, vmax, ncomp)
    ref_min = np.full(ncomp, np.inf)
    ref_max = np.full(ncomp, -np.inf)
    np.minimum.at(ref_min, comp[mask], vmin[mask])
    np.maximum.at(ref_max, comp[mask], vmax[mask])
    np.testing.assert_array_equal(cmin, ref_min)
    np.testing.assert_array_equal(cmax, ref_max)
    np.testing.assert_array_equal(sizes, np.bincount(comp[mask], minlength=ncomp))
