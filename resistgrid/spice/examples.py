"""The example netlists shipped in ``netlists/``, and how to regenerate them.

Run ``python -m resistgrid.spice.examples [FOLDER]`` (default
``netlists``) to write them again; the output is byte-identical as long as
the writer and the resistgrid version are unchanged (a test checks this).
Each example is built here from an explicit label array, so that it does
not move when the gallery does.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..grid import GOAL, OBSTACLE, SOURCE, Grid
from ._writer import write_netlist

__all__ = ["EXAMPLES", "Example", "main", "write_examples"]


@dataclass(frozen=True)
class Example:
    """One example netlist: its file, the grid it wires, and the options."""

    filename: str
    describe: str
    grid: Callable[[], Grid]
    options: dict = field(default_factory=dict)
    probe: str = ""  # a node whose voltage netlists/README.md quotes


def _chain() -> Grid:
    labels = np.zeros(8, dtype=np.int8)
    labels[0], labels[-1] = GOAL, SOURCE
    return Grid(labels)


def _room() -> Grid:
    labels = np.zeros((8, 8), dtype=np.int8)
    labels[2, 2] = GOAL
    return Grid(labels)


def _u_trap() -> Grid:
    n = 16
    labels = np.zeros((n, n), dtype=np.int8)
    a, b = n // 4, 3 * n // 4
    labels[a:b, a] = OBSTACLE
    labels[a:b, b] = OBSTACLE
    labels[b, a : b + 1] = OBSTACLE
    labels[n - 3, n // 2] = GOAL
    return Grid(labels)


def _torus() -> Grid:
    labels = np.zeros((12, 12), dtype=np.int8)
    labels[6:10, 6:10] = OBSTACLE
    labels[2, 2] = GOAL
    return Grid(labels, periodic=True)


def _block3d() -> Grid:
    labels = np.zeros((6, 6, 6), dtype=np.int8)
    labels[2:4, 1:5, 3] = OBSTACLE
    labels[1, 1, 1] = GOAL
    return Grid(labels)


#: Problem A's configuration space at 24 x 24 (theta1 down, theta2 across, both periodic),
#: as ``resistgrid.arm.problem_a().cspace(24)`` gave it when this example was made; frozen
#: here so that the golden netlist stays put. ``.`` free, ``#`` obstacle, ``G`` goal,
#: ``S`` source (the virtual obstacles at the arm's singularities sin(theta2) = 0).
_PROBLEM_A_CSPACE_24 = (
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S....##.....",
    "S...........S..####.....",
    "S...........#######.....",
    "S........#########G.....",
    "S.......#########.......",
    "S.....########..........",
    "S.....####..S...........",
    "S....###....S...........",
    "S....##.....S...........",
    "S.....G.....S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
    "S...........S...........",
)


def _problem_a_cspace() -> Grid:
    code = {".": 0, "#": OBSTACLE, "G": GOAL, "S": SOURCE}
    labels = np.array([[code[c] for c in row] for row in _PROBLEM_A_CSPACE_24], dtype=np.int8)
    return Grid(labels, periodic=True, spacing=2 * np.pi / 24)


def _tolerance_conductances() -> tuple[np.ndarray, ...]:
    """Per-edge conductances of a 6x6 grid with a uniform +-5 % spread (seeded)."""
    rng = np.random.default_rng(2024)
    return tuple(1.0 + 0.05 * (2.0 * rng.random(shape) - 1.0) for shape in ((5, 6), (6, 5)))


def _tolerance_room() -> Grid:
    labels = np.zeros((6, 6), dtype=np.int8)
    labels[0, 0] = GOAL
    labels[5, 5] = SOURCE
    return Grid(labels)


EXAMPLES: tuple[Example, ...] = (
    Example("chain8.cir", "1-D chain of 8 cells: goal at 0, source at 7, wall open",
            _chain, {"wall": "open"}, probe="n3"),
    Example("room8_dirichlet.cir", "8x8 empty room, goal at (2, 2), wall at the high rail",
            _room, {}, probe="n5_5"),
    Example("u_trap16_neumann.cir", "16x16 U-shaped obstacle, goal below it, bc=neumann",
            _u_trap, {"bc": "neumann"}, probe="n8_8"),
    Example("torus12_periodic.cir", "12x12 torus (both axes periodic), 4x4 obstacle block",
            _torus, {}, probe="n2_8"),
    Example("block6x6x6_3d.cir", "6x6x6 box with an obstacle plate, goal at (1, 1, 1)",
            _block3d, {}, probe="n4_4_4"),
    Example("room6_tolerance.cir", "6x6 grid, resistors +-5 % (seeded), goal and source "
            "in opposite corners, wall open", _tolerance_room,
            {"wall": "open", "conductances": "tolerance"}, probe="n2_3"),
    Example("problem_a_cspace24.cir", "Problem A c-space of the two-link arm, 24x24 torus",
            _problem_a_cspace, {}, probe="n11_18"),
)


def write_examples(folder="netlists") -> list[Path]:
    """Write every example netlist into ``folder``; returns the paths.

    Examples
    --------
    >>> import tempfile
    >>> paths = write_examples(tempfile.mkdtemp())
    >>> [p.name for p in paths][:2]
    ['chain8.cir', 'room8_dirichlet.cir']
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ex in EXAMPLES:
        opts = dict(ex.options)
        if opts.get("conductances") == "tolerance":
            opts["conductances"] = _tolerance_conductances()
        title = f"resistgrid example {ex.filename[:-4]}: {ex.describe}"
        write_netlist(ex.grid(), folder / ex.filename, title=title, **opts)
        paths.append(folder / ex.filename)
    return paths


def main(argv: list[str] | None = None) -> int:
    """``python -m resistgrid.spice.examples [FOLDER]``."""
    argv = sys.argv[1:] if argv is None else argv
    folder = argv[0] if argv else "netlists"
    for p in write_examples(folder):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
