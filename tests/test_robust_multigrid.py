"""The precision-robust potential by multigrid levels (3-D worlds, periodic
configuration spaces) against SuperLU's extended substitutions."""

import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.arm import problem_c
from resistgrid.connectivity import goal_connected
from resistgrid.network import build_network
from resistgrid.paths import valid_cells
from resistgrid.precision import MG_THRESHOLD, multigrid_levels
from resistgrid.precision._multigrid import conducting_dilation

#: A level iterates to a relative residual near 1e-16 and accepts values above
#: MG_THRESHOLD (1e-12) of its data, so an accepted cell carries a relative error
#: of about 1e-16 / 1e-12 at worst (2.3e-7 measured on rooms 48^3); the levels'
#: errors add.  ln u must agree with the exact route to this.
LOG_TOL = 10 * 1e-16 / MG_THRESHOLD


def agree(grid, **kw):
    m = rg.solve_robust(grid, factorization="multigrid", **kw)
    s = rg.solve_robust(grid, factorization="superlu", **kw)
    fin = np.isfinite(s.log_u)
    np.testing.assert_array_equal(np.isfinite(m.log_u), fin)
    np.testing.assert_array_equal(m.log_u[~fin], s.log_u[~fin])
    err = np.abs(m.log_u[fin] - s.log_u[fin])
    assert err.max() <= LOG_TOL, err.max()
    return m, s


def test_rooms_several_levels_match_superlu():
    g = rg.gallery.rooms((40, 40, 40), room=5)
    m, _ = agree(g)
    assert m.info["factorization"] in ("multigrid", "multigrid+superlu")
    # the far rooms fall below a level's threshold: several multigrid levels
    assert len(m.info["multigrid_iterations"]) >= 3
    assert m.log10_u[np.isfinite(m.log_u)].min() < -40
    assert m.levels == len(m.level_sizes) >= len(m.info["multigrid_iterations"])
    assert m.info["multigrid_windows"] == 0  # the cells left reach across the grid


def test_auto_picks_multigrid_for_open_3d_and_the_corridor_order_for_a_maze():
    assert rg.solve_robust(rg.gallery.rooms((20, 20, 20), room=6)).info["factorization"] \
        .startswith("multigrid")
    assert rg.solve_robust(rg.gallery.maze(10, ndim=3)).info["factorization"] == "ldl"
    # 2-D keeps its factorisations
    assert rg.solve_robust(rg.gallery.boxes((40, 40))).info["factorization"] \
        == "nested-dissection"


def test_maze_forced_onto_multigrid_finishes_with_superlu():
    """A tree of 1-cell corridors falls 0.268 per cell: the multigrid levels
    stall and SuperLU finishes the cells left, far below float64's range."""
    m, _ = agree(rg.gallery.maze(10, ndim=3))
    assert m.info["factorization"] == "multigrid+superlu"
    assert m.log10_u[np.isfinite(m.log_u)].min() < -300


def test_corridor_decay_below_underflow():
    """2-D corridor of 1200 cells: ln u at the far end as the exact route has it
    (about 10^-685.8), through the stalled levels and SuperLU's finish."""
    g = rg.gallery.corridor(1200)
    m = rg.solve_robust(g, factorization="multigrid")
    assert round(float(m.log10_u[1, 1200]), 1) == -685.8
    assert np.isfinite(m.log_u[1, 1:1201]).all()


def test_max_levels_hands_the_rest_to_superlu():
    g = rg.gallery.rooms((27, 27, 27), room=4)
    net = build_network(g)
    conn = goal_connected(net) & net.unknown
    full, sizes, info = multigrid_levels(net, conn, superlu_rest=0)
    one, sizes1, info1 = multigrid_levels(net, conn, max_levels=1, superlu_rest=0)
    few, _, info2 = multigrid_levels(net, conn)  # SuperLU takes the last few cells
    assert 0 < info2["superlu"] <= 8192 and len(info2["iterations"]) < len(sizes)
    assert info["superlu"] == 0 and len(sizes) >= 2
    assert len(info1["iterations"]) == 1 and info1["superlu"] == sizes1[-1] > 0
    fin = np.isfinite(full)
    np.testing.assert_array_equal(np.isfinite(one), fin)
    assert np.abs(full[fin] - one[fin]).max() <= LOG_TOL
    np.testing.assert_array_equal(np.isfinite(few), fin)
    assert np.abs(full[fin] - few[fin]).max() <= LOG_TOL


