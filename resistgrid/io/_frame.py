"""The world frame of a 2-D map (ROS map_server's convention) and its cells.

:func:`cell_to_world` and :func:`world_to_cell` convert between array
indices ``(row, col)`` and world coordinates in metres, given the grid's
``resolution`` and ``origin``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..exceptions import GridError, ParameterError
from ..grid import Grid, check_grid

__all__ = ["cell_to_world", "world_to_cell"]


def _frame(grid: Grid) -> tuple[float, float, float, float, int]:
    """Resolution, origin ``x``, ``y``, yaw and the number of rows of a 2-D map."""
    check_grid("grid", grid)
    if grid.ndim != 2:
        raise GridError(f"world coordinates are defined for 2-D maps; got a {grid.ndim}-D grid")
    if grid.resolution is None:
        raise GridError(
            "world coordinates need the map's resolution, but grid.resolution is None; load "
            "a ROS map yaml, or pass resolution= (and origin=) to load_map"
        )
    o = (0.0, 0.0, 0.0) if grid.origin is None else tuple(float(v) for v in grid.origin)
    if len(o) == 2:
        o = (*o, 0.0)
    if len(o) != 3:
        raise GridError(f"grid.origin must be (x, y) or (x, y, yaw) for world coordinates; "
                        f"got {grid.origin!r}")
    return float(grid.resolution), o[0], o[1], o[2], grid.shape[0]


def cell_to_world(grid: Grid, cell: npt.ArrayLike) -> np.ndarray:
    """World position ``(x, y)`` in metres of the centre of a cell of a 2-D map.

    Parameters
    ----------
    grid : Grid
        A 2-D grid with ``resolution`` set (a ROS map, or a map loaded with
        ``resolution=``); ``origin`` defaults to ``(0, 0, 0)``.
    cell : array_like, shape (2,) or (..., 2)
        Array indices ``(row, col)``.  Fractional indices (points of a
        path) are allowed: integer values are cell centres.

    Returns
    -------
    ndarray of float64, shape (2,) or (..., 2)
        ``(x, y)`` in the world frame.

    Raises
    ------
    GridError
        If the grid is not 2-D or has no resolution.
    ParameterError
        If ``grid`` is not a Grid or ``cell`` is not a sequence of (row, col)
        pairs.

    Notes
    -----
    ROS map_server's convention: image row 0 is the top of the map (largest
    map-frame y), column 0 the left (smallest x), and ``origin`` =
    :math:`(x_0, y_0, \\theta)` is the world pose of the lower-left corner of
    the lower-left pixel.  For a map of :math:`H` rows at resolution
    :math:`r`, the centre of cell ``(row, col)`` is

    .. math:: \\begin{pmatrix} x \\\\ y \\end{pmatrix} =
              \\begin{pmatrix} x_0 \\\\ y_0 \\end{pmatrix} +
              R(\\theta) \\, r \\begin{pmatrix} \\mathrm{col} + 1/2 \\\\
              H - \\mathrm{row} - 1/2 \\end{pmatrix},

    with :math:`R(\\theta)` the counter-clockwise rotation by the yaw.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> g = rg.Grid(np.zeros((4, 6), int), resolution=0.5, origin=(-1.0, 2.0, 0.0))
    >>> cell_to_world(g, (3, 0)).tolist()   # the lower-left cell
    [-0.75, 2.25]
    >>> cell_to_world(g, [(0, 5), (3.5, -0.5)]).tolist()   # top-right centre; a corner
    [[1.75, 3.75], [-1.0, 2.0]]
    """
    res, x0, y0, yaw, height = _frame(grid)
    try:
        c = np.asarray(cell, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(f"cell must be (row, col) or an array of them; got {cell!r}") from None
    if c.ndim == 0 or c.shape[-1] != 2:
        raise ParameterError(f"cell must be (row, col) or an array of shape (..., 2); got shape "
                        f"{c.shape}")
    u = (c[..., 1] + 0.5) * res
    v = (height - c[..., 0] - 0.5) * res
    cs, sn = math.cos(yaw), math.sin(yaw)
    return np.stack([x0 + cs * u - sn * v, y0 + sn * u + cs * v], axis=-1)


def world_to_cell(grid: Grid, x: npt.ArrayLike, y: npt.ArrayLike, *,
                  check: bool = True) -> tuple[int, int] | np.ndarray:
    """Array index ``(row, col)`` of the cell that contains world point ``(x, y)``.

    Parameters
    ----------
    grid : Grid
        A 2-D grid with ``resolution`` set (see :func:`cell_to_world`).
    x, y : float or array_like
        World coordinates in metres (broadcast against each other).
    check : bool, keyword-only
        Refuse points outside the map (default).  With ``False`` such points
        get indices outside ``[0, H) x [0, W)``.

    Returns
    -------
    tuple of int, or ndarray of int64 with shape (..., 2)
        ``(row, col)`` for scalar input, else an array of them.

    Raises
    ------
    GridError
        If the grid is not 2-D or has no resolution, or a point lies outside
        the map (with ``check``); the message gives its coordinates.
    ParameterError
        If ``grid`` is not a Grid or ``x``, ``y`` are not numbers of one
        shape.

    Notes
    -----
    The inverse of :func:`cell_to_world`: with
    :math:`(u, v) = R(-\\theta)(x - x_0, y - y_0) / r`,
    :math:`\\mathrm{col} = \\lfloor u \\rfloor` and
    :math:`\\mathrm{row} = H - 1 - \\lfloor v \\rfloor`.  A point on the
    border between two cells belongs to the one to its right (larger x) or
    below it (smaller y).

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> g = rg.Grid(np.zeros((4, 6), int), resolution=0.5, origin=(-1.0, 2.0, 0.0))
    >>> world_to_cell(g, -0.75, 2.25)
    (3, 0)
    >>> world_to_cell(g, [1.9, 0.0], [3.9, 2.0]).tolist()
    [[0, 5], [3, 2]]
    """
    res, x0, y0, yaw, height = _frame(grid)
    try:
        px, py = np.broadcast_arrays(np.asarray(x, dtype=np.float64),
                                     np.asarray(y, dtype=np.float64))
    except (TypeError, ValueError):
        raise ParameterError(f"x and y must be numbers or arrays of one shape; got {x!r}, "
                        f"{y!r}") from None
    dx, dy = px - x0, py - y0
    cs, sn = math.cos(yaw), math.sin(yaw)
    u = (cs * dx + sn * dy) / res
    v = (-sn * dx + cs * dy) / res
    with np.errstate(invalid="ignore"):
        fu, fv = np.floor(u), np.floor(v)
    finite = np.isfinite(fu) & np.isfinite(fv)
    big = float(2**62)
    col = np.clip(np.where(finite, fu, 0.0), -big, big).astype(np.int64)
    row = (height - 1) - np.clip(np.where(finite, fv, 0.0), -big, big).astype(np.int64)
    if check:
        inside = finite & (row >= 0) & (row < height) & (col >= 0) & (col < grid.shape[1])
        if not inside.all():
            i = np.unravel_index(int(np.flatnonzero(~inside.ravel())[0]), inside.shape)
            raise GridError(
                f"world point (x={float(px[i])!r}, y={float(py[i])!r}) lies outside the map: "
                f"{grid.shape[1]} x {height} cells of {res} m from origin "
                f"({x0}, {y0}, yaw {yaw})"
            )
    out = np.stack([row, col], axis=-1)
    if out.ndim == 1:
        return (int(out[0]), int(out[1]))
    return out
