"""Physical laws of the resistor grid, checked on random n-D problems.

Every property here is a statement about the circuit that holds whatever the
code does internally: the maximum principle, superposition, reciprocity,
Kirchhoff's current law, Tellegen's theorem and Thomson's principle, the
grid's symmetries, and agreement of every solver with the sparse direct
solve and with an independent dense reference assembled from the labels.
Problems are random 1-D to 3-D grids with obstacles, goals, sources,
periodic axes, anisotropic spacing and heterogeneous conductances, under
Dirichlet, Neumann and mixed (k-blended, open-wall) boundary conditions.
"""

from __future__ import annotations

import dataclasses
import warnings

import _bounds as bd
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

import resistgrid as rg
from resistgrid.solvers._direct import solve_direct

# the optional "petsc" method has its own tests (tests/test_petsc.py), under MPI too
ITERATIVE = tuple(m for m in rg.solvers.METHODS if m not in ("auto", "direct", "petsc"))


# -- random problems ----------------------------------------------------------------
@dataclasses.dataclass
class Problem:
    grid: rg.Grid
    bc: str
    wall: str
    high: float
    low: float

    def network(self, **changes) -> rg.Network:
        grid = changes.pop("grid", self.grid)
        opts = dict(bc=self.bc, wall=self.wall, high=self.high, low=self.low)
        opts.update(changes)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rg.FlatFieldWarning)
            return rg.build_network(grid, **opts)

    def solve(self, grid=None, **kw) -> rg.Field:
        opts = dict(bc=self.bc, wall=self.wall, high=self.high, low=self.low, method="direct")
        opts.update(kw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rg.FlatFieldWarning)
            return rg.solve(self.grid if grid is None else grid, **opts)


@st.composite
def problems(draw, *, max_cells=180, max_side=8, bcs=("dirichlet", "neumann"),
             heterogeneous=True, periodic=True):
    """A random labelled grid of 1 to 3 axes with at least one goal."""
    nd = draw(st.integers(1, 3))
    side_cap = max_side if nd > 1 else max(max_side, 24)
    shape = []
    for _ in range(nd):
        room = max_cells // max(int(np.prod(shape)) if shape else 1, 1)
        shape.append(draw(st.sampled_from(range(1, max(1, min(side_cap, room)) + 1))))
    shape = tuple(shape)
    per = tuple(draw(st.booleans()) if periodic else False for _ in range(nd))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    p_obs = draw(st.sampled_from([0.0, 0.15, 0.35, 0.5]))
    p_src = draw(st.sampled_from([0.0, 0.05, 0.1]))
    u = rng.random(shape)
    labels = np.where(u < p_obs, rg.OBSTACLE, rg.FREE).astype(np.int8)
    labels[(u >= p_obs) & (u < p_obs + p_src)] = rg.SOURCE
    n_goals = draw(st.integers(1, 3))
    flat = rng.choice(labels.size, size=min(n_goals, labels.size), replace=False)
    labels.flat[flat] = rg.GOAL
    spacing = tuple(draw(st.sampled_from([1.0, 0.5, 2.0, 0.3])) for _ in range(nd))
    if heterogeneous and draw(st.booleans()):
        g = rg.Grid(labels, periodic=per)
        cond = tuple(np.exp(rng.normal(0.0, 0.7, g.pair_shape(a))) for a in range(nd))
    else:
        cond = draw(st.sampled_from([1.0, 1e-3, 47.0]))
    grid = rg.Grid(labels, periodic=per, spacing=spacing, conductance=cond)
    bc = draw(st.sampled_from(bcs))
    wall = draw(st.sampled_from(["fixed", "open"]))
    low = draw(st.sampled_from([0.0, -1.5, 0.25]))
    high = low + draw(st.sampled_from([1.0, 3.3, 1e-3]))
    return Problem(grid, bc, wall, high, low)


