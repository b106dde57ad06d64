"""The multigrid on several threads: the same iterates as on one."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import resistgrid as rg
from resistgrid._validation import check_workers
from resistgrid.exceptions import GridError
from resistgrid.precision._multigrid import u_network
from resistgrid.solvers import _threads, solve_network
from resistgrid.solvers import multigrid as M
from resistgrid.solvers.multigrid import _grid_level
from resistgrid.solvers.multigrid import _kernels as K


def _grid(shape, seed, *, fraction=0.2, periodic=False, conductance=False):
    rng = np.random.default_rng(seed)
    lab = np.where(rng.random(shape) < fraction, rg.OBSTACLE, rg.FREE).astype(np.int8)
    lab.reshape(-1)[rng.integers(lab.size)] = rg.GOAL
    grid = rg.Grid(lab, periodic=periodic)
    if conductance:
        cond = [rng.lognormal(0.0, 0.7, size=grid.pair_shape(a)) for a in range(grid.ndim)]
        grid = grid.replace(conductance=cond)
    return grid


def _fine(grid, bc):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
        net = rg.build_network(grid, bc=bc)
    h = M.Hierarchy(net)
    return net, h


def _cuts(m, sizes):
    """Chunk bounds from chunk sizes (each even, the last takes the rest)."""
    cuts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return np.append(cuts[cuts < m], m)


@settings(max_examples=40, deadline=None)
@given(
    dims=st.sampled_from([(2, 24, 48), (2, 41, 19), (2, 30, 17), (3, 20, 7), (3, 17, 9),
                          (3, 22, 6)]),
    chunk=st.lists(st.sampled_from([4, 6, 8, 10]), min_size=1, max_size=4),
    bc=st.sampled_from(["dirichlet", "neumann"]),
    wrap=st.booleans(),
    zero=st.booleans(),
    seed=st.integers(0, 10_000),
)
def test_threaded_sweeps_give_the_single_thread_iterates(dims, chunk, bc, wrap, zero, seed):
    ndim, m, n = dims
    shape = (m, n) if ndim == 2 else (m, n, n)
    periodic = (wrap,) + (False,) * (ndim - 1)  # grid axis 0 is the slab axis
    _, h = _fine(_grid(shape, seed, periodic=periodic, conductance=seed % 2 == 0), bc)
    F = h.fine
    assume(h.levels and F.colour == 0)  # an odd periodic axis stays on one thread
    m3 = F.shape3[0] if F.shape3[0] > 1 else F.shape3[1]
    cuts = _cuts(m3, chunk)
    assume(cuts.size >= 3 and np.diff(cuts).min() >= 4)
    rng = np.random.default_rng(seed)
    b = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    x0 = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    nc = h._work[0][1].size
    e = rng.standard_normal(nc)
    x1, x2 = x0.copy(), x0.copy()
    r1, r2 = np.zeros(nc), np.zeros(nc)
    K.grid_sweep_restrict(x1, b, F.w, F.d, *F.g, *F.per, F.span, F.agg, r1, 0, zero)
    K.grid_sweep_restrict_par(x2, b, F.w, F.d, *F.g, *F.per, F.span, F.agg, r2, zero, cuts)
    np.testing.assert_array_equal(x2, x1)
    np.testing.assert_allclose(r2, r1, rtol=1e-13, atol=1e-13 * np.abs(r1).max())
    d1 = K.grid_prolong_sweep(x1, b, F.w, *F.g, *F.per, F.span, F.agg, e, 1.5, 0)
    d2 = K.grid_prolong_sweep_par(x2, b, F.w, *F.g, *F.per, F.span, F.agg, e, 1.5, cuts)
    np.testing.assert_array_equal(x2, x1)
    assert d2 == pytest.approx(d1, rel=1e-12, abs=1e-12)
    q1, q2 = np.empty_like(x1), np.empty_like(x1)
    a1 = K.grid_apply(x1, q1, F.d, *F.g, *F.per, F.span)
    a2 = K.grid_apply_par(x1, q2, F.d, *F.g, *F.per, F.span, cuts.size - 1)
    np.testing.assert_array_equal(q2, q1)
    assert a2 == pytest.approx(a1, rel=1e-12, abs=1e-12)


def test_threaded_cg_updates_match():
    rng = np.random.default_rng(3)
    x, r, p, q, z = (rng.standard_normal(1001) for _ in range(5))
    x2, r2, p2 = x.copy(), r.copy(), p.copy()
    rr1 = K.update_xr(x, r, p, q, 0.3)
    rr2 = K.update_xr_par(x2, r2, p2, q, 0.3, 3)
    np.testing.assert_array_equal(x2, x)
    np.testing.assert_array_equal(r2, r)
    assert rr2 == pytest.approx(rr1, rel=1e-13)
    K.update_p(p, z, 0.7)
    K.update_p_par(p2, z, 0.7, 3)
    np.testing.assert_array_equal(p2, p)


def test_cuts_are_even_and_skip_what_cannot_be_threaded(monkeypatch):
    monkeypatch.setattr(_grid_level, "PAR_MIN", 64)
    _, h = _fine(_grid((50, 40), 1), "dirichlet")
    cuts = h.fine.cuts(2)
    assert cuts.tolist() == [0, 24, 50]  # the slabs of a 2-D grid are its rows
    assert h.fine.cuts(3).tolist() == [0, 16, 32, 50]
    assert h.fine.cuts(1) is None
    for periodic in ((False, True), (True, False), True):  # even periodic axes
        _, h = _fine(_grid((50, 40), 1, periodic=periodic), "dirichlet")
        assert h.fine.cuts(2).tolist() == [0, 24, 50]
    # an improper colouring (an odd periodic axis), too few slabs: one thread
    _, h = _fine(_grid((50, 41), 1, periodic=(False, True)), "dirichlet")
    assert h.fine.colour == -1 and h.fine.cuts(2) is None
    _, h = _fine(_grid((12, 200), 1), "dirichlet")
    assert h.fine.cuts(2) is None
    monkeypatch.setattr(_grid_level, "PAR_MIN", 10**9)
    _, h = _fine(_grid((50, 40), 1), "dirichlet")
    assert h.fine.cuts(2) is None


@pytest.mark.parametrize(
    ("shape", "periodic", "bc"),
    [((96, 80), False, "dirichlet"), ((96, 80), False, "neumann"),
     ((64, 66), (True, False), "dirichlet"), ((64, 66), (False, True), "dirichlet"),
     ((33, 64), True, "neumann"),
     ((40, 24, 18), False, "dirichlet"), ((40, 24, 18), (False, True, False), "neumann")],
)
def test_threaded_solve_agrees_with_one_thread_and_direct(monkeypatch, shape, periodic, bc):
    monkeypatch.setattr(_grid_level, "PAR_MIN", 256)
    grid = _grid(shape, 11, periodic=periodic)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
        net = rg.build_network(grid, bc=bc)
        one, _, i1 = solve_network(net, method="multigrid", tol=1e-12, workers=1)
        two, _, i2 = solve_network(net, method="multigrid", tol=1e-12, workers=2)
        ref, _, _ = solve_network(net, method="direct")
    assert abs(i1["iterations"] - i2["iterations"]) <= 1
    np.testing.assert_allclose(two, one, rtol=0, atol=1e-11)
    np.testing.assert_allclose(two, ref, rtol=0, atol=1e-8)


def test_solve_passes_workers_through():
    g = rg.gallery.boxes((200, 200), seed=2)
    f1 = rg.solve(g, method="multigrid", workers=1)
    f2 = rg.solve(g, method="multigrid", workers=2)
    np.testing.assert_allclose(f2.phi, f1.phi, rtol=0, atol=1e-12)
    fk = rg.solve(g, method="multigrid", k=0.5, workers=2)
    assert np.isfinite(fk.phi).all()


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True])
def test_workers_must_be_a_positive_integer(bad):
    g = rg.gallery.boxes((16, 16))
    with pytest.raises(GridError, match="workers must be a positive integer or None"):
        rg.solve(g, method="multigrid", workers=bad)
    assert issubclass(GridError, ValueError)


def _boxes_network(seed):
    return rg.build_network(rg.gallery.boxes((256, 256), seed=seed))


def test_info_reports_the_threads_used():
    _, _, info = solve_network(_boxes_network(1), method="multigrid", workers=1)
    assert info["workers"] == 1
    _, _, info = solve_network(_boxes_network(1), method="multigrid", workers=2)
    assert info["workers"] == min(2, check_workers(None))


def test_concurrent_threaded_solves_agree():
    """Python threads solving at once: one runs threaded, the others on one
    thread, and every result is the single-thread one."""
    import threading

    nets = [_boxes_network(s) for s in range(3)]
    ref = [solve_network(_boxes_network(s), method="multigrid", workers=1)[0] for s in range(3)]
    out = [None] * 3

    def run(i):
        out[i] = solve_network(nets[i], method="multigrid", workers=2)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for (phi, _, _), r in zip(out, ref):
        np.testing.assert_allclose(phi, r, rtol=0, atol=1e-12)
    assert not _threads._THREADED.locked()


def _child_solve(queue):
    phi, _, info = solve_network(_boxes_network(5), method="multigrid", workers=2)
    queue.put((info["workers"], float(phi.sum())))


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs os.fork")
def test_forked_child_solves_on_one_thread():
    import multiprocessing as mp

    solve_network(_boxes_network(5), method="multigrid", workers=2)  # threads used here first
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child_solve, args=(queue,))
    proc.start()
    workers, total = queue.get(timeout=120)
    proc.join(timeout=60)
    assert proc.exitcode == 0
    ref, _, _ = solve_network(_boxes_network(5), method="multigrid", workers=1)
    assert workers == 1
    assert total == pytest.approx(float(ref.sum()), rel=1e-13)


def test_threaded_solve_on_a_cropped_finest_level(monkeypatch):
    monkeypatch.setattr(_grid_level, "PAR_MIN", 256)
    rng = np.random.default_rng(8)
    lab = np.full((160, 120), rg.OBSTACLE, np.int8)
    inner = np.where(rng.random((100, 70)) < 0.2, rg.OBSTACLE, rg.FREE).astype(np.int8)
    inner[50, 35] = rg.GOAL
    lab[30:130, 25:95] = inner
    net = rg.build_network(rg.Grid(lab))
    two, _, _ = solve_network(net, method="multigrid", tol=1e-12, workers=2)
    assert M.build_hierarchy(net).fine.shape3 == (1, 102, 72)
    one, _, _ = solve_network(rg.build_network(rg.Grid(lab)), method="multigrid", tol=1e-12,
                              workers=1)
    ref, _, _ = solve_network(rg.build_network(rg.Grid(lab)), method="direct")
    np.testing.assert_allclose(two, one, rtol=0, atol=1e-11)
    np.testing.assert_allclose(two, ref, rtol=0, atol=1e-8)


@pytest.mark.parametrize(("shape", "periodic"), [((24, 48), (True, False)),
                                                 ((10, 6, 8), (True, False, True))])
def test_a_sweep_is_every_red_cell_then_every_black_one(shape, periodic):
    """Also across the wrap of a periodic slab axis, where the fused sweep
    updates the last plane's red cells first."""
    _, h = _fine(_grid(shape, 3, periodic=periodic), "dirichlet")
    F = h.fine
    assert F.colour == 0 and (F.per[0] if F.shape3[0] > 1 else F.per[1])
    rng = np.random.default_rng(3)
    b = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    x0 = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    x1, ref = x0.copy(), x0.copy()
    K.grid_sweep_restrict(x1, b, F.w, F.d, *F.g, *F.per, F.span, F.agg, np.zeros(F.n), 0, False)
    n0, n1 = F.shape3[:2]
    for c in (0, 1):  # the unfused reference, row by row
        for i in range(n0):
            for j in range(n1):
                K.relax_rows(ref, b, F.w, *F.g, *F.per, F.span, i, j, j + 1, c, False)
    np.testing.assert_array_equal(x1, ref)
    # and the backward sweep is its exact reverse: black cells, then red ones
    x2, ref2 = x0.copy(), x0.copy()
    K.grid_prolong_sweep(x2, b, F.w, *F.g, *F.per, F.span, F.agg, np.zeros(F.n), 0.0, 0)
    for c in (1, 0):
        for i in range(n0 - 1, -1, -1):
            for j in range(n1 - 1, -1, -1):
                K.relax_rows(ref2, b, F.w, *F.g, *F.per, F.span, i, j, j + 1, c, True)
    np.testing.assert_array_equal(x2, ref2)


