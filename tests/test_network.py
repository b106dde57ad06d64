"""The circuit model: boundary conditions, analytic circuits, Kirchhoff's law,
floating islands and the networkx export, against independent references."""

import warnings

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import resistgrid as rg
from resistgrid.exceptions import FlatFieldWarning, GridError, ProblemTooLargeError
from resistgrid.network._assembly import edge_matrix, stencil_matrix


def dense_reference(net: rg.Network) -> np.ndarray:
    """Slow, independent solve: the full graph Laplacian from networkx, dense numpy."""
    G = net.to_networkx()
    nodes = list(G.nodes)
    pos = {v: k for k, v in enumerate(nodes)}
    L = nx.laplacian_matrix(G, nodelist=nodes, weight="conductance").toarray()
    fixed = np.array([G.nodes[v]["fixed"] for v in nodes])
    volts = np.array([G.nodes[v].get("voltage", 0.0) for v in nodes])
    # free nodes that are not floating
    unk = np.array([not fixed[k] and not net.floating[v] for k, v in enumerate(nodes)
                    if True])
    x = np.full(len(nodes), net.high)
    x[fixed] = volts[fixed]
    if unk.any():
        A = L[np.ix_(unk, unk)]
        b = -L[np.ix_(unk, fixed)] @ volts[fixed]
        x[unk] = np.linalg.solve(A, b)
    phi = np.empty(net.shape)
    for v in nodes:
        if v != "wall":
            phi[v] = x[pos[v]]
    return phi


# -- analytic circuits --------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 10, 101])
def test_chain_is_linear(n):
    f = rg.solve(rg.gallery.chain(n), method="direct")
    np.testing.assert_allclose(f.phi, np.arange(n) / (n - 1), atol=1e-12)
    # the same current flows through every resistor: 1 V over n - 1 ohms
    np.testing.assert_allclose(f.currents[0], -1.0 / (n - 1), rtol=1e-12)


def test_chain_with_rails_and_spacing():
    g = rg.gallery.chain(5, spacing=0.5)
    f = rg.solve(g, method="direct", high=5.0, low=-1.0)
    np.testing.assert_allclose(f.phi, -1.0 + 6.0 * np.arange(5) / 4, atol=1e-12)
    # a chain of resistors each 0.5 ohm (G = 1/h in 1-D): I = 6 V / 2 ohm
    np.testing.assert_allclose(f.currents[0], -3.0, rtol=1e-12)


def test_series_resistors_divide_voltage():
    # goal - R1 - node - R2 - source: V = R1 / (R1 + R2)
    r1, r2 = 3.0, 7.0
    g = rg.Grid(np.array([rg.GOAL, rg.FREE, rg.SOURCE]), conductance=[np.array([1 / r1, 1 / r2])])
    f = rg.solve(g, method="direct")
    assert f.phi[1] == pytest.approx(r1 / (r1 + r2), rel=1e-14)


def test_balanced_wheatstone_bridge_carries_no_cross_current():
    # two parallel branches goal -> n -> source joined by a cross resistor;
    # R1/R2 = R3/R4 so the bridge is balanced
    labels = np.array([[2, 0, 3], [2, 0, 3]])
    r1, r2, r3, r4 = 1.0, 2.0, 3.0, 6.0
    g0 = np.array([[0.5, 5.0, 0.5]])  # cross links (axis 0): the middle one is the bridge
    g1 = np.array([[1 / r1, 1 / r2], [1 / r3, 1 / r4]])
    g = rg.Grid(labels, conductance=[g0, g1])
    f = rg.solve(g, method="direct", wall="open")
    assert abs(f.currents[0][0, 1]) < 1e-14
    # total current = 1 V over (r1 + r2) || (r3 + r4)
    total = -f.net_current()[:, 0].sum()
    assert total == pytest.approx(1 / (r1 + r2) + 1 / (r3 + r4), rel=1e-12)


def test_parallel_resistors_add_conductances():
    # k identical parallel chains of m resistors: equivalent R = m / k
    k, m = 4, 5
    labels = np.zeros((k, m + 1), dtype=int)
    labels[:, 0] = rg.GOAL
    labels[:, -1] = rg.SOURCE
    f = rg.solve(rg.Grid(labels), method="direct", wall="open")
    current_into_goals = -f.net_current()[:, 0].sum()
    assert current_into_goals == pytest.approx(k / m, rel=1e-12)