# -- an independent dense reference ----------------------------------------------
def reference_circuit(p: Problem):
    """Dense Laplacian of every cell plus a wall rail, built from the labels.

    Returns ``(L, inj, fixed, vfix)`` for the cells only: ``L`` (N x N) with the
    wall folded into the diagonal, ``inj`` the current the wall rail pushes into
    each cell when all cells are at 0 V, and the fixed mask and voltages.
    """
    grid = p.grid
    labels = grid.labels
    n = labels.size
    idx = np.arange(n).reshape(labels.shape)
    h = np.asarray(grid.spacing)
    L = np.zeros((n, n))
    inj = np.zeros(n)
    obstacle = labels == rg.OBSTACLE
    for a in range(grid.ndim):
        scale = np.prod(h) / h[a] ** 2
        if isinstance(grid.conductance, float):
            g = np.full(grid.pair_shape(a), grid.conductance * scale)
        else:
            g = grid.conductance[a] * scale
        if grid.periodic[a]:
            lo, hi = idx, np.roll(idx, -1, axis=a)
            olo, ohi = obstacle, np.roll(obstacle, -1, axis=a)
        else:
            m = labels.shape[a]
            lo, hi = np.take(idx, range(m - 1), axis=a), np.take(idx, range(1, m), axis=a)
            olo = np.take(obstacle, range(m - 1), axis=a)
            ohi = np.take(obstacle, range(1, m), axis=a)
        if p.bc == "neumann":
            g = np.where(olo | ohi, 0.0, g)
        for i, j, w in zip(lo.ravel(), hi.ravel(), g.ravel()):
            if i == j:
                continue
            L[i, i] += w
            L[j, j] += w
            L[i, j] -= w
            L[j, i] -= w
        if not grid.periodic[a] and p.wall == "fixed":
            w = grid.conductance_scale * scale
            for face in (0, labels.shape[a] - 1):
                cells = np.take(idx, [face], axis=a).ravel()
                if p.bc == "neumann":
                    cells = cells[~obstacle.ravel()[cells]]
                np.add.at(L, (cells, cells), w)
                np.add.at(inj, cells, w * p.high)
    fixed = (labels != rg.FREE).ravel()
    vfix = np.where(labels.ravel() == rg.GOAL, p.low, p.high) * fixed
    return L, inj, fixed, vfix


def reference_phi(p: Problem) -> np.ndarray:
    """Potential by a dense solve of the reference circuit (floating cells at high)."""
    L, inj, fixed, vfix = reference_circuit(p)
    free = ~fixed
    # anchored free cells: connected (through free cells) to a fixed cell or the wall
    off = (L != 0) & ~np.eye(L.shape[0], dtype=bool)
    sub = off[np.ix_(free, free)]
    ncomp, comp = connected_components(sp.csr_matrix(sub), directed=False)
    touches = (np.abs(L[np.ix_(free, fixed)]).sum(axis=1) > 0) | (inj[free] > 0)
    anchored_comp = np.bincount(comp, weights=touches, minlength=ncomp) > 0
    unk = np.flatnonzero(free)[anchored_comp[comp]]
    phi = np.where(fixed, vfix, p.high)
    if unk.size:
        rhs = inj[unk] - L[np.ix_(unk, np.flatnonzero(fixed))] @ vfix[fixed]
        phi[unk] = np.linalg.solve(L[np.ix_(unk, unk)], rhs)
    return phi.reshape(p.grid.shape)


def neighbour_range(net: rg.Network, phi: np.ndarray):
    """Lowest and highest voltage among each cell's conducting neighbours and rails."""
    n = net.size
    lo_v = np.full(n, np.inf)
    hi_v = np.full(n, -np.inf)
    flat = phi.ravel()
    for _a, i, j, _g in net.edges():
        for me, other in ((i, j), (j, i)):
            np.minimum.at(lo_v, me, flat[other])
            np.maximum.at(hi_v, me, flat[other])
    for a, pair in enumerate(net.g_wall):
        if pair is None:
            continue
        for face, gw in zip((0, net.shape[a] - 1), pair):
            cells = np.take(np.arange(n).reshape(net.shape), [face], axis=a).ravel()
            on = cells[gw.ravel() > 0]
            np.minimum.at(lo_v, on, net.v_wall)
            np.maximum.at(hi_v, on, net.v_wall)
    return lo_v.reshape(net.shape), hi_v.reshape(net.shape)


# -- the direct solve against the dense reference ------------------------------
@settings(max_examples=120)
@given(problems())
def test_direct_solve_matches_dense_reference(p):
    f = p.solve()
    ref = reference_phi(p)
    # two backward-stable solves of one circuit (the dense one with the wall folded
    # into the same matrix): bound 3 of tests/_bounds.py
    np.testing.assert_allclose(f.phi, ref, rtol=0, atol=bd.voltage_bound(f.network))


