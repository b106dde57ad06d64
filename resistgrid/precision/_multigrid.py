"""The level scheme on multigrid solves: :math:`\\ln u` in 3-D and on periodic
grids without a sparse factorisation of the whole grid.

Each level is a multigrid solve (:func:`resistgrid.solvers.multigrid.solve_multigrid`)
for :math:`u` on the cells still unresolved, the resolved cells next to them
held at their values rescaled to order one; a multigrid solve keeps about
fifteen digits relative to its largest value, so a level accepts the cells
above :data:`MG_THRESHOLD` of it.  Where progress stalls (a tree of long
corridors, which falls a fixed factor per cell and would need a level every
few dozen cells, :data:`MG_MAX_LEVELS`) or few cells are left
(:data:`MG_SUPERLU_REST`), those cells are solved at once with SuperLU's
factors and the extended-range substitutions.  After each level the cells
left fall into connected components, which the resolved cells between them
keep apart: one whose box is a small part of the grid (:data:`MG_WINDOW_SHARE`)
goes on by levels on that box alone (:func:`resistgrid.network.window_network`),
and where no large component is left to the grid the small ones go to SuperLU
at once.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import scipy.sparse as sp

from .._validation import check_integer, check_mask, check_positive, check_workers
from ..connectivity import components
from ..connectivity._kernels import component_boxes
from ..exceptions import ConvergenceWarning, ParameterError
from ..grid import GOAL
from ..network import Network, window_network
from ..network._network import SolverCache
from ..solvers._direct import factorize
from ..solvers.multigrid import solve_multigrid
from ._extended import extended_lu_solve
from ._levels import level_scheme

__all__ = ["MG_FLOOR", "MG_MAX_LEVELS", "MG_SUPERLU_REST", "MG_THRESHOLD", "MG_WINDOW_SHARE",
           "conducting_dilation", "multigrid_levels", "rest_system", "u_network"]

#: A multigrid level accepts the cells whose value exceeds this fraction of
#: its boundary data (the float64 solve keeps ~1e-15 of it: the accepted
#: cells carry a relative error below ~1e-6).
MG_THRESHOLD = 1e-12
#: Relative residual the level solves iterate towards (while it still falls).
MG_FLOOR = 1e-17
#: Levels after which the cells left go to SuperLU's extended substitutions.
MG_MAX_LEVELS = 24
#: Cells left at which SuperLU finishes at once (its factors of so few cells
#: cost less than the further levels would), on 2-D grids and on grids of
#: more axes (whose factors fill in faster).  In 2-D, 16,384: of the 49,255
#: cells nav2_warehouse's second level leaves, a level on their own box and
#: SuperLU on the 4,175 left after it take about 0.1 s less than SuperLU on
#: them all.
MG_SUPERLU_REST = {2: 16384, 3: 8192}
#: A level whose solve stops above this relative residual raises its own
#: acceptance threshold to this many times its residual.
_MARGIN = 1e3
#: After a level, a component of the cells left whose box (with a one-cell
#: frame) holds at most this share of the grid's cells is solved on that box
#: alone: the later levels of a map whose unresolved cells lie in a few
#: regions cost those regions' boxes, not the grid's.
MG_WINDOW_SHARE = 0.75


def u_network(net: Network, fixed: np.ndarray, v_fixed: np.ndarray, *,
              share_cache: bool = False) -> Network:
    """The network of the hitting probability: the same conductances, the
    nodes in ``fixed`` held at ``v_fixed``, the wall rail at 0 V, and the
    unknowns measured from 0 V (so the multigrid's iterate is ``u`` itself and
    its rounding is relative to ``u``).

    Its unknowns are the cells not in ``fixed``, every one of them
    goal-connected (the cells a level has left): each conducting component
    of them reaches the goal through a cell outside it, a fixed one, so none
    floats, and the network needs no pass over its pairs to know that."""
    sub = dataclasses.replace(net, fixed=fixed, v_fixed=v_fixed, v_wall=0.0, high=0.0, low=1.0,
                              cache=net.cache if share_cache else SolverCache())
    sub.__dict__["floating"] = np.zeros(net.shape, dtype=bool)
    sub.__dict__["unknown"] = ~fixed
    return sub


def conducting_dilation(net: Network, mask: np.ndarray) -> np.ndarray:
    """``mask`` and every cell joined to it by a conducting edge."""
    out = mask.copy()
    for a in range(net.ndim):
        joined = net.g[a] > 0
        n = net.shape[a]
        if net.periodic[a]:
            up = np.roll(mask, -1, axis=a)  # the cell above, i + 1 (mod n)
            out |= up & joined
            out |= np.roll(mask & joined, 1, axis=a)
        else:
            lo = [slice(None)] * net.ndim
            hi = [slice(None)] * net.ndim
            lo[a], hi[a] = slice(0, n - 1), slice(1, n)
            lo, hi = tuple(lo), tuple(hi)
            out[lo] |= mask[hi] & joined
            out[hi] |= mask[lo] & joined
    return out


def multigrid_levels(net: Network, conn: np.ndarray, *, threshold: float = MG_THRESHOLD,
                     workers: int = 1, max_levels: int = MG_MAX_LEVELS,
                     superlu_rest: int | None = None):
    """``ln u`` at every cell of ``net`` by multigrid levels.

    Parameters
    ----------
    net : Network
    conn : bool ndarray of the grid's shape
        The goal-connected unknowns (``-inf`` everywhere else that is not a goal).
    threshold : float, keyword-only
        A level's acceptance threshold, relative to its boundary data, in
        ``(0, 1e-3]`` (a level raises it to a thousand times its final
        relative residual where that is larger).
    workers : int, keyword-only
        Threads of the multigrid solves (a positive integer).
    max_levels : int, keyword-only
        Multigrid levels after which the cells left are solved with SuperLU
        (0: SuperLU solves them all).
    superlu_rest : int, optional, keyword-only
        SuperLU solves the cells left once they are at most this many
        (default :data:`MG_SUPERLU_REST` for the grid's dimension; 0: only
        after ``max_levels``).

    Returns
    -------
    log_u : ndarray of the grid's shape
    sizes : list of int
        Unknowns of every multigrid level in the order they ran (a
        component's levels on its own box among them), then, where SuperLU
        took over, the unknowns it finished (all its solves together).
    info : dict
        ``iterations`` (per multigrid level), ``superlu`` (the unknowns
        SuperLU finished, 0 if none) and ``windows`` (the components solved
        on their own boxes).

    Raises
    ------
    ParameterError
        If ``conn`` is not a boolean mask of the network's shape or marks a
        cell that is not an unknown, or an option lies outside its range.

    Notes
    -----
    Level :math:`k` solves :math:`A_{RR}\\,y = -A_{RF}\\,u_F / s` on the
    unresolved cells :math:`R`, the resolved cells :math:`F` next to them held
    at their values over :math:`s = \\max_F u`.  Both :math:`A_{RR}^{-1}` and
    :math:`-A_{RF}` are non-negative, so a relative error of the boundary data
    reaches the level's cells no larger: the levels' errors add, they do not
    multiply.  The accepted cells are those with :math:`y > \\tau` (the
    threshold), :math:`\\ln u = \\ln y + \\ln s`.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> from resistgrid.connectivity import goal_connected
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.rooms((40, 40, 40), room=5))
    >>> log_u, sizes, info = multigrid_levels(net, goal_connected(net) & net.unknown)
    >>> len(info["iterations"]) >= 3, info["superlu"] <= 8192    # levels, then SuperLU
    (True, True)
    >>> bool(log_u[net.unknown].min() / np.log(10) < -40)      # far below one level's reach
    True
    """
    conn = check_mask("conn", conn, net.shape)
    stray = int(np.count_nonzero(conn & ~net.unknown))
    if stray:
        raise ParameterError(f"conn must mark unknowns of net only; got {stray} fixed or "
                             "floating cells in it")
    threshold = check_positive("threshold", threshold)
    if threshold > 1e-3:
        raise ParameterError(f"threshold must be a number in (0, 1e-3]; got {threshold!r}")
    workers = check_workers(workers)
    max_levels = check_integer("max_levels", max_levels, minimum=0)
    if superlu_rest is not None:
        superlu_rest = check_integer("superlu_rest", superlu_rest, minimum=0)
    goal = net.fixed & (net.labels == GOAL)
    log_u = np.full(net.shape, -np.inf)
    log_u[goal] = 0.0
    small = MG_SUPERLU_REST[min(max(net.ndim, 2), 3)] if superlu_rest is None else superlu_rest
    run = _Run(threshold=threshold, workers=workers, max_levels=max_levels, small=small)
    run.levels(net, conn.copy(), goal.astype(np.float64), 0.0, None, log_u, whole=True)
    sizes = run.sizes + ([run.superlu] if run.superlu else [])
    return log_u, sizes, {"iterations": run.its, "superlu": run.superlu,
                          "windows": run.windows}


@dataclasses.dataclass
class _Run:
    """One :func:`multigrid_levels` call: its options and what it has done."""

    threshold: float
    workers: int
    max_levels: int
    small: int
    sizes: list = dataclasses.field(default_factory=list)
    its: list = dataclasses.field(default_factory=list)
    superlu: int = 0
    windows: int = 0

    def levels(self, net: Network, R: np.ndarray, v: np.ndarray, offset: float, start,
               log_u: np.ndarray, *, whole: bool = False) -> None:
        """Fill ``log_u`` on ``R`` (in place), level by level, from the
        boundary data ``v`` (``u`` over ``exp(offset)``; ``start``: the
        last level's values on that scale, or None)."""
        first = True
        while R.any():
            if len(self.its) >= self.max_levels or (self.its and R.sum() <= self.small):
                break
            if not first:
                left = self._split(net, R, components(R, net.g, periodic=net.periodic),
                                   offset, start, log_u)
                if left is not R:
                    R = left
                    if not R.any():
                        return
            first = False
            sub = u_network(net, ~R, v, share_cache=whole and not self.its
                            and R.sum() == net.unknown.sum())
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                y, info = solve_multigrid(sub, tol=1e-13, maxiter=80, floor=MG_FLOOR,
                                          workers=self.workers, x0=start)
            tau = max(self.threshold, _MARGIN * info["history"][-1])
            acc = R & (y > tau)
            self.sizes.append(int(R.sum()))
            self.its.append(int(info["iterations"]))
            if not acc.any():
                break
            log_u[acc] = np.log(y[acc]) + offset
            R &= ~acc
            if not R.any():
                return
            v, new = _boundary_data(net, log_u, R)
            # the level's own values below its threshold, rescaled, start the next one
            with np.errstate(under="ignore", over="ignore"):
                start = np.where(R, np.clip(y, 0.0, None) * np.exp(offset - new), 0.0)
            offset = new
        if R.any():
            self.superlu += int(R.sum())
            _superlu_rest(net, log_u, R)

    def _split(self, net: Network, R: np.ndarray, parts, offset: float, start: np.ndarray,
               log_u: np.ndarray) -> np.ndarray:
        """Finish the components of ``R`` (``parts``: their number and every
        cell's component, :func:`~resistgrid.connectivity.components` of
        ``R``) that need no more of this
        grid: those whose box is a small part of it by levels on that box
        alone and, where that leaves no large component on the grid, the
        small ones with SuperLU.  Returns the cells left to this grid's
        levels (``R`` itself where nothing splits off: the small components
        then ride along with the grid's next level, at no cost of their own)."""
        ncomp, comp = parts
        comp = comp.ravel()
        if ncomp == 0:
            return R
        lab = comp.reshape(net.shape)
        count, lo, hi = component_boxes(comp, np.asarray(net.shape, dtype=np.int64), ncomp)
        big = np.flatnonzero(count > self.small)
        own = [c for c in big if _volume(_box(net, lo[c], hi[c])) <= MG_WINDOW_SHARE * net.size]
        if len(own) < big.size and not own:
            return R
        left = R.copy()
        if len(own) == big.size:  # no grid-wide level follows: SuperLU takes the small ones
            few = count <= self.small
            if few.any():
                cells = R & few[np.maximum(lab, 0)]
                self.superlu += int(count[few].sum())
                _superlu_rest(net, log_u, cells)  # the work of those cells alone
                left &= ~cells
        for c in own:
            win, where = window_network(net, np.zeros(net.shape), *_box(net, lo[c], hi[c]))
            Rw = lab[where] == c
            lw = log_u[where]  # a view: the window's levels write through
            vw, new = _boundary_data(win, lw, Rw)
            with np.errstate(under="ignore", over="ignore"):
                sw = np.where(Rw, start[where] * np.exp(offset - new), 0.0)
            self.windows += 1
            self.levels(win, Rw, vw, new, sw, lw)
            left &= lab != c
        return left


def _box(net: Network, lo, hi) -> tuple[list[int], list[int]]:
    """The box ``[lo, hi)``, whole along periodic axes."""
    return ([0 if p else int(a) for a, p in zip(lo, net.periodic)],
            [n if p else int(b) for b, n, p in zip(hi, net.shape, net.periodic)])


def _volume(box) -> int:
    """Cells of a box and the one-cell frame around it."""
    return int(np.prod([h - lo + 2 for lo, h in zip(*box)]))


def _boundary_data(net: Network, log_u: np.ndarray, R: np.ndarray):
    """The resolved cells next to ``R`` at ``u / s``; 0 elsewhere; and ``ln s``."""
    front = conducting_dilation(net, R) & ~R & np.isfinite(log_u)
    s = float(log_u[front].max())
    v = np.zeros(net.shape)
    v[front] = np.exp(log_u[front] - s)
    return v, s


def rest_system(net: Network, log_u: np.ndarray, R: np.ndarray):
    """The Kirchhoff system of the hitting probability on the cells ``R``
    alone, every other cell held at its ``u`` (``exp(log_u)``, 0 where
    ``-inf``), the wall rail at 0 V: ``A`` (CSR, rows in the C order of
    ``R``'s cells), ``b / s`` and ``ln s``, ``s`` the largest ``u`` next to
    ``R``.  The work is that of ``R``'s cells and their neighbours, not of
    the grid: the cells a level leaves to SuperLU are few, however large
    the box they are scattered over.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> net = rg.build_network(rg.gallery.corridor(4))    # goal, then 4 free cells
    >>> log_u = np.full(net.shape, -np.inf)
    >>> log_u[1, 1], log_u[1, 2] = 0.0, np.log(0.25)     # the goal, a resolved cell
    >>> R = np.zeros(net.shape, bool)
    >>> R[1, 3:5] = True
    >>> A, b, ls = rest_system(net, log_u, R)
    >>> A.toarray().tolist(), b.tolist(), round(float(np.exp(ls)), 2)
    ([[4.0, -1.0], [-1.0, 4.0]], [1.0, 0.0], 0.25)
    """
    shape, nd = net.shape, net.ndim
    cells = np.flatnonzero(R.ravel())
    coords = np.unravel_index(cells, shape)
    flat_log = log_u.ravel()
    inside = R.ravel()
    diag = np.zeros(cells.size)
    rows, cols, vals, feed, feed_g = [], [], [], [], []
    for a in range(nd):
        n, per = shape[a], net.periodic[a]
        stride = int(np.prod(shape[a + 1:], dtype=np.int64))
        ca = coords[a]
        for up in (True, False):
            # the cells with a pair on this side, the pair's own cell, the neighbour
            idx = np.arange(cells.size) if per else np.flatnonzero(ca < n - 1 if up else ca > 0)
            if idx.size == 0:
                continue
            i = ca[idx]
            pc = list(c[idx] for c in coords)
            if up:
                nbi = cells[idx] + np.where(i < n - 1, stride, -(n - 1) * stride)
            else:
                nbi = cells[idx] + np.where(i > 0, -stride, (n - 1) * stride)
                pc[a] = (i - 1) % n
            g = net.g[a][tuple(pc)]
            diag[idx] += g
            own = inside[nbi] & (g > 0)
            rows.append(idx[own])
            cols.append(np.searchsorted(cells, nbi[own]))
            vals.append(-g[own])
            out = ~inside[nbi] & (g > 0)
            feed.append((idx[out], nbi[out]))
            feed_g.append(g[out])
        if net.g_wall[a] is not None:
            face = tuple(c for b_, c in enumerate(coords) if b_ != a)
            fshape = tuple(m for b_, m in enumerate(shape) if b_ != a)
            for at, gw in zip((0, n - 1), net.g_wall[a]):
                on = np.flatnonzero(coords[a] == at)
                if on.size:
                    diag[on] += np.asarray(gw).reshape(fshape)[tuple(c[on] for c in face)]
    rows_f = np.concatenate([r for r, _ in feed]) if feed else np.zeros(0, np.int64)
    nbs_f = np.concatenate([c for _, c in feed]) if feed else np.zeros(0, np.int64)
    g_f = np.concatenate(feed_g) if feed_g else np.zeros(0)
    lf = flat_log[nbs_f]
    fin = np.isfinite(lf)
    if not fin.any():
        raise ParameterError("rest_system needs a resolved cell next to R; got none")
    ls = float(lf[fin].max())
    with np.errstate(under="ignore"):
        b = np.bincount(rows_f, weights=g_f * np.exp(lf - ls), minlength=cells.size)
    n_r = cells.size
    A = sp.csr_matrix((np.concatenate(vals + [diag]),
                       (np.concatenate(rows + [np.arange(n_r)]),
                        np.concatenate(cols + [np.arange(n_r)]))), shape=(n_r, n_r))
    return A, b, ls


def _superlu_rest(net: Network, log_u: np.ndarray, R: np.ndarray) -> None:
    """Fill ``log_u`` on ``R`` from its resolved neighbours with SuperLU's
    factors of ``A_RR`` (extended-range substitutions, the float64 level
    scheme where those do not apply)."""
    A, b, s = rest_system(net, log_u, R)
    with np.errstate(under="ignore"):
        lu = factorize(A, net.ndim)
        L = extended_lu_solve(lu, b)
        if L is None:
            L, _ = level_scheme(A, lu.solve(b), np.ones(b.size, bool), 1e-280, ndim=net.ndim)
    log_u[R] = L + s
