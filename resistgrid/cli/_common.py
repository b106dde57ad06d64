"""Helpers shared by the subcommands: options, cells on the command line, output.

Maps are read by :func:`resistgrid.io.load_map` itself; here are only the
command line's conventions (cells as ``X,Y``, errors that quote them as typed).
"""

from __future__ import annotations

import argparse
import json
import sys

from ..exceptions import GridError
from ..grid import GOAL, OBSTACLE, SOURCE, Grid
from ..network import BCS, WALLS

__all__ = [
    "add_bc_option",
    "add_input_options",
    "add_map_options",
    "add_solver_options",
    "add_wall_option",
    "finite_positive_float",
    "format_xy",
    "parse_xy",
    "place_cells",
    "positive_int",
    "print_json",
]


def finite_positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (a bad one reported with the option)."""
    try:
        x = float(text)
    except ValueError:
        x = float("nan")
    if not (x > 0 and x != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive finite number; got {text!r}")
    return x


def positive_int(text: str) -> int:
    """An argparse type: a whole number > 0."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive whole number; got {text!r}")
    return n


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


def format_xy(cell) -> str:
    """Array index ``(row, col, ...)`` -> the command line's ``"X,Y"``."""
    return ",".join(str(int(v)) for v in reversed(tuple(cell)))


def place_cells(grid: Grid, cells, *, label: int, flag: str) -> Grid:
    """Label command-line cells, refusing any outside the map or in an obstacle
    with the coordinates as the user typed them (X,Y)."""
    labels = grid.labels.copy()
    for cell in cells:
        xy = format_xy(cell)
        if len(cell) != grid.ndim:
            raise GridError(f"{flag} {xy} must have {grid.ndim} coordinates for this map")
        if any(not 0 <= c < n for c, n in zip(cell, grid.shape)):
            size = "x".join(str(n) for n in reversed(grid.shape))
            raise GridError(f"{flag} {xy} lies outside the map ({size} cells, X by Y)")
        if labels[cell] == OBSTACLE and label in (GOAL, SOURCE):
            raise GridError(f"{flag} {xy} lies inside an obstacle")
        labels[cell] = label
    return grid.replace(labels=labels)


def add_input_options(p: argparse.ArgumentParser) -> None:
    """``INPUT`` (a label array or map file) and repeatable ``--goal X,Y``."""
    p.add_argument("input", metavar="INPUT", help="label array (.npy) or map file")
    p.add_argument("--goal", action="append", default=[], metavar="X,Y",
                   type=lambda s: parse_xy(s, name="--goal"),
                   help="add a goal cell (column,row); repeatable")


def add_bc_option(p: argparse.ArgumentParser) -> None:
    """``--bc``: the boundary condition at obstacles (:data:`resistgrid.network.BCS`)."""
    p.add_argument("--bc", choices=BCS, default="dirichlet",
                   help="boundary condition at obstacles (default: dirichlet)")


def add_wall_option(p: argparse.ArgumentParser, *, outside: str = "grid") -> None:
    """``--wall``: the wall outside the ``outside`` (:data:`resistgrid.network.WALLS`)."""
    p.add_argument("--wall", choices=WALLS, default="fixed",
                   help=f"wall outside the {outside}: high rail or open (default: fixed)")


def add_solver_options(p: argparse.ArgumentParser) -> None:
    from ..solvers import METHODS

    add_bc_option(p)
    add_wall_option(p)
    p.add_argument("--method", choices=METHODS, default="auto",
                   help="solver (default: auto, chosen by size)")
    p.add_argument("--tol", type=float, default=1e-10,
                   help="relative residual of iterative solvers (default: 1e-10)")
    p.add_argument("--maxiter", type=int, default=None, help="iteration cap of iterative solvers")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads for the multigrid (default: every numba thread)")


def add_map_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--unknown", choices=("obstacle", "free"), default="obstacle",
                   help="how unknown cells of a ROS map are treated (default: obstacle)")


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")