# -- maximum principle ----------------------------------------------------------
@settings(max_examples=120)
@given(problems())
def test_maximum_principle(p):
    f = p.solve()
    net = f.network
    # the exact solution obeys both principles exactly; the computed one is within
    # bound 3 of it at every node, so comparisons between nodes are off by twice that
    eps = 2 * bd.voltage_bound(net, solves=1)
    # global: every voltage lies between the rails
    assert np.all(f.phi >= p.low - eps) and np.all(f.phi <= p.high + eps)
    # local: an unknown node is a weighted mean of its neighbours, so it is never a
    # strict extremum of its neighbourhood (no local minima in free space)
    lo_v, hi_v = neighbour_range(net, f.phi)
    unk = net.unknown
    assert np.all(f.phi[unk] >= lo_v[unk] - eps)
    assert np.all(f.phi[unk] <= hi_v[unk] + eps)
    # fixed nodes sit exactly on their rail, floating cells at the high rail
    assert np.array_equal(f.phi[p.grid.goals], np.full(int(p.grid.goals.sum()), p.low))
    assert np.all(f.phi[p.grid.sources | p.grid.obstacles | f.floating] == p.high)


@settings(max_examples=60)
@given(problems(bcs=("dirichlet",)), st.data())
def test_comparison_principle(p, data):
    """More goals can only lower the potential; more Dirichlet obstacles only raise it."""
    base = p.solve().phi
    free = np.argwhere(p.grid.labels == rg.FREE)
    if len(free) == 0:
        return
    k = data.draw(st.integers(0, len(free) - 1))
    cell = tuple(free[k])
    base_err = bd.voltage_bound(p.network(), solves=1)
    g_lower = p.grid.with_goals([cell])
    lower = p.solve(g_lower).phi
    assert np.all(lower <= base + base_err + bd.voltage_bound(p.network(grid=g_lower), solves=1))
    mask = np.zeros(p.grid.shape, bool)
    mask[cell] = True
    g_higher = p.grid.with_obstacles(mask)
    higher = p.solve(g_higher).phi
    assert np.all(higher >= base - base_err - bd.voltage_bound(p.network(grid=g_higher), solves=1))


# -- superposition -------------------------------------------------------------
@settings(max_examples=80)
@given(problems())
def test_rails_are_affine(p):
    """phi(high, low) = low + (high - low) phi(1, 0): the rails enter linearly."""
    unit = p.solve(high=1.0, low=0.0).phi
    f = p.solve()
    span = p.high - p.low
    # each solve within bound 3 of its exact voltages; then the affine map's rounding
    atol = (span * bd.voltage_bound(p.network(high=1.0, low=0.0), solves=1)
            + bd.voltage_bound(f.network, solves=1) + 3 * bd.EPS * bd.circuit_scale(f.network)[1])
    np.testing.assert_allclose(f.phi, p.low + span * unit, rtol=0, atol=atol)


@settings(max_examples=80)
@given(problems(), st.integers(0, 2**32 - 1))
def test_superposition_of_source_sets(p, seed):
    """Two sets of source voltages (fixed nodes and wall rail) add: A x = b1 + b2."""
    rng = np.random.default_rng(seed)
    net = p.network()
    if net.n_unknowns == 0:
        return
    fixed = net.fixed

    def variant(vf, vw):
        return dataclasses.replace(net, v_fixed=np.where(fixed, vf, 0.0), v_wall=float(vw),
                                   cache=rg.network.SolverCache())

    v1, v2 = rng.normal(size=net.shape), rng.normal(size=net.shape)
    w1, w2 = rng.normal(), rng.normal()
    n1, n2, n12 = variant(v1, w1), variant(v2, w2), variant(v1 + v2, w1 + w2)
    (A1, b1), (A2, b2), (A12, b12) = n1.reduced_system(), n2.reduced_system(), n12.reduced_system()
    assert (A1 != A12).nnz == 0 and (A2 != A12).nnz == 0
    np.testing.assert_allclose(b1 + b2, b12, rtol=1e-12, atol=1e-12 * np.abs(b12).max())
    # b1 + b2 and b12 are each sums of at most m terms (bound 1)
    g, _, m = bd.circuit_scale(n12)
    vmax = max(float(np.abs(v).max()) for v in (v1, v2, v1 + v2)) + abs(w1) + abs(w2)
    np.testing.assert_allclose(b1 + b2, b12, rtol=0, atol=3 * m * bd.EPS * m * g * vmax)
    x = [rg.solvers.solve_network(n, method="direct")[0][net.unknown] for n in (n1, n2, n12)]
    atol = sum(bd.voltage_bound(n, solves=1) for n in (n1, n2, n12))
    np.testing.assert_allclose(x[0] + x[1], x[2], rtol=0, atol=atol)


