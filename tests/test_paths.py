"""Streamlines, the current read-out and gradient sampling, against analytic
fields, a slow reference walk and the discrete geometry of the grid."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid.paths import goal_connected, has_descent, sample_gradient, valid_cells


def _strip(n_rows=5, n_cols=10, *, spacing=1.0):
    """Periodic along axis 0, goal column 0, source column n-1: phi = j/(n-1)."""
    lab = np.zeros((n_rows, n_cols), dtype=np.int8)
    lab[:, 0] = rg.GOAL
    lab[:, -1] = rg.SOURCE
    return rg.Grid(lab, periodic=(True, False), spacing=spacing)


def _neighbours(a, b, grid):
    """Whether cells a and b differ by one step along one axis (with wrap)."""
    d = np.abs(np.asarray(a) - np.asarray(b))
    for ax, n in enumerate(grid.shape):
        if grid.periodic[ax]:
            d[ax] = min(d[ax], n - d[ax])
    return d.sum() == 1


def _check_geometry(path, grid):
    """Every visited cell is free (or the start/goal), consecutive cells are
    neighbours and every point lies in the closed box of a visited cell."""
    lab = grid.labels
    cells = path.cells
    for c in cells[1:]:
        assert lab[tuple(c)] in (rg.FREE, rg.GOAL), f"entered {tuple(c)} label {lab[tuple(c)]}"
    for a, b in itertools.pairwise(cells):
        assert _neighbours(a, b, grid)
    pts = path.points
    boxes = np.asarray(cells, dtype=float)
    for p in pts:
        d = np.abs(p[None, :] - boxes)
        for ax, n in enumerate(grid.shape):
            if grid.periodic[ax]:
                d[:, ax] = np.minimum(d[:, ax], n - d[:, ax])
        assert (d.max(axis=1) <= 0.5 + 1e-9).any(), f"point {p} outside the visited cells"


# --- analytic fields ---------------------------------------------------------------------
def test_chain_streamline_and_current_path_are_exact():
    f = rg.solve(rg.gallery.chain(9), method="direct")  # goal at 0, source at 8
    p = rg.streamline(f, (6,))
    assert p.status == "reached" and p.goal == (0,)
    assert p.length == pytest.approx(6.0, abs=1e-12)
    assert p.cells.ravel().tolist() == [6, 5, 4, 3, 2, 1, 0]
    q = rg.current_path(f, (6,))
    assert q.cells.ravel().tolist() == [6, 5, 4, 3, 2, 1, 0]
    assert q.length == 6.0


@pytest.mark.parametrize("spacing", [1.0, (1.0, 0.5), (2.0, 0.25)])
def test_sample_gradient_of_a_linear_field(spacing):
    grid = _strip(spacing=spacing)
    f = rg.solve(grid, method="direct")
    h = grid.spacing[1]
    np.testing.assert_allclose(f.phi[2], np.arange(10) / 9, atol=1e-12)
    pts = np.array([[0.0, 1.0], [2.3, 4.49], [4.4, 7.51], [-0.3, 3.0], [5.2, 8.0]])
    gr = sample_gradient(f, pts)  # periodic rows wrap: -0.3 and 5.2 are fine
    np.testing.assert_allclose(gr[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(gr[:, 1], 1.0 / (9 * h), rtol=1e-10)
    np.testing.assert_allclose(sample_gradient(f, pts[1]), gr[1])


def test_sample_gradient_is_the_node_gradient_at_cell_centres_of_a_smooth_field():
    f = rg.solve(rg.gallery.room(20), method="direct")
    cells = np.argwhere(f.grid.free)[::7]
    cells = cells[(cells > 1).all(axis=1) & (cells < 18).all(axis=1)]
    # at a centre the interpolation averages the two faces: the central difference
    np.testing.assert_allclose(sample_gradient(f, cells.astype(float)),
                               f.gradient[:, cells[:, 0], cells[:, 1]].T, rtol=1e-12, atol=1e-15)


def test_normal_component_at_walls_dirichlet_repels_neumann_vanishes():
    g = rg.gallery.corridor(30, width=1)
    fd = rg.solve(g, method="direct")
    fn = rg.solve(g.with_sources([(1, 30)]), bc="neumann", method="direct")
    pts = np.array([[1.0 + s, 15.0] for s in (-0.5, -0.45, 0.0, 0.45, 0.4999)])
    gd = sample_gradient(fd, pts)
    gn = sample_gradient(fn, pts)
    # Neumann: the normal component is exactly zero anywhere in a 1-cell corridor
    assert np.all(gn[:, 0] == 0.0)
    assert np.all(gn[:, 1] > 0)
    # Dirichlet: grad phi points into the wall (phi rises towards it), the descent away
    assert gd[0, 0] < 0 < gd[-1, 0]
    assert abs(gd[2, 0]) < 1e-15  # symmetric at the centre line


def test_streamline_in_one_cell_corridor_stays_on_the_centre_line():
    f = rg.solve(rg.gallery.corridor(20), method="direct")
    p = rg.streamline(f, (1, 20))
    assert p.status == "reached"
    np.testing.assert_array_equal(p.points[:, 0], 1.0)
    assert p.length == pytest.approx(19.0, abs=1e-9)


def test_periodic_axis_wraps_the_short_way_round():
    lab = np.zeros(12, dtype=np.int8)
    lab[0] = rg.GOAL
    lab[6] = rg.SOURCE
    f = rg.solve(rg.Grid(lab, periodic=True), method="direct")
    p = rg.streamline(f, (10,))
    assert p.status == "reached" and p.goal == (0,)
    assert p.cells.ravel().tolist() == [10, 11, 0]
    assert p.length == pytest.approx(2.0, abs=1e-12)
    assert p.points[:, 0].min() >= -0.5 and p.points[:, 0].max() <= 11.5
    q = rg.current_path(f, (10,))
    assert q.cells.ravel().tolist() == [10, 11, 0] and q.length == 2.0


def test_a_start_array_outside_a_periodic_axis_is_wrapped_but_left_as_given():
    lab = np.zeros(12, dtype=np.int8)
    lab[0] = rg.GOAL
    lab[6] = rg.SOURCE
    f = rg.solve(rg.Grid(lab, periodic=True), method="direct")
    start = np.array([22.2])  # cell 22 = 10 (mod 12)
    p = rg.streamline(f, start)
    assert p.status == "reached" and p.start == (10,) and p.points[0, 0] == pytest.approx(10.2)
    assert start.tolist() == [22.2]  # the caller's array, unchanged
    q = rg.current_path(f, start)
    assert q.cells.ravel().tolist() == [10, 11, 0] and start.tolist() == [22.2]


def test_streamline_and_current_path_in_3d():
    lab = np.zeros((7, 8, 9), dtype=np.int8)
    lab[3, 2:6, 2:7] = rg.OBSTACLE
    lab[5, 4, 4] = rg.GOAL
    grid = rg.Grid(lab, periodic=(False, False, True))
    f = rg.solve(grid, method="direct")
    for c in np.argwhere(grid.free)[::11]:
        p = rg.streamline(f, tuple(c))
        assert p.status == "reached" and p.goal == (5, 4, 4)
        _check_geometry(p, grid)
        q = rg.current_path(f, tuple(c))
        assert q.status == "reached"


# --- geometry and correctness ------------------------------------------------------------
@pytest.mark.parametrize("k", [None, 0.0, 0.5, 1.0])
def test_paths_never_enter_obstacles_and_reach_from_every_cell_u_trap(k):
    grid = rg.gallery.u_trap(24)
    if k is None:
        f = rg.solve(grid, method="direct")
    else:
        f = rg.solve(grid, k=k, method="direct")  # the open wall is the Neumann high node
    conn = goal_connected(f.network)
    for c in np.argwhere(conn)[::5]:
        p = rg.streamline(f, tuple(c))
        assert p.status == "reached", (tuple(c), p.message)
        assert grid.labels[p.goal] == rg.GOAL
        _check_geometry(p, grid)


@st.composite
def _random_grids(draw):
    rows = draw(st.integers(3, 9))
    cols = draw(st.integers(3, 9))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    lab = np.where(rng.random((rows, cols)) < 0.3, rg.OBSTACLE, rg.FREE).astype(np.int8)
    free = np.argwhere(lab == rg.FREE)
    if free.size == 0:
        lab[0, 0] = rg.FREE
        free = np.argwhere(lab == rg.FREE)
    ngoal = draw(st.integers(1, 3))
    for idx in rng.choice(len(free), size=min(ngoal, len(free)), replace=False):
        lab[tuple(free[idx])] = rg.GOAL
    per = (draw(st.booleans()), draw(st.booleans()))
    return rg.Grid(lab, periodic=per)


@settings(max_examples=40)
@given(grid=_random_grids(), bc=st.sampled_from(["dirichlet", "neumann", "blend"]))
def test_random_grids_reach_or_report_no_path(grid, bc):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        if bc == "blend":
            f = rg.solve(grid, k=0.5, method="direct")
        else:
            f = rg.solve(grid, bc=bc, method="direct")
        dirichlet_flat = bool(rg.build_network(grid).flat_regions())
    conn = goal_connected(f.network if bc == "dirichlet" else
                          getattr(f, "neumann", f).network)
    # a degenerate Dirichlet grid: a region with no obstacle, source or fixed wall
    # (fully periodic, say) has every anchor at the low rail and a flat potential;
    # a walk there may stall, and must then say why
    flat = bc != "neumann" and dirichlet_flat
    for c in np.argwhere(grid.free):
        c = tuple(int(v) for v in c)
        p = rg.streamline(f, c)
        q = rg.current_path(f, c)
        if not conn[c]:
            assert p.status == q.status == "no_path"
            assert p.goal is None and len(p.points) == 1
            continue
        for path in (p, q):
            _check_geometry(path, grid)
            if path.status == "reached":
                assert grid.labels[path.goal] == rg.GOAL
                assert tuple(path.cells[-1]) == path.goal
            elif flat:  # Dirichlet, or a blend whose both parts are flat
                assert path.status == "stalled" and "flat" in path.message
            else:  # a Neumann circuit carries no current into a dead end
                assert bc == "neumann" and path.status == "stalled"
                assert "flat" in path.message and "start_as_source" in path.message
        if bc == "dirichlet" and not flat:
            assert p.status == q.status == "reached"


def test_a_flat_dirichlet_region_says_so():
    """A fully periodic grid with no obstacle has no high rail: its potential is flat."""
    lab = np.zeros((3, 3), np.int8)
    lab[2, 1] = rg.GOAL
    grid = rg.Grid(lab, periodic=(True, True))
    with pytest.warns(rg.FlatFieldWarning):
        f = rg.solve(grid, method="direct")
    p = rg.streamline(f, (0, 2))
    assert p.status == "stalled" and p.goal is None
    assert "flat" in p.message and "held at the high rail" in p.message


def test_several_goals_end_at_the_one_reached():
    g = rg.gallery.corridor(30).with_goals([(1, 30)])  # goals at both ends
    f = rg.solve(g, method="direct")
    assert rg.streamline(f, (1, 27)).goal == (1, 30)
    assert rg.streamline(f, (1, 4)).goal == (1, 1)
    assert rg.current_path(f, (1, 27)).goal == (1, 30)


def test_start_in_a_goal_is_reached_at_once():
    f = rg.solve(rg.gallery.room(8), method="direct")
    p = rg.streamline(f, (2, 2))
    assert p.status == "reached" and p.length == 0.0 and p.goal == (2, 2)
    p = rg.streamline(f, (2.3, 1.8))
    assert p.status == "reached" and p.length == pytest.approx(np.hypot(0.3, 0.2))


def test_continuous_start_point():
    f = rg.solve(rg.gallery.u_trap(24), method="direct")
    p = rg.streamline(f, (20.3, 3.2))
    assert p.status == "reached"
    np.testing.assert_allclose(p.points[0], [20.3, 3.2])
    assert tuple(p.cells[0]) == (20, 3)


def test_no_path_by_the_papers_criterion_and_the_graph():
    lab = np.zeros((9, 9), dtype=np.int8)
    lab[2:7, 2] = lab[2:7, 6] = rg.OBSTACLE
    lab[2, 2:7] = lab[6, 2:7] = rg.OBSTACLE  # a closed box around (3..5, 3..5)
    lab[0, 0] = rg.GOAL
    grid = rg.Grid(lab)
    for bc in ("dirichlet", "neumann"):
        f = rg.solve(grid, bc=bc, method="direct")
        assert f.phi[4, 4] == pytest.approx(f.high, abs=1e-14)  # the rail, up to rounding
        assert not goal_connected(f.network)[4, 4]
        p = rg.streamline(f, (4, 4))
        assert p.status == "no_path" and p.goal is None
        assert "(4, 4)" in p.message
        assert rg.current_path(f, (4, 4)).status == "no_path"
        assert rg.streamline(f, (8, 8)).status == "reached"


def test_a_corrupted_field_stalls_and_never_claims_the_goal():
    f = rg.solve(rg.gallery.room(12), method="direct")
    phi = f.phi.copy()
    phi[8, 8] = phi[8, 8] - 0.2  # a local minimum that Kirchhoff's law forbids
    bad = rg.Field(phi=phi, grid=f.grid, network=f.network, bc="dirichlet", method="direct")
    p = rg.streamline(bad, (10, 10), robust=False)
    assert p.status == "stalled" and p.goal is None
    assert tuple(p.cells[-1]) == (8, 8) and "local minimum" in p.message
    q = rg.current_path(bad, (10, 10), robust=False)
    assert q.status == "stalled" and tuple(q.cells[-1]) == (8, 8)


def test_flat_dirichlet_field_falls_back_to_the_robust_potential():
    f = rg.solve(rg.gallery.corridor(80), method="direct")
    assert f.phi[1, 80] == 1.0  # rounded to the rail
    assert has_descent(f)[1, 2:20].all() and not has_descent(f)[1, 60:].all()
    p = rg.streamline(f, (1, 80), robust=False)
    assert p.status == "stalled" and "connected to a goal" in p.message
    p = rg.streamline(f, (1, 80))
    assert p.status == "reached" and p.representation == "log_u"
    assert p.length == pytest.approx(79.0)
    q = rg.current_path(f, (1, 80))
    assert q.status == "reached" and q.representation == "log_u"
    assert not valid_cells(f)[-1] and valid_cells(f, robust=True).all()


def test_the_auto_policy_scans_a_fields_faces_once(monkeypatch):
    """robust="auto" decides from every face of the field; the decision is kept
    with the field's faces, not made again for each streamline."""
    from resistgrid.paths import _robust

    f = rg.solve(rg.gallery.corridor(80), method="direct")
    calls = []
    real = _robust.descent_faces
    monkeypatch.setattr(_robust, "descent_faces", lambda fld: calls.append(fld) or real(fld))
    paths = [rg.streamline(f, (1, c)) for c in (80, 70, 60)]
    assert [p.representation for p in paths] == ["log_u"] * 3
    assert [p.status for p in paths] == ["reached"] * 3
    assert calls == [f]
    fine = rg.solve(rg.gallery.corridor(10), method="direct")
    assert rg.streamline(fine, (1, 10)).representation == "phi"
    assert rg.streamline(fine, (1, 9)).representation == "phi" and calls == [f, fine]