def test_periodic_cspace_of_three_links():
    g = problem_c().cspace(20)
    assert all(g.periodic)
    m, _ = agree(g)
    assert m.info["factorization"] == "multigrid"


def test_neumann_walls():
    agree(rg.gallery.rooms((18, 18, 18), room=5), bc="neumann")


def test_every_sampled_start_reaches_in_3d_rooms():
    g = rg.gallery.rooms((40, 40, 40), room=8)
    r = rg.solve_robust(g)
    conn = np.argwhere(goal_connected(r.network))
    rng = np.random.default_rng(20)
    starts = conn[rng.choice(len(conn), 150, replace=False)]
    assert valid_cells(r, starts).all()
    plain = rg.solve(g, method="multigrid")
    assert valid_cells(plain, starts).mean() < 0.5  # what the robust field repairs


def test_every_cell_has_an_ascending_neighbour_in_log_u():
    g = rg.gallery.rooms((30, 30, 30), room=6)
    r = rg.solve_robust(g)
    net = r.network
    L = r.log_u
    conn = goal_connected(net) & net.unknown
    best = np.full(L.shape, -np.inf)
    for a in range(L.ndim):
        n = L.shape[a]
        lo = [slice(None)] * L.ndim
        hi = [slice(None)] * L.ndim
        lo[a], hi[a] = slice(0, n - 1), slice(1, n)
        lo, hi = tuple(lo), tuple(hi)
        j = net.g[a] > 0
        best[lo] = np.maximum(best[lo], np.where(j, L[hi], -np.inf))
        best[hi] = np.maximum(best[hi], np.where(j, L[lo], -np.inf))
    assert (best[conn] > L[conn]).all()


def test_conducting_dilation_respects_cut_edges_and_wraps():
    g = rg.Grid(np.zeros((4, 5), np.int8), periodic=(False, True))
    net = build_network(g.with_goals([(0, 0)]))
    m = np.zeros((4, 5), bool)
    m[2, 4] = True
    d = conducting_dilation(net, m)
    assert d[2, 0] and d[2, 3] and d[1, 4] and d[3, 4]  # wraps along the periodic axis
    assert d.sum() == 5


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(6, 16), room=st.integers(2, 5),
       bc=st.sampled_from(["dirichlet", "neumann"]))
def test_property_multigrid_levels_match_superlu(seed, n, room, bc):
    rng = np.random.default_rng(seed)
    g = rg.gallery.rooms((n, n, n), room=room, seed=seed)
    free = np.argwhere(g.labels == rg.FREE)
    goal = tuple(free[rng.integers(len(free))])
    labels = g.labels.copy()
    labels[labels == rg.GOAL] = rg.FREE
    labels[goal] = rg.GOAL
    agree(rg.Grid(labels), bc=bc)


def test_bad_factorization_names_the_choices():
    with pytest.raises(rg.ParameterError, match="multigrid"):
        rg.solve_robust(rg.gallery.room(6), factorization="amg")


def test_four_link_cspace():
    """Four axes: the multigrid's graph levels, every axis periodic."""
    from resistgrid.arm import PlanarArm

    arm = PlanarArm([1.0, 0.8, 0.6, 0.4])
    g = arm.cspace(obstacles=[(1.0, -0.7, 1.3, 0.3)], goal=(1.45, -0.25, 1.85, 0.1),
                   resolution=8)
    assert g.ndim == 4 and (g.labels == rg.GOAL).any()
    m, _ = agree(g)
    assert m.info["factorization"].startswith("multigrid")



