"""The nested-dissection factorisation against SuperLU and closed forms: every
entry to a small relative error (the M-matrix promise), the same numbers on
any number of threads, and its use by the robust potential."""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.exceptions import GridError
from resistgrid.solvers.nested_dissection import factor_network, goal_depth, nd_factor, nd_solve


def _system(unk, gx, gy, leak):
    """The five-point M-matrix of ``nd_factor``'s arguments, assembled
    independently (COO), restricted to the unknowns."""
    h, w = unk.shape
    ex = unk[:, :-1] & unk[:, 1:] & (gx > 0)
    ey = unk[:-1] & unk[1:] & (gy > 0)
    d = leak.copy()
    d[:, :-1] += np.where(ex, gx, 0)
    d[:, 1:] += np.where(ex, gx, 0)
    d[:-1] += np.where(ey, gy, 0)
    d[1:] += np.where(ey, gy, 0)
    idx = np.arange(h * w).reshape(h, w)
    r = np.concatenate([idx[:, :-1][ex], idx[:-1][ey]])
    c = np.concatenate([idx[:, 1:][ex], idx[1:][ey]])
    v = -np.concatenate([gx[ex], gy[ey]])
    n = h * w
    diag = np.arange(n)
    rows, cols = np.concatenate([r, c, diag]), np.concatenate([c, r, diag])
    A = sp.coo_matrix((np.concatenate([v, v, d.ravel()]), (rows, cols)), shape=(n, n)).tocsr()
    keep = unk.ravel()
    return A[keep][:, keep].tocsc(), d


def _random_problem(h, w, seed, holes, decades, keep=True):
    rng = np.random.default_rng(seed)
    unk = (rng.random((h, w)) >= holes) & keep
    gx = 10.0 ** rng.uniform(-decades, decades, (h, w - 1))
    gy = 10.0 ** rng.uniform(-decades, decades, (h - 1, w))
    # every unknown leaks to a 0 V rail (so no piece floats), some cells a lot
    leak = 10.0 ** rng.uniform(-1, 0, (h, w))
    leak += np.where(rng.random((h, w)) < 0.2, 10.0 ** rng.uniform(-decades, decades, (h, w)), 0)
    A, d = _system(unk, gx, gy, leak)
    return unk, d, gx, gy, A, float((d / leak).max())


@settings(deadline=None, max_examples=60)
@given(h=st.integers(1, 30), w=st.integers(1, 30), seed=st.integers(0, 2**16),
       holes=st.sampled_from([0.0, 0.1, 0.4]), decades=st.sampled_from([0.0, 1.0, 3.0]),
       leaf=st.sampled_from([1, 4, 9, 25, 60]))
def test_matches_superlu_entry_by_entry(h, w, seed, holes, decades, leaf):
    unk, d, gx, gy, A, dominance = _random_problem(h, w, seed, holes, decades)
    n = A.shape[0]
    b = np.random.default_rng(seed + 1).random(n)
    f = nd_factor(unk, d, gx, gy, leaf=leaf)
    assert f.shape == (n, n)
    x = f.solve(b)
    if n == 0:
        assert x.size == 0
        return
    ref = spla.spsolve(A, b)
    # an M-matrix and b >= 0: every entry to a small relative error, which
    # only the pivots' cancellation (diagonal over leak) can enlarge, in both
    assert (x > 0).all()
    np.testing.assert_allclose(x, ref, rtol=max(1e-12, 1e-14 * dominance))
    # the one-right-hand-side route (forward substitution fused, no inverses)
    y = nd_solve(unk, d, gx, gy, b, leaf=leaf)
    assert (y > 0).all()
    np.testing.assert_allclose(y, ref, rtol=max(1e-12, 1e-14 * dominance))


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("decades", [1.0, 3.0])
def test_large_fronts_match_superlu_entry_by_entry(seed, decades):
    """Fronts past BLAS_FRONT (the fused solve's Cholesky and rank-k update,
    the factor's inverses), over conductances spread through 2 or 6 decades:
    every entry to the same small relative error as the small fronts'."""
    from resistgrid.solvers.nested_dissection._frontal import BLAS_FRONT

    unk, d, gx, gy, A, dominance = _random_problem(150, 170, seed, 0.1, decades)
    b = np.random.default_rng(seed + 1).random(A.shape[0]) ** 4   # entries over decades
    f = nd_factor(unk, d, gx, gy)
    assert int(np.diff(f._fronts[0]).max()) > 3 * BLAS_FRONT
    ref = spla.spsolve(A, b)
    for x in (f.solve(b), nd_solve(unk, d, gx, gy, b, workers=2)):
        assert (x > 0).all()
        np.testing.assert_allclose(x, ref, rtol=max(1e-12, 1e-14 * dominance))


