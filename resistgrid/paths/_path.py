"""A robot path (:class:`Path`) and the checks of where one starts."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._validation import check_integer
from ..exceptions import GridError, ParameterError
from ..grid import OBSTACLE

if TYPE_CHECKING:  # pragma: no cover
    from ..field import Field

__all__ = ["Path", "check_max_cells", "flat_index", "normalise_start", "normalize_start",
           "start_point"]


@dataclass(eq=False)
class Path:
    """A robot path on a grid.

    Attributes
    ----------
    points : ndarray, shape (N, ndim)
        The path in continuous array-index coordinates (cell ``(i, j)`` is
        centred on ``(i, j)``); periodic axes are kept in ``[-1/2, n - 1/2)``,
        so the path jumps where it wraps (the crossing point is repeated on
        both sides).  A streamline has a point on every face it crosses and
        ``substeps - 1`` points inside each cell; a reached path ends at the
        goal cell's centre.
    cells : ndarray of int, shape (M, ndim)
        The cells visited, in order, starting with the start cell.
    status : {"reached", "no_path", "stalled"}
        ``"reached"``: the path ends in a goal cell.  ``"no_path"``: no goal
        can be reached from the start (the field is flat at the high rail
        there and the graph agrees).  ``"stalled"``: the descent stopped
        somewhere else (see ``message``); this never happens from a
        goal-connected cell of a precision-robust field.
    length : float
        Euclidean length in cells (array-index units).
    length_world : float
        Length with the grid's ``spacing`` applied (per-axis units).
    length_m : float or None
        ``length * grid.resolution`` when the grid has a resolution (metres).
    start, goal : tuple of int
        Start cell and the goal cell reached (None unless reached).
    method : {"streamline", "current"}
    representation : {"phi", "log_u", "blend_log"}
        Which form of the potential was descended (``"blend_log"``: a k-blend
        whose Dirichlet part is taken in the log form where the Neumann part
        carries no current).
    message : str
        Why a path stalled or has no goal ("" when reached).
    field : Field
        The field that was descended.
    """

    points: np.ndarray
    cells: np.ndarray
    status: str
    length: float
    length_world: float
    length_m: float | None
    start: tuple
    goal: tuple | None
    method: str
    representation: str
    message: str = ""
    field: Field | None = field(default=None, repr=False)

    @property
    def reached(self) -> bool:
        """Whether the path ends in a goal cell."""
        return self.status == "reached"

    def xy(self) -> list[list[float]]:
        """The points of a 2-D path as ``[x, y] = [column, row]`` pairs."""
        pts = np.asarray(self.points)
        return [[float(p[-1]), float(p[0])] for p in pts] if pts.shape[1] == 2 else (
            pts[:, ::-1].tolist()
        )

    def plot(self, ax=None, **kwargs):
        """Draw the path over the field (or the labels); returns the Axes."""
        from ..plotting._paths import plot_path

        return plot_path(self, ax=ax, **kwargs)

    def __repr__(self) -> str:
        return (
            f"Path(status={self.status!r}, length={self.length:.3f}, start={self.start}, "
            f"goal={self.goal}, points={len(self.points)}, method={self.method!r}, "
            f"representation={self.representation!r})"
        )


def start_point(start, grid) -> tuple[np.ndarray, tuple[int, ...]]:
    """A start as a continuous point and its cell (periodic axes wrapped into
    the grid); ParameterError for a malformed start, GridError for one
    outside the grid or inside an obstacle.  The point is a new array: a
    start given as an array is never changed by the wrap."""
    shape = grid.shape
    x = None
    if type(start) is tuple and len(start) == len(shape) and all(type(v) is int for v in start):
        vals = start  # a cell as a tuple of ints (the common case): its centre, below
    else:
        try:
            x = np.array(start, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ParameterError(f"start must be a cell or point of {grid.ndim} coordinates; "
                                 f"got {start!r}") from None
        vals = x.tolist()
        if len(vals) != len(shape) or not all(math.isfinite(v) for v in vals):
            raise ParameterError(f"start must have {grid.ndim} finite coordinates for a grid "
                                 f"of shape {shape}; got {start!r}")
    cell = []
    for a, (v, n, per) in enumerate(zip(vals, shape, grid.periodic)):
        c = math.floor(v + 0.5)
        if per:
            shift = c // n
            if shift:
                c -= shift * n
                if x is not None:
                    x[a] -= shift * n
        elif not 0 <= c < n:
            raise GridError(f"start {tuple(start)} lies outside the grid of shape {shape}")
        cell.append(c)
    cell_t = tuple(cell)
    if grid.labels[cell_t] == OBSTACLE:
        raise GridError(f"start {cell_t} lies inside an obstacle")
    return (np.array(cell_t, dtype=np.float64) if x is None else x), cell_t


def flat_index(cell, shape) -> int:
    """The C-order flat index of ``cell`` (a tuple of ints inside ``shape``).

    Examples
    --------
    >>> flat_index((1, 2, 3), (4, 5, 6))
    45
    """
    flat = 0
    for c, n in zip(cell, shape):
        flat = flat * n + c
    return flat


def check_max_cells(max_cells, size: int) -> int:
    """The cap on the cells a walk crosses: a positive integer, or None for
    ``4 * size + 16`` (an exact descent visits every cell at most once)."""
    if max_cells is None:
        return 4 * size + 16
    return check_integer("max_cells", max_cells, minimum=1)


def normalize_start(start, grid) -> tuple[int, ...]:
    """A start cell inside the grid and outside obstacles (GridError otherwise).

    Examples
    --------
    >>> import resistgrid as rg
    >>> rg.paths.normalize_start((2.2, 3.9), rg.gallery.room(6))
    (2, 4)
    """
    _, cell = start_point(start, grid)
    return cell


#: The British spelling of :func:`normalize_start`.
normalise_start = normalize_start
