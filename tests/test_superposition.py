"""The k-superposition phi = k phi_D + (1 - k) phi_N: harmonic, no local minima,
collision-free paths whose clearance from obstacles grows with k."""

from __future__ import annotations

import numpy as np
import pytest

import resistgrid as rg
from resistgrid.paths import descent_faces, goal_connected


def _stencil_residual(phi, labels, *, open_obstacles, high=1.0):
    """Independent 5-point Kirchhoff residual sum_j (phi_j - phi_i) at every cell.

    Obstacles (and the wall, held at ``high``) are neighbours at the high rail,
    or, with ``open_obstacles``, obstacle edges are open (the Neumann stencil;
    the wall still conducts at free border cells)."""
    p = np.pad(phi, 1, constant_values=high)
    lab = np.pad(labels, 1, constant_values=-1)  # -1: the wall
    res = np.zeros(phi.shape)
    centre = p[1:-1, 1:-1]
    for sl in ((slice(0, -2), slice(1, -1)), (slice(2, None), slice(1, -1)),
               (slice(1, -1), slice(0, -2)), (slice(1, -1), slice(2, None))):
        nb = p[sl]
        conduct = np.ones(phi.shape, dtype=bool)
        if open_obstacles:
            conduct = lab[sl] != rg.OBSTACLE
        res += np.where(conduct, nb - centre, 0.0)
    return res


@pytest.mark.parametrize("k", [0.0, 0.3, 0.5, 1.0])
def test_blend_is_harmonic_at_every_free_cell(k):
    grid = rg.gallery.boxes((40, 40), fraction=0.25, seed=3)
    f = rg.solve(grid, k=k, method="direct")
    assert f.bc == "blend" and f.k == k
    free = grid.free
    lab = grid.labels
    obstacle_nb = np.zeros(grid.shape, dtype=bool)
    po = np.pad(lab == rg.OBSTACLE, 1)
    for sl in ((slice(0, -2), slice(1, -1)), (slice(2, None), slice(1, -1)),
               (slice(1, -1), slice(0, -2)), (slice(1, -1), slice(2, None))):
        obstacle_nb |= po[sl]
    # away from obstacles both stencils agree: the plain Laplacian of the blend is zero
    plain = _stencil_residual(f.phi, lab, open_obstacles=False)
    inner = free & ~obstacle_nb
    assert np.abs(plain[inner]).max() < 1e-12
    # next to obstacles the blend obeys the k-combination of the two stencils
    rd = _stencil_residual(f.dirichlet.phi, lab, open_obstacles=False)
    rn = _stencil_residual(f.neumann.phi, lab, open_obstacles=True)
    combo = k * rd + (1 - k) * rn
    assert np.abs(combo[free]).max() < 1e-12
    # ... and not the plain one (the Neumann part is not harmonic through the obstacle)
    if 0 < k < 1:
        assert np.abs(plain[free & obstacle_nb]).max() > 1e-6
    assert f.residual < 1e-12
    for a in range(2):
        np.testing.assert_allclose(
            f.currents[a], k * f.dirichlet.currents[a] + (1 - k) * f.neumann.currents[a])


