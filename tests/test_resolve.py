"""Solving an edited grid again: the rewired network against a fresh build,
bit for bit; the window's circuit against the whole grid's solution; the
re-solve against an independent direct solve, and the residual it claims."""

import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.exceptions import FlatFieldWarning, GridError, ParameterError
from resistgrid.network import edit_network, window_network
from resistgrid.solvers import solve_network
from resistgrid.solvers._resolve import edit_window
from resistgrid.solvers.multigrid import carry_fine_level, fine_level
from resistgrid.solvers.multigrid._cg import fine_vectors


def _arrays(net: rg.Network):
    """Every array that defines a network, in a fixed order."""
    out = [net.fixed, net.v_fixed, net.labels, net.unknown, net.floating, *net.g]
    for pair in net.g_wall:
        out += [] if pair is None else list(pair)
    return out


def assert_same_network(a: rg.Network, b: rg.Network) -> None:
    assert (a.shape, a.periodic, a.bc, a.wall, a.high, a.low, a.v_wall, a.nominal) == (
        b.shape, b.periodic, b.bc, b.wall, b.high, b.low, b.v_wall, b.nominal)
    assert [p is None for p in a.g_wall] == [p is None for p in b.g_wall]
    for x, y in zip(_arrays(a), _arrays(b), strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype
        assert np.array_equal(x, y)
    assert a.flat_regions() == b.flat_regions()


def new_obstacles(g: rg.Grid, box) -> rg.Grid:
    """``g`` with the free cells of ``box`` (an index expression) obstacles."""
    mask = np.zeros(g.shape, bool)
    mask[box] = True
    return g.with_obstacles(mask & (g.labels == rg.FREE))


def relative_residual(field: rg.Field) -> float:
    A, b = field.network.reduced_system()
    x = field.network.restrict(field.phi)
    return float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))


@st.composite
def edits(draw):
    """A small grid of up to three axes with a goal, and an edit of some of
    its free cells into obstacles or sources."""
    ndim = draw(st.integers(1, 3))
    shape = tuple(draw(st.lists(st.integers(1, 7), min_size=ndim, max_size=ndim)))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    labels = np.where(rng.random(shape) < draw(st.sampled_from([0.0, 0.2, 0.5])),
                      rg.OBSTACLE, rg.FREE).astype(np.int8)
    labels.reshape(-1)[rng.integers(labels.size)] = rg.GOAL
    periodic = tuple(draw(st.lists(st.booleans(), min_size=ndim, max_size=ndim)))
    grid = rg.Grid(labels, periodic=periodic)
    free = np.flatnonzero(labels.reshape(-1) == rg.FREE)
    pick = free[rng.random(free.size) < draw(st.sampled_from([0.1, 0.5, 1.0]))]
    new = labels.copy()
    new.reshape(-1)[pick] = np.where(rng.random(pick.size) < 0.8, rg.OBSTACLE, rg.SOURCE)
    return grid, grid.replace(labels=new), draw(st.sampled_from(["dirichlet", "neumann"])), \
        draw(st.sampled_from(["fixed", "open"]))


@settings(max_examples=300, deadline=None)
@given(edits())
def test_rewired_network_is_the_fresh_one_bit_for_bit(case):
    before, after, bc, wall = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        old = rg.build_network(before, bc=bc, wall=wall)
        old.unknown  # noqa: B018  (the old network's analysis, as after a solve)
        new = edit_network(old, after)
        fresh = rg.build_network(after, bc=bc, wall=wall)
    assert new is not None
    assert_same_network(new, fresh)
    # the old network is left as it was
    assert_same_network(old, rg.build_network(before, bc=bc, wall=wall, warn_flat=False))


@st.composite
def dirichlet_edits(draw):
    """A grid of up to three axes (half of them inside a margin of obstacles,
    so that the multigrid crops its fine level), solved, and an edit."""
    ndim = draw(st.integers(1, 3))
    shape = tuple(draw(st.lists(st.integers(1, 8), min_size=ndim, max_size=ndim)))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    labels = np.where(rng.random(shape) < 0.3, rg.OBSTACLE, rg.FREE).astype(np.int8)
    if draw(st.booleans()):
        framed = np.full(tuple(n + 6 for n in shape), rg.OBSTACLE, np.int8)
        framed[tuple(slice(3, 3 + n) for n in shape)] = labels
        labels = framed
    labels.reshape(-1)[rng.integers(labels.size)] = rg.GOAL
    periodic = tuple(bool(p) for p in rng.random(labels.ndim) < 0.3)
    grid = rg.Grid(labels, periodic=periodic)
    free = np.flatnonzero(labels.reshape(-1) == rg.FREE)
    pick = free[rng.random(free.size) < draw(st.sampled_from([0.05, 0.3]))]
    new = labels.copy()
    new.reshape(-1)[pick] = np.where(rng.random(pick.size) < 0.8, rg.OBSTACLE, rg.SOURCE)
    return grid, grid.replace(labels=new), draw(st.sampled_from(["fixed", "open"]))