def test_phi_and_log_u_give_the_same_streamline_where_phi_is_precise():
    grid = rg.gallery.u_trap(24)
    f = rg.solve(grid, method="direct")
    r = rg.solve_robust(grid)
    for c in [(20, 3), (2, 2), (10, 12), (12, 20)]:
        p = rg.streamline(f, c, robust=False)
        q = rg.streamline(r, c)
        assert p.representation == "phi" and q.representation == "log_u"
        np.testing.assert_array_equal(p.cells, q.cells)
        np.testing.assert_allclose(p.points, q.points, atol=1e-8)
        np.testing.assert_array_equal(rg.current_path(f, c, robust=False).cells,
                                      rg.current_path(r, c).cells)


def _reference_current_walk(f, start):
    """Slow reference: step to the neighbour with the largest outgoing current."""
    g, phi, lab = f.network.g, f.phi, f.grid.labels
    cur = tuple(start)
    out = [cur]
    while lab[cur] != rg.GOAL:
        best, nxt = 0.0, None
        for a in range(phi.ndim):
            for d in (-1, 1):
                nb = list(cur)
                nb[a] += d
                if not 0 <= nb[a] < phi.shape[a]:
                    continue
                nb = tuple(nb)
                pair = list(cur)
                pair[a] = min(cur[a], nb[a])
                i = g[a][tuple(pair)] * (phi[cur] - phi[nb])
                if i > best:
                    best, nxt = i, nb
        assert nxt is not None
        cur = nxt
        out.append(cur)
    return out


