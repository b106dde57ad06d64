"""Streamlines: follow the descent of a field from a start to a goal."""

from __future__ import annotations

import sys
from collections import deque
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from .._validation import check_integer, check_workers
from ..exceptions import GridError
from ..grid import SOURCE
from ..solvers._threads import thread_budget
from ._faces import Faces, descent_faces
from ._path import Path, check_max_cells, flat_index, start_point
from ._robust import choose_field
from ._status import REACHED
from ._verdict import finish, no_path
from ._walk import reach_many, run_walk

if TYPE_CHECKING:  # pragma: no cover
    from ..field import Field

__all__ = ["SOURCE_RING", "VALID_BATCH", "streamline", "valid_cells"]


def streamline(
    field: Field,
    start: Sequence[float] | npt.ArrayLike,
    *,
    robust: bool | str = "auto",
    substeps: int = 4,
    max_cells: int | None = None,
) -> Path:
    """Follow the descent of a field from ``start`` until a goal cell.

    Parameters
    ----------
    field : Field
        A solved grid (Dirichlet, Neumann, a k-blend, or a
        :class:`~resistgrid.precision.RobustField`).
    start : sequence of float
        A cell index ``(row, col, ...)`` (its centre) or any continuous point
        in array-index coordinates.
    robust : {"auto", True, False}, keyword-only
        ``"auto"``: descend a plain Dirichlet field as it is unless its
        float64 potential has lost the descent at some goal-connected cell
        (``phi`` rounded to the high rail); then descend the precision-robust
        potential of the same problem (:func:`resistgrid.solve_robust`,
        computed once and cached on the field).  A k-blend (k > 0) that lost
        the descent somewhere takes its Dirichlet part in that form wherever
        its Neumann part carries no current (dead ends; everywhere for
        k = 1).  ``True``: always the robust form.  ``False``: never.
    substeps : int, keyword-only
        Points recorded per cell crossed (>= 1); they lie on the exact curve.
    max_cells : int, optional, keyword-only
        Cap on the number of cells crossed (default ``4 * grid.size + 16``;
        an exact descent visits every cell at most once).

    Returns
    -------
    Path
        ``status`` is ``"reached"``, ``"no_path"`` or ``"stalled"``.

    Raises
    ------
    GridError
        If ``start`` lies outside the grid or inside an obstacle.
    ParameterError
        If ``start`` is not a point of the grid's dimension, or an option is
        invalid.

    Notes
    -----
    The descent velocity on the face between cells :math:`i` and
    :math:`j = i + e_a` is :math:`(\\phi_i - \\phi_j)/h_a` (0 on an open
    edge; the wall rail on the outer faces).  Inside cell :math:`c` with local
    coordinate :math:`s_a = x_a - c_a \\in [-1/2, 1/2]`, the velocity
    component :math:`v_a = A_a + B_a s_a` interpolates its two faces
    linearly, so :math:`s_a(t) = s_a(0) + v_a(0)\\,t\\,(e^{B_a t} - 1)/(B_a t)`
    and the exit time through the face the particle moves to is
    :math:`t_a = \\ln(v_a^{\\text{face}}/v_a(0)) / B_a`; the particle leaves
    through the axis with the smallest :math:`t_a` (Pollock 1988).  Scaling
    the velocities of one cell does not change its streamline, so each cell
    is normalised by its largest face value: tiny potential differences
    (1e-300) are followed as well as large ones.  The descent strictly
    lowers the potential from cell to cell, so it never revisits a cell; in
    a harmonic field every free cell with flow has an outflow face, so it can
    only end at a goal.  A point at rest (a saddle at the cell centre, say)
    is moved 1e-7 of a cell towards its strongest outflow face.

    In a precision-robust field the same is done with the relative
    differences :math:`(u_j - u_i)/u_i = \\operatorname{expm1}(\\ln u_j -
    \\ln u_i)` of :math:`u = (V_{high} - \\phi)/(V_{high} - V_{low})`, which is
    the same streamline without the rounding of :math:`\\phi` to the rail.

    The start has no path to a goal when the paper's criterion holds there
    (:math:`\\nabla\\phi = 0` and :math:`\\phi = V_{high}`, Connolly & Grupen
    1992, conjecture 1) and graph connectivity agrees; the path is then
    ``"no_path"``.

    References
    ----------
    D. W. Pollock, "Semianalytical computation of path lines for
    finite-difference models", Ground Water 26(6), 1988.

    Examples
    --------
    >>> import resistgrid as rg
    >>> f = rg.solve(rg.gallery.u_trap(24), method="direct")
    >>> p = rg.streamline(f, (20, 3))
    >>> p.status, p.goal
    ('reached', (21, 12))
    >>> p.cells[0].tolist(), bool(8.5 < p.length < 10.5)
    ([20, 3], True)
    """
    substeps = check_integer("substeps", substeps, minimum=1)
    grid = field.grid
    x0, cell = start_point(start, grid)
    used = choose_field(field, robust)
    fc = descent_faces(used)
    mc = check_max_cells(max_cells, grid.size)
    flat0 = flat_index(cell, grid.shape)
    none = no_path(field, used, fc, cell, flat0, x0, "streamline")
    if none is not None:
        return none
    centre = np.asarray(cell, dtype=np.float64)
    if grid.labels[cell] == SOURCE and np.array_equal(x0, centre):
        best = None
        for x in _source_exits(used, fc, cell, grid):
            run = run_walk(fc, x, mc, int(substeps))
            lead = x - centre
            if lead.any():  # the straight start from the source's centre
                run = (run[0], np.vstack([centre, run[1]]), run[2],
                       run[3] + float(np.linalg.norm(lead)),
                       run[4] + float(np.linalg.norm(lead * fc.spacing)), run[5])
            key = (run[0] != REACHED, run[3])
            if best is None or key < best[0]:
                best = (key, run)
        status, pts, cells, length, wlength, coords = best[1]
    else:
        status, pts, cells, length, wlength, coords = run_walk(fc, x0, mc, int(substeps))
    return finish(field, used, fc, status, cells, coords, cell, pts, length, wlength,
                  "streamline")


