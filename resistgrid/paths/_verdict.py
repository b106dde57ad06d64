"""What a path comes to: the no-path decision at the start, the end of a walk.

The start has no path to a goal when the paper's criterion holds there
(the potential at the high rail with zero gradient) and graph connectivity
agrees; a walk that stops anywhere but a goal is ``"stalled"``, and its
message says why.
"""

from __future__ import annotations

import numpy as np

from ..grid import SOURCE
from ._faces import NOISE, Faces
from ._path import Path
from ._status import FLAT, REACHED, REASONS, TRAPPED

__all__ = ["NO_PATH_RTOL", "finish", "no_path", "start_connected"]


def start_connected(fc: Faces, labels: np.ndarray, flat: int) -> bool:
    """Graph side of the no-path decision for the start cell.  A source cell
    (the start held at the high rail) counts as connected when one of its
    conducting neighbours is."""
    if labels[flat] != SOURCE:
        return bool(fc.connected[flat])
    nd = fc.shape.shape[0]
    c = np.array(np.unravel_index(flat, tuple(fc.shape)))
    for a in range(nd):
        for d, v in ((1, fc.vplus[a, flat]), (-1, fc.vminus[a, flat])):
            if v == 0:
                continue
            nb = c.copy()
            nb[a] += d
            if fc.periodic[a]:
                nb[a] %= fc.shape[a]
            elif not 0 <= nb[a] < fc.shape[a]:
                continue
            j = int(np.ravel_multi_index(tuple(nb), tuple(fc.shape)))
            if fc.connected[j] or fc.goal[j]:
                return True
    return False


#: Relative tolerance of the paper's no-path criterion (phi at the rail, zero gradient).
NO_PATH_RTOL = 1e-9


def _papers_criterion(fld, fc: Faces, flat: int) -> bool:
    """grad phi = 0 and phi = the high rail at a cell, to ``NO_PATH_RTOL`` of
    the rail difference (a region tied only to the high rail solves to the
    rail up to rounding)."""
    span = abs(fld.network.high - fld.network.low) or 1.0
    tol = NO_PATH_RTOL * span
    if fld.representation == "log_u":
        return not np.isfinite(fld.log_u.ravel()[flat])
    at_rail = abs(float(np.asarray(fld.phi).ravel()[flat]) - fld.high) <= tol
    grad = max(np.abs(fc.vplus[:, flat]).max(), np.abs(fc.vminus[:, flat]).max())
    return bool(at_rail and grad <= tol)


def no_path(fld, used, fc: Faces, start_cell, flat: int, x0, method) -> Path | None:
    """The no-path decision at the start: the paper's criterion AND the graph.

    Returns the ``"no_path"`` Path when both agree, None when the start is
    connected to a goal, and raises nothing: when the graph says 'no path'
    but the field is not flat there, the walk goes ahead and its result is
    reported as it is (it cannot reach a goal).
    """
    if start_connected(fc, fld.grid.labels.ravel(), flat):
        return None
    if not _papers_criterion(used, fc, flat):
        return None
    res = fld.grid.resolution
    return Path(
        points=np.asarray(x0, dtype=np.float64).reshape(1, -1),
        cells=np.asarray(start_cell, dtype=np.int64).reshape(1, -1),
        status="no_path",
        length=0.0,
        length_world=0.0,
        length_m=None if res is None else 0.0,
        start=start_cell,
        goal=None,
        method=method,
        representation=fc.representation,
        message=(f"no goal is reachable from {start_cell}: the potential there is at the high "
                 "rail with zero gradient and no chain of free cells joins it to a goal"),
        field=used,
    )


def _only_rounding(fld, fc: Faces, flat: int) -> bool:
    """Whether every face of cell ``flat`` differs from it by rounding noise only
    (a float64 potential: NOISE of the rails; the log forms' faces are
    relative differences of u, flat to NOISE where a region has no high node)."""
    faces = max(np.abs(fc.vplus[:, flat]).max(), np.abs(fc.vminus[:, flat]).max())
    if fc.representation != "phi":
        return bool(faces <= NOISE)
    net = fld.network
    tol = NOISE * max(abs(net.high), abs(net.low), abs(net.high - net.low))
    return bool(faces <= tol)


def finish(fld, used, fc, status, cells_flat, cells, start_cell, points, length, wlength,
           method) -> Path:
    """The Path of a walk that ended with kernel ``status``: reached, or
    stalled with a message that says where and why (``cells_flat`` and
    ``cells``: the cells it visited, as flat indices and as coordinates)."""
    if status == REACHED:
        st, goal, msg = "reached", tuple(cells[-1].tolist()), ""
    else:
        st, goal = "stalled", None
        where = tuple(cells[-1].tolist())
        if status == TRAPPED and _only_rounding(used, fc, int(cells_flat[-1])):
            status = FLAT  # a "minimum" made by rounding only: the potential is flat
        msg = f"stopped at cell {where}: {REASONS.get(status, 'unknown')}"
        if start_connected(fc, fld.grid.labels.ravel(), int(cells_flat[0])):
            msg += " although the start is connected to a goal"
            if status == FLAT and used.bc != "dirichlet":
                msg += ("; a Neumann circuit carries no current into dead ends or regions "
                        "with no high node: hold the start at the high rail "
                        "(plan(..., start_as_source=True))")
            elif status == FLAT:
                msg += ("; nothing in its region is held at the high rail (no obstacle, "
                        "source or fixed wall), so its potential is flat (FlatFieldWarning): "
                        "add a source or a fixed wall")
        else:
            msg += ("; no chain of free cells joins the start to a goal, but the field is "
                    "not flat at the high rail there")
    res = fld.grid.resolution
    return Path(
        points=points,
        cells=cells,
        status=st,
        length=float(length),
        length_world=float(wlength),
        length_m=None if res is None else float(length) * float(res),
        start=start_cell,
        goal=goal,
        method=method,
        representation=fc.representation,
        message=msg,
        field=used,
    )