def test_current_path_follows_the_largest_branch_current():
    lab = np.zeros((12, 14), dtype=np.int8)
    lab[3:9, 6] = rg.OBSTACLE
    lab[6, 2] = rg.GOAL
    rng = np.random.default_rng(5)
    cond = [rng.uniform(0.5, 2.0, (11, 14)), rng.uniform(0.5, 2.0, (12, 13))]
    grid = rg.Grid(lab, conductance=cond)
    f = rg.solve(grid, method="direct")
    for c in [(0, 13), (11, 10), (6, 9), (2, 7)]:
        ref = _reference_current_walk(f, c)
        got = [tuple(int(v) for v in x) for x in rg.current_path(f, c, robust=False).cells]
        assert got == ref


def test_lengths_in_world_units_and_metres():
    lab = np.zeros((6, 12), dtype=np.int8)
    lab[2, 0] = rg.GOAL
    f = rg.solve(rg.Grid(lab, spacing=(1.0, 0.5), resolution=0.05), method="direct")
    p = rg.current_path(f, (2, 9))
    assert p.length == 9.0 and p.length_world == pytest.approx(4.5)
    assert p.length_m == pytest.approx(0.45)
    q = rg.streamline(f, (2, 9))
    assert q.length_m == pytest.approx(0.05 * q.length)
    assert rg.streamline(rg.solve(rg.gallery.room(6), method="direct"), (5, 5)).length_m is None