def _source_exits(fld, fc: Faces, cell, grid) -> list[np.ndarray]:
    """Starting points in a source cell for the candidate field lines.

    Field lines leave a point source in every direction and all of them
    reach the goal; the one from its very centre follows the local imbalance
    of its branch currents (an obstacle beside the source, say), which on a
    cluttered map can be a long way round.  The candidates are the centre,
    a point next to each outflow face, and one next to the face through
    which the lowest potential within ``SOURCE_RING`` steps is reached,
    displaced towards that cell; the streamline keeps the shortest.
    """
    centre = np.asarray(cell, dtype=np.float64)
    flat0 = flat_index(cell, grid.shape)
    out = [centre]
    for a in range(grid.ndim):
        for d, v in ((1, fc.vplus[a, flat0]), (-1, -fc.vminus[a, flat0])):
            if v > 0:
                x = centre.copy()
                x[a] += 0.45 * d
                out.append(x)
    out.append(_leave_source(fld, fc, cell, grid))
    return out


#: How far (cells) a streamline from a source looks for the way down.
SOURCE_RING = 12


def _leave_source(fld, fc: Faces, cell, grid) -> np.ndarray:
    """A start next to the face of a source cell through which the lowest
    potential within ``SOURCE_RING`` steps of connected free cells is
    reached (breadth-first from each outflow face), displaced along the face
    towards that cell."""
    nd = grid.ndim
    shape = grid.shape
    centre = np.asarray(cell, dtype=np.float64)
    flat0 = flat_index(cell, shape)
    passable = fc.connected | fc.goal
    if fld.representation == "log_u":
        score = -np.asarray(fld.log_u).ravel()
    else:
        sign = 1.0 if fld.network.high >= fld.network.low else -1.0
        score = sign * np.asarray(fld.phi).ravel()

    def step(c, a, d):
        n = list(c)
        n[a] += d
        if not 0 <= n[a] < shape[a]:
            if not grid.periodic[a]:
                return None
            n[a] %= shape[a]
        return tuple(n)

    origin = {}
    queue = deque()
    for a in range(nd):
        for d, v in ((1, fc.vplus[a, flat0]), (-1, -fc.vminus[a, flat0])):
            nb = step(cell, a, d)
            if nb is None or v <= 0:
                continue
            j = flat_index(nb, shape)
            if passable[j] and j not in origin:
                origin[j] = (a, d)
                queue.append((nb, 1))
    best, face, target = np.inf, None, None
    while queue:
        c, depth = queue.popleft()
        j = flat_index(c, shape)
        if score[j] < best:
            best, face, target = score[j], origin[j], c
        if fc.goal[j] or depth >= SOURCE_RING:
            continue
        for a in range(nd):
            for d in (1, -1):
                nb = step(c, a, d)
                if nb is None:
                    continue
                k = flat_index(nb, shape)
                if passable[k] and k not in origin and k != flat0:
                    origin[k] = origin[j]
                    queue.append((nb, depth + 1))
    if face is None:
        return centre
    # leave through that face, displaced along it towards the target
    d = np.asarray(target, dtype=np.float64) - centre
    for a in range(nd):
        if grid.periodic[a]:
            d[a] = (d[a] + shape[a] / 2) % shape[a] - shape[a] / 2
    x0 = centre + 0.45 * d / max(np.abs(d).max(), 1.0)
    x0[face[0]] = centre[face[0]] + 0.45 * face[1]
    return x0