def test_periodic_ring():
    n = 8
    labels = np.zeros(n, dtype=int)
    labels[0], labels[4] = rg.GOAL, rg.SOURCE
    f = rg.solve(rg.Grid(labels, periodic=True), method="direct")
    expect = np.array([0, 1, 2, 3, 4, 3, 2, 1]) / 4
    np.testing.assert_allclose(f.phi, expect, atol=1e-12)
    # the wrap edge (7 -> 0) carries the current of the second arc
    assert f.currents[0][-1] == pytest.approx(0.25, rel=1e-12)


# -- boundary conditions -----------------------------------------------------

def test_dirichlet_ties_cells_to_wall_and_obstacles():
    # one free cell between a goal and the wall: 1/2 from the wall rail
    f = rg.solve(rg.Grid(np.array([2, 0])), method="direct")
    assert f.phi[1] == pytest.approx(0.5)
    with pytest.warns(FlatFieldWarning):
        f = rg.solve(rg.Grid(np.array([2, 0])), method="direct", wall="open")
    assert f.phi[1] == pytest.approx(0.0)
    f = rg.solve(rg.Grid(np.array([2, 0, 1]), periodic=False), method="direct", wall="open")
    assert f.phi[1] == pytest.approx(0.5)


def test_neumann_open_edges_carry_no_current():
    g = rg.gallery.u_trap(20)
    f = rg.solve(g, bc="neumann", method="direct")
    obs = g.labels == rg.OBSTACLE
    for a, cur in enumerate(f.currents):
        lo = obs[tuple(slice(0, -1) if b == a else slice(None) for b in range(2))]
        hi = obs[tuple(slice(1, None) if b == a else slice(None) for b in range(2))]
        assert np.all(cur[lo | hi] == 0.0)
    # and current does flow elsewhere
    assert max(np.abs(c).max() for c in f.currents) > 1e-3
    # obstacles are reported at the high rail
    assert np.all(f.phi[obs] == 1.0)


def test_neumann_differs_from_dirichlet_near_obstacles():
    g = rg.gallery.u_trap(20)
    fd = rg.solve(g, method="direct")
    fn = rg.solve(g, bc="neumann", method="direct")
    assert np.abs(fd.phi - fn.phi).max() > 0.01


def test_sources_stay_high_in_both_modes():
    labels = np.zeros((5, 5), dtype=int)
    labels[0, 0], labels[4, 4], labels[2, 2] = rg.GOAL, rg.SOURCE, rg.OBSTACLE
    for bc in ("dirichlet", "neumann"):
        f = rg.solve(rg.Grid(labels), bc=bc, wall="open", method="direct")
        assert f.phi[4, 4] == 1.0 and f.phi[0, 0] == 0.0
        assert 0 < f.phi[2, 3] < 1


# -- floating islands ------------------------------------------------------------

def test_enclosed_region_floats_under_neumann_and_is_high_under_dirichlet():
    labels = np.zeros((9, 9), dtype=int)
    labels[2:7, 2:7] = rg.OBSTACLE
    labels[3:6, 3:6] = rg.FREE  # an enclosed pocket of 9 cells
    labels[0, 0] = rg.GOAL
    g = rg.Grid(labels)
    fn = rg.solve(g, bc="neumann", method="direct")
    pocket = np.zeros_like(labels, dtype=bool)
    pocket[3:6, 3:6] = True
    assert np.array_equal(fn.floating, pocket)
    assert np.all(fn.phi[pocket] == 1.0)
    assert fn.network.n_unknowns == (labels == 0).sum() - 9
    fd = rg.solve(g, bc="dirichlet", method="direct")
    assert not fd.floating.any()
    np.testing.assert_allclose(fd.phi[pocket], 1.0, atol=1e-14)
    np.testing.assert_allclose(fd.gradient[:, pocket], 0.0, atol=1e-12)


def test_isolated_cells_with_open_wall_float():
    g = rg.Grid(np.array([2, 0, 1, 0, 0]))
    with pytest.warns(FlatFieldWarning, match="1 free cells"):
        f = rg.solve(g, bc="neumann", wall="open", method="direct")
    assert f.floating.tolist() == [False, False, False, True, True]
    assert f.phi.tolist() == [0.0, 0.0, 1.0, 1.0, 1.0]