@settings(max_examples=25, deadline=None)
@given(ndim=st.sampled_from([2, 3]), wrap=st.booleans(), seed=st.integers(0, 10_000),
       radius=st.floats(0.2, 0.9))
def test_sweeps_within_the_rows_spans_give_the_whole_rows_iterates(ndim, wrap, seed, radius):
    """A level whose unknowns fill part of each row (a shell far from the goal,
    as a level of the robust solve leaves) is swept over each row's span of
    unknowns only; the iterate, the restricted residual and ``b . x`` are those
    of sweeping every cell of every row, on one thread and on several."""
    shape = (40, 36) if ndim == 2 else (18, 16, 14)
    grid = _grid(shape, seed, fraction=0.1, periodic=(False,) * (ndim - 1) + (wrap,))
    net = rg.build_network(grid)
    far = np.linalg.norm(np.indices(shape) / np.array(shape).reshape((-1,) + (1,) * ndim),
                         axis=0) > radius
    R = net.unknown & far
    assume(R.any())
    h = M.Hierarchy(u_network(net, ~R, np.zeros(shape)))
    F = h.fine
    assume(h.levels and F.colour == 0)
    spans = F.span
    assert (spans[..., 1] - spans[..., 0]).sum() < F.n  # some rows are cut short
    whole = np.zeros_like(spans)
    whole[..., 1] = F.shape3[2]
    rng = np.random.default_rng(seed)
    b = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    x0 = np.where(F.w > 0, rng.standard_normal(F.shape3), 0.0)
    nc = h._work[0][1].size
    e = rng.standard_normal(nc)
    m3 = F.shape3[0] if F.shape3[0] > 1 else F.shape3[1]
    cuts = _cuts(m3, [8])
    for zero in (False, True):
        xs, rs, ds = [], [], []
        for sp in (spans, whole):
            x = x0.copy()
            r = np.zeros(nc)
            K.grid_sweep_restrict(x, b, F.w, F.d, *F.g, *F.per, sp, F.agg, r, 0, zero)
            d = K.grid_prolong_sweep(x, b, F.w, *F.g, *F.per, sp, F.agg, e, 1.5, 0)
            xp = x0.copy()
            rp = np.zeros(nc)
            K.grid_sweep_restrict_par(xp, b, F.w, F.d, *F.g, *F.per, sp, F.agg, rp, zero, cuts)
            dp = K.grid_prolong_sweep_par(xp, b, F.w, *F.g, *F.per, sp, F.agg, e, 1.5, cuts)
            xs += [x, xp]
            rs += [r, rp]
            ds += [d, dp]
        np.testing.assert_array_equal(xs[0], xs[2])
        np.testing.assert_array_equal(xs[1], xs[3])
        np.testing.assert_array_equal(rs[0], rs[2])
        np.testing.assert_array_equal(rs[1], rs[3])
        assert ds[0] == ds[2] and ds[1] == ds[3]
    # the operator: 0 outside the spans, written over whatever the buffer held
    qs, dots = [], []
    for sp in (spans, whole):
        for nt in (0, 2):
            q = rng.standard_normal(F.shape3)
            dots.append(K.grid_apply_par(x0, q, F.d, *F.g, *F.per, sp, nt) if nt
                        else K.grid_apply(x0, q, F.d, *F.g, *F.per, sp))
            qs.append(q)
    for q, dot in zip(qs[1:], dots[1:]):
        np.testing.assert_array_equal(q, qs[0])
        assert dot == pytest.approx(dots[0], rel=1e-13)
    np.testing.assert_array_equal(qs[0][F.w == 0], 0.0)