@settings(deadline=None, max_examples=15)
@given(seed=st.integers(0, 2**16), workers=st.integers(2, 5))
def test_threads_give_the_same_numbers(seed, workers):
    # fronts above the BLAS threshold and levels of many nodes are both hit
    unk, d, gx, gy, A, _ = _random_problem(90, 70, seed, 0.1, 1.0)
    b = np.random.default_rng(seed).random(A.shape[0])
    one = nd_factor(unk, d, gx, gy, workers=1)
    many = nd_factor(unk, d, gx, gy, workers=workers)
    assert np.array_equal(one._r[0], many._r[0])
    assert np.array_equal(one.solve(b), many.solve(b))
    assert np.array_equal(nd_solve(unk, d, gx, gy, b, workers=1),
                          nd_solve(unk, d, gx, gy, b, workers=workers))


def test_wall_separators():
    # full walls become separators with no unknowns, on fronts large enough
    # for the BLAS route (the wall row splits both halves of the first cut)
    keep = np.ones((131, 262), bool)
    keep[65, :] = False
    keep[:, 130] = False
    unk, d, gx, gy, A, _ = _random_problem(131, 262, 5, 0.05, 1.0, keep)
    b = np.random.default_rng(3).random(A.shape[0])
    ref = spla.spsolve(A, b)
    for x in (nd_factor(unk, d, gx, gy, workers=2).solve(b),
              nd_solve(unk, d, gx, gy, b, workers=2)):
        np.testing.assert_allclose(x, ref, rtol=1e-11)


def test_chain_is_linear_and_corners_are_exact():
    # a chain tied to 0 V at both ends carrying a unit current in at one end
    f = nd_factor(np.ones((1, 9), bool), np.full((1, 9), 2.0), np.ones((1, 8)), np.ones((0, 9)),
                  leaf=2)
    x = f.solve(np.eye(9)[0])
    np.testing.assert_allclose(x, np.arange(9, 0, -1) / 10, rtol=1e-14)
    empty = nd_factor(np.zeros((3, 4), bool), np.ones((3, 4)), np.ones((3, 3)), np.ones((2, 4)))
    assert empty.shape == (0, 0) and empty.solve(np.zeros(0)).size == 0


def test_goal_depth():
    unk = np.ones((3, 5), bool)
    unk[1, 1:4] = False
    seeds = np.zeros_like(unk)
    seeds[1, 0] = True
    assert goal_depth(unk, seeds) == 6     # around the block to (1, 4)
    assert goal_depth(unk, np.zeros_like(unk)) == -1


def test_underflow_falls_back_to_the_extended_substitutions():
    g = rg.gallery.corridor(1200)                   # u_1200 ~ 1e-686
    f = rg.solve_robust(g)
    # in the corridor order (LDL^T), whose factors the extended substitutions read
    assert f.info["factorization"] == "nested-dissection+ldl"
    assert np.isfinite(f.log_u[1, 1200])
    ref = rg.solve_robust(g, factorization="superlu")
    np.testing.assert_allclose(f.log_u, ref.log_u, rtol=1e-14)


