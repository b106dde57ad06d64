"""Helpers shared by the subcommands: reading inputs, parsing cells, output."""

from __future__ import annotations

import argparse
import json
import sys

from ..grid import Grid
from ..io import load_map

__all__ = ["add_solver_options", "load_grid", "parse_xy", "print_json"]


def load_grid(path: str, **kwargs) -> Grid:
    """Read a grid from any map file :func:`resistgrid.io.load_map` reads.

    A MovingAI ``.map``, a ROS map_server ``.yaml`` (with its image), a
    PGM/PNG image or a ``.npy`` label array; ``kwargs`` go to ``load_map``.
    Errors name the file (and the line for text formats).
    """
    return load_map(path, **kwargs)


def parse_xy(text: str, *, name: str = "cell") -> tuple[int, ...]:
    """``"X,Y"`` (column, row) -> array index ``(row, col)``; n-D ``"a,b,c"`` is
    reversed the same way (last axis first on the command line)."""
    try:
        vals = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{name} must be integers X,Y (column,row); got {text!r}"
        ) from None
    if len(vals) < 1:
        raise argparse.ArgumentTypeError(f"{name} must be X,Y; got {text!r}")
    return tuple(reversed(vals))


def add_solver_options(p: argparse.ArgumentParser) -> None:
    from ..solvers import METHODS

    p.add_argument("--bc", choices=("dirichlet", "neumann"), default="dirichlet",
                   help="boundary condition at obstacles (default: dirichlet)")
    p.add_argument("--wall", choices=("fixed", "open"), default="fixed",
                   help="wall outside the grid: high rail or open (default: fixed)")
    p.add_argument("--method", choices=METHODS, default="auto",
                   help="solver (default: auto, chosen by size)")
    p.add_argument("--tol", type=float, default=1e-10,
                   help="relative residual of iterative solvers (default: 1e-10)")
    p.add_argument("--maxiter", type=int, default=None, help="iteration cap of iterative solvers")


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")