def test_load_map_path_lengths_use_the_map_resolution(tmp_path):
    img = np.full((6, 10), 254, dtype=np.uint8)
    pgm = tmp_path / "m.pgm"
    pgm.write_bytes(b"P5\n10 6\n255\n" + img.tobytes())
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    grid = rg.load_map(tmp_path / "m.yaml").with_goals([(3, 1)])
    p = rg.current_path(rg.solve(grid, method="direct"), (3, 8))
    assert p.status == "reached" and p.length_m == pytest.approx(0.7)


# --- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("start, match", [
    ((30, 3), r"\(30, 3\).*outside"),
    ((-1, 3), r"outside"),
    ((6, 6), r"\(6, 6\) lies inside an obstacle"),
    ((1, 2, 3), r"2 finite coordinates"),
    ((np.nan, 2), r"finite"),
    ("ab", r"start must"),
])
def test_bad_starts_are_refused_with_the_coordinates(start, match):
    f = rg.solve(rg.gallery.u_trap(24), method="direct")
    with pytest.raises(rg.GridError, match=match):
        rg.streamline(f, start)
    if start != (1, 2, 3) and start != "ab":
        with pytest.raises(rg.GridError, match=match):
            rg.current_path(f, start)


def test_bad_options_are_refused():
    f = rg.solve(rg.gallery.room(6), method="direct")
    with pytest.raises(rg.GridError, match="substeps"):
        rg.streamline(f, (1, 1), substeps=0)
    with pytest.raises(rg.GridError, match="max_cells"):
        rg.streamline(f, (1, 1), max_cells=-3)
    with pytest.raises(rg.GridError, match="robust"):
        rg.streamline(f, (1, 1), robust="maybe")
    # integers beyond 64 bits (float() overflows on them; the kernel takes int64)
    for big in (2**63, 10**400):
        with pytest.raises(rg.ParameterError, match=r"max_cells must be an integer >= 1 of at "
                                                    r"most 64 bits .* got \d+$"):
            rg.streamline(f, (1, 1), max_cells=big)
    with pytest.raises(rg.ParameterError, match="substeps must be an integer >= 1; got -"):
        rg.streamline(f, (1, 1), substeps=-10**400)
    assert rg.streamline(f, (1, 1), max_cells=2**63 - 1).reached
    with pytest.raises(rg.GridError, match=r"outside the grid .* axis 1"):
        sample_gradient(f, [[1.0, 6.2]])
    with pytest.raises(rg.GridError, match=r"shape \(M, 2\)"):
        sample_gradient(f, [[1.0, 2.0, 3.0]])


