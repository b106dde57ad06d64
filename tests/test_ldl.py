"""The simplicial L D L^T factorisation in a given order, and the corridor
order that the robust solve gives it on mazes: against SuperLU, in float64
and in the extended range, and its refusals."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.exceptions import SolverError
from resistgrid.network import build_network
from resistgrid.precision import ORDER_FILL, corridor_order
from resistgrid.precision._extended import extended_lu_solve
from resistgrid.precision._field import goal_conductance
from resistgrid.solvers._direct import factorize
from resistgrid.solvers._ldl import LDLFactor
from resistgrid.solvers.nested_dissection import goal_order


def _m_matrix(rng, n, density):
    """A random symmetric M-matrix: negative couplings, a positive leak."""
    G = sp.random(n, n, density=density, random_state=rng,
                  data_rvs=lambda k: rng.uniform(0.1, 3, k))
    G = sp.triu(G, 1)
    G = G + G.T
    return (sp.diags(np.asarray(G.sum(axis=1)).ravel() + rng.uniform(0.01, 1, n)) - G).tocsr()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.sampled_from([0.02, 0.1, 0.4]))
def test_solves_random_m_matrices_in_any_order(seed, n, density):
    rng = np.random.default_rng(seed)
    A = _m_matrix(rng, n, density)
    order = rng.permutation(n)
    f = LDLFactor(A, order)
    b = rng.random(n)
    x = f.solve(b)
    ref = spla.spsolve(A.tocsc(), b)
    np.testing.assert_allclose(x, ref, rtol=1e-10, atol=0)
    B = rng.random((n, 3))
    np.testing.assert_allclose(f.solve(B), spla.spsolve(A.tocsc(), B).reshape(n, 3), rtol=1e-10)
    # L D L^T rebuilt from its parts is P A P^T
    L = sp.csc_matrix((f.data, f.indices, f.indptr), shape=(n, n)) + sp.eye(n)
    P = A[order][:, order].toarray()
    np.testing.assert_allclose((L @ sp.diags(f.diagonal) @ L.T).toarray(), P,
                               atol=1e-12 * abs(P).max())
    assert (f.data <= 0).all() and (f.diagonal > 0).all()       # the M-matrix signs
    # the extended-range substitutions agree with SuperLU's (ln x, absolutely)
    ext = extended_lu_solve(f, b)
    np.testing.assert_allclose(ext, extended_lu_solve(factorize(A, 2), b), rtol=0, atol=1e-12)


def test_a_matrix_that_is_not_positive_definite_is_refused():
    A = sp.csr_matrix(np.array([[1.0, -2.0], [-2.0, 1.0]]))
    with pytest.raises(SolverError, match="not positive"):
        LDLFactor(A, np.array([0, 1]))


def test_the_corridor_order_of_a_maze_and_its_refusal_on_open_space():
    net = build_network(rg.gallery.maze(20, seed=3))
    seeds = net.unknown & (goal_conductance(net).reshape(net.shape) > 0)
    order = corridor_order(net, seeds)
    assert np.array_equal(np.sort(order), np.arange(net.n_unknowns))
    # farthest first: the steps from the goal never increase along the order
    _, hops = goal_order(net.unknown, seeds)
    steps = hops[np.flatnonzero(net.unknown.ravel())][order]
    assert (np.diff(steps) <= 0).all() and steps[-1] == 0
    A, _ = net.reduced_system()
    f = LDLFactor.within(A, order, ORDER_FILL * net.n_unknowns)
    assert f is not None and f.nnz <= 6 * net.n_unknowns         # a 1-cell-corridor maze
    # open space fills in like a band: refused within the budget
    open_net = build_network(rg.gallery.boxes((120, 120), fraction=0.05))
    seeds = open_net.unknown & (goal_conductance(open_net).reshape(open_net.shape) > 0)
    A, _ = open_net.reduced_system()
    order = corridor_order(open_net, seeds)
    assert LDLFactor.within(A, order, ORDER_FILL * open_net.n_unknowns) is None
    with pytest.raises(SolverError, match="max_fill"):
        LDLFactor(A, order, max_fill=10)


@pytest.mark.parametrize("grid", [rg.gallery.maze(80, seed=0), rg.gallery.maze(12, ndim=3, seed=1),
                                  rg.gallery.maze(30, corridor=3, seed=2)],
                         ids=["maze 161^2", "maze 25^3", "maze 121^2, 3-wide"])
def test_mazes_take_the_corridor_order_and_agree_with_superlu(grid):
    f = rg.solve_robust(grid)
    # beyond the dissection's depth limit, or after its solve fell below float64's range
    assert f.info["factorization"] in ("ldl", "nested-dissection+ldl")
    ref = rg.solve_robust(grid, factorization="superlu")
    fin = np.isfinite(ref.log_u)
    np.testing.assert_array_equal(np.isfinite(f.log_u), fin)
    # far below float64's range (1e-2785 on the 161^2 maze), relative in ln u
    np.testing.assert_allclose(f.log_u[fin], ref.log_u[fin], rtol=1e-12, atol=1e-12)
    # the factor serves later direct solves of the same network
    phi = rg.solve(grid, method="direct", network=f.network).phi
    np.testing.assert_allclose(phi, rg.solve(grid, method="direct").phi, atol=1e-12)


def test_a_corridor_factor_whose_fill_underflows_is_left_to_superlu():
    """With the goal in the middle of a 161^2 maze of 1-cell corridors, some
    fill joins two cells along a chain of thousands eliminated before them
    and underflows: the extended substitutions could not read it exactly,
    so SuperLU's order serves, to the same ln u."""
    from resistgrid.precision._extended import coefficients_in_range
    from resistgrid.precision._solve import _corridor_factor

    g = rg.gallery.maze(80, seed=0)
    g = g.with_goals([(81, 81)])
    net = build_network(g)
    A, _ = net.reduced_system()
    seeds = net.unknown & (goal_conductance(net).reshape(net.shape) > 0)
    raw = LDLFactor(A, corridor_order(net, seeds))
    # entries that underflowed to 0, or below what the extended arithmetic reads
    assert not (raw.data.all() and coefficients_in_range(raw.data))
    assert _corridor_factor(net, A, seeds) is None
    f = rg.solve_robust(g)
    assert f.info["factorization"] == "superlu" and f.levels == 1
    corner = rg.solve_robust(rg.gallery.maze(80, seed=0))          # goal at (1, 1)
    assert corner.info["factorization"] == "ldl" and corner.levels == 1