@pytest.mark.parametrize("k", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("make", [lambda: rg.gallery.u_trap(32),
                                  lambda: rg.gallery.boxes((40, 40), fraction=0.25, seed=3)])
def test_blend_has_no_local_minima(k, make):
    grid = make()
    f = rg.solve(grid, k=k, method="direct")
    conn = goal_connected(f.neumann.network)
    p = np.pad(f.phi, 1, constant_values=np.inf)
    lower = np.zeros(grid.shape, dtype=bool)
    for sl in ((slice(0, -2), slice(1, -1)), (slice(2, None), slice(1, -1)),
               (slice(1, -1), slice(0, -2)), (slice(1, -1), slice(2, None))):
        lower |= p[sl] < f.phi
    assert lower[conn].all()


@pytest.mark.parametrize("k", [0.1, 0.5, 0.9])
def test_blend_repels_at_every_obstacle_face(k):
    """The paper's collision-free argument: on a face between a free cell and an
    obstacle the descent has the outward component k dphi_D/dn > 0."""
    grid = rg.gallery.boxes((40, 40), fraction=0.25, seed=3)
    f = rg.solve(grid, k=k, method="direct")
    fc = descent_faces(f)
    obs = grid.obstacles.ravel()
    free = grid.free.ravel()
    shape = grid.shape
    idx = np.arange(grid.size).reshape(shape)
    checked = 0
    for a in range(2):
        lo = idx[(slice(None),) * a + (slice(0, -1),)].ravel()
        hi = idx[(slice(None),) * a + (slice(1, None),)].ravel()
        m = free[lo] & obs[hi]  # obstacle on the + side of a free cell
        assert (fc.vplus[a, lo[m]] < 0).all()
        m2 = free[hi] & obs[lo]  # obstacle on the - side
        assert (fc.vminus[a, hi[m2]] > 0).all()
        checked += m.sum() + m2.sum()
    assert checked > 50
    fn = rg.solve(grid, bc="neumann", method="direct")  # k = 0: no normal component at all
    fcn = descent_faces(fn)
    lo = idx[:-1, :].ravel()
    hi = idx[1:, :].ravel()
    m = free[lo] & obs[hi]
    assert (fcn.vplus[0, lo[m]] == 0).all()


def _check_free(path, grid):
    for c in path.cells[1:]:
        assert grid.labels[tuple(c)] in (rg.FREE, rg.GOAL)


@pytest.mark.parametrize("k", [0.0, 0.25, 0.75, 1.0])
def test_blend_streamlines_are_collision_free_and_reach(k):
    grid = rg.gallery.u_trap(32)
    f = rg.solve(grid, k=k, method="direct")
    for c in np.argwhere(goal_connected(f.neumann.network))[::9]:
        p = rg.streamline(f, tuple(c))
        assert p.status == "reached", (k, tuple(c), p.message)
        _check_free(p, grid)


def _clearance(points, obstacles, shape):
    """Distance from each point to the nearest obstacle cell (a unit box) or the wall."""
    d = np.abs(points[:, None, :] - obstacles[None, :, :]) - 0.5
    d = np.sqrt((np.maximum(d, 0.0) ** 2).sum(-1)).min(axis=1)
    for a, n in enumerate(shape):
        d = np.minimum(d, np.minimum(points[:, a] + 0.5, n - 0.5 - points[:, a]))
    return d


def test_obstacle_clearance_grows_with_k():
    grid = rg.gallery.u_trap(48)
    obstacles = np.argwhere(grid.obstacles).astype(float)
    starts = [tuple(c) for c in np.argwhere(grid.free)[::97]]
    ks = [0.0, 0.25, 0.5, 0.75, 1.0]
    mean_min = []
    for k in ks:
        f = rg.solve(grid, k=k, method="direct")
        mins = []
        for s in starts:
            p = rg.streamline(f, s)
            assert p.reached
            mins.append(_clearance(p.points, obstacles, grid.shape).min())
        mean_min.append(np.mean(mins))
    # measured: 0.44, 0.56, 0.69, 0.95, 1.89 cells
    assert np.all(np.diff(mean_min) > 0.05), mean_min
    assert mean_min[-1] > 3 * mean_min[0]


def test_solve_k_is_the_blend_of_the_two_solves():
    g = rg.gallery.u_trap(20)
    f = rg.solve(g, k=0.4, method="direct")
    d = rg.solve(g, bc="dirichlet", method="direct")
    n = rg.solve(g, bc="neumann", method="direct")
    np.testing.assert_allclose(f.phi, 0.4 * d.phi + 0.6 * n.phi, atol=1e-15)
    np.testing.assert_allclose(rg.blend(d, n, 0.4).phi, f.phi, atol=1e-15)


@pytest.mark.parametrize("k", [-0.1, 1.5, np.nan, "a", None])
def test_bad_k(k):
    g = rg.gallery.u_trap(12)
    d = rg.solve(g, method="direct")
    n = rg.solve(g, bc="neumann", method="direct")
    with pytest.raises(rg.GridError, match="k must be a number in"):
        rg.blend(d, n, k)


def test_blend_refuses_mismatched_fields():
    g = rg.gallery.u_trap(12)
    d = rg.solve(g, method="direct")
    n = rg.solve(g, bc="neumann", method="direct")
    other = rg.solve(rg.gallery.u_trap(12).with_goals([(0, 0)]), bc="neumann", method="direct")
    with pytest.raises(rg.GridError, match="same grid"):
        rg.blend(d, other, 0.5)
    with pytest.raises(rg.GridError, match="dirichlet and a neumann"):
        rg.blend(n, d, 0.5)


@pytest.mark.parametrize("k", [0.5, 1.0])
def test_blend_reaches_from_every_cell_where_both_parts_are_flat(k):
    """A walled maze: the Neumann part has no high node (flat at the goal rail)
    and the Dirichlet part rounds to the rail after ~27 cells; the descent then
    takes the Dirichlet part in the log form."""
    import warnings

    grid = rg.gallery.maze(20, seed=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        f = rg.solve(grid, k=k, method="direct")
    cells = np.argwhere(goal_connected(f.neumann.network))
    plain = [rg.streamline(f, tuple(c), robust=False).status for c in cells[::13]]
    assert plain.count("stalled") > 0
    for c in cells:
        p = rg.streamline(f, tuple(c))
        assert p.status == "reached" and p.representation == "blend_log"
        _check_free(p, grid)
    for c in cells[::5]:
        assert rg.current_path(f, tuple(c)).status == "reached"
