"""Every solver agrees with the sparse direct solve (<= 1e-8 on phi).

2-D and 3-D, Dirichlet and Neumann, periodic or not, odd and even sizes,
per-edge conductances, open walls and floating islands.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from _problems import conductances as _conductances
from _problems import island as _island
from _problems import labels as _labels

import resistgrid as rg
from resistgrid.solvers import METHODS

ITERATIVE_TOL = {"jacobi": 1e-12, "gauss-seidel": 1e-12, "sor": 1e-12, "amg": 1e-12,
                 "multigrid": 1e-12, "auto": 1e-12}


# (name, grid factory, bc, wall)
PROBLEMS = {
    "2d-dirichlet-even": (lambda: rg.Grid(_labels((12, 12), 1)), "dirichlet", "fixed"),
    "2d-dirichlet-odd-periodic": (
        lambda: rg.Grid(_labels((13, 11), 2), periodic=(True, False)), "dirichlet", "fixed"),
    "2d-neumann-source": (lambda: rg.Grid(_labels((14, 9), 3, source=True)), "neumann", "fixed"),
    "2d-neumann-torus-odd": (
        lambda: rg.Grid(_labels((11, 7), 4, source=True), periodic=True), "neumann", "fixed"),
    "2d-dirichlet-open-wall": (lambda: rg.Grid(_labels((10, 13), 5)), "dirichlet", "open"),
    "2d-conductances": (
        lambda: rg.Grid(_labels((10, 12), 6), conductance=_conductances((10, 12), (0, 0), 7)),
        "dirichlet", "fixed"),
    "2d-conductances-periodic-neumann": (
        lambda: rg.Grid(_labels((9, 8), 8, source=True), periodic=(False, True),
                        conductance=_conductances((9, 8), (0, 1), 9)), "neumann", "fixed"),
    "2d-floating-island": (lambda: rg.Grid(_island()), "neumann", "fixed"),
    "3d-dirichlet-odd": (lambda: rg.Grid(_labels((6, 7, 5), 10)), "dirichlet", "fixed"),
    "3d-neumann-periodic": (
        lambda: rg.Grid(_labels((5, 6, 7), 11, source=True), periodic=(True, False, True)),
        "neumann", "fixed"),
    "3d-conductances-even": (
        lambda: rg.Grid(_labels((6, 6, 4), 12),
                        conductance=_conductances((6, 6, 4), (0, 0, 0), 13)),
        "dirichlet", "fixed"),
}


@functools.cache
def _reference(name):
    make, bc, wall = PROBLEMS[name]
    grid = make()
    return grid, rg.solve(grid, bc=bc, wall=wall, method="direct")


@pytest.mark.parametrize("name", sorted(PROBLEMS))
# the optional "petsc" method: tests/test_petsc.py, against the same problems
@pytest.mark.parametrize("method", [m for m in METHODS if m not in ("direct", "petsc")])
def test_method_agrees_with_direct(name, method):
    grid, ref = _reference(name)
    _, bc, wall = PROBLEMS[name]
    f = rg.solve(grid, bc=bc, wall=wall, method=method, tol=ITERATIVE_TOL[method],
                 maxiter=200_000)
    assert np.abs(f.phi - ref.phi).max() <= 1e-8
    np.testing.assert_array_equal(f.floating, ref.floating)


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_direct_satisfies_kirchhoff(name):
    _, ref = _reference(name)
    assert ref.residual <= 1e-9


def test_floating_island_is_reported_high():
    grid, ref = _reference("2d-floating-island")
    assert ref.floating[3:6, 3:6].all()
    for method in ("multigrid", "sor"):
        f = rg.solve(grid, bc="neumann", method=method, tol=1e-12)
        assert (f.phi[3:6, 3:6] == 1.0).all()


@pytest.mark.parametrize(("shape", "periodic"), [((6, 7), (False, False)), ((5, 7), (False, True)),
                                                 ((5, 4, 3), (True, False, True))])
def test_the_relaxation_coloring_is_proper(shape, periodic):
    """No two neighbours share a colour, across periodic wraps too; the British
    spelling stays an alias."""
    c = rg.solvers.coloring(shape, periodic)
    for a, n in enumerate(shape):
        pairs = n if periodic[a] else n - 1
        here = np.take(c, np.arange(pairs), axis=a)
        there = np.take(c, (np.arange(pairs) + 1) % n, axis=a)
        assert not np.any(here == there)
    assert rg.solvers.colouring is rg.solvers.coloring