def valid_cells(
    field: Field,
    cells: npt.ArrayLike | None = None,
    *,
    robust: bool | str = False,
    max_cells: int | None = None,
    workers: int | None = None,
    progress: bool | None = None,
) -> np.ndarray:
    """Whether each cell is *valid*: it has a descent and its streamline
    reaches a goal (the metric of Wray et al., IROS 2016).

    Parameters
    ----------
    field : Field
    cells : array_like of int, shape (M, ndim), optional
        Start cells (default: every goal-connected free cell).
    robust : {False, True, "auto"}, keyword-only
        Which potential to descend (see :func:`streamline`); the default
        measures the field exactly as given.
    max_cells : int, optional, keyword-only
        Cap on the cells each walk crosses (see :func:`streamline`).
    workers : int, optional, keyword-only
        Threads that share the walks (default: every numba thread); each
        walk is the same on any number of them.
    progress : bool, optional, keyword-only
        A progress bar on stderr over the batches of :data:`VALID_BATCH`
        starts (default: on a terminal, where there is more than one batch).

    Returns
    -------
    bool ndarray, shape (M,)

    Raises
    ------
    GridError
        If a cell lies outside the grid.

    Examples
    --------
    >>> import resistgrid as rg
    >>> f = rg.solve(rg.gallery.corridor(60), method="direct")
    >>> v = rg.paths.valid_cells(f)     # phi rounds to 1.0 beyond ~27 cells
    >>> bool(v[:20].all()), bool(v.mean() < 0.6)
    (True, True)
    >>> float(rg.paths.valid_cells(f, robust=True).mean())
    1.0
    """
    from tqdm.auto import tqdm

    used = choose_field(field, robust)
    fc = descent_faces(used)
    if cells is None:
        cells = np.argwhere(fc.connected.reshape(tuple(fc.shape)))
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, field.grid.ndim)
    outside = ((cells < 0) | (cells >= np.asarray(field.grid.shape))).any(axis=1)
    if outside.any():
        raise GridError(f"cells must lie inside the grid of shape {field.grid.shape}; got "
                        f"{tuple(cells[np.argmax(outside)].tolist())}")
    flat = np.ravel_multi_index(tuple(cells.T), field.grid.shape)
    ok = ((fc.vplus[:, flat] > 0) | (fc.vminus[:, flat] < 0)).any(axis=0)
    mc = check_max_cells(max_cells, field.grid.size)
    workers = check_workers(workers)
    starts = cells.astype(np.float64)
    batches = range(0, len(starts), VALID_BATCH)
    if progress is None:
        progress = len(batches) > 1 and sys.stderr.isatty()
    status = np.empty(len(starts), dtype=np.int64)
    with tqdm(total=len(starts), desc="valid cells", unit="start", disable=not progress,
              leave=False, file=sys.stderr) as bar, thread_budget(workers) as nt:
        for lo in batches:
            hi = min(lo + VALID_BATCH, len(starts))
            status[lo:hi] = reach_many(fc, starts[lo:hi], mc, nt)
            bar.update(hi - lo)
    return ok & (status == REACHED)


#: Starts per compiled call of :func:`valid_cells` (a step of its progress bar).
VALID_BATCH = 1 << 16
