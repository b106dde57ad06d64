"""The nested-dissection factor of a 2-D box of cells or of a network, and
its solve."""

from __future__ import annotations

import numpy as np

from ..._validation import check_memory
from .._direct import direct_memory_estimate
from .._threads import thread_budget
from ._frontal import factor_chunk, factor_par, scatter
from ._fronts import front_cells, front_links
from ._substitute import back_substitute, boundary_offsets, forward_substitute, level_chunks
from ._tree import column_counts, dissection_tree

__all__ = ["NDFactor", "factor_network", "nd_factor", "nd_solve", "solve_network_nd"]


class NDFactor:
    """A nested-dissection factorisation of a 2-D five-point M-matrix.

    Made by :func:`nd_factor`; :meth:`solve` takes and returns vectors over
    the unknowns, in the C order of their cells.

    Attributes
    ----------
    shape : tuple of int
        ``(n, n)``, ``n`` the number of unknowns.
    nbytes : int
        Memory held by the factor.
    levels : int
        Depth of the dissection tree plus one.
    """

    def __init__(self, unk, fronts, r_store, r_ptr, levels, workers):
        self.unknown = unk
        self._fronts = fronts
        self._r = (r_store, r_ptr)
        self._levels = levels
        self._workers = workers
        n = int(unk.sum())
        self.shape = (n, n)
        self.nbytes = int(r_store.nbytes + sum(a.nbytes for a in fronts))
        self.levels = len(levels)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^{-1} rhs``."""
        ptr, cells, nint = self._fronts
        r_store, r_ptr = self._r
        flat = self.unknown.ravel()
        b = np.zeros(flat.size)
        b[flat] = rhs
        with thread_budget(self._workers) as nt:
            z = forward_substitute(self._levels, ptr, cells, nint, r_store, r_ptr, b, nt)
            x = back_substitute(self._levels, ptr, cells, nint, r_store, r_ptr, z, nt)
        return x[flat]


def nd_factor(unk, diag, gx, gy, *, leaf: int = 25, workers: int = 1) -> NDFactor:
    """Factor the five-point system of a 2-D box of cells.

    Parameters
    ----------
    unk : bool array (h, w)
        The unknowns.
    diag : float array (h, w)
        The system's diagonal at the unknowns.
    gx, gy : float arrays (h, w - 1) and (h - 1, w)
        Pair conductances along the rows and down the columns (an entry
        ``-g`` of the system where both cells are unknowns and ``g > 0``).
    leaf : int, keyword-only
        Largest number of cells of a leaf box.
    workers : int, keyword-only
        Threads for the levels of the tree (one in a forked child, or while
        another Python thread runs a threaded solve).

    Returns
    -------
    NDFactor

    Raises
    ------
    ProblemTooLargeError
        If the factor would not fit in memory.

    Notes
    -----
    A front's interior block :math:`F_{II}` is an M-matrix: its inverse is
    non-negative, :math:`Y = F_{II}^{-1} F_{IB} \\le 0` and the Schur
    complement :math:`F_{BB} - F_{BI} Y` has non-positive off-diagonals
    again.  Small fronts are eliminated by symmetric Gaussian elimination
    (four pivots a pass; their pivot rows are kept), large ones with
    LAPACK's inverse and BLAS products (in :func:`nd_solve`, by Cholesky
    instead: :math:`F_{II} = L L^T`, :math:`W = L^{-1} F_{IB} \\le 0`, the
    Schur complement :math:`F_{BB} - W^T W` by a symmetric rank-k update);
    neither needs pivoting, the blocks being symmetric positive definite
    and diagonally dominant.  The Cholesky factor of an M-matrix has
    non-positive off-diagonal entries too, so its triangular solves keep
    the signs; a block that rounding leaves not positive definite is solved
    by LU.  Only the upper triangles of the fronts and of the Schur
    complements are formed.  Per level, the work is cut into one chunk per
    thread; the result does not depend on the number of threads.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.solvers.nested_dissection import nd_factor
    >>> unk = np.ones((1, 4), bool)                  # a chain tied to 0 V at both ends
    >>> f = nd_factor(unk, np.full((1, 4), 2.0), np.ones((1, 3)), np.ones((0, 4)))
    >>> f.solve(np.array([1.0, 0, 0, 0])).round(12).tolist()
    [0.8, 0.6, 0.4, 0.2]
    """
    return _run(unk, diag, gx, gy, leaf=leaf, workers=workers, rhs=None)[0]


def nd_solve(unk, diag, gx, gy, rhs, *, leaf: int = 25, workers: int = 1) -> np.ndarray:
    """``A^{-1} rhs`` for one right-hand side: :func:`nd_factor` with the
    forward substitution done during the factorisation, and the large
    fronts' interiors factored by Cholesky instead of inverted (less work;
    the factor is kept for the back substitution only, not for another
    right-hand side).

    Parameters as for :func:`nd_factor`; ``rhs`` over the unknowns.
    """
    return _run(unk, diag, gx, gy, leaf=leaf, workers=workers, rhs=rhs)[1]


def _run(unk, diag, gx, gy, *, leaf, workers, rhs):
    """The factorisation (``rhs`` None) or the fused solve: ``(factor, x)``."""
    unk = np.ascontiguousarray(unk, dtype=np.bool_)
    h, w = unk.shape
    # before any allocation: a sparse factor's size and the tree's arrays
    check_memory("a nested-dissection factorisation",
                 direct_memory_estimate(int(unk.sum()), 2) / 3 + 96.0 * h * w)
    colsum, rowsum_t = column_counts(unk)
    y0, x0, hy, hx, axis, cut, kids, depth = dissection_tree(h, w, int(leaf), colsum, rowsum_t)
    with thread_budget(workers) as nt:
        ptr, cells, nint = front_cells(unk, y0, x0, hy, hx, axis, cut, nt)
    fsize = np.diff(ptr)
    nb = fsize - nint
    r_ptr = np.zeros(nint.size + 1, np.int64)
    np.cumsum(nint * fsize, out=r_ptr[1:])
    u_most = max(float((nb[depth == d] ** 2).sum()) for d in range(int(depth.max()) + 1))
    check_memory("a nested-dissection factorisation",
                 8.0 * (r_ptr[-1] + 2 * u_most + 7 * float((fsize ** 2).max()) * max(workers, 1))
                 + 40.0 * cells.size)
    with thread_budget(workers) as nt:
        eptr, ecount, er, ec, ev, mptr, maps = front_links(
            unk, np.ascontiguousarray(diag, dtype=np.float64),
            np.ascontiguousarray(gx, dtype=np.float64),
            np.ascontiguousarray(gy, dtype=np.float64), ptr, cells, nint, kids, nt)
    r_store = np.empty(r_ptr[-1])
    fused = rhs is not None
    b = np.zeros(unk.size)
    if fused:
        b[unk.ravel()] = rhs
    z = np.zeros_like(b)
    child_u = np.zeros(0)
    child_uptr = np.zeros(nint.size, np.int64)
    levels = [np.flatnonzero(depth == d) for d in range(int(depth.max()), -1, -1)]
    # the Schur complements of two consecutive levels, in two buffers used in turn
    u_size = max(int((nb[nodes] ** 2).sum()) for nodes in levels)
    u_bufs = (np.empty(u_size), np.empty(u_size))
    with thread_budget(workers) as nt:
        # one workspace per thread for every level (its pages faulted once)
        work = np.empty((max(nt, 1), 7 * int((fsize ** 2).max())))
        for lev, nodes in enumerate(levels):
            u_ptr = np.zeros(nint.size, np.int64)
            off = np.zeros(nodes.size + 1, np.int64)
            np.cumsum(nb[nodes] * nb[nodes], out=off[1:])
            u_ptr[nodes] = off[:-1]
            u_out = u_bufs[lev % 2][:off[-1]]
            fmax = int(fsize[nodes].max())
            chunks = level_chunks(nodes, fsize, nt)
            dptr = (boundary_offsets(nodes, nb) if fused
                    else np.zeros(nodes.size + 1, np.int64))
            delta = np.empty(dptr[-1])
            args = (ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps, child_u, child_uptr,
                    u_out, u_ptr, r_store, r_ptr, fmax, fused, cells, b, z, delta, dptr)
            if chunks.size > 2:
                factor_par(nodes, chunks, *args, work)
            else:
                factor_chunk(nodes, 0, nodes.size, *args, work[0])
            if fused:
                scatter(nodes, ptr, cells, nint, delta, dptr, b)
            child_u, child_uptr = u_out, u_ptr
    fronts = (ptr, cells, nint)
    if not fused:
        return NDFactor(unk, fronts, r_store, r_ptr, levels, workers), None
    with thread_budget(workers) as nt:
        x = back_substitute(levels, ptr, cells, nint, r_store, r_ptr, z, nt, chol=True)
    return None, x[unk.ravel()]


def _diagonal(net) -> np.ndarray:
    """The reduced system's diagonal at every cell of a 2-D network without
    a periodic axis (0 off the unknowns), without assembling the matrix:
    the conductance to fixed nodes and rails, plus the conducting pairs to
    unknowns above, plus those below, summed as the assembly sums them (so
    the value is the matrix's own, bit for bit)."""
    unk = net.unknown
    up = np.zeros(unk.shape)
    down = np.zeros(unk.shape)
    for a in range(2):
        lo = (slice(0, -1), slice(None)) if a == 0 else (slice(None), slice(0, -1))
        hi = (slice(1, None), slice(None)) if a == 0 else (slice(None), slice(1, None))
        g = net.g[a]
        w = np.where(unk[lo] & unk[hi] & (g > 0), g, 0.0)
        up[lo] += w
        down[hi] += w
    diag = (net.connectivity.gsum.reshape(unk.shape) + up) + down
    diag[~unk] = 0.0
    return diag


def _network_box(net):
    """The unknowns' bounding box of a 2-D network: its mask, diagonal and
    pair conductances."""
    unk = net.unknown
    rows = np.flatnonzero(unk.any(axis=1))
    cols = np.flatnonzero(unk.any(axis=0))
    if rows.size == 0:
        return np.zeros((1, 1), bool), np.ones((1, 1)), np.zeros((1, 0)), np.zeros((0, 1))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    diag = _diagonal(net)
    return (unk[r0:r1, c0:c1], diag[r0:r1, c0:c1], net.g[1][r0:r1, c0:c1 - 1],
            net.g[0][r0:r1 - 1, c0:c1])


def factor_network(net, *, workers: int = 1, leaf: int = 25) -> NDFactor:
    """:func:`nd_factor` of a 2-D network's reduced system (no periodic
    axis), on the box that holds its unknowns; :meth:`NDFactor.solve` works
    in the network's numbering of the unknowns."""
    return nd_factor(*_network_box(net), leaf=leaf, workers=workers)


def solve_network_nd(net, b, *, workers: int = 1, leaf: int = 25) -> np.ndarray:
    """:func:`nd_solve` of a 2-D network's reduced system for ``b`` (over
    its unknowns)."""
    return nd_solve(*_network_box(net), b, leaf=leaf, workers=workers)
