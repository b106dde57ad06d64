"""``resistgrid demo``: the built-in main job, no input files needed."""

from __future__ import annotations

import time
from pathlib import Path

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="run the built-in demonstration and write its figures",
        description="Solve a built-in gallery problem end to end and write PNG figures.",
    )
    p.add_argument("--out", default="resistgrid-demo", metavar="DIR",
                   help="folder for the figures (default: ./resistgrid-demo/)")
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import gallery, solve
    from ..plotting import save_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grid = gallery.u_trap(48)
    for bc in ("dirichlet", "neumann"):
        t0 = time.perf_counter()
        field = solve(grid, bc=bc)
        dt = time.perf_counter() - t0
        save_figure(field.plot(), out / f"u_trap_{bc}.png")
        print(f"{bc:9s} solve of the U-trap {grid.shape}: {dt:.3f} s -> {out / f'u_trap_{bc}.png'}")
    return 0