def pockets(periodic=(False, False)):
    """A hub round the goal and rooms of 8 x 11 cells, each at the end of its
    own 1-cell corridor of 28 cells (u falls about 0.268 a cell along it, so
    every room lies below a level's threshold): four rooms, or with a
    periodic second axis three, the east one across the seam."""
    lab = np.full((96, 96), rg.OBSTACLE, np.int8)
    lab[36:60, 36:60] = rg.FREE
    lab[8:36, 48] = lab[60:88, 48] = lab[48, 60:88] = rg.FREE  # north, south, east corridors
    lab[0:8, 43:54] = lab[88:96, 43:54] = rg.FREE
    if periodic[1]:
        lab[48, 88:90] = rg.FREE
        lab[43:54, 90:96] = lab[43:54, 0:2] = rg.FREE
    else:
        lab[48, 8:36] = rg.FREE  # west corridor
        lab[43:54, 0:8] = lab[43:54, 88:96] = rg.FREE
    lab[48, 48] = rg.GOAL
    return rg.Grid(lab, periodic=periodic)


@pytest.mark.parametrize("periodic", [(False, False), (False, True)])
def test_components_of_the_cells_left_solve_on_their_own_boxes(periodic, monkeypatch):
    """After level 1 each room is a component of its own: each is solved on
    its own box (a window of the grid), and ln u agrees with SuperLU's."""
    g = pockets(periodic)
    net = build_network(g)
    conn = goal_connected(net) & net.unknown
    log_u, _, info = multigrid_levels(net, conn, superlu_rest=40)
    s = rg.solve_robust(g, factorization="superlu")
    fin = np.isfinite(s.log_u)
    np.testing.assert_array_equal(np.isfinite(log_u), fin)
    assert np.abs(log_u[fin] - s.log_u[fin]).max() <= LOG_TOL
    rooms = 3 if periodic[1] else 4
    assert info["windows"] == rooms and len(info["iterations"]) == 1 + rooms
    assert log_u[fin].min() / np.log(10) < -20
    # the same without windows (every box too large a share of the grid)
    monkeypatch.setattr("resistgrid.precision._multigrid.MG_WINDOW_SHARE", 0.0)
    whole, _, info0 = multigrid_levels(net, conn, superlu_rest=40)
    assert info0["windows"] == 0 and len(info0["iterations"]) == 2
    assert np.abs(whole[fin] - log_u[fin]).max() <= LOG_TOL


def test_small_components_go_to_superlu_at_once():
    """Rooms of at most ``superlu_rest`` cells are finished by SuperLU right
    after the level that leaves them, with no level of their own."""
    g = pockets()
    net = build_network(g)
    conn = goal_connected(net) & net.unknown
    log_u, sizes, info = multigrid_levels(net, conn, superlu_rest=400)
    s = rg.solve_robust(g, factorization="superlu")
    fin = np.isfinite(s.log_u)
    assert np.abs(log_u[fin] - s.log_u[fin]).max() <= LOG_TOL
    assert len(info["iterations"]) == 1 and info["windows"] == 0
    # the four rooms (8 x 11 cells each) and what their corridors leave, all at once
    assert sizes == [int(conn.sum()), info["superlu"]] and info["superlu"] >= 4 * 88


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**16), ndim=st.sampled_from([2, 3]), room=st.integers(2, 6),
       bc=st.sampled_from(["dirichlet", "neumann"]), wrap=st.booleans(),
       rest=st.integers(0, 60), share=st.sampled_from([0.3, 0.75, 1.0]))
def test_property_split_levels_match_superlu(seed, ndim, room, bc, wrap, rest, share):
    """With few cells handed to SuperLU (``superlu_rest``) the cells left split
    into components after every level, small ones to SuperLU, others onto
    boxes of their own, on random rooms with a random goal (a periodic first
    axis or not): ln u as SuperLU's extended substitutions have it."""
    rng = np.random.default_rng(seed)
    n = 40 if ndim == 2 else 14
    g = rg.gallery.rooms((n,) * ndim, room=room, seed=seed)
    labels = g.labels.copy()
    labels[labels == rg.GOAL] = rg.FREE
    free = np.argwhere(labels == rg.FREE)
    labels[tuple(free[rng.integers(len(free))])] = rg.GOAL
    grid = rg.Grid(labels, periodic=(wrap,) + (False,) * (ndim - 1))
    net = build_network(grid, bc=bc)
    conn = goal_connected(net) & net.unknown
    import resistgrid.precision._multigrid as mgmod
    old = mgmod.MG_WINDOW_SHARE
    try:
        mgmod.MG_WINDOW_SHARE = share
        log_u, sizes, info = multigrid_levels(net, conn, superlu_rest=rest)
    finally:
        mgmod.MG_WINDOW_SHARE = old
    s = rg.solve_robust(grid, bc=bc, factorization="superlu")
    fin = np.isfinite(s.log_u)
    np.testing.assert_array_equal(np.isfinite(log_u), fin)
    assert np.abs(log_u[fin] - s.log_u[fin]).max() <= LOG_TOL
    # level 1 takes every connected cell; SuperLU's share, if any, comes last
    assert not conn.any() or sizes[0] == int(conn.sum())
    assert info["superlu"] == 0 or sizes[-1] == info["superlu"]


