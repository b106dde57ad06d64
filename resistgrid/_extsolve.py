"""Triangular solves in an extended exponent range (numba).

Each value is carried as ``a * 2**f`` with a double ``a`` and an int64
exponent ``f``, so nothing underflows however small it gets.  Used on the LU
factors of an M-matrix with a non-negative right-hand side, where every term
of both substitutions is non-negative: no cancellation, so each entry keeps a
small *relative* error at any depth (see :func:`resistgrid.solve_robust`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["extended_lu_solve"]

_opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")


@njit(inline="always", **_opts)
def _add(a, f, i, t, te):
    """``(a[i], f[i]) += t * 2**te`` for ``t >= 0``."""
    if t == 0.0:
        return
    ai = a[i]
    if ai == 0.0:
        a[i] = t
        f[i] = te
    elif te > f[i]:
        a[i] = math.ldexp(ai, f[i] - te) + t
        f[i] = te
    else:
        a[i] = ai + math.ldexp(t, te - f[i])


@njit(**_opts)
def _lower(indptr, indices, data, a, f):
    """Forward substitution with a unit lower factor in CSC, in place."""
    n = a.size
    for j in range(n):
        m, ex = math.frexp(a[j])
        a[j] = m
        f[j] += ex
        if m == 0.0:
            continue
        for p in range(indptr[j], indptr[j + 1]):
            i = indices[p]
            if i > j:
                _add(a, f, i, -data[p] * m, f[j])


@njit(**_opts)
def _upper(indptr, indices, data, a, f):
    """Back substitution with an upper factor (diagonal included) in CSC."""
    n = a.size
    for j in range(n - 1, -1, -1):
        diag = 0.0
        for p in range(indptr[j], indptr[j + 1]):
            if indices[p] == j:
                diag = data[p]
        m, ex = math.frexp(a[j] / diag)
        a[j] = m
        f[j] += ex
        if m == 0.0:
            continue
        for p in range(indptr[j], indptr[j + 1]):
            i = indices[p]
            if i < j:
                _add(a, f, i, -data[p] * m, f[j])


def extended_lu_solve(lu, b: np.ndarray) -> np.ndarray:
    """``ln x`` for ``A x = b`` from SuperLU factors of an M-matrix ``A``, ``b >= 0``.

    Parameters
    ----------
    lu : scipy.sparse.linalg.SuperLU
        Factors ``Pr A Pc = L U`` of a matrix whose factors have non-positive
        off-diagonal entries (an M-matrix factored without pivoting).
    b : ndarray
        Non-negative right-hand side.

    Returns
    -------
    ndarray
        ``ln x`` (``-inf`` where ``x = 0``), with no underflow: values far
        below 1e-308 come out finite.

    Notes
    -----
    With :math:`c = P_r b`, :math:`y = U^{-1} L^{-1} c` and
    :math:`x = P_c y`.  Column-oriented substitutions scatter
    :math:`-L_{ij} z_j \\ge 0` and :math:`-U_{ij} y_j \\ge 0` into
    accumulators ``a * 2**f`` whose exponent follows the largest term, so a
    term smaller than :math:`2^{-1074}` of the running sum is the only thing
    ever dropped.
    """
    b = np.asarray(b, dtype=np.float64)
    n = b.size
    L = lu.L.tocsc()
    U = lu.U.tocsc()
    a = np.empty(n)
    a[lu.perm_r] = b
    f = np.zeros(n, dtype=np.int64)
    _lower(L.indptr.astype(np.int64), L.indices.astype(np.int64), L.data, a, f)
    del L
    _upper(U.indptr.astype(np.int64), U.indices.astype(np.int64), U.data, a, f)
    out = np.full(n, -np.inf)
    pos = a > 0
    out[pos] = np.log(a[pos]) + f[pos] * math.log(2.0)
    return out[lu.perm_c]
