"""``resistgrid solve``: the potential of a labelled grid or map."""

from __future__ import annotations

import time

from .._atomic import save_npy
from ..grid import GOAL
from ..io import load_map
from ..solvers import solve
from ._common import add_input_options, add_map_options, add_solver_options, place_cells

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser(
        "solve",
        help="solve Kirchhoff's equations of a grid; write the potential as .npy",
        description=(
            "Solve the resistor grid of INPUT (a .npy label array of any dimension with "
            "0 free, 1 obstacle, 2 goal, 3 source, or a map file) and write the node "
            "potential as a float64 .npy array of the same shape, atomically."
        ),
    )
    add_input_options(p)
    add_solver_options(p)
    add_map_options(p)
    p.add_argument("--out", required=True, metavar="PHI.npy", help="where to write the potential")
    p.add_argument("--plot", metavar="PNG", help="also draw the potential into this PNG file")
    p.set_defaults(func=run)


def run(args) -> int:
    grid = load_map(args.input, unknown=args.unknown)
    if args.goal:
        grid = place_cells(grid, args.goal, label=GOAL, flag="--goal")
    t0 = time.perf_counter()
    field = solve(grid, bc=args.bc, method=args.method, tol=args.tol, maxiter=args.maxiter,
                  wall=args.wall, workers=args.workers)
    dt = time.perf_counter() - t0
    if field.info.get("rank", 0) != 0:  # method="petsc" under mpiexec: rank 0 writes
        return 0
    save_npy(args.out, field.phi)
    if args.plot:
        from ..plotting import save_figure

        save_figure(field.plot(), args.plot)
    print(f"solved {grid.shape} grid ({field.network.n_unknowns} unknowns) with {field.method} "
          f"in {dt:.3f} s; Kirchhoff residual {field.residual:.2e} A; wrote {args.out}")
    return 0