@settings(max_examples=200, deadline=None)
@given(dirichlet_edits())
def test_carried_fine_level_is_the_fresh_one_bit_for_bit(case):
    before, after, wall = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        old = rg.build_network(before, wall=wall)
        solve_network(old, method="multigrid", tol=1e-10)  # its fine level and right-hand side
        new = edit_network(old, after)
        fresh = rg.build_network(after, wall=wall)
    changed = np.flatnonzero(before.labels.reshape(-1) != after.labels.reshape(-1))
    carried = carry_fine_level(old, new, changed)
    F, G = fine_level(new), fine_level(fresh)
    assert F.box == G.box and F.per == G.per
    for name in ("unknown", "d", "leak", "w"):
        assert np.array_equal(getattr(F, name), getattr(G, name)), name
    assert (F.n_unknowns, F.colour) == (G.n_unknowns, G.colour)
    for x, y in zip(F.g, G.g, strict=True):
        assert np.array_equal(x, y)
    b_new = fine_vectors(new, F, None, new.high)[0]
    assert np.array_equal(b_new, fine_vectors(fresh, G, None, fresh.high)[0])
    if carried and np.any(after.labels != before.labels):
        assert F.rhs[0] is new.v_fixed  # the right-hand side came along


def test_resolve_is_the_solve_of_a_fresh_network_bit_for_bit():
    g = rg.gallery.boxes((256, 240), seed=5)
    f = rg.solve(g, method="multigrid")
    edited = new_obstacles(g, np.s_[150:160, 50:65])
    up = rg.resolve(f, edited, method="multigrid")
    assert up.network.cache.multigrid_fine is not None and up.info["window_solves"] == 1
    window = edit_window(edited, np.flatnonzero(g.labels != edited.labels))
    assert window is not None
    fresh, *_ = solve_network(rg.build_network(edited), method="multigrid", x0=f.phi,
                              window=window)
    assert np.array_equal(up.phi, fresh)


def test_rewiring_skips_the_connectivity_only_where_it_cannot_change():
    g = rg.gallery.room(12)
    old = rg.build_network(g)
    edited = new_obstacles(g, np.s_[3:9, 6])  # a wall across most of the room
    new = edit_network(old, edited)
    assert "_components" not in new.__dict__  # Dirichlet, nothing floating: not recomputed
    assert_same_network(new, rg.build_network(edited))
    # Neumann: the new obstacles can seal off a pocket, which then floats
    lab = np.zeros((7, 9), np.int8)
    lab[3, 0] = rg.GOAL
    ring = np.zeros(lab.shape, bool)
    ring[2:5, 4:7] = True
    ring[3, 5] = False  # the cell inside the ring
    grid = rg.Grid(lab)
    old = rg.build_network(grid, bc="neumann")
    new = edit_network(old, grid.with_obstacles(ring))
    assert new.floating[3, 5] and new.floating.sum() == 1
    assert_same_network(new, rg.build_network(grid.with_obstacles(ring), bc="neumann"))


def test_rewiring_warns_of_a_flat_region_as_a_fresh_build_does():
    # Neumann, open wall: obstacles that cut the goal's side off from the source
    lab = np.zeros((3, 6), np.int8)
    lab[1, 0] = rg.GOAL
    lab[1, 5] = rg.SOURCE
    grid = rg.Grid(lab)
    cut = np.zeros(lab.shape, bool)
    cut[:, 2] = True
    old = rg.build_network(grid, bc="neumann", wall="open")
    with pytest.warns(FlatFieldWarning, match="flat"):
        new = edit_network(old, grid.with_obstacles(cut))
    assert new.flat_regions() == [5]  # columns 0-1, less the goal


def test_other_edits_are_not_rewired():
    g = rg.gallery.boxes((16, 16), seed=0)
    net = rg.build_network(g)
    assert edit_network(net, g) is net
    lab = g.labels.copy()
    lab.reshape(-1)[np.flatnonzero(lab.reshape(-1) == rg.OBSTACLE)[0]] = rg.FREE  # removed
    assert edit_network(net, g.replace(labels=lab)) is None
    assert edit_network(net, g.with_goals([(5, 5)])) is None


