"""A simplicial :math:`L D L^T` factorisation (numba) of a symmetric positive
definite matrix in a given elimination order: the direct solve of a grid of
corridors, whose order (farthest from the goal first) keeps every column of
``L`` short, where SuperLU's supernodal machinery costs more than the few
entries it computes."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from .._validation import check_memory
from ..exceptions import SolverError
from ._jit import JIT

__all__ = ["LDLFactor"]


@njit(**JIT)
def _symbolic(n, indptr, indices, budget):  # pragma: no cover - compiled
    """The elimination tree and the column pointers of ``L`` (up-looking:
    row ``k`` of ``L`` is the set of tree paths from the entries of row
    ``k`` of the matrix left of the diagonal up to ``k``); stops, with
    ``ok`` false, once ``L`` would hold more than ``budget`` entries."""
    parent = np.full(n, -1, np.int64)
    count = np.zeros(n, np.int64)
    flag = np.empty(n, np.int64)
    total = 0
    lp = np.zeros(n + 1, np.int64)
    for k in range(n):
        flag[k] = k
        for p in range(indptr[k], indptr[k + 1]):
            i = indices[p]
            while i < k and flag[i] != k:
                if parent[i] == -1:
                    parent[i] = k
                count[i] += 1
                total += 1
                flag[i] = k
                i = parent[i]
        if total > budget:
            return parent, lp, False
    for k in range(n):
        lp[k + 1] = lp[k] + count[k]
    return parent, lp, True


@njit(**JIT)
def _numeric(n, indptr, indices, data, parent, lp):  # pragma: no cover - compiled
    """``L`` (strictly lower, by columns) and ``D``, row by row; -1 and the
    row where a pivot is not positive."""
    li = np.empty(lp[n], np.int64)
    lx = np.empty(lp[n])
    d = np.empty(n)
    y = np.zeros(n)
    fill = np.zeros(n, np.int64)
    flag = np.empty(n, np.int64)
    pattern = np.empty(n, np.int64)
    for k in range(n):
        top = n
        flag[k] = k
        for p in range(indptr[k], indptr[k + 1]):
            i = indices[p]
            if i > k:
                continue
            y[i] += data[p]
            length = 0
            while flag[i] != k:
                pattern[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                pattern[top] = pattern[length]
        dk = y[k]
        y[k] = 0.0
        for t in range(top, n):
            i = pattern[t]
            yi = y[i]
            y[i] = 0.0
            p2 = lp[i] + fill[i]
            for p in range(lp[i], p2):
                y[li[p]] -= lx[p] * yi
            lki = yi / d[i]
            dk -= lki * yi
            li[p2] = k
            lx[p2] = lki
            fill[i] += 1
        if not dk > 0.0:
            return li, lx, d, k
        d[k] = dk
    return li, lx, d, -1


@njit(**JIT)
def _solve(lp, li, lx, d, b):  # pragma: no cover - compiled
    """``L D L^T x = b`` in place (``b`` in the elimination order)."""
    n = d.size
    for j in range(n):
        bj = b[j]
        if bj != 0.0:
            for p in range(lp[j], lp[j + 1]):
                b[li[p]] -= lx[p] * bj
    for j in range(n):
        b[j] /= d[j]
    for j in range(n - 1, -1, -1):
        s = b[j]
        for p in range(lp[j], lp[j + 1]):
            s -= lx[p] * b[li[p]]
        b[j] = s


class LDLFactor:
    """:math:`P A P^T = L D L^T` for a symmetric positive definite ``A`` and
    a given elimination order.

    Parameters
    ----------
    A : sparse matrix
        Symmetric positive definite (both triangles stored).
    order : int ndarray
        A permutation of the rows: ``order[k]`` is eliminated ``k``-th.
    max_fill : int, optional, keyword-only
        Most entries ``L`` may hold (see :meth:`within`).

    Attributes
    ----------
    order : int ndarray
    indptr, indices, data : ndarrays
        The strictly lower triangle of ``L`` by columns (CSC), in the
        elimination order; ``L`` has a unit diagonal.
    diagonal : ndarray
        ``D``.
    nnz, shape

    Raises
    ------
    SolverError
        If a pivot is not positive (``A`` is not positive definite, or
        rounding made it so), or ``L`` would hold more than ``max_fill``
        entries.

    Notes
    -----
    Up-looking, as in T. A. Davis's LDL: the elimination tree and the column
    counts first, then row :math:`k` of :math:`L` from a sparse triangular
    solve along the tree paths of row :math:`k` of :math:`A`.  The work is
    the sum of the squared column counts, so on a maze ordered from its dead
    ends inwards (:func:`resistgrid.precision.corridor_order`), whose columns
    hold about five entries, it factors maze512-4-0's 209,262 unknowns in
    0.03 s (SuperLU: 0.25 s in its minimum-degree order).  For an M-matrix
    :math:`L` has non-positive off-diagonal entries and :math:`D > 0`, so both
    substitutions add terms of one sign.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> A = sp.diags([[-1.0] * 3, [2.0] * 4, [-1.0] * 3], [-1, 0, 1])   # a chain, 0 V ends
    >>> f = LDLFactor(A, np.array([3, 2, 1, 0]))
    >>> f.solve(np.array([1.0, 0, 0, 0])).round(12).tolist()
    [0.8, 0.6, 0.4, 0.2]
    """

    def __init__(self, A, order: np.ndarray, *, max_fill: int | None = None):
        order = np.asarray(order, dtype=np.int64)
        n = order.size
        inv = np.empty_like(order)
        inv[order] = np.arange(n)
        C = sp.csr_matrix(A)
        P = sp.csr_matrix((C.data, inv[C.indices], C.indptr), shape=C.shape)[order]
        budget = np.iinfo(np.int64).max if max_fill is None else int(max_fill)
        parent, lp, ok = _symbolic(n, P.indptr, P.indices, budget)
        if not ok:
            raise SolverError(f"in this order L would hold more than max_fill={budget} entries")
        check_memory("an LDL^T factorisation", 16.0 * float(lp[n]) + 64.0 * n)
        li, lx, d, bad = _numeric(n, P.indptr, P.indices, P.data, parent, lp)
        if bad >= 0:
            raise SolverError(f"the LDL^T factorisation met a pivot that is not positive at "
                              f"row {int(order[bad])} (of {n}): the matrix is not positive "
                              "definite")
        self.order = order
        self.indptr, self.indices, self.data, self.diagonal = lp, li, lx, d
        self.shape = (n, n)
        self.nnz = int(lp[n]) + n

    @classmethod
    def within(cls, A, order: np.ndarray, max_fill: int) -> LDLFactor | None:
        """The factor, or None where ``L`` would hold more than ``max_fill``
        entries (the symbolic pass stops there, so a refusal costs at most
        that many steps)."""
        try:
            return cls(A, order, max_fill=max_fill)
        except SolverError as err:
            if "max_fill" in str(err):
                return None
            raise

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^{-1} rhs`` (a vector, or one right-hand side per column)."""
        rhs = np.asarray(rhs, dtype=np.float64)
        if rhs.ndim == 2:
            return np.column_stack([self.solve(rhs[:, j]) for j in range(rhs.shape[1])])
        b = np.ascontiguousarray(rhs[self.order])
        _solve(self.indptr, self.indices, self.data, self.diagonal, b)
        x = np.empty_like(b)
        x[self.order] = b
        return x