def test_max_cells_stops_a_long_descent_as_stalled():
    f = rg.solve(rg.gallery.corridor(40), method="direct")
    p = rg.streamline(f, (1, 20), max_cells=5)
    assert p.status == "stalled" and "step limit" in p.message and len(p.cells) == 6


# --- plots -------------------------------------------------------------------------------
def test_path_plot_writes_a_png(tmp_path):
    from resistgrid.plotting import save_figure

    f = rg.solve(rg.gallery.u_trap(32), method="direct")
    p = rg.streamline(f, (28, 4))
    ax = p.plot()
    assert "reached" in ax.get_title()
    save_figure(ax, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"



def test_plot_labels_names_labels_that_are_not_a_2d_array():
    from resistgrid.plotting import plot_labels

    for bad in ("x", np.zeros(5), np.zeros((2, 2, 2))):
        with pytest.raises(rg.ParameterError, match="labels must be a 2-D array"):
            plot_labels(bad)


# --- the planner ---------------------------------------------------------------------------
def _ref(grid, **kw):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        return rg.solve(grid, method="direct", **kw)


@pytest.mark.parametrize("goals", [[(1, 1)], [(1, 1), (13, 13), (7, 3)]])
def test_planner_fields_equal_fresh_solves(goals):
    m = rg.gallery.maze(7, seed=4)  # walled all round: the Neumann circuit floats
    start = (11, 9)
    gq = m.with_goals(goals)
    pd = rg.paths.Planner(m, robust=False)
    np.testing.assert_allclose(pd.field(goals).phi, _ref(gq).phi, atol=1e-13)
    pr = rg.paths.Planner(m)
    ref = rg.solve_robust(gq)
    got = pr.field(goals)
    assert isinstance(got, rg.RobustField)
    np.testing.assert_array_equal(np.isfinite(got.log_u), np.isfinite(ref.log_u))
    fin = np.isfinite(ref.log_u)
    np.testing.assert_allclose(got.log_u[fin], ref.log_u[fin], rtol=1e-12, atol=1e-13)
    pn = rg.paths.Planner(m, bc="neumann")
    assert pn.start_as_source
    gs = gq.with_sources([start])
    np.testing.assert_allclose(pn.field(goals, start).phi, _ref(gs, bc="neumann").phi,
                               atol=1e-12)
    pb = rg.paths.Planner(m, k=0.25)
    np.testing.assert_allclose(pb.field(goals, start).phi,
                               rg.blend(_ref(gs), _ref(gs, bc="neumann", wall="open"), 0.25).phi,
                               atol=1e-12)


def test_planner_anchored_neumann_with_the_wall_fixed_equals_a_fresh_solve():
    room = rg.Grid(np.zeros((14, 16), dtype=np.int8))
    pn = rg.paths.Planner(room, bc="neumann", start_as_source=False)
    gq = room.with_goals([(3, 3), (10, 4)])
    np.testing.assert_allclose(pn.field([(3, 3), (10, 4)]).phi, _ref(gq, bc="neumann").phi,
                               atol=1e-13)
    pn2 = rg.paths.Planner(room, bc="neumann")  # source-sink: wall left open
    gs = room.with_goals([(3, 3)]).with_sources([(12, 14)])
    np.testing.assert_allclose(pn2.field([(3, 3)], (12, 14)).phi,
                               _ref(gs, bc="neumann", wall="open").phi, atol=1e-12)


def test_planner_paths_reach_from_every_cell_of_a_maze_for_every_circuit():
    m = rg.gallery.maze(5, seed=7)
    goal = (1, 1)
    cells = [tuple(c) for c in np.argwhere(m.free)]
    for kw in ({"bc": "dirichlet"}, {"bc": "neumann"}, {"k": 0.5}):
        pl = rg.paths.Planner(m, **kw)
        for c in cells:
            p = pl.plan(c, [goal])
            assert p.status == "reached", (kw, c, p.message)
            _check_geometry(p, p.field.grid)
            assert pl.plan(c, [goal], method="current").status == "reached"


def test_planner_reports_no_path_across_components():
    lab = np.zeros((8, 12), dtype=np.int8)
    lab[:, 6] = rg.OBSTACLE
    grid = rg.Grid(lab)
    for kw in ({"bc": "dirichlet"}, {"bc": "neumann"}, {"k": 0.5}):
        p = rg.paths.Planner(grid, **kw).plan((4, 10), [(4, 2)])
        assert p.status == "no_path" and p.goal is None, (kw, p.message)


def test_plan_helper_and_bad_queries():
    g = rg.gallery.u_trap(20)
    p = rg.paths.plan(g, (17, 2), [(17, 10)], bc="neumann")
    assert p.status == "reached" and p.goal == (17, 10)
    with pytest.raises(rg.GridError, match="at least one goal"):
        rg.paths.Planner(rg.Grid(np.zeros((4, 4), dtype=np.int8))).plan((1, 1), [])
    pl = rg.paths.Planner(g)
    with pytest.raises(rg.GridError, match=r"goal \(5, 5\) lies inside an obstacle"):
        pl.plan((17, 2), [(5, 5)])
    with pytest.raises(rg.GridError, match=r"start \(5, 5\) lies inside an obstacle"):
        pl.plan((5, 5), [(17, 10)])
    with pytest.raises(rg.GridError, match="method"):
        pl.plan((17, 2), [(17, 10)], method="astar")


def test_planner_reaches_the_far_end_of_a_long_one_cell_maze():
    m = rg.gallery.maze(24, seed=1)  # 49 x 49, 1-cell corridors
    pl = rg.paths.Planner(m)
    f = pl.field([(1, 1)])
    far = np.unravel_index(np.argmin(np.where(np.isfinite(f.log_u), f.log_u, 0.0)), m.shape)
    assert f.log10_u[far] < -300  # far below float64's range
    p = pl.plan(far, [(1, 1)])
    assert p.status == "reached" and p.representation == "log_u" and p.length > 400


def test_planner_with_a_goal_region_of_many_cells_matches_a_fresh_solve():
    room = rg.Grid(np.zeros((30, 30), dtype=np.int8)).with_obstacles(
        np.pad(np.ones((6, 20), bool), ((12, 12), (5, 5))))
    region = [(r, c) for r in range(0, 3) for c in range(0, 30)]  # 90 goal cells
    f = rg.paths.Planner(room).field(region)
    ref = rg.solve_robust(room.with_goals(region))
    fin = np.isfinite(ref.log_u)
    np.testing.assert_allclose(f.log_u[fin], ref.log_u[fin], rtol=1e-12, atol=1e-13)
    p = rg.paths.Planner(room).plan((28, 15), region)
    assert p.status == "reached" and p.goal[0] == 2


def test_planner_robust_query_below_underflow_matches_solve_robust():
    # deep enough that the first (float64) level leaves cells behind: the rest
    # is solved at once with extended-exponent substitutions
    m = rg.gallery.maze(30, seed=2)
    goals = [tuple(int(v) for v in np.argwhere(m.labels == rg.GOAL)[0])]
    m = m.replace(labels=np.where(m.labels == rg.GOAL, rg.FREE, m.labels).astype(np.int8))
    got = rg.paths.Planner(m).field(goals)
    assert len(got.level_sizes) == 2
    ref = rg.solve_robust(m.with_goals(goals))
    fin = np.isfinite(ref.log_u)
    assert ref.log10_u[fin].min() < -400
    np.testing.assert_array_equal(np.isfinite(got.log_u), fin)
    np.testing.assert_allclose(got.log_u[fin], ref.log_u[fin], rtol=1e-12, atol=1e-10)


def test_a_rounding_level_minimum_in_a_dead_end_is_reported_flat():
    """Neumann dead end: the exact potential is flat there, float64 leaves it 1 ulp
    below its neighbour; the walk must say the field is flat, not a local minimum."""
    import warnings

    grid = rg.Grid(np.array([[1, 1, 1], [0, 1, 2], [1, 0, 0], [0, 1, 1]]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        f = rg.solve(grid, bc="neumann", method="direct")
    for path in (rg.streamline(f, (2, 1)), rg.current_path(f, (2, 1))):
        assert path.status == "stalled"
        assert "flat" in path.message and "start_as_source" in path.message


def _pollock_points(path, fc, substeps):
    """Every point of ``path`` again, from the closed form of the flow in each
    cell: ``v_a(s) = lo + (hi - lo)(s + 1/2)``, so ``s_a(t) = s_a + v0_a
    (e^(b t) - 1) / b``, the exit time the least ``ln(v_face / v0) / b`` of
    the axes moving towards a face, and ``substeps`` points at equal times.
    Each cell starts from the path's own point on its entry face, so the
    rounding of one cell does not carry into the next."""
    shape = tuple(int(n) for n in fc.shape)
    h2 = np.asarray(fc.spacing) ** 2
    out = [np.asarray(path.points[0], dtype=np.float64)]
    for j, c in enumerate(path.cells[:-1]):
        flat = np.ravel_multi_index(tuple(c), shape)
        lo = fc.vminus[:, flat] / h2
        hi = fc.vplus[:, flat] / h2
        s = path.points[j * substeps] - c
        b = hi - lo
        v0 = lo + b * (s + 0.5)
        times = []
        for a in range(len(shape)):
            toward = hi[a] if v0[a] > 0 else lo[a]
            if v0[a] == 0 or np.sign(toward) != np.sign(v0[a]):
                times.append(np.inf)
            elif b[a] == 0:
                times.append((0.5 * np.sign(v0[a]) - s[a]) / v0[a])
            else:  # ln(v_face / v0) / b, with v_face - v0 = b d (d to the face)
                d = 0.5 * np.sign(v0[a]) - s[a]
                times.append(np.log1p(b[a] * d / v0[a]) / b[a])
        axis = int(np.argmin(times))
        for k in range(1, substeps + 1):
            t = times[axis] * k / substeps
            with np.errstate(invalid="ignore", divide="ignore"):
                move = np.where(b == 0, v0 * t, v0 * np.expm1(b * t) / b)
            p = np.clip(s + move, -0.5, 0.5)
            if k == substeps:
                p[axis] = 0.5 * np.sign(v0[axis])
            out.append(c + p)
    out.append(np.asarray(path.cells[-1], dtype=np.float64))  # the goal's centre
    return np.array(out)


@pytest.mark.parametrize("grid", [rg.gallery.boxes((96, 96)), rg.gallery.rooms((24,) * 3, room=6)],
                         ids=["boxes 2-D", "rooms 3-D"])
@pytest.mark.parametrize("substeps", [1, 3, 4])
def test_streamline_points_follow_the_closed_form_in_every_cell(grid, substeps):
    """The kernel's points (one exponential per axis and cell, its powers by
    recursion) against the closed form evaluated directly, on paths of
    hundreds of cells in 2-D and 3-D."""
    from resistgrid.paths._faces import descent_faces

    f = rg.solve_robust(grid)
    fc = descent_faces(f)
    rng = np.random.default_rng(11)
    starts = np.argwhere(rg.paths.goal_connected(f.network) & (grid.labels == rg.FREE))
    crossed = 0
    for s in starts[rng.choice(len(starts), 12, replace=False)]:
        x = s + rng.uniform(-0.45, 0.45, s.size)
        p = rg.streamline(f, x, substeps=substeps)
        assert p.reached
        ref = _pollock_points(p, fc, substeps)
        assert ref.shape == p.points.shape
        np.testing.assert_allclose(p.points, ref, rtol=0, atol=1e-9)
        crossed += len(p.cells) - 1
    assert crossed > 100


@st.composite
def _conducting_grids(draw):
    """Small non-periodic 2-D and 3-D grids: random obstacles, log-normal
    conductances, unequal spacings and one or two goals."""
    from tests._problems import conductances, labels

    shape = tuple(draw(st.lists(st.integers(3, 8), min_size=2, max_size=3)))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    lab = labels(shape, rng, fraction=0.2)
    if draw(st.booleans()):
        free = np.argwhere(lab == rg.FREE)
        lab[tuple(free[rng.integers(len(free))])] = rg.GOAL
    spacing = tuple(draw(st.lists(st.floats(0.25, 4.0), min_size=len(shape),
                                  max_size=len(shape))))
    g = conductances(shape, (False,) * len(shape), seed)
    return rg.Grid(lab, spacing=spacing, conductance=g), seed


@settings(max_examples=60, deadline=None)
@given(case=_conducting_grids(), substeps=st.integers(1, 6))
def test_streamline_points_follow_the_closed_form_on_random_grids(case, substeps):
    """Every point of a streamline from every goal-connected free cell (an
    off-centre start in it) against the closed form of the flow in each cell.
    The field is the robust one: a float64 potential at the rail has faces of
    rounding noise, where the flow (and any closed form of it) is decided by
    the rounding."""
    from resistgrid.paths._faces import descent_faces

    grid, seed = case
    f = rg.solve_robust(grid)
    fc = descent_faces(f)
    rng = np.random.default_rng(seed)
    starts = np.argwhere(rg.paths.goal_connected(f.network) & (grid.labels == rg.FREE))
    for s in starts:
        p = rg.streamline(f, s + rng.uniform(-0.4, 0.4, s.size), substeps=substeps)
        assert p.reached
        ref = _pollock_points(p, fc, substeps)
        assert ref.shape == p.points.shape
        np.testing.assert_allclose(p.points, ref, rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(grid=_random_grids(), robust=st.booleans())
def test_valid_cells_is_the_descent_and_the_streamline_of_each_cell(grid, robust):
    """The batched, threaded walks of valid_cells against one streamline per
    free cell (one substep), on periodic and bounded random grids, on one
    thread and on two."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        f = rg.solve_robust(grid) if robust else rg.solve(grid, method="direct")
    cells = np.argwhere(grid.free)
    expect = []
    for c in cells:
        c = tuple(int(v) for v in c)
        p = rg.streamline(f, c, robust=False, substeps=1)
        expect.append(bool(has_descent(f)[c]) and p.reached)
    for workers in (1, 2):
        np.testing.assert_array_equal(valid_cells(f, cells, workers=workers), expect)


def test_valid_cells_refuses_cells_outside_the_grid():
    f = rg.solve(rg.gallery.room(6), method="direct")
    with pytest.raises(rg.GridError, match=r"cells must lie inside the grid of shape \(6, 6\); "
                                           r"got \(2, 6\)"):
        valid_cells(f, [[1, 1], [2, 6]])
    with pytest.raises(rg.ParameterError, match="workers"):
        valid_cells(f, [[1, 1]], workers=0)
    assert valid_cells(f, np.zeros((0, 2), dtype=int)).shape == (0,)


def test_valid_cells_in_batches_with_a_progress_bar(monkeypatch, capsys):
    """Batches of starts (a step of the bar each) give the same answer as one."""
    import resistgrid.paths._streamline as sl

    f = rg.solve_robust(rg.gallery.boxes((40, 40)))
    cells = np.argwhere(rg.paths.goal_connected(f.network))
    whole = valid_cells(f, cells, progress=False)
    assert whole.all() and capsys.readouterr().err == ""
    monkeypatch.setattr(sl, "VALID_BATCH", 97)
    np.testing.assert_array_equal(valid_cells(f, cells, progress=True), whole)
    err = capsys.readouterr().err
    assert "valid cells" in err and f"/{len(cells)}" in err  # the bar, over every start


@pytest.mark.parametrize("spacing", [1.0, (1.0, 0.5), (0.5, 0.5), (2.0, 1.0)])
def test_streamline_world_length_sums_its_scaled_steps(spacing):
    # the walk sums each substep's length in grid and in world units; with
    # unit spacing both are the same sums (one root a step), bit for bit
    lab = np.zeros((9, 14), dtype=np.int8)
    lab[4, 7] = rg.OBSTACLE
    lab[1, 1] = rg.GOAL
    f = rg.solve(rg.Grid(lab, spacing=spacing), method="direct")
    p = rg.streamline(f, (7.2, 12.3))
    assert p.status == "reached"
    steps = np.diff(p.points, axis=0)
    h = np.broadcast_to(np.asarray(spacing, dtype=float), (2,))
    assert p.length == pytest.approx(np.sqrt((steps ** 2).sum(axis=1)).sum(), rel=1e-12)
    assert p.length_world == pytest.approx(
        np.sqrt(((steps * h) ** 2).sum(axis=1)).sum(), rel=1e-12)
    if np.all(h == 1.0):
        assert p.length_world == p.length


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 6), st.integers(1, 6), st.booleans(), st.integers(-8, 14),
       st.integers(-8, 14), st.integers(0, 2**16))
def test_a_start_of_ints_is_read_as_its_centre(h, w, per, i, j, seed):
    # the tuple-of-ints shortcut gives the cell, the point and the errors of
    # the general reading (the same start as an array of floats)
    from resistgrid.exceptions import GridError
    from resistgrid.paths._path import start_point

    labels = np.where(np.random.default_rng(seed).random((h, w)) < 0.3, rg.OBSTACLE, rg.FREE)
    grid = rg.Grid(labels.astype(np.int8), periodic=(per, False))

    def read(start):
        try:
            x, cell = start_point(start, grid)
        except GridError as e:
            return "outside" if "outside" in str(e) else "obstacle"
        return x.tolist(), cell

    assert read((i, j)) == read(np.array([i, j], dtype=float))