# -- reciprocity ----------------------------------------------------------------
@settings(max_examples=80)
@given(problems(), st.data())
def test_reciprocity(p, data):
    """Every fixed node grounded: a unit current at i gives at j the voltage that a
    unit current at j gives at i, since (A^-1)_ij = (A^-1)_ji."""
    net = p.network()
    nu = net.n_unknowns
    if nu == 0:
        return
    A, _ = net.reduced_system()
    i = data.draw(st.integers(0, nu - 1))
    j = data.draw(st.integers(0, nu - 1))
    ei, ej = np.zeros(nu), np.zeros(nu)
    ei[i] = 1.0
    ej[j] = 1.0
    xi, _ = solve_direct(A, ei, cache=None, ndim=net.ndim)
    xj, _ = solve_direct(A, ej, cache=None, ndim=net.ndim)
    g, _, m = bd.circuit_scale(net)
    err = bd.unit_solve_bound(A, m, g)  # bound 2 then 3, for each unit solve
    assert abs(xi[j] - xj[i]) <= 2 * err
    # the transfer resistance is positive and at most either driving-point resistance
    assert xi[i] > 0 and xj[j] > 0
    assert -err <= xi[j] <= min(xi[i], xj[j]) + 2 * err
    # an independent factorisation agrees
    yj = spla.spsolve(A.tocsc(), ej)
    np.testing.assert_allclose(yj, xj, rtol=0, atol=2 * err)


@settings(max_examples=60)
@given(problems())
def test_reduced_system_is_the_reference_laplacian(p):
    """A is the symmetric Kirchhoff matrix of the unknowns, as assembled by hand."""
    net = p.network()
    A, b = net.reduced_system()
    assert (A - A.T).nnz == 0 or abs(A - A.T).max() == 0
    L, inj, fixed, vfix = reference_circuit(p)
    unk = np.flatnonzero(net.unknown.ravel())
    g, vmax, m = bd.circuit_scale(net)
    np.testing.assert_allclose(A.toarray(), L[np.ix_(unk, unk)], rtol=0,
                               atol=bd.assembly_bound(m, g))
    b_ref = inj[unk] - L[np.ix_(unk, np.flatnonzero(fixed))] @ vfix[fixed]
    np.testing.assert_allclose(b, b_ref, rtol=0, atol=bd.assembly_bound(m, g) * vmax)


# -- Kirchhoff, Tellegen, Thomson ---------------------------------------------------
_ONE_GOAL_CELL = Problem(rg.Grid(np.array([rg.GOAL], np.int8), conductance=1e-3), "dirichlet",
                         "fixed", -1.499, -1.5)


