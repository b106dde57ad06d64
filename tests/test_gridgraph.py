"""The compiled connectivity and anchoring of a grid network against the
sparse-graph reference (``csgraph.connected_components`` and bincounts)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

import resistgrid as rg
from resistgrid.connectivity import (
    anchors,
    component_boxes,
    components,
    edge_components,
    goal_connected,
)
from resistgrid.connectivity._graph import graph_anchors, graph_components
from resistgrid.connectivity._kernels import grid3, grid_components
from resistgrid.network._assembly import free_edges


def _reference_components(net):
    i, j, _ = free_edges(net)
    n = net.size
    adj = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    return connected_components(adj, directed=False)


def _reference_goal_connected(net):
    """Free cells whose csgraph component has a conducting pair into a goal."""
    free = (net.labels == rg.FREE).ravel()
    goal = (net.labels == rg.GOAL).ravel()
    n = net.size
    ii, jj = [], []
    touches = np.zeros(n, dtype=bool)
    for a in range(net.ndim):
        lo, hi = rg.network.pair_indices(net.shape, a, net.periodic[a])
        lo, hi = lo.ravel(), hi.ravel()
        on = net.g[a].ravel() > 0
        both = on & free[lo] & free[hi]
        ii.append(lo[both])
        jj.append(hi[both])
        touches[lo[on & free[lo] & goal[hi]]] = True
        touches[hi[on & free[hi] & goal[lo]]] = True
    i, j = np.concatenate(ii), np.concatenate(jj)
    adj = sp.coo_matrix((np.ones(i.size, dtype=np.int8), (i, j)), shape=(n, n))
    ncomp, comp = connected_components(adj, directed=False)
    good = np.zeros(ncomp, dtype=bool)
    good[comp[touches]] = True
    return (good[comp] & free).reshape(net.shape)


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
    free = ~net.fixed.ravel()
    shape3, per, gs = grid3(net.shape, net.periodic, net.g)
    k_ncomp, k_comp = grid_components(net.fixed.reshape(shape3), *gs, *per)
    assert k_ncomp == np.unique(comp[free]).size
    assert (k_comp[~free] == -1).all()
    assert _same_partition(k_comp[free], comp[free])
    # numbered in the order of their first cell
    assert (np.diff(np.unique(k_comp[free], return_index=True)[1]) > 0).all()
    # the sparse-graph route numbers them alike
    g_ncomp, g_comp = graph_components(~net.fixed, net.g, net.periodic)
    assert g_ncomp == k_ncomp
    np.testing.assert_array_equal(g_comp, k_comp)
    # the network's own anchors (compiled kernels + wall) against the bincount path
    gsum, inj, vmin, vmax = graph_anchors(net.fixed, net.v_fixed, net.g, net.periodic)
    net._add_wall_anchors(gsum, inj, vmin, vmax)
    c = net.connectivity
    np.testing.assert_allclose(c.gsum, gsum, rtol=1e-13, atol=0)
    np.testing.assert_allclose(c.inj, inj, rtol=1e-13, atol=1e-300)
    np.testing.assert_array_equal(c.vmin, vmin)
    np.testing.assert_array_equal(c.vmax, vmax)
    ref_anchored = np.bincount(comp, weights=gsum, minlength=ncomp) > 0
    np.testing.assert_array_equal(c.anchored[c.comp[free]], ref_anchored[comp[free]])
    np.testing.assert_array_equal(~ref_anchored[comp] & free, net.floating.ravel())
    np.testing.assert_array_equal(goal_connected(net), _reference_goal_connected(net))


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 5), st.integers(0, 2**32 - 1))
def test_public_components_agree_with_the_graph_in_any_dimension(nd, seed):
    rng = np.random.default_rng(seed)
    shape = tuple(int(n) for n in rng.integers(1, 5 if nd > 3 else 8, nd))
    periodic = tuple(bool(p) for p in rng.random(nd) < 0.4)
    mask = rng.random(shape) < 0.7
    pairs = [shape[:a] + (n if p else n - 1,) + shape[a + 1:]
             for a, (n, p) in enumerate(zip(shape, periodic))]
    g = tuple(np.where(rng.random(s) < 0.2, 0.0, 1.0) for s in pairs)
    ncomp, labels = components(mask, g, periodic=periodic)
    g_ncomp, g_labels = graph_components(mask, g, periodic)
    assert ncomp == g_ncomp
    np.testing.assert_array_equal(labels.ravel(), g_labels)
    fixed = ~mask
    vf = rng.choice([0.0, 0.5, 1.0], shape)
    for x, y in zip(anchors(fixed, vf, g, periodic=periodic),
                    graph_anchors(fixed, vf, g, periodic)):
        np.testing.assert_array_equal(x, y)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_component_boxes_are_the_sizes_and_bounding_boxes_of_the_labels(nd, seed):
    """Against bincount and ``ndimage.find_objects`` (any number of axes)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    shape = tuple(int(n) for n in rng.integers(1, 9, nd))
    mask = rng.random(shape) < 0.6
    ncomp, labels = components(mask, periodic=bool(rng.random() < 0.5))
    sizes, lo, hi = component_boxes(labels, ncomp)
    np.testing.assert_array_equal(sizes, np.bincount(labels[mask], minlength=ncomp))
    for c, sl in enumerate(ndimage.find_objects(labels + 1)):
        assert [(s.start, s.stop) for s in sl] == list(zip(lo[c], hi[c]))
    assert len(ndimage.find_objects(labels + 1)) == ncomp


