"""Test problems for ``method="petsc"``, and a script that solves them on every MPI rank.

    mpiexec -n 2 python tests/_petsc_worker.py OUT NAME [NAME ...]

For every problem NAME of :data:`PROBLEMS` it writes, from rank 0, ``OUT/NAME.npy``
(the potential of ``rg.solve(..., method="petsc")``), ``OUT/NAME.root.npy`` (the one
``solve_distributed(..., gather="root")`` gathers on rank 0) and ``OUT/NAME.json``
(the solve's info); and from every rank ``OUT/NAME.rank<R>.npz``, the block that
``solve_distributed`` leaves that rank (``local``, ``start``, ``stop``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from _problems import conductances as _conductances
from _problems import island as _island
from _problems import labels as _labels

import resistgrid as rg

#: Relative residual of every petsc solve here (as tests/test_solver_agreement.py).
TOL = 1e-12


def _grid(shape, seed, *, periodic=False, conductance=False, source=False):
    per = (periodic,) * len(shape) if isinstance(periodic, bool) else periodic
    g = _conductances(shape, per, seed + 100) if conductance else 1.0
    return rg.Grid(_labels(shape, seed, source=source), periodic=per, conductance=g)


#: name -> (grid factory, bc, wall)
PROBLEMS = {
    "1d-dirichlet": (lambda: _grid((40,), 16), "dirichlet", "fixed"),
    "1d-neumann-ring-odd": (lambda: _grid((41,), 26, periodic=True, source=True), "neumann",
                            "fixed"),
    "2d-dirichlet": (lambda: _grid((16, 13), 1), "dirichlet", "fixed"),
    "2d-neumann-source": (lambda: _grid((14, 9), 3, source=True), "neumann", "fixed"),
    "2d-neumann-torus-odd": (lambda: _grid((11, 7), 4, periodic=True, source=True),
                             "neumann", "fixed"),
    "2d-dirichlet-open-wall": (lambda: _grid((10, 13), 5), "dirichlet", "open"),
    "2d-conductances-periodic-neumann": (
        lambda: _grid((9, 8), 8, periodic=(False, True), conductance=True, source=True),
        "neumann", "fixed"),
    "2d-floating-island": (lambda: rg.Grid(_island()), "neumann", "fixed"),
    "3d-dirichlet-odd": (lambda: _grid((7, 6, 5), 10), "dirichlet", "fixed"),
    "3d-neumann-periodic-odd": (
        lambda: _grid((5, 6, 7), 11, periodic=(True, False, True), source=True),
        "neumann", "fixed"),
    "3d-conductances": (lambda: _grid((6, 6, 4), 12, conductance=True), "dirichlet", "fixed"),
    "3d-periodic-length-2": (lambda: _grid((6, 2, 5), 13, periodic=(False, True, False)),
                             "dirichlet", "fixed"),
    "4d-dirichlet": (lambda: _grid((5, 4, 4, 3), 14), "dirichlet", "fixed"),
    "4d-conductances-periodic-neumann": (
        lambda: _grid((4, 5, 3, 5), 15, periodic=(False, True, False, True), conductance=True,
                      source=True), "neumann", "fixed"),
}


def problem(name: str):
    """``(grid, bc, wall)`` of the problem ``name``."""
    make, bc, wall = PROBLEMS[name]
    return make(), bc, wall


def _solve_one(out: Path, name: str) -> None:
    from resistgrid.solvers.petsc import solve_distributed

    grid, bc, wall = problem(name)
    f = rg.solve(grid, bc=bc, wall=wall, method="petsc", tol=TOL)
    sol = solve_distributed(f.network, tol=TOL, gather="root")
    rank = f.info["rank"]
    ranges = [sl.indices(n)[:2] for sl, n in zip(sol.box, grid.shape)]
    np.savez(out / f"{name}.rank{rank}.npz", local=sol.local,
             start=[r[0] for r in ranges], stop=[r[1] for r in ranges])
    if rank == 0:
        np.save(out / f"{name}.npy", f.phi)
        np.save(out / f"{name}.root.npy", sol.phi)
        info = {k: v for k, v in f.info.items() if k != "history"}
        (out / f"{name}.json").write_text(json.dumps(info))


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    for name in argv[1:]:
        _solve_one(out, name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