@settings(max_examples=80)
@given(problems())
@example(_ONE_GOAL_CELL)  # no edge, no unknown: only the wall link carries current
def test_kirchhoff_tellegen_thomson(p):
    f = p.solve()
    net = f.network
    g, vmax, m = bd.circuit_scale(net)
    span = p.high - p.low
    r_max = bd.residual_bound(net)
    # Kirchhoff's current law at every unknown node, by the library and by hand
    assert f.residual <= r_max
    L, inj, _, _ = reference_circuit(p)
    kcl = (L @ f.phi.ravel() - inj).reshape(p.grid.shape)
    assert np.abs(kcl[net.unknown]).max(initial=0.0) <= r_max
    np.testing.assert_allclose(f.net_current(), kcl, rtol=0, atol=bd.kcl_evaluation_bound(net))
    # Tellegen: the power the sources deliver (fixed nodes and the wall rail) equals the
    # power the resistors burn, because no current collects at an unknown node
    flat = f.phi.ravel()
    burnt = sum(float((gg * (flat[i] - flat[j]) ** 2).sum()) for _a, i, j, gg in net.edges())
    wall_current = 0.0
    for a, pair in enumerate(net.g_wall):
        if pair is None:
            continue
        for face, gw in zip((0, net.shape[a] - 1), pair):
            v = np.take(f.phi, [face], axis=a)
            burnt += float((gw * (v - net.v_wall) ** 2).sum())
            wall_current += float((gw * (net.v_wall - v)).sum())  # into the grid
    delivered = float((f.phi * f.net_current())[net.fixed].sum()) + net.v_wall * wall_current
    # delivered - burnt = -sum_unknown phi_i r_i exactly; then the rounding of the two
    # sums (bound 1): K = m N terms of at most g span^2 (burnt) and of at most
    # m g span V (delivered, one term per fixed node and the wall)
    n_cells = p.grid.size
    slack = (n_cells * vmax * r_max
             + bd.power_sum_bound(net, terms=m * n_cells,
                                  term=g * span * (span + 4 * bd.EPS * vmax))
             + bd.power_sum_bound(net, terms=n_cells + 1, term=m * g * span * vmax))
    assert abs(delivered - burnt) <= slack
    # Thomson: the solution burns the least power of all potentials with the same
    # boundary values: P(phi + d) - P(phi) = d'A d - 2 d'r >= -2 |d|_1 r_max, and each
    # power sum is rounded by bound 1 (terms of at most g (span + |d|_inf)^2)
    rng = np.random.default_rng(0)
    if net.n_unknowns:
        def power(phi):
            flat = phi.ravel()
            e = sum(float((gg * (flat[i] - flat[j]) ** 2).sum()) for _a, i, j, gg in net.edges())
            for a, pair in enumerate(net.g_wall):
                if pair is None:
                    continue
                for face, gw in zip((0, net.shape[a] - 1), pair):
                    e += float((gw * (np.take(phi, [face], axis=a) - net.v_wall) ** 2).sum())
            return e

        e0 = power(f.phi)
        for _ in range(3):
            q = f.phi.copy()
            d = 0.1 * span * rng.normal(size=net.n_unknowns)
            q[net.unknown] += d
            dmax = float(np.abs(d).max())
            rounding = 2 * bd.power_sum_bound(net, terms=m * n_cells,
                                              term=g * (span + 2 * dmax) ** 2)
            assert power(q) >= e0 - 2 * float(np.abs(d).sum()) * r_max - rounding


# -- symmetries -----------------------------------------------------------------
def _flip(p: Problem, axis: int) -> Problem:
    grid = p.grid
    labels = np.flip(grid.labels, axis)
    cond = grid.conductance
    if not isinstance(cond, float):
        new = []
        for b, c in enumerate(cond):
            c = np.flip(c, axis)
            if b == axis and grid.periodic[axis]:
                c = np.roll(c, -1, axis=axis)  # pair (i, i+1) becomes (n-2-i, n-1-i)
            new.append(c)
        cond = tuple(new)
    return dataclasses.replace(p, grid=grid.replace(labels=labels, conductance=cond))


def _transpose(p: Problem, perm) -> Problem:
    grid = p.grid
    cond = grid.conductance
    if not isinstance(cond, float):
        cond = tuple(np.transpose(cond[perm[k]], perm) for k in range(grid.ndim))
    g = rg.Grid(np.transpose(grid.labels, perm),
                periodic=tuple(grid.periodic[k] for k in perm),
                spacing=tuple(grid.spacing[k] for k in perm), conductance=cond)
    return dataclasses.replace(p, grid=g)


def _shift(p: Problem, axis: int, s: int) -> Problem:
    grid = p.grid
    cond = grid.conductance
    if not isinstance(cond, float):
        cond = tuple(np.roll(c, s, axis=axis) for c in cond)
    return dataclasses.replace(
        p, grid=grid.replace(labels=np.roll(grid.labels, s, axis=axis), conductance=cond))