def test_flat_field_warns():
    g = rg.gallery.room(6)
    with pytest.warns(FlatFieldWarning, match="no conducting path"):
        f = rg.solve(g, bc="neumann", wall="open", method="direct")
    assert np.all(f.phi[g.labels == rg.FREE] == 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rg.solve(g.with_sources([(5, 5)]), bc="neumann", wall="open", method="direct")


# -- Kirchhoff's law, maximum principle, symmetry ---------------------------

@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
@pytest.mark.parametrize("grid", [rg.gallery.u_trap(24),
                                  rg.gallery.maze(6, seed=3).with_sources([(11, 11)]),
                                  rg.gallery.boxes((12, 10, 8), seed=1)])
def test_kirchhoff_and_maximum_principle(grid, bc):
    f = rg.solve(grid, bc=bc, method="direct")
    assert f.residual <= 1e-9
    free = grid.labels == rg.FREE
    assert f.phi[free].min() >= 0.0 and f.phi[free].max() <= 1.0
    # discrete maximum principle: every unknown lies within its neighbours' range
    net = f.network
    nb = np.stack([np.roll(f.phi, s, axis=a) for a in range(grid.ndim) for s in (1, -1)])
    unk = net.unknown.copy()
    # restrict to interior cells (no wall, no open edge) for the neighbour check
    for a in range(grid.ndim):
        sl = [slice(None)] * grid.ndim
        sl[a] = slice(0, 1)
        unk[tuple(sl)] = False
        sl[a] = slice(-1, None)
        unk[tuple(sl)] = False
    if bc == "dirichlet":
        assert np.all(f.phi[unk] >= nb.min(axis=0)[unk] - 1e-12)
        assert np.all(f.phi[unk] <= nb.max(axis=0)[unk] + 1e-12)


def test_mirror_symmetry():
    labels = np.zeros((15, 21), dtype=int)
    labels[7, 10] = rg.GOAL
    labels[3:5, 4:6] = rg.OBSTACLE
    labels[3:5, 15:17] = rg.OBSTACLE
    labels[10:12, 4:6] = rg.OBSTACLE
    labels[10:12, 15:17] = rg.OBSTACLE
    for bc in ("dirichlet", "neumann"):
        f = rg.solve(rg.Grid(labels), bc=bc, method="direct")
        np.testing.assert_allclose(f.phi, f.phi[::-1, :], atol=1e-13)
        np.testing.assert_allclose(f.phi, f.phi[:, ::-1], atol=1e-13)


def test_transpose_symmetry_3d():
    g = rg.gallery.boxes((8, 8, 8), seed=4)
    lab = g.labels
    f = rg.solve(g, method="direct")
    ft = rg.solve(rg.Grid(np.transpose(lab, (2, 0, 1))), method="direct")
    np.testing.assert_allclose(ft.phi, np.transpose(f.phi, (2, 0, 1)), atol=1e-13)


def test_periodic_shift_invariance():
    g = rg.gallery.boxes((12, 10), seed=2)
    f = rg.solve(rg.Grid(g.labels, periodic=True), method="direct")
    shifted = np.roll(g.labels, (3, -4), axis=(0, 1))
    fs = rg.solve(rg.Grid(shifted, periodic=True), method="direct")
    np.testing.assert_allclose(fs.phi, np.roll(f.phi, (3, -4), axis=(0, 1)), atol=1e-13)


def test_four_dimensional_grid():
    g = rg.gallery.boxes((5, 4, 6, 3), seed=0, box=2)
    f = rg.solve(g, method="direct")
    assert f.phi.shape == (5, 4, 6, 3)
    assert f.residual <= 1e-9
    np.testing.assert_allclose(f.phi, dense_reference(f.network), atol=1e-12)
    fs = rg.solve(g, method="sor", tol=1e-13)
    np.testing.assert_allclose(fs.phi, f.phi, atol=1e-8)


# -- the networkx export and the matrix ---------------------------------------

@pytest.mark.parametrize("periodic", [False, (True, False), True])
@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_networkx_export_matches_matrix(periodic, bc):
    labels = rg.gallery.boxes((7, 6), seed=5, box=2).labels.copy()
    free = np.argwhere(labels == rg.FREE)
    labels[tuple(free[-1])] = rg.SOURCE  # a high node for fully periodic Neumann
    g = rg.Grid(labels, periodic=periodic)
    net = rg.build_network(g, bc=bc)
    G = net.to_networkx()
    cell = (1, 2)
    assert G.nodes[cell]["label"] == int(g.labels[cell])
    A, b = net.reduced_system()
    unk_cells = [tuple(c) for c in np.argwhere(net.unknown)]
    rest = [v for v in G if v not in set(unk_cells)]
    L = nx.laplacian_matrix(G, nodelist=unk_cells + rest, weight="conductance").toarray()
    m = len(unk_cells)
    np.testing.assert_allclose(A.toarray(), L[:m, :m], atol=1e-14)
    # b = -L_uf v_f, with floating cells (no edge to the unknowns) contributing nothing
    v_rest = np.array([G.nodes[v].get("voltage", 0.0) for v in rest])
    np.testing.assert_allclose(b, -L[:m, m:] @ v_rest, atol=1e-14)
    np.testing.assert_allclose(dense_reference(net), rg.solve(g, bc=bc, method="direct").phi,
                               atol=1e-12)


def test_networkx_edge_attributes():
    net = rg.build_network(rg.gallery.chain(4))
    G = net.to_networkx()
    assert G[(0,)][(1,)] == {"conductance": 1.0, "axis": 0}
    assert G.nodes[(3,)]["voltage"] == 1.0 and G.nodes[(0,)]["voltage"] == 0.0


# -- hypothesis: random grids against the slow reference ---------------------

labels_2d3d = st.integers(2, 3).flatmap(
    lambda nd: hnp.arrays(
        np.int8,
        hnp.array_shapes(min_dims=nd, max_dims=nd, min_side=1, max_side=6 if nd == 2 else 4),
        elements=st.sampled_from([0, 0, 0, 0, 1, 2, 3]),
    )
).filter(lambda a: (a == rg.GOAL).any())


@given(labels=labels_2d3d, bc=st.sampled_from(["dirichlet", "neumann"]),
       wall=st.sampled_from(["fixed", "open"]), periodic=st.booleans())
def test_random_grids_against_dense_reference(labels, bc, wall, periodic):
    g = rg.Grid(labels, periodic=periodic)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        f = rg.solve(g, bc=bc, wall=wall, method="direct")
    np.testing.assert_allclose(f.phi, dense_reference(f.network), atol=1e-10)
    assert f.residual <= 1e-9
    assert np.all((f.phi >= -1e-12) & (f.phi <= 1 + 1e-12))
    assert np.all(f.phi[f.floating] == 1.0)
    assert np.all(f.phi[labels == rg.GOAL] == 0.0)


labels_1d3d = st.integers(1, 3).flatmap(
    lambda nd: hnp.arrays(
        np.int8,
        hnp.array_shapes(min_dims=nd, max_dims=nd, min_side=1,
                         max_side={1: 12, 2: 7, 3: 4}[nd]),
        elements=st.sampled_from([0, 0, 0, 0, 1, 2, 3]),
    )
).filter(lambda a: (a == rg.GOAL).any())


@given(labels=labels_1d3d, bc=st.sampled_from(["dirichlet", "neumann"]),
       wall=st.sampled_from(["fixed", "open"]), seed=st.integers(0, 2**16),
       uniform=st.booleans())
def test_stencil_assembly_matches_the_edge_list_bit_for_bit(labels, bc, wall, seed, uniform):
    """The one-pass CSR assembly (grids without periodic axes) and the
    COO-from-edges one give identical arrays, diagonal summation included."""
    g = rg.Grid(labels)
    if not uniform:
        rng = np.random.default_rng(seed)
        g = rg.Grid(labels, conductance=[rng.uniform(0.1, 3.0, g.pair_shape(a))
                                         for a in range(g.ndim)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        net = rg.build_network(g, bc=bc, wall=wall)
        gfixed = net.connectivity.gsum[net.unknown.ravel()]
    a = stencil_matrix(net, net.unknown, net.index_map, gfixed)
    b = edge_matrix(net, net.index_map, gfixed)
    assert a.shape == b.shape
    assert a.has_canonical_format and b.has_canonical_format
    for x, y in ((a.indptr, b.indptr), (a.indices, b.indices), (a.data, b.data)):
        assert np.array_equal(x, y)
    assert net.reduced_system()[0] is net.cache.matrix


def test_periodic_grids_take_the_edge_list_assembly():
    g = rg.Grid(np.array([[0, 2, 0, 1, 0]]), periodic=(False, True))
    net = rg.build_network(g)
    A, _ = net.reduced_system()
    gfixed = net.connectivity.gsum[net.unknown.ravel()]
    B = edge_matrix(net, net.index_map, gfixed)
    assert (A != B).nnz == 0
    # unknowns are cells 0, 2 and 4; the wrap joins cells 4 and 0
    assert A.shape == (3, 3) and A[2, 0] == A[0, 2] == -1.0 and A[1, 0] == 0.0


# -- bad input ------------------------------------------------------------------

def test_no_goal_is_refused():
    with pytest.raises(GridError, match="at least one GOAL"):
        rg.solve(rg.Grid(np.zeros((3, 3))))


@pytest.mark.parametrize("kw, match", [
    ({"bc": "robin"}, "bc must be one of 'dirichlet', 'neumann'; got 'robin'"),
    ({"wall": "sticky"}, "wall must be one of 'fixed', 'open'"),
    ({"method": "magic"}, "method must be one of 'auto', 'direct'"),
    ({"tol": 0}, "tol must be a positive"),
    ({"tol": -1e-3}, "tol must be a positive"),
    ({"tol": float("nan")}, "tol must be a positive"),
    ({"maxiter": 0, "method": "sor"}, "maxiter must be an integer >= 1"),
    ({"x0": np.zeros(3), "method": "sor"}, "x0 must have the grid's shape"),
    ({"high": float("inf")}, "high must be a finite voltage"),
])
def test_bad_options(kw, match):
    with pytest.raises(GridError, match=match):
        rg.solve(rg.gallery.room(5), **kw)


def test_too_large_is_refused_before_allocating(monkeypatch):
    import resistgrid._validation as v

    monkeypatch.setattr(v, "available_memory", lambda: 10 * 2**20)
    with pytest.raises(ProblemTooLargeError, match=r"GiB of memory is available"):
        rg.solve(rg.gallery.room(200), method="direct")


def test_new_rails_reuse_the_factorisation():
    g = rg.gallery.u_trap(16)
    net = rg.build_network(g)
    f1 = rg.solve(g, network=net, method="direct")
    net2 = net.with_rails(high=3.0, low=1.0)
    f2 = rg.solve(g, network=net2, method="direct")
    assert net2.cache.lu is net.cache.lu
    np.testing.assert_allclose(f2.phi, 1.0 + 2.0 * f1.phi, atol=1e-12)
    fresh = rg.solve(g, method="direct", high=3.0, low=1.0)
    np.testing.assert_allclose(f2.phi, fresh.phi, atol=1e-13)


def test_reversed_rails_do_not_warn_and_complement():
    g = rg.gallery.u_trap(16)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fc = rg.solve(g, method="direct", high=0.0, low=1.0)
    f = rg.solve(g, method="direct")
    np.testing.assert_allclose(fc.phi, 1.0 - f.phi, atol=1e-13)


class _Plain:
    """A network seen only through what ``goal_connected`` reads generally
    (no ``fixed``, so no shortcut through its own components)."""

    def __init__(self, net):
        self.labels, self.g, self.periodic = net.labels, net.g, net.periodic


def _goal_conductance_reference(net):
    """Per cell, the conductance of its pairs into goal cells: a loop over
    every pair."""
    out = np.zeros(net.shape)
    goal = net.labels == rg.GOAL
    for a in range(net.ndim):
        n = net.shape[a]
        for p in np.ndindex(net.g[a].shape):
            lo = p
            hi = p[:a] + ((p[a] + 1) % n,) + p[a + 1:]
            g = net.g[a][p]
            if g > 0:
                out[lo] += g if goal[hi] else 0.0
                out[hi] += g if goal[lo] else 0.0
    return out.ravel()


@given(labels=labels_1d3d, bc=st.sampled_from(["dirichlet", "neumann"]),
       wall=st.sampled_from(["fixed", "open"]), seed=st.integers(0, 2**16),
       periodic=st.booleans())
def test_goal_connected_and_goal_conductance_against_slow_references(labels, bc, wall, seed,
                                                                     periodic):
    from resistgrid.precision._field import goal_conductance

    per = (periodic,) + (False,) * (labels.ndim - 1)
    probe = rg.Grid(labels, periodic=per)
    rng = np.random.default_rng(seed)
    g = rg.Grid(labels, periodic=per,
                conductance=[rng.uniform(0.1, 3.0, probe.pair_shape(a)) for a in range(probe.ndim)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        net = rg.build_network(g, bc=bc, wall=wall)
    fast = rg.paths.goal_connected(net)
    np.testing.assert_array_equal(fast, rg.paths.goal_connected(_Plain(net)))
    np.testing.assert_allclose(goal_conductance(net), _goal_conductance_reference(net),
                               rtol=1e-15, atol=0)