def test_multigrid_levels_name_a_bad_argument():
    net = build_network(rg.gallery.corridor(30))
    conn = goal_connected(net) & net.unknown
    with pytest.raises(rg.ParameterError, match=r"conn must be a boolean mask .* \(3, 32\)"):
        multigrid_levels(net, np.ones((3, 3), bool))
    with pytest.raises(rg.ParameterError, match="conn must mark unknowns of net only; got 1 "):
        multigrid_levels(net, conn | (net.labels == rg.GOAL))
    # a pocket that Neumann walls cut off floats: not an unknown either
    lab = rg.gallery.corridor(9).labels.copy()
    lab[:, 5] = rg.OBSTACLE
    with pytest.warns(rg.FlatFieldWarning):  # the goal's side has no high rail
        cut = build_network(rg.Grid(lab), bc="neumann")
    pocket = cut.floating.sum()
    assert pocket > 0
    with pytest.raises(rg.ParameterError, match=f"got {pocket} fixed or floating"):
        multigrid_levels(cut, ~cut.fixed)
    for kw, name in (({"threshold": -1.0}, "threshold"), ({"threshold": 0.5}, "threshold"),
                     ({"max_levels": -2}, "max_levels"), ({"superlu_rest": 2.5}, "superlu_rest"),
                     ({"workers": 0}, "workers")):
        with pytest.raises(rg.ParameterError, match=name):
            multigrid_levels(net, conn, **kw)
    # no multigrid level at all: SuperLU solves every cell
    log_u, sizes, info = multigrid_levels(net, conn, max_levels=0)
    assert info["iterations"] == [] and sizes == [info["superlu"]] == [int(conn.sum())]
    assert round(float(log_u[1, 30] / np.log(10)), 1) == round(float(
        rg.solve_robust(rg.gallery.corridor(30)).log10_u[1, 30]), 1)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**16), ndim=st.sampled_from([2, 3]),
       bc=st.sampled_from(["dirichlet", "neumann"]), wall=st.sampled_from(["fixed", "open"]),
       wrap=st.booleans(), share=st.floats(0.05, 0.9))
def test_property_rest_system_is_the_networks_own(seed, ndim, bc, wall, wrap, share):
    """The system SuperLU solves for the cells a level leaves, assembled from
    those cells alone, is the reduced system of the network that holds every
    other cell at its value (periodic axes, open edges and wall rails
    included)."""
    from resistgrid.precision._multigrid import _boundary_data, rest_system, u_network

    rng = np.random.default_rng(seed)
    n = 16 if ndim == 2 else 7
    g = rg.gallery.rooms((n,) * ndim, room=3, seed=seed)
    grid = rg.Grid(g.labels, periodic=(wrap,) + (False,) * (ndim - 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        net = build_network(grid, bc=bc, wall=wall)
    conn = goal_connected(net) & net.unknown
    R = conn & (rng.random(net.shape) < share)
    log_u = np.where(conn & ~R, rng.normal(-5, 3, net.shape),
                     np.where(net.labels == rg.GOAL, 0.0, -np.inf))
    front = conducting_dilation(net, R) & ~R & np.isfinite(log_u)
    assume(R.any() and front.any())
    v, s = _boundary_data(net, log_u, R)
    A0, b0 = u_network(net, ~R, v).reduced_system()
    A, b, ls = rest_system(net, log_u, R)
    assert ls == s
    np.testing.assert_allclose(A.toarray(), A0.toarray(), rtol=1e-14, atol=0)
    np.testing.assert_allclose(b, b0, rtol=1e-13, atol=1e-300)