def test_window_of_the_solution_solves_to_the_solution():
    g = rg.gallery.boxes((40, 36), seed=3).replace(periodic=(False, True))
    net = rg.build_network(g)
    phi, *_ = solve_network(net, method="direct")
    win, where = window_network(net, phi, (5, 0), (30, 36))
    assert where == (slice(4, 31), slice(0, 36)) and win.periodic == (False, True)
    sub, *_ = solve_network(win, method="direct")
    np.testing.assert_allclose(sub, phi[where], rtol=0, atol=1e-13)
    # the frame is held: a different potential there changes the inside
    bent = phi.copy()
    bent[4] += 0.1
    win2, _ = window_network(net, bent, (5, 0), (30, 36))
    sub2, *_ = solve_network(win2, method="direct")
    assert np.abs(sub2[1:-1] - phi[5:30]).max() > 1e-3
    with pytest.raises(GridError, match="periodic axis 1 whole"):
        window_network(net, phi, (5, 2), (30, 36))


@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
@pytest.mark.parametrize("method", ["multigrid", "auto", "amg", "sor"])
def test_resolve_matches_an_independent_direct_solve(bc, method):
    g = rg.gallery.boxes((120, 110), seed=1)
    f = rg.solve(g, bc=bc, method="multigrid")
    edited = new_obstacles(g, np.s_[60:68, 40:70])
    up = rg.resolve(f, edited, method=method, tol=1e-10)
    ref = rg.solve(edited, bc=bc, method="direct")
    assert up.bc == bc and up.grid is edited
    np.testing.assert_allclose(up.phi, ref.phi, rtol=0, atol=1e-8)
    assert relative_residual(up) <= 1e-10
    assert np.array_equal(up.network.unknown, ref.network.unknown)


def test_resolve_solves_the_window_first_and_still_meets_the_tolerance():
    g = rg.gallery.boxes((256, 256), seed=2)
    f = rg.solve(g, method="multigrid")
    edited = new_obstacles(g, np.s_[150:160, 150:160])
    up = rg.resolve(f, edited, method="multigrid", tol=1e-10)
    assert up.info["window_solves"] == 1
    assert relative_residual(up) <= 1e-10
    # the window took the start's residual down by orders (the global
    # iterations begin from there), and left fewer of them to do
    plain = rg.solve(edited, method="multigrid", tol=1e-10, x0=f)
    assert up.residual_history[0] < 1e-2 * plain.residual_history[0]
    assert up.iterations < plain.iterations
    ref = rg.solve(edited, method="direct")
    np.testing.assert_allclose(up.phi, ref.phi, rtol=0, atol=1e-8)


def test_an_edit_below_the_tolerance_needs_no_cycle_and_no_hierarchy():
    # Dirichlet corridor: 1 - phi falls by ~e^-pi per cell from the goal, so
    # at its far end the potential already sits at the high rail
    g = rg.gallery.corridor(300, width=3)
    f = rg.solve(g, method="multigrid")
    far = np.zeros(g.shape, bool)
    far[2, 290] = True
    up = rg.resolve(f, g.with_obstacles(far), method="multigrid")
    assert up.iterations == 0 and up.network.cache.multigrid is None
    assert up.info["levels"] == [up.network.cache.multigrid_fine.n]
    assert relative_residual(up) <= 1e-10
    # the same grid again: the same network, its factorisation reused
    d = rg.solve(g, method="direct")
    again = rg.resolve(d, g, method="direct")
    assert again.network is d.network and again.network.cache.lu is d.network.cache.lu


def test_resolve_of_a_blend_and_of_a_periodic_3d_grid():
    g = rg.gallery.room(30)
    f = rg.solve(g, k=0.9, method="multigrid")
    edited = new_obstacles(g, np.s_[10:20, 12])
    up = rg.resolve(f, edited, method="multigrid")
    ref = rg.solve(edited, k=0.9, method="direct")
    assert isinstance(up, rg.BlendedField) and up.k == 0.9
    np.testing.assert_allclose(up.phi, ref.phi, rtol=0, atol=1e-8)
    g3 = rg.gallery.boxes((20, 18, 16), seed=4).replace(periodic=(True, False, False))
    f3 = rg.solve(g3, method="multigrid")
    edited3 = new_obstacles(g3, np.s_[5:8, 5:8, 5:8])
    up3 = rg.resolve(f3, edited3, method="multigrid")
    ref3 = rg.solve(edited3, method="direct")
    np.testing.assert_allclose(up3.phi, ref3.phi, rtol=0, atol=1e-8)
    assert relative_residual(up3) <= 1e-10


def test_resolve_builds_afresh_where_it_cannot_rewire():
    g = rg.gallery.boxes((24, 20), seed=0)
    f = rg.solve(g, method="multigrid")
    lab = g.labels.copy()
    lab.reshape(-1)[np.flatnonzero(lab.reshape(-1) == rg.OBSTACLE)[0]] = rg.FREE  # removed
    up = rg.resolve(f, g.replace(labels=lab), method="multigrid")
    np.testing.assert_allclose(up.phi, rg.solve(g.replace(labels=lab), method="direct").phi,
                               rtol=0, atol=1e-8)
    # other spacing: another circuit, built from the new grid
    wide = g.replace(spacing=(1.0, 2.0))
    up = rg.resolve(f, wide, method="multigrid")
    np.testing.assert_allclose(up.phi, rg.solve(wide, method="direct").phi, rtol=0, atol=1e-8)


