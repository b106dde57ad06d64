"""Surface normals from the Dirichlet gradient against analytic normals of
voxelised discs and spheres, symmetry, periodic wrap and deep pockets."""

from __future__ import annotations

import numpy as np
import pytest

import resistgrid as rg


def _ball(radius, ndim, *, pad=1):
    n = int(2 * radius + 1 + 2 * pad)
    c = (n - 1) / 2
    grids = np.indices((n,) * ndim)
    return sum((g - c) ** 2 for g in grids) <= radius * radius, c


def _angles(sn, centre):
    exact = sn.cells - centre
    exact = exact / np.linalg.norm(exact, axis=1)[:, None]
    cos = np.clip((sn.normals * exact).sum(axis=1), -1, 1)
    return np.degrees(np.arccos(cos))


@pytest.mark.parametrize("R, radius, bound", [
    (8, 3.0, 2.0), (16, 3.0, 2.0), (32, 3.0, 2.2), (32, 8.0, 1.2), (64, np.sqrt(128), 0.8),
])
def test_disc_normals_match_the_analytic_normals(R, radius, bound):
    obst, c = _ball(R, 2)
    sn = rg.surface_normals(rg.Grid(obst.astype(int)), radius=radius)
    ang = _angles(sn, c)
    assert ang.mean() < bound and ang.max() < 6 * bound
    np.testing.assert_allclose(np.linalg.norm(sn.normals, axis=1), 1.0)
    # every boundary cell, nothing else
    lab = obst
    nb = np.zeros_like(lab)
    p = np.pad(lab, 1)
    for sl in ((slice(0, -2), slice(1, -1)), (slice(2, None), slice(1, -1)),
               (slice(1, -1), slice(0, -2)), (slice(1, -1), slice(2, None))):
        nb |= ~p[sl]
    assert {tuple(x) for x in sn.cells.tolist()} == {tuple(x) for x in np.argwhere(lab & nb)}


def test_the_plain_central_difference_is_worse_than_the_fit():
    obst, c = _ball(16, 2)
    g = rg.Grid(obst.astype(int))
    near = _angles(rg.surface_normals(g, radius=1), c).mean()
    fit = _angles(rg.surface_normals(g, radius=3), c).mean()
    assert near > 5 and fit < near / 4


def test_sphere_normals_match_the_analytic_normals():
    obst, c = _ball(5, 3)
    sn = rg.surface_normals(rg.Grid(obst.astype(int)), margin=6)
    ang = _angles(sn, c)
    assert sn.normals.shape[1] == 3
    assert ang.mean() < 3.5 and ang.max() < 10


def test_face_centres_of_a_box_are_axis_aligned_and_symmetric():
    lab = np.zeros((21, 25), dtype=int)
    lab[6:15, 5:20] = rg.OBSTACLE  # rows 6..14 (centre 10), cols 5..19 (centre 12)
    sn = rg.surface_normals(rg.Grid(lab))
    arr = sn.as_array()
    np.testing.assert_allclose(arr[:, 6, 12], [-1, 0], atol=1e-12)
    np.testing.assert_allclose(arr[:, 14, 12], [1, 0], atol=1e-12)
    np.testing.assert_allclose(arr[:, 10, 5], [0, -1], atol=1e-12)
    np.testing.assert_allclose(arr[:, 10, 19], [0, 1], atol=1e-12)
    # mirror symmetry of the whole set
    np.testing.assert_allclose(arr[0, 6, 5:20], -arr[0, 14, 5:20], atol=1e-10)
    np.testing.assert_allclose(arr[1, 6:15, 5], -arr[1, 6:15, 19], atol=1e-10)
    assert np.isnan(arr[:, 10, 12]).all()  # interior cells carry no normal
    assert np.isnan(arr[:, 0, 0]).all()


def test_periodic_axis_wraps_like_a_shifted_copy():
    obst, c = _ball(6, 2, pad=14)
    n = obst.shape[0]
    shifted = np.roll(obst, n // 2, axis=1)  # the disc now straddles the wrap of axis 1
    a = rg.surface_normals(rg.Grid(obst.astype(int), periodic=(False, True)), margin=10)
    b = rg.surface_normals(rg.Grid(shifted.astype(int), periodic=(False, True)), margin=10)
    aa = a.as_array()
    bb = np.roll(b.as_array(), -(n // 2), axis=2)
    np.testing.assert_allclose(bb, aa, atol=1e-10)
    assert np.mean(_angles(a, c)) < 3


def test_normals_deep_in_a_one_cell_slot_keep_their_direction():
    lab = np.full((9, 260), rg.OBSTACLE, dtype=int)
    lab[4, 200:] = rg.FREE  # a 60-cell slot open to the right... and open space beyond
    lab[:, 255:] = rg.FREE
    sn = rg.surface_normals(rg.Grid(lab), margin=8)
    arr = sn.as_array()
    # the end of the slot (cell (4, 199)) faces along the slot, into it
    np.testing.assert_allclose(arr[:, 4, 199], [0, 1], atol=1e-9)
    # the slot walls face into the slot, also 50 cells deep where phi rounds to the rail
    np.testing.assert_allclose(arr[:, 3, 205], [1, 0], atol=0.05)
    np.testing.assert_allclose(arr[:, 5, 205], [-1, 0], atol=0.05)
    assert np.isfinite(sn.normals).all()


def test_bad_input():
    with pytest.raises(rg.GridError, match="at least one OBSTACLE"):
        rg.surface_normals(rg.Grid(np.zeros((4, 4), dtype=int)))
    with pytest.raises(rg.GridError, match="free space"):
        rg.surface_normals(rg.Grid(np.ones((4, 4), dtype=int)))
    g = rg.Grid(_ball(3, 2)[0].astype(int))
    with pytest.raises(rg.GridError, match="radius"):
        rg.surface_normals(g, radius=0.5)
    with pytest.raises(rg.GridError, match="margin"):
        rg.surface_normals(g, margin=0)


def test_plot_writes_a_png(tmp_path):
    from resistgrid.plotting import save_figure

    obst, _ = _ball(6, 2, pad=3)
    ax = rg.surface_normals(rg.Grid(obst.astype(int))).plot()
    assert "normals" in ax.get_title()
    save_figure(ax, tmp_path / "n.png")
    assert (tmp_path / "n.png").read_bytes()[:4] == b"\x89PNG"