def test_component_boxes_refuses_labels_outside_its_components():
    labels = np.array([[0, -1], [1, 1]])
    with pytest.raises(rg.ParameterError, match="ncomp - 1 = 0"):
        component_boxes(labels, 1)
    with pytest.raises(rg.ParameterError, match="ncomp - 1 = 1"):
        component_boxes(labels - 1, 2)
    with pytest.raises(rg.ParameterError, match="integer array"):
        component_boxes(labels.astype(float), 2)
    with pytest.raises(rg.ParameterError, match="ncomp"):
        component_boxes(labels, -1)
    sizes, lo, hi = component_boxes(labels, 3)  # component 2 has no cells
    assert sizes.tolist() == [1, 2, 0] and lo[2].tolist() == [2, 2] and hi[2].tolist() == [0, 0]


def test_edge_components_number_nodes_in_order():
    ncomp, labels = edge_components(6, [4, 1], [5, 3])
    assert ncomp == 4
    assert labels.tolist() == [0, 1, 2, 1, 3, 3]


def test_two_cell_periodic_ring_counts_both_resistors():
    # on a periodic axis of length 2 the cells are joined twice (pair and wrap)
    grid = rg.Grid(np.array([2, 0], dtype=np.int8), periodic=(True,))
    net = rg.build_network(grid, warn_flat=False)
    gsum = net.connectivity.gsum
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
    from resistgrid.connectivity._kernels import component_extrema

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


def test_connectivity_functions_name_a_malformed_argument():
    mask = np.ones((4, 4), bool)
    with pytest.raises(rg.ParameterError, match=r"pair shapes \[\(3, 4\), \(4, 3\)\]"):
        components(mask, (np.ones((2, 2)), np.ones((2, 2))))
    with pytest.raises(rg.ParameterError, match="conductances must be 2 arrays"):
        components(mask, (np.ones((3, 4)),))
    with pytest.raises(rg.ParameterError, match=r"pair shapes \[\(4, 4\), \(4, 3\)\]"):
        components(mask, (np.ones((3, 4)), np.ones((4, 3))), periodic=(True, False))
    with pytest.raises(rg.ParameterError, match="v_fixed must have the shape of fixed"):
        anchors(mask, np.ones((2, 2)), (np.ones((3, 4)), np.ones((4, 3))))
    with pytest.raises(rg.ParameterError, match="conductances"):
        anchors(mask, np.ones((4, 4)), None)
    with pytest.raises(rg.ParameterError, match=r"j must hold nodes 0 .. n - 1 = 2"):
        edge_components(3, np.array([0, 1]), np.array([1, 5]))
    with pytest.raises(rg.ParameterError, match="one node each per edge"):
        edge_components(3, np.array([0, 1]), np.array([1]))


def test_goal_depth_names_mismatched_masks():
    from resistgrid.solvers.nested_dissection import goal_depth

    with pytest.raises(rg.ParameterError, match=r"one 2-D shape; got \(4, 4\) and \(2, 2\)"):
        goal_depth(np.ones((4, 4), bool), np.ones((2, 2), bool))
    with pytest.raises(rg.ParameterError, match="2-D"):
        goal_depth(np.ones((2, 2, 2), bool), np.ones((2, 2, 2), bool))