def test_resolve_keeps_custom_conductances():
    g = rg.gallery.boxes((16, 16), seed=0)
    rng = np.random.default_rng(7)
    cond = tuple(rng.uniform(0.5, 2.0, g.pair_shape(a)) for a in range(2))
    net = rg.build_network(g, bc="neumann", conductances=cond)
    f = rg.solve(g, bc="neumann", network=net, method="direct")
    edited = new_obstacles(g, np.s_[6:9, 6:9])
    up = rg.resolve(f, edited, method="direct")
    # the same resistors, the new obstacles' edges open (the old ones' were
    # given as conducting, and stay so)
    new_only = rg.Grid(np.where(edited.labels != g.labels, rg.OBSTACLE, rg.FREE))
    cut = rg.circuit_conductances(new_only, bc="neumann")
    ref_net = rg.build_network(edited, bc="neumann",
                               conductances=tuple(np.where(c > 0, x, 0.0)
                                                  for c, x in zip(cut, cond)))
    ref = rg.solve(edited, bc="neumann", network=ref_net, method="direct")
    np.testing.assert_allclose(up.phi, ref.phi, rtol=0, atol=1e-12)
    assert not up.network.nominal
    lab = g.labels.copy()
    lab.reshape(-1)[np.flatnonzero(lab.reshape(-1) == rg.OBSTACLE)[0]] = rg.FREE
    with pytest.raises(GridError, match="custom conductances"):
        rg.resolve(f, g.replace(labels=lab))


def test_resolve_errors_name_the_parameter():
    g = rg.gallery.room(10)
    f = rg.solve(g, method="direct")
    with pytest.raises(ParameterError, match="previous must be a Field"):
        rg.resolve(f.phi, g)
    with pytest.raises(ParameterError, match=r"grid must have the previous field's shape"):
        rg.resolve(f, rg.gallery.room(12))
    with pytest.raises(ParameterError, match="grid must be a Grid"):
        rg.resolve(f, g.labels)
    with pytest.raises(GridError, match="method"):
        rg.resolve(f, g, method="fast")


def test_resolve_in_four_dimensions_and_with_a_sealed_pocket():
    rng = np.random.default_rng(11)
    lab = np.where(rng.random((6, 5, 4, 4)) < 0.15, rg.OBSTACLE, rg.FREE).astype(np.int8)
    lab[0, 0, 0, 0] = rg.GOAL
    g = rg.Grid(lab)
    f = rg.solve(g, method="multigrid")
    edited = new_obstacles(g, np.s_[3:5, 2:4, 1:3, 1:3])
    up = rg.resolve(f, edited, method="multigrid")
    np.testing.assert_allclose(up.phi, rg.solve(edited, method="direct").phi, rtol=0, atol=1e-8)
    # Neumann: a ring of new obstacles seals one cell off; it floats at the high rail
    lab = np.zeros((9, 11), np.int8)
    lab[4, 0] = rg.GOAL
    g = rg.Grid(lab)
    f = rg.solve(g, bc="neumann", method="multigrid")
    ring = np.zeros(g.shape, bool)
    ring[3:6, 5:8] = True
    ring[4, 6] = False
    up = rg.resolve(f, g.with_obstacles(ring), method="multigrid")
    ref = rg.solve(g.with_obstacles(ring), bc="neumann", method="direct")
    assert up.floating[4, 6] and up.phi[4, 6] == up.high
    np.testing.assert_allclose(up.phi, ref.phi, rtol=0, atol=1e-8)


def test_window_network_names_a_bad_box_or_potential():
    net = rg.build_network(rg.gallery.corridor(30))
    phi = np.zeros(net.shape)
    for lo, hi, match in (((0, 0), (5, 50), "0 <= lo < hi <= 3 along axis 0"),
                          ((1, 5), (3, 5), "0 <= lo < hi <= 32 along axis 1"),
                          ((-1, 0), (2, 5), "got lo=-1"),
                          ((0,), (2,), "lo must be 2 integers"),
                          ((0, 0), (2, 5.5), "hi must be 2 integers"),
                          ("ab", (2, 5), "lo must be 2 integers")):
        with pytest.raises(rg.ParameterError, match=re.escape(match)):
            window_network(net, phi, lo, hi)
    with pytest.raises(rg.ParameterError, match=r"phi must have the network's shape \(3, 32\)"):
        window_network(net, np.zeros((2, 2)), (0, 0), (2, 5))