def test_auto_choice(monkeypatch):
    import resistgrid.precision._solve as P

    grid = rg.gallery.boxes((30, 40))
    assert rg.solve_robust(grid).info["factorization"] == "nested-dissection"
    # deeper than the limit (mazes): LDL^T in the corridor order, whose
    # factors the extended substitutions read to any depth; SuperLU's own
    # order where the corridor order would fill in too much
    monkeypatch.setattr(P, "ND_DEPTH_LIMIT", 10)
    assert rg.solve_robust(grid).info["factorization"] == "ldl"
    monkeypatch.setattr(P, "ORDER_FILL", 1)
    assert rg.solve_robust(grid).info["factorization"] == "superlu"
    monkeypatch.undo()
    labels = np.pad(np.zeros((4, 4, 4), np.int8), 1, constant_values=1)
    labels[2, 2, 2] = rg.GOAL
    # 3-D: the multigrid levels, or the corridor order for a tree of long corridors
    assert rg.solve_robust(rg.Grid(labels)).info["factorization"] == "multigrid"
    monkeypatch.setattr(P, "MG_TORTUOSITY", 0)
    assert rg.solve_robust(rg.Grid(labels)).info["factorization"] == "ldl"


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_robust_potential_agrees_with_superlu(bc):
    grid = rg.gallery.boxes((60, 80), seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        a = rg.solve_robust(grid, bc=bc, factorization="nested-dissection", workers=2)
        b = rg.solve_robust(grid, bc=bc, factorization="superlu")
    fin = np.isfinite(b.log_u)
    np.testing.assert_array_equal(np.isfinite(a.log_u), fin)
    np.testing.assert_allclose(a.log_u[fin], b.log_u[fin], rtol=1e-12, atol=1e-12)
    # workers are capped at numba's threads (NUMBA_NUM_THREADS, the CPU count)
    import numba

    assert a.info["workers"] == min(2, numba.config.NUMBA_NUM_THREADS)


def test_factor_network_crops_to_the_unknowns():
    grid = rg.gallery.corridor(30, width=3, wall=4)
    net = rg.build_network(grid)
    f = factor_network(net)
    assert f.unknown.shape[0] < net.shape[0] and f.shape[0] == net.n_unknowns
    A, b = net.reduced_system()
    np.testing.assert_allclose(f.solve(b), spla.spsolve(A.tocsc(), b), rtol=1e-12)


def test_bad_factorization_options():
    g = rg.gallery.room(6)
    with pytest.raises(GridError, match="factorization must be one of 'auto'"):
        rg.solve_robust(g, factorization="cholmod")
    with pytest.raises(GridError, match="needs a 2-D grid without periodic axes"):
        rg.solve_robust(rg.Grid(g.labels, periodic=(False, True)),
                        factorization="nested-dissection")
    with pytest.raises(GridError, match="workers must be a positive integer"):
        rg.solve_robust(g, workers=0)


def test_concurrent_factorisations_agree():
    unk, d, gx, gy, A, _ = _random_problem(120, 90, 7, 0.1, 1.0)
    b = np.random.default_rng(0).random(A.shape[0])
    want = nd_factor(unk, d, gx, gy, workers=1).solve(b)
    out = [None] * 3

    def run(i):
        out[i] = nd_factor(unk, d, gx, gy, workers=2).solve(b)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for x in out:
        assert np.array_equal(x, want)


def test_too_large_is_refused_before_allocating(monkeypatch):
    import resistgrid._validation as v
    from resistgrid.exceptions import ProblemTooLargeError

    # room for the reduced system (~18 MB) but not for the factor (~50 MB)
    monkeypatch.setattr(v, "available_memory", lambda: 25 * 2**20)
    with pytest.raises(ProblemTooLargeError, match="nested-dissection factorisation"):
        rg.solve_robust(rg.gallery.room(300), factorization="nested-dissection")


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.integers(1, 12),
       st.sampled_from(["dirichlet", "neumann"]), st.sampled_from(["fixed", "open"]))
def test_the_dissection_reads_the_matrix_diagonal_without_assembling_it(seed, h, w, bc, wall):
    from resistgrid.solvers.nested_dissection._factorization import _diagonal
    from resistgrid.solvers.nested_dissection._tree import column_counts

    rng = np.random.default_rng(seed)
    labels = rng.choice([rg.FREE, rg.OBSTACLE, rg.SOURCE], size=(h, w), p=[0.7, 0.25, 0.05])
    labels[rng.integers(h), rng.integers(w)] = rg.GOAL
    probe = rg.Grid(labels.astype(np.int8))
    g = rg.Grid(labels.astype(np.int8), spacing=tuple(rng.uniform(0.3, 3.0, 2)),
                conductance=[rng.lognormal(0, 1, probe.pair_shape(a)) for a in range(2)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        net = rg.build_network(g, bc=bc, wall=wall)
    A, _ = net.reduced_system()
    diag = np.zeros(net.shape)
    diag[net.unknown] = A.diagonal()
    assert np.array_equal(_diagonal(net), diag)            # bit for bit
    colsum, rowsum_t = column_counts(net.unknown)
    assert np.array_equal(colsum[1:], np.cumsum(net.unknown, axis=0))
    assert np.array_equal(rowsum_t[1:], np.cumsum(net.unknown.T, axis=0))
    assert not colsum[0].any() and not rowsum_t[0].any()


def test_a_front_that_is_not_positive_definite_is_solved_by_lu():
    """The large fronts' Cholesky solve falls back to LU where a block is
    not positive definite: a five-point matrix whose diagonal (2) is below
    its row sums is indefinite and, here, well away from singular."""
    h = w = 90
    unk = np.ones((h, w), bool)
    gx, gy = np.ones((h, w - 1)), np.ones((h - 1, w))
    A, _ = _system(unk, gx, gy, np.zeros((h, w)))
    d = np.full((h, w), 2.0 + np.pi / 7)
    A = (A - sp.diags(A.diagonal()) + sp.diags(d.ravel())).tocsc()
    rhs = np.random.default_rng(3).random(h * w)
    ref = spla.spsolve(A, rhs)
    x = nd_solve(unk, d, gx, gy, rhs, leaf=25)
    assert np.abs(A @ x - rhs).max() < 1e-8 * np.abs(rhs).max() * np.abs(ref).max()
    np.testing.assert_allclose(x, ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())