@settings(max_examples=80)
@given(problems(), st.data())
def test_symmetries(p, data):
    """Flipping, permuting axes and shifting periodic axes commute with the solve."""
    phi = p.solve().phi
    nd = p.grid.ndim
    # the same circuit with its nodes renumbered: two solves, bound 3
    atol = bd.voltage_bound(p.network())
    axis = data.draw(st.integers(0, nd - 1))
    np.testing.assert_allclose(_flip(p, axis).solve().phi, np.flip(phi, axis), rtol=0, atol=atol)
    perm = tuple(data.draw(st.permutations(range(nd))))
    np.testing.assert_allclose(_transpose(p, perm).solve().phi, np.transpose(phi, perm),
                               rtol=0, atol=atol)
    periodic_axes = [a for a in range(nd) if p.grid.periodic[a]]
    if periodic_axes:
        a = data.draw(st.sampled_from(periodic_axes))
        s = data.draw(st.integers(1, max(1, p.grid.shape[a] - 1)))
        np.testing.assert_allclose(_shift(p, a, s).solve().phi, np.roll(phi, s, axis=a),
                                   rtol=0, atol=atol)


def test_symmetric_problem_has_symmetric_solution():
    """A room mirror-symmetric about its middle column has a mirror-symmetric potential."""
    labels = np.zeros((9, 11), np.int8)
    labels[4, 5] = rg.GOAL
    labels[2:7, 2] = labels[2:7, 8] = rg.OBSTACLE
    for bc in ("dirichlet", "neumann"):
        phi = rg.solve(rg.Grid(labels), bc=bc, method="direct").phi
        np.testing.assert_allclose(phi, phi[:, ::-1], rtol=0, atol=1e-13)
        np.testing.assert_allclose(phi, phi[::-1, :], rtol=0, atol=1e-13)


# -- every solver against the direct solve ------------------------------------------
_ZERO_RHS = [  # every node that feeds the unknowns at 0 V, but a wall rail or an obstacle
    # at another voltage that touches none of them: b is exactly 0 (its rounding once made
    # the multigrid chase noise)
    Problem(grid=rg.Grid(np.array([0, 0, 2, 0, 2], dtype=np.int8), periodic=(True,),
                         conductance=(np.array([1.94, 0.61, 0.41, 0.65, 1.03]),)),
            bc="dirichlet", wall="fixed", high=3.3, low=0.0),
    Problem(grid=rg.Grid(np.pad(np.zeros((3, 4), dtype=np.int8), 1, constant_values=rg.GOAL),
                         conductance=[np.linspace(0.5, 2.0, 24).reshape(4, 6),
                                      np.linspace(2.0, 0.3, 25).reshape(5, 5)]),
            bc="dirichlet", wall="fixed", high=3.3, low=0.0),
    Problem(grid=rg.Grid(np.array([[[0, 2], [1, 0], [2, 0]]], dtype=np.int8),
                         periodic=(True, True, True), spacing=(1.0, 2.0, 1.0), conductance=0.001),
            bc="neumann", wall="fixed", high=0.001, low=0.0),
]


@pytest.mark.parametrize("method", ITERATIVE)
@settings(max_examples=25)
@given(p=problems(max_cells=48, max_side=6))
@example(p=_ZERO_RHS[0])
@example(p=_ZERO_RHS[1])
@example(p=_ZERO_RHS[2])
def test_iterative_solvers_match_direct(method, p):
    tol = 1e-12
    ref = p.solve().phi
    f = p.solve(method=method, tol=tol, maxiter=200_000)
    assert f.method == method
    # the stop test |r|_2 <= tol |b|_2 bounds the voltage error through |A^-1|_inf
    np.testing.assert_allclose(f.phi, ref, rtol=0, atol=bd.iterative_voltage_bound(f.network, tol))
    _, b = f.network.reduced_system()
    assert f.residual <= tol * float(np.linalg.norm(b)) + bd.residual_bound(f.network)


@pytest.mark.parametrize("method", [m for m in rg.solvers.METHODS if m not in ("direct", "petsc")])
def test_solvers_on_a_3d_mixed_problem(method):
    """Sources, obstacles, an open wall and a periodic axis at once, in 3-D."""
    g = rg.gallery.boxes((6, 7, 5), seed=4, box=2)
    free = np.argwhere(g.labels == rg.FREE)
    g = g.with_sources([tuple(free[0]), tuple(free[-1])]).replace(periodic=(False, True, False))
    for bc in ("dirichlet", "neumann"):
        ref = rg.solve(g, bc=bc, wall="open", method="direct").phi
        f = rg.solve(g, bc=bc, wall="open", method=method, tol=1e-12, maxiter=200_000)
        np.testing.assert_allclose(f.phi, ref, rtol=0, atol=1e-8)


