"""The hardware's discrete read-out: follow the largest branch current."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .._validation import check_choice
from ..connectivity._pairs import axis_slice
from ._faces import descent_faces, field_cache
from ._follow import follow
from ._path import Path, check_max_cells, flat_index, start_point
from ._robust import choose_field
from ._verdict import finish, no_path

if TYPE_CHECKING:  # pragma: no cover
    from ..field import Field

__all__ = ["current_faces", "current_path"]


def current_faces(fld):
    """Currents leaving each cell through its + and - faces along every axis
    (the branch currents, or their relative form g (u_j - u_i)/u_i)."""
    per_field = field_cache(fld)
    if "currents" in per_field:
        return per_field["currents"]
    shape = tuple(fld.phi.shape)
    nd = len(shape)
    if fld.representation in ("log_u", "blend_log"):
        fc = descent_faces(fld)
        gp = np.zeros((nd,) + shape)
        gm = np.zeros((nd,) + shape)
        for a in range(nd):
            ga = fld.network.g[a]
            if fld.grid.periodic[a]:
                gp[a] = ga
                gm[a] = np.roll(ga, 1, axis=a)
            else:
                gp[a][axis_slice(nd, a, slice(0, -1))] = ga
                gm[a][axis_slice(nd, a, slice(1, None))] = ga
        # out through +: g * (u_j - u_i)/u_i = g * vplus; out through -: -g * vminus
        out = (gp.reshape(nd, -1) * fc.vplus, -gm.reshape(nd, -1) * fc.vminus)
    else:
        sign = 1.0 if fld.network.high >= fld.network.low else -1.0
        cur = fld.currents
        ip = np.zeros((nd,) + shape)
        im = np.zeros((nd,) + shape)
        for a in range(nd):
            ia = sign * cur[a]
            if fld.grid.periodic[a]:
                ip[a] = ia
                im[a] = -np.roll(ia, 1, axis=a)
            else:
                ip[a][axis_slice(nd, a, slice(0, -1))] = ia
                im[a][axis_slice(nd, a, slice(1, None))] = -ia
        out = (ip.reshape(nd, -1), im.reshape(nd, -1))
    out = (np.ascontiguousarray(out[0]), np.ascontiguousarray(out[1]))
    per_field["currents"] = out
    return out


def current_path(
    field: Field,
    start: Sequence[int],
    *,
    robust: bool | str = "auto",
    max_cells: int | None = None,
) -> Path:
    """The hardware's discrete read-out: from each node, follow the resistor
    that carries the largest current out of it.

    Parameters
    ----------
    field : Field
    start : sequence of int
        The start cell ``(row, col, ...)``.
    robust : {"auto", True, False}, keyword-only
        As for :func:`streamline`; with the robust potential the currents are
        compared in the relative form :math:`g_{ij}(u_j - u_i)/u_i`, which
        orders the branches of a node exactly as the currents do.
    max_cells : int, optional, keyword-only
        Cap on the number of steps (default ``4 * grid.size + 16``).

    Returns
    -------
    Path
        The points are the centres of the visited cells.

    Notes
    -----
    The current from node :math:`i` to a neighbour :math:`j` is
    :math:`I_{ij} = g_{ij}(\\phi_i - \\phi_j)`; the largest one leads to the
    steepest-descent neighbour (for equal conductances).  Every step lowers
    the potential strictly, so no cell is visited twice.

    Examples
    --------
    >>> import resistgrid as rg
    >>> f = rg.solve(rg.gallery.corridor(6), method="direct")
    >>> p = rg.current_path(f, (1, 6))
    >>> p.status, p.cells[:, 1].tolist()
    ('reached', [6, 5, 4, 3, 2, 1])
    """
    check_choice("robust", str(robust), ("auto", "True", "False"))
    grid = field.grid
    _, cell = start_point(start, grid)
    used = choose_field(field, robust)
    fc = descent_faces(used)
    iplus, iminus = current_faces(used)
    mc = check_max_cells(max_cells, grid.size)
    flat0 = flat_index(cell, grid.shape)
    none = no_path(field, used, fc, cell, flat0, np.asarray(cell, dtype=float), "current")
    if none is not None:
        return none
    buf = np.empty(min(mc, grid.size) + 2, dtype=np.int64)
    status, n = follow(flat0, iplus, iminus, fc.shape, fc.strides, fc.periodic, fc.goal,
                       fc.blocked, mc, buf)
    cells = buf[:n].copy()
    coords = np.stack(np.unravel_index(cells, grid.shape), axis=1).astype(np.int64)
    pts = coords.astype(np.float64)
    steps = np.diff(pts, axis=0)
    for a in range(grid.ndim):  # wrapped steps are one cell long
        if grid.periodic[a]:
            n_a = grid.shape[a]
            steps[:, a] = (steps[:, a] + n_a / 2) % n_a - n_a / 2
    length = float(np.sqrt((steps**2).sum(axis=1)).sum())
    wlength = float(np.sqrt(((steps * fc.spacing) ** 2).sum(axis=1)).sum())
    return finish(field, used, fc, status, cells, coords, cell, pts, length, wlength, "current")
