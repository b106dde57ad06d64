"""The matrix-free aggregation multigrid: kernels, hierarchy, cycle, solves."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from _problems import labels
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

import resistgrid as rg
from resistgrid.exceptions import ConvergenceWarning
from resistgrid.network import pair_indices
from resistgrid.solvers import choose_method
from resistgrid.solvers import multigrid as M
from resistgrid.solvers.multigrid import _kernels as K
from resistgrid.solvers.multigrid._diagonal import diagonal_and_leak, shape_3d


def _random_grid(shape, seed, *, periodic=False, fraction=0.2, source=False, conductance=False):
    rng = np.random.default_rng(seed)
    grid = rg.Grid(labels(shape, rng, fraction=fraction, source=source), periodic=periodic)
    if conductance:
        cond = [rng.lognormal(0.0, 0.7, size=grid.pair_shape(a)) for a in range(grid.ndim)]
        grid = grid.replace(conductance=cond)
    return grid


GRIDS = {
    "2d": lambda: _random_grid((17, 12), 1),
    "2d-periodic-odd": lambda: _random_grid((9, 13), 2, periodic=True),
    "2d-periodic-even": lambda: _random_grid((10, 12), 8, periodic=True),
    "2d-periodic-short": lambda: _random_grid((2, 7), 3, periodic=(True, False)),
    "2d-length-one-periodic": lambda: _random_grid((1, 9), 4, periodic=True),
    "3d": lambda: _random_grid((6, 5, 7), 5, conductance=True),
    "3d-periodic-mixed": lambda: _random_grid((3, 6, 5), 6, periodic=(True, False, True)),
    "3d-periodic-even": lambda: _random_grid((6, 4, 8), 9, periodic=(True, False, True)),
    "4d": lambda: _random_grid((4, 3, 5, 4), 7, periodic=(False, True, False, False)),
}
BCS = ("dirichlet", "neumann")


def _network(name, bc):
    grid = GRIDS[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
        return grid, rg.build_network(grid, bc=bc)


def _direct(net):
    A, b = net.reduced_system()
    return net.lift(sp.linalg.spsolve(A.tocsc(), b))


def _p_matrix(agg, n_coarse):
    rows = np.flatnonzero(agg >= 0)
    return sp.csr_matrix((np.ones(rows.size), (np.arange(rows.size), agg[rows])),
                         shape=(rows.size, n_coarse))


# -- the grid kernels against the assembled matrix ------------------------------
@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", [n for n in GRIDS if n != "4d"])
def test_grid_operator_matches_reduced_matrix(name, bc, rng):
    _, net = _network(name, bc)
    F = M.GridLevel.from_network(net)
    A, _ = net.reduced_system()
    unk = net.unknown.reshape(F.shape3)
    p = np.where(unk, rng.standard_normal(F.shape3), 0.0)
    q = F.vec()
    dot = F.apply(p, q)
    np.testing.assert_allclose(q[unk], A @ p[unk], rtol=0, atol=1e-12)
    assert (q[~unk] == 0).all()
    assert dot == pytest.approx(float(p[unk] @ (A @ p[unk])), rel=1e-12)
    np.testing.assert_allclose(F.d[unk], A.diagonal(), rtol=1e-14)
    # the leak is the conductance to fixed nodes: the row sums of A
    np.testing.assert_allclose(F.leak[unk], A @ np.ones(A.shape[0]), rtol=0, atol=1e-12)


def test_numpy_diagonal_and_leak_agree_with_kernel():
    for name in GRIDS:
        for bc in BCS:
            _, net = _network(name, bc)
            d, leak = diagonal_and_leak(net)
            A, _ = net.reduced_system()
            np.testing.assert_allclose(d[net.unknown], A.diagonal(), rtol=1e-14)
            np.testing.assert_allclose(leak[net.unknown], A @ np.ones(A.shape[0]), atol=1e-12)


# -- the hierarchy ------------------------------------------------------------------
def _rows_and_cols(parent, child):
    """P of the transfer from ``parent`` to ``child``: (unknown rows, child columns)."""
    agg = np.asarray(parent.agg).reshape(-1)
    if isinstance(parent, M.GridLevel):
        agg = agg[parent.unknown.reshape(-1)]
    if isinstance(child, M.GridLevel):
        compact = np.full(child.n, -1)
        compact[child.unknown.reshape(-1)] = np.arange(child.n_unknowns)
        agg = compact[agg]
    assert (agg >= 0).all()
    return _p_matrix(agg, child.n_unknowns)


@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", sorted(GRIDS))
def test_coarse_networks_are_galerkin(name, bc):
    """Every coarse matrix is P^T A P of the level above (piecewise-constant P)."""
    _, net = _network(name, bc)
    h = M.Hierarchy(net, coarsest=8)
    A, _ = net.reduced_system()
    chain = [h.fine, *h.levels]
    mats = [A] + [L.matrix() for L in h.levels]
    for lev in range(len(h.levels)):
        P = _rows_and_cols(chain[lev], chain[lev + 1])
        galerkin = (P.T @ mats[lev] @ P).toarray()
        np.testing.assert_allclose(mats[lev + 1].toarray(), galerkin, rtol=1e-13, atol=1e-13)
    sizes = h.sizes[1:]
    assert all(a > b for a, b in itertools.pairwise(sizes))


def test_open_edges_choose_connectivity_aware_levels():
    """A Neumann maze (walls are open edges) coarsens into graph levels that keep
    corridors apart; a Dirichlet one, whose walls are fixed nodes, into grids."""
    lab = rg.gallery.maze(12, seed=2).labels.copy()
    lab[-2, -2] = rg.SOURCE
    grid = rg.Grid(lab)
    hn = M.Hierarchy(rg.build_network(grid, bc="neumann"), coarsest=4)
    hd = M.Hierarchy(rg.build_network(grid, bc="dirichlet"), coarsest=4)
    assert any(isinstance(L, M.GraphLevel) for L in hn.levels)
    assert all(isinstance(L, M.GridLevel) for L in hd.levels)


@pytest.mark.parametrize("name", ["2d", "2d-periodic-odd", "3d-periodic-mixed"])
def test_aggregates_are_connected_pieces_of_blocks(name):
    """An aggregate never joins cells across a wall or an open edge."""
    _grid, net = _network(name, "neumann")
    F = M.GridLevel.from_network(net)
    n_agg, _ = K.block_aggregate(F.unknown, *F.g, *F.per, F.agg, F.n_unknowns)
    agg = F.agg.reshape(-1)
    nd = net.ndim
    blocks = np.stack(np.unravel_index(np.arange(net.size), net.shape), axis=1) // 2
    unk = np.flatnonzero(agg >= 0)
    for a_ in range(n_agg):  # one block per aggregate
        assert len({tuple(b) for b in blocks[agg == a_]}) == 1
    ii, jj = [], []
    for a in range(nd):
        lo, hi = pair_indices(net.shape, a, net.periodic[a])
        lo, hi, g = lo.ravel(), hi.ravel(), net.g[a].ravel()
        keep = (g > 0) & (agg[lo] >= 0) & (agg[lo] == agg[hi])
        ii.append(lo[keep])
        jj.append(hi[keep])
    ii, jj = np.concatenate(ii), np.concatenate(jj)
    adj = sp.coo_matrix((np.ones(ii.size), (ii, jj)), shape=(net.size, net.size))
    _, comp = connected_components(adj, directed=False)
    # the cells of each aggregate form exactly one component of the intra-aggregate graph
    pieces = {(int(agg[c]), int(comp[c])) for c in unk}
    assert len(pieces) == n_agg


def test_walls_split_blocks():
    """Two free cells of one 2x2 block that touch only diagonally (the other two
    cells are obstacles) are two aggregates, under either boundary condition."""
    lab = np.zeros((6, 6), dtype=np.int8)
    lab[2, 3] = lab[3, 2] = rg.OBSTACLE
    lab[0, 0] = rg.GOAL
    lab[5, 5] = rg.SOURCE
    for bc in BCS:
        net = rg.build_network(rg.Grid(lab), bc=bc)
        F = M.GridLevel.from_network(net)
        K.block_aggregate(F.unknown, *F.g, *F.per, F.agg, F.n_unknowns)
        agg = F.agg.reshape(net.shape)
        assert agg[2, 2] >= 0 and agg[3, 3] >= 0 and agg[2, 2] != agg[3, 3]
        assert agg[2, 3] == agg[3, 2] == -1


# -- the cycle is a valid CG preconditioner ----------------------------------------
@pytest.mark.parametrize("name", ["2d-periodic-odd", "2d-length-one-periodic", "3d-periodic-mixed"])
def test_backward_sweep_is_the_adjoint_of_the_forward_sweep(name, rng):
    _, net = _network(name, "dirichlet")
    F = M.GridLevel.from_network(net)
    unk = net.unknown.reshape(F.shape3)
    u = np.where(unk, rng.standard_normal(F.shape3), 0.0)
    v = np.where(unk, rng.standard_normal(F.shape3), 0.0)
    fu, bv = F.vec(), F.vec()
    F.sweep(fu, u, True)
    F.sweep(bv, v, False)
    assert float(np.vdot(v, fu)) == pytest.approx(float(np.vdot(u, bv)), rel=1e-12)


@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", sorted(GRIDS))
def test_preconditioner_is_symmetric_positive_definite(name, bc, rng):
    _, net = _network(name, bc)
    h = M.Hierarchy(net, coarsest=6)
    F = h.fine
    mask = net.unknown.reshape(F.shape3) if h.structured else np.ones(F.n, dtype=bool)
    u = np.where(mask, rng.standard_normal(mask.shape), 0.0)
    v = np.where(mask, rng.standard_normal(mask.shape), 0.0)
    bu, bv = F.vec(), F.vec()
    uBu = h.precondition(u, bu)
    h.precondition(v, bv)
    assert float(np.vdot(v, bu)) == pytest.approx(float(np.vdot(u, bv)), rel=1e-10, abs=1e-12)
    assert uBu > 0
    assert uBu == pytest.approx(float(np.vdot(u, bu)), rel=1e-12)
    assert (bu[~mask] == 0).all()


# -- solves ---------------------------------------------------------------------------
@pytest.mark.parametrize("bc", BCS)
@pytest.mark.parametrize("name", sorted(GRIDS))
def test_multigrid_agrees_with_direct(name, bc):
    _grid, net = _network(name, bc)
    ref = _direct(net)
    phi, _, info = rg.solvers.solve_network(net, method="multigrid", tol=1e-12)
    assert info["converged"]
    assert np.abs(phi - ref).max() <= 1e-8


def test_chain_is_linear():
    f = rg.solve(rg.gallery.chain(1001), method="multigrid", tol=1e-13)
    np.testing.assert_allclose(f.phi, np.linspace(0, 1, 1001), atol=1e-10)


def test_neumann_serpentine_corridor_near_singular():
    """A 1-cell corridor thousands of cells long, open walls: nearly singular."""
    grid = rg.gallery.maze(24, seed=3)
    lab = grid.labels.copy()
    lab[-2, -2] = rg.SOURCE
    grid = rg.Grid(lab)
    net = rg.build_network(grid, bc="neumann", wall="open")
    ref = _direct(net)
    phi, _, info = rg.solvers.solve_network(net, method="multigrid", tol=1e-13)
    assert info["converged"] and info["iterations"] < 60
    assert np.abs(phi - ref).max() <= 1e-8


def test_box_field_maximum_principle_and_residual():
    grid = rg.gallery.boxes((96, 80), seed=4)
    f = rg.solve(grid, method="multigrid", tol=1e-12)
    free = grid.labels == rg.FREE
    assert f.phi[free].min() >= 0.0 and f.phi[free].max() <= 1.0
    assert f.residual <= 1e-9
    assert f.method == "multigrid" and f.iterations == len(f.residual_history) - 1


def test_symmetric_problem_gives_symmetric_field():
    lab = np.zeros((31, 31), dtype=np.int8)
    lab[15, 15] = rg.GOAL
    lab[5:9, 5:9] = lab[5:9, 22:26] = lab[22:26, 5:9] = lab[22:26, 22:26] = rg.OBSTACLE
    f = rg.solve(rg.Grid(lab), method="multigrid", tol=1e-13)
    for g in (f.phi.T, f.phi[::-1], f.phi[:, ::-1]):
        np.testing.assert_allclose(g, f.phi, atol=1e-11)


def test_warm_start_from_solution_and_from_field():
    grid = rg.gallery.boxes((64, 64), seed=1)
    cold = rg.solve(grid, method="multigrid", tol=1e-12)
    again = rg.solve(grid, method="multigrid", tol=1e-10, x0=cold.phi)
    assert again.iterations == 0
    lab = grid.labels.copy()
    lab[10:14, 40:44] = np.where(lab[10:14, 40:44] == rg.FREE, rg.OBSTACLE, lab[10:14, 40:44])
    edited = rg.Grid(lab)
    warm = rg.solve(edited, method="multigrid", tol=1e-12, x0=cold)
    ref = rg.solve(edited, method="direct")
    assert np.abs(warm.phi - ref.phi).max() <= 1e-8


def test_hierarchy_is_cached_on_the_network():
    net = rg.build_network(rg.gallery.boxes((40, 40)))
    rg.solvers.solve_network(net, method="multigrid")
    h = net.cache.multigrid
    rg.solvers.solve_network(net, method="multigrid")
    assert net.cache.multigrid is h


def test_maxiter_reached_warns():
    grid = rg.gallery.boxes((64, 64))
    with pytest.warns(ConvergenceWarning, match="multigrid stopped after 1 iterations"):
        f = rg.solve(grid, method="multigrid", maxiter=1, tol=1e-14)
    assert not f.info["converged"]


def test_high_and_low_rails_are_respected():
    grid = rg.gallery.boxes((40, 36))
    a = rg.solve(grid, method="multigrid", high=5.0, low=-2.0, tol=1e-13)
    b = rg.solve(grid, method="direct", high=5.0, low=-2.0)
    assert np.abs(a.phi - b.phi).max() <= 1e-8


def test_choose_method_picks_multigrid_for_large_systems():
    assert choose_method(10, 2) == "direct"
    assert choose_method(10**6, 2) == "multigrid"
    assert choose_method(10**6, 3) == "multigrid"
    assert choose_method(10**5, 1) == "direct"
    grid = rg.gallery.boxes((400, 400))
    assert rg.solve(grid).method == "multigrid"


def test_auto_converges_multigrid_to_the_float64_floor():
    """auto's multigrid keeps going past tol=1e-10 to AUTO_FLOOR, which keeps the
    order of the far field; an explicit method stops at tol."""
    grid = rg.gallery.boxes((160, 160), seed=2)
    auto = rg.solve(grid)
    assert auto.method == "multigrid"
    assert auto.residual_history[-1] <= rg.solvers.AUTO_FLOOR
    explicit = rg.solve(grid, method="multigrid")
    assert 1e-14 < explicit.residual_history[-1] <= 1e-10
    assert auto.iterations > explicit.iterations


@settings(max_examples=40)
@given(
    shape=st.lists(st.integers(1, 9), min_size=1, max_size=3).filter(
        lambda s: int(np.prod(s)) >= 2),
    periodic=st.lists(st.booleans(), min_size=3, max_size=3),
    bc=st.sampled_from(BCS),
    wall=st.sampled_from(("fixed", "open")),
    seed=st.integers(0, 2**16),
)
def test_random_grids_agree_with_direct(shape, periodic, bc, wall, seed):
    grid = _random_grid(tuple(shape), seed, periodic=tuple(periodic[: len(shape)]),
                        source=seed % 2 == 0, conductance=seed % 3 == 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
        net = rg.build_network(grid, bc=bc, wall=wall)
    ref = _direct(net) if net.n_unknowns else net.lift(np.zeros(0))
    phi, _, _ = rg.solvers.solve_network(net, method="multigrid", tol=1e-13)
    assert np.abs(phi - ref).max() <= 1e-8


def _framed(shape, margin, *, periodic=False, seed=0):
    """Random obstacles inside a thick frame of obstacles (a map's margins)."""
    rng = np.random.default_rng(seed)
    lab = np.full(shape, rg.OBSTACLE, np.int8)
    inner = tuple(slice(m, n - m) for n, m in zip(shape, margin))
    sub = np.where(rng.random(lab[inner].shape) < 0.2, rg.OBSTACLE, rg.FREE).astype(np.int8)
    sub.reshape(-1)[5] = rg.GOAL
    lab[inner] = sub
    return rg.Grid(lab, periodic=periodic)


@pytest.mark.parametrize(
    ("shape", "margin", "periodic", "bc", "wall"),
    [((120, 90), (30, 20), False, "dirichlet", "fixed"),
     ((120, 90), (30, 0), False, "neumann", "open"),
     ((120, 90), (0, 20), False, "dirichlet", "fixed"),
     ((40, 50, 30), (10, 5, 8), False, "dirichlet", "fixed"),
     ((64, 90), (0, 25), (True, False), "dirichlet", "fixed"),
     ((64, 90), (20, 25), (True, False), "neumann", "fixed")],
)
def test_cropped_finest_level_agrees_with_direct(shape, margin, periodic, bc, wall):
    grid = _framed(shape, margin, periodic=periodic)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
        ref = rg.solve(grid, bc=bc, wall=wall, method="direct").phi
        f = rg.solve(grid, bc=bc, wall=wall, method="multigrid", tol=1e-12)
        warm = rg.solve(grid, bc=bc, wall=wall, method="multigrid", tol=1e-12,
                        x0=ref + 1e-3 * np.sin(np.arange(ref.size)).reshape(ref.shape))
    fine = M.build_hierarchy(f.network).fine
    assert fine.n < 0.9 * f.network.size  # the frame was cut away ...
    for a3, n in enumerate(fine.shape3):  # ... but not along periodic axes
        if fine.per[a3]:
            assert n == shape_3d(shape)[a3]
    np.testing.assert_allclose(f.phi, ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.phi, ref, rtol=0, atol=1e-9)
    assert f.phi[grid.labels == rg.OBSTACLE].tolist() == ref[grid.labels == rg.OBSTACLE].tolist()


def test_crop_keeps_the_full_grid_when_it_would_save_little():
    net = rg.build_network(rg.gallery.boxes((64, 64)))
    fine = M.build_hierarchy(net).fine
    assert fine.n == net.size and fine.box == (slice(0, 1), slice(0, 64), slice(0, 64))


def test_rails_all_at_zero_volts_give_zero_exactly():
    """Every node feeding the unknowns at 0 V: b = 0, so the potential is 0, with no
    iteration; the shifted right-hand side b + shift * leak is rounding noise there and
    must not set the residual's scale."""
    import warnings

    lab = np.array([[[2, 0], [0, 2]]], np.int8)
    grid = rg.Grid(lab, spacing=(1.0, 1.0, 0.5), conductance=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        warnings.simplefilter("error", rg.ConvergenceWarning)
        f = rg.solve(grid, wall="open", high=1e-3, method="multigrid", tol=1e-12)
        ref = rg.solve(grid, wall="open", high=1e-3, method="direct")
    np.testing.assert_array_equal(f.phi, ref.phi)
    assert f.info["converged"] and f.info["iterations"] == 0
