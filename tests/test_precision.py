"""The precision-robust potential ln u against analytic decay rates, an
independent float64 solve, threshold independence, and the promise that the
streamline from every goal-connected cell reaches the goal."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.connectivity import goal_connected
from resistgrid.paths import has_descent, valid_cells
from resistgrid.precision import level_scheme


def _complementary(grid):
    """u solved directly in float64: goal 1 V, obstacles and wall 0 V."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        return rg.solve(grid, method="direct", high=0.0, low=1.0)


@pytest.mark.parametrize("length, factorization", [
    (50, "auto"), (400, "nested-dissection"), (1200, "auto")])
def test_one_cell_corridor_matches_the_analytic_decay(length, factorization):
    # 4 u_j = u_{j-1} + u_{j+1}, u = 1 at the goal (column 1), 0 at the end wall:
    # u_j = sinh(lam (L + 1 - j)) / sinh(lam L), cosh(lam) = 2; u_400 ~ 1e-229 is
    # still float64 for the nested dissection, u_1200 ~ 1e-686 needs the extended route
    g = rg.gallery.corridor(length)
    f = rg.solve_robust(g, factorization=factorization)
    assert f.info["factorization"] == ("nested-dissection+ldl" if length > 600
                                       else "nested-dissection")
    lam = np.arccosh(2.0)
    j = np.arange(1, length + 1)
    exact = (np.log(-np.expm1(-2 * lam * (length + 1 - j))) + lam * (length + 1 - j)
             - np.log(-np.expm1(-2 * lam * length)) - lam * length)
    np.testing.assert_allclose(f.log_u[1, 1:length + 1], exact, rtol=1e-12, atol=1e-12)
    assert f.relative_residual < 1e-12
    if length > 600:
        assert np.isfinite(f.log_u[1, length])
        lv = rg.solve_robust(g, scheme="levels")
        assert lv.levels > 1
        np.testing.assert_allclose(lv.log_u[1, 1:length + 1], exact, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("width, ratio", [(3, 0.473), (5, 0.599)])
def test_wider_corridors_decay_by_the_measured_factor(width, ratio):
    f = rg.solve_robust(rg.gallery.corridor(400, width=width))
    mid = 1 + width // 2
    rates = np.exp(np.diff(f.log_u[mid, 100:300]))
    np.testing.assert_allclose(rates, ratio, atol=5e-4)


def test_three_dimensional_corridor():
    # 6 u_j = u_{j-1} + u_{j+1}: ratio 3 - sqrt(8) per cell
    lab = np.full((3, 3, 700), rg.OBSTACLE, dtype=np.int8)
    lab[1, 1, 1:-1] = rg.FREE
    lab[1, 1, 1] = rg.GOAL
    f = rg.solve_robust(rg.Grid(lab))
    assert rg.solve_robust(rg.Grid(lab), scheme="levels").levels > 1
    np.testing.assert_allclose(np.exp(np.diff(f.log_u[1, 1, 10:600])), 3 - np.sqrt(8),
                               rtol=1e-9)


def test_agrees_with_a_float64_solve_where_u_is_representable():
    g = rg.gallery.maze(30, seed=2)
    f = rg.solve_robust(g)
    u = _complementary(g).phi
    ok = np.isfinite(f.log_u) & (u > 1e-250)
    assert ok.sum() > 100
    np.testing.assert_allclose(np.exp(f.log_u[ok]), u[ok], rtol=1e-10)
    assert f.log10_u[np.isfinite(f.log_u)].min() < -400  # and it goes on below underflow


def test_threshold_does_not_change_the_result():
    g = rg.gallery.maze(30, seed=2)
    a = rg.solve_robust(g, threshold=1e-200, scheme="levels")
    b = rg.solve_robust(g, threshold=1e-60, scheme="levels")
    assert b.levels > a.levels
    fin = np.isfinite(a.log_u)
    np.testing.assert_array_equal(fin, np.isfinite(b.log_u))
    np.testing.assert_allclose(a.log_u[fin], b.log_u[fin], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("grid", [
    rg.gallery.maze(30, seed=2),
    rg.gallery.maze(24, seed=5).replace(periodic=(True, False)),
    rg.gallery.boxes((40, 50)),
    rg.gallery.u_trap(33),
])
@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_extended_scheme_matches_the_level_scheme(grid, bc):
    # two independent routes below float64's range: one factorisation with
    # extended-exponent substitutions, and a float64 factorisation per level
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        ext = rg.solve_robust(grid, bc=bc)
        lev = rg.solve_robust(grid, bc=bc, scheme="levels")
    assert ext.levels == 1
    fin = np.isfinite(lev.log_u)
    np.testing.assert_array_equal(np.isfinite(ext.log_u), fin)
    np.testing.assert_allclose(ext.log_u[fin], lev.log_u[fin], rtol=1e-12, atol=1e-10)
    assert ext.relative_residual < 1e-12


def test_bad_scheme():
    with pytest.raises(rg.GridError, match="scheme"):
        rg.solve_robust(rg.gallery.corridor(5), scheme="fast")


def test_phi_view_and_cells_without_a_path():
    lab = np.zeros((6, 10), dtype=np.int8)
    lab[:, 5] = rg.OBSTACLE
    lab[2, 1] = rg.GOAL
    f = rg.solve_robust(rg.Grid(lab))
    assert np.all(f.log_u[:, 6:] == -np.inf) and np.all(f.phi[:, 6:] == 1.0)
    assert f.log_u[2, 1] == 0.0 and f.phi[2, 1] == 0.0
    ref = rg.solve(rg.Grid(lab), method="direct")
    np.testing.assert_allclose(f.phi, ref.phi, atol=1e-14)
    assert "RobustField" in repr(f)


def test_level_scheme_on_a_chain_reaches_far_below_underflow():
    # a 1-D chain with a leak to ground at every node: u_j = r^j, far below 1e-308
    n = 3000
    leak = 2.0  # diag 4, off-diagonals -1: ratio 2 - sqrt 3
    import scipy.sparse as sp

    A = sp.diags([-np.ones(n - 1), np.full(n, 2.0 + leak), -np.ones(n - 1)], [-1, 0, 1])
    b = np.zeros(n)
    b[0] = 1.0
    from scipy.sparse.linalg import spsolve

    x = spsolve(A.tocsc(), b)
    L, sizes = level_scheme(A, x, np.ones(n, dtype=bool), 1e-200)
    assert len(sizes) > 5
    r = 2 - np.sqrt(3)
    np.testing.assert_allclose(np.diff(L[10:2900]), np.log(r), rtol=1e-10)


@pytest.mark.parametrize("bad", [0.0, 1.0, -1e-10, np.nan, "x"])
def test_bad_threshold(bad):
    with pytest.raises(rg.GridError, match="threshold"):
        rg.solve_robust(rg.gallery.corridor(5), threshold=bad)


def test_network_mismatch_is_refused():
    g = rg.gallery.corridor(5)
    net = rg.build_network(g, bc="dirichlet")
    with pytest.raises(rg.GridError, match="network was built"):
        rg.solve_robust(g, bc="neumann", network=net)


# --- the valid-cell fraction: every goal-connected cell reaches the goal -------------------
def _goal_near_centre(grid):
    """The free cell of the largest 4-connected free region nearest the map centre."""
    from scipy import ndimage

    lab, _ = ndimage.label(grid.free)
    big = np.bincount(lab[lab > 0]).argmax()
    cells = np.argwhere(lab == big)
    centre = (np.array(grid.shape) - 1) / 2
    return tuple(int(v) for v in cells[np.argmin(((cells - centre) ** 2).sum(axis=1))])


def _three_forms(grid):
    f = rg.solve(grid, method="direct")
    u = _complementary(grid)
    r = rg.solve_robust(grid)
    return f, u, r


@pytest.mark.maps
@pytest.mark.parametrize("name", ["maze-32-32-2", "room-32-32-4", "random-32-32-10"])
def test_every_cell_of_the_small_maps_is_valid(maps_dir, name):
    g = rg.load_map(maps_dir / "movingai" / f"{name}.map")
    g = g.with_goals([_goal_near_centre(g)])
    f, u, r = _three_forms(g)
    conn = goal_connected(r.network)
    vr = valid_cells(r)
    assert vr.size == conn.sum() and vr.all()
    assert has_descent(r)[conn].all()
    # the float64 forms are measured, not required; phi loses cells on the maze
    vf = valid_cells(f, robust=False)
    if name == "maze-32-32-2":
        assert vf.mean() < 0.9
    # u itself stays representable on 32x32 maps (it only underflows after ~500 cells)
    assert valid_cells(u).all()
    # the default ("auto") streamline falls back to the robust form and reaches too
    cells = np.argwhere(conn)[::17]
    assert all(rg.streamline(f, tuple(c)).reached for c in cells)


@pytest.mark.slow
def test_every_cell_of_a_161_maze_with_one_cell_corridors_is_valid():
    g = rg.gallery.maze(80, seed=0)  # 161 x 161, paths of thousands of cells
    f, u, r = _three_forms(g)
    assert r.log10_u[np.isfinite(r.log_u)].min() < -2000
    vr = valid_cells(r)
    assert vr.size == goal_connected(r.network).sum() == 12798 and vr.all()
    assert valid_cells(f).mean() < 0.05 and valid_cells(u).mean() < 0.2


@pytest.mark.parametrize("symmetric", [True, False])
def test_extended_solve_on_a_leaky_chain_far_below_underflow(symmetric):
    # u_j = r^j with r = 2 - sqrt 3 exactly in the infinite chain: e^(-1.317 j),
    # 10^-1700 at the end, with both back substitutions
    import scipy.sparse as sp

    from resistgrid.precision._extended import extended_lu_solve
    from resistgrid.solvers._direct import factorize

    n = 3000
    A = sp.diags([-np.ones(n - 1), np.full(n, 4.0), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    b = np.zeros(n)
    b[0] = 1.0
    L = extended_lu_solve(factorize(A, 1), b, symmetric=symmetric)
    assert np.isfinite(L).all() and L[-1] < -3900
    np.testing.assert_allclose(np.diff(L[10:2900]), np.log(2 - np.sqrt(3)), rtol=1e-10)
    # where float64 still holds u, the same numbers as the plain solve
    x = sp.linalg.spsolve(A.tocsc(), b)
    ok = x > 1e-300
    np.testing.assert_allclose(np.exp(L[ok]), x[ok], rtol=1e-12)


def test_extreme_conductance_ratios_fall_back_to_the_level_scheme():
    # a 1e-130 S link puts factor entries beyond the extended arithmetic's
    # coefficient range: the level scheme answers instead
    from resistgrid.precision._extended import extended_lu_solve
    from resistgrid.solvers._direct import factorize

    grid = rg.gallery.corridor(300)
    g = [c.copy() for c in rg.circuit_conductances(grid)]
    g[1][1, 150] = 1e-130
    net = rg.build_network(grid, conductances=tuple(g))
    A, _ = net.reduced_system()
    assert extended_lu_solve(factorize(A, 2), np.ones(A.shape[0])) is None
    f = rg.solve_robust(grid, network=net)
    assert f.levels > 1
    assert np.isfinite(f.log_u[1, 1:301]).all()
    # the fallback left SuperLU's factors on the network (the corridor order's
    # hold the same out-of-range entry), which the second call's first level
    # reuses: the two first levels differ in the last bits
    lev = rg.solve_robust(grid, network=net, scheme="levels")
    assert f.info["factorization"] == "nested-dissection+superlu"
    assert lev.info["factorization"] == "superlu"
    np.testing.assert_array_equal(np.isfinite(f.log_u), np.isfinite(lev.log_u))
    fin = np.isfinite(f.log_u)
    np.testing.assert_allclose(f.log_u[fin], lev.log_u[fin], rtol=1e-13)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["dirichlet", "neumann"]),
       st.tuples(st.integers(3, 40), st.integers(3, 40)))
def test_extended_and_level_schemes_agree_on_random_circuits(seed, bc, shape):
    rng = np.random.default_rng(seed)
    labels = rng.choice([0, 0, 0, 0, 1], size=shape).astype(np.int8)
    labels.flat[rng.integers(labels.size)] = rg.GOAL
    grid = rg.Grid(labels)
    # conductances over six decades, as a badly matched resistor grid would have
    cond = tuple(c * 10.0 ** rng.uniform(-3, 3, c.shape)
                 for c in rg.circuit_conductances(grid, bc=bc))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        net = rg.build_network(grid, bc=bc, conductances=cond)
    ext = rg.solve_robust(grid, bc=bc, network=net)
    lev = rg.solve_robust(grid, bc=bc, network=net, scheme="levels", threshold=1e-30,
                          factorization="superlu")
    assert ext.info["factorization"] == "nested-dissection"
    assert lev.info["factorization"] == "superlu"
    fin = np.isfinite(lev.log_u)
    np.testing.assert_array_equal(np.isfinite(ext.log_u), fin)
    np.testing.assert_allclose(ext.log_u[fin], lev.log_u[fin], rtol=1e-11, atol=1e-10)
    # these circuits stay inside float64, so solve_robust answers with one
    # float64 solve; the extended substitutions on the same factors agree
    unk = net.unknown
    if unk.any():
        from resistgrid.precision._extended import extended_lu_solve
        from resistgrid.precision._field import goal_conductance

        L = extended_lu_solve(net.cache.lu, goal_conductance(net)[unk.ravel()])
        if L is not None:
            ok = fin[unk]
            np.testing.assert_allclose(L[ok], lev.log_u[unk][ok], rtol=1e-11, atol=1e-10)


def test_float64_suffices_on_shallow_grids_and_the_extended_route_agrees():
    # a 40^2 box map bottoms out far above float64's underflow: the first
    # (float64) solve is the answer, and the extended substitutions give the
    # same numbers
    from resistgrid.precision._extended import extended_lu_solve
    from resistgrid.precision._field import goal_conductance

    grid = rg.gallery.boxes((40, 50))
    f = rg.solve_robust(grid)
    assert f.levels == 1 and f.level_sizes == [f.network.n_unknowns]
    fin = np.isfinite(f.log_u)
    assert f.log10_u[fin].min() > -280
    # the first solve is the nested dissection's, the extended one SuperLU's
    assert f.info["factorization"] == "nested-dissection"
    from resistgrid.solvers._direct import factorize

    unk = f.network.unknown
    lu = factorize(f.network.reduced_system()[0], 2)
    L = extended_lu_solve(lu, goal_conductance(f.network)[unk.ravel()])
    np.testing.assert_allclose(L[fin[unk]], f.log_u[unk][fin[unk]], rtol=1e-13, atol=1e-12)


def test_coefficient_range_check():
    from resistgrid.precision._extended import _in_range

    assert _in_range(np.array([0.0, 1.0, -3.0, 1e-100]))
    assert _in_range(np.zeros(3)) and _in_range(np.zeros(0))
    assert not _in_range(np.array([1.0, 1e-130]))
    assert not _in_range(np.array([1.0, 1e40]))
    assert not _in_range(np.array([1.0, np.nan, 2.0]))
    assert not _in_range(np.array([np.inf, 1.0]))


def test_level_scheme_names_a_malformed_argument():
    import scipy.sparse as sp

    A = sp.diags([2.0] * 5).tocsr()
    ok = np.ones(5, bool)
    with pytest.raises(rg.ParameterError, match="candidates a boolean mask of its length"):
        level_scheme(A, np.ones(3), ok, 1e-12)
    with pytest.raises(rg.ParameterError, match="candidates a boolean mask"):
        level_scheme(A, np.ones(5), np.ones(5), 1e-12)
    with pytest.raises(rg.ParameterError, match="threshold"):
        level_scheme(A, np.ones(5), ok, -1.0)
    with pytest.raises(rg.ParameterError, match=r"A must be a sparse 5 x 5 matrix"):
        level_scheme(np.eye(5), np.ones(5), ok, 1e-12)
    log_u, sizes = level_scheme(A, np.full(5, 0.5), ok, 1e-12)   # every cell above: one level
    assert sizes == [5] and np.allclose(log_u, np.log(0.5))