# -- mixed boundary conditions: the k blend ----------------------------------------
@settings(max_examples=60)
@given(problems(), st.floats(0.0, 1.0))
def test_k_blend_is_the_superposition(p, k):
    fd = p.solve(bc="dirichlet")
    fn = p.solve(bc="neumann")
    fk = p.solve(k=k)
    err_d = bd.voltage_bound(fd.network, solves=1)
    err_n = bd.voltage_bound(fn.network, solves=1)
    vmax = bd.circuit_scale(fd.network)[1]
    # two solves of each circuit, then the blend's rounding (bound 1, two terms)
    atol = 2 * (k * err_d + (1 - k) * err_n) + 4 * bd.EPS * vmax
    np.testing.assert_allclose(fk.phi, k * fd.phi + (1 - k) * fn.phi, rtol=0, atol=atol)
    eps = k * err_d + (1 - k) * err_n + 4 * bd.EPS * vmax
    assert np.all(fk.phi >= p.low - eps) and np.all(fk.phi <= p.high + eps)
    r_k = k * bd.residual_bound(fd.network) + (1 - k) * bd.residual_bound(fn.network)
    assert fk.residual <= r_k + bd.kcl_evaluation_bound(fd.network)


@settings(max_examples=60)
@given(problems(bcs=("neumann",)))
def test_neumann_obstacles_carry_no_current(p):
    f = p.solve()
    obs = p.grid.obstacles
    for a, cur in enumerate(f.currents):
        if p.grid.periodic[a]:
            touch = obs | np.roll(obs, -1, axis=a)
        else:
            m = p.grid.shape[a]
            touch = np.take(obs, range(m - 1), axis=a) | np.take(obs, range(1, m), axis=a)
        assert np.all(cur[touch] == 0.0)
    assert np.all(f.net_current()[obs] == 0.0)


# -- the same laws on larger problems -------------------------------------------
SCALE_CASES = {
    "maze-2d": lambda: rg.gallery.maze(15, seed=2),
    "u-trap-2d-periodic": lambda: rg.gallery.u_trap(48).replace(periodic=(True, False)),
    "boxes-3d": lambda: rg.gallery.boxes((14, 15, 13), seed=1, box=3),
}


@pytest.mark.parametrize("name", sorted(SCALE_CASES))
@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_laws_at_scale(name, bc):
    grid = SCALE_CASES[name]()
    free = np.argwhere(grid.labels == rg.FREE)
    grid = grid.with_sources([tuple(free[len(free) // 3])])
    p = Problem(grid, bc, "fixed", 2.5, -0.5)
    f = p.solve()
    net = f.network
    eps = 1e-9 * (p.high - p.low)
    lo_v, hi_v = neighbour_range(net, f.phi)
    unk = net.unknown
    assert np.all(f.phi[unk] >= lo_v[unk] - eps) and np.all(f.phi[unk] <= hi_v[unk] + eps)
    assert f.residual <= 1e-9 * (p.high - p.low)
    np.testing.assert_allclose(p.solve(method="amg", tol=1e-12).phi, f.phi, rtol=0, atol=1e-8)
    np.testing.assert_allclose(p.solve(high=1.0, low=0.0).phi * 3.0 - 0.5, f.phi, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(_flip(p, 0).solve().phi, np.flip(f.phi, 0), rtol=0, atol=1e-9)
    perm = tuple(reversed(range(grid.ndim)))
    np.testing.assert_allclose(_transpose(p, perm).solve().phi, np.transpose(f.phi, perm),
                               rtol=0, atol=1e-9)
    # reciprocity between a few far-apart unknowns
    A, _ = net.reduced_system()
    rng = np.random.default_rng(7)
    cols = rng.choice(net.n_unknowns, size=4, replace=False)
    E = np.zeros((net.n_unknowns, 4))
    E[cols, range(4)] = 1.0
    X = np.column_stack([solve_direct(A, E[:, k], cache=net.cache, ndim=grid.ndim)[0]
                         for k in range(4)])
    G = X[cols, :]
    np.testing.assert_allclose(G, G.T, rtol=1e-10, atol=1e-14)
