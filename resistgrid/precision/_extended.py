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

from .._validation import check_memory
from ..solvers._ldl import LDLFactor

__all__ = ["COEFF_RANGE", "coefficients_in_range", "extended_lu_solve"]

_opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")


#: Exponents are kept in steps of ``_STEP`` bits: a double holds any value of
#: its block (``a`` in ``[0.5, 2**_STEP)`` after normalising), so adding terms
#: of one block is a plain addition and a neighbouring block one product.
_STEP = 512
_DOWN = 2.0 ** -_STEP


@njit(inline="always", **_opts)
def _add(a, f, i, t, te):
    """``(a[i], f[i]) += t * 2**te`` for ``t >= 0`` (exponents multiples of _STEP)."""
    if t == 0.0:
        return
    fi = f[i]
    if te == fi:
        a[i] += t
    elif a[i] == 0.0:
        a[i] = t
        f[i] = te
    elif te > fi:  # the sum moves up a block; two or more blocks down is below rounding
        a[i] = (a[i] * _DOWN if te - fi == _STEP else 0.0) + t
        f[i] = te
    elif fi - te == _STEP:
        a[i] += t * _DOWN


@njit(inline="always", **_opts)
def _normalise(a, f, j, v):
    """Store ``v * 2**f[j]`` as ``a[j] * 2**f[j]``, ``a[j]`` in ``[0.5, 2**_STEP)``."""
    if v == 0.0:
        a[j] = 0.0
        return 0.0
    m, ex = math.frexp(v)
    blk = (ex // _STEP) * _STEP
    m = math.ldexp(m, ex - blk)
    a[j] = m
    f[j] += blk
    return m


@njit(**_opts)
def _lower(indptr, indices, data, a, f):
    """Forward substitution with a unit lower factor in CSC, in place."""
    n = a.size
    for j in range(n):
        m = _normalise(a, f, j, a[j])
        if m == 0.0:
            continue
        fj = f[j]
        for p in range(indptr[j], indptr[j + 1]):
            i = indices[p]
            if i > j:
                _add(a, f, i, -data[p] * m, fj)


@njit(**_opts)
def _upper(indptr, indices, data, a, f):
    """Back substitution with an upper factor (diagonal included) in CSC."""
    n = a.size
    for j in range(n - 1, -1, -1):
        diag = 0.0
        for p in range(indptr[j], indptr[j + 1]):
            if indices[p] == j:
                diag = data[p]
        m = _normalise(a, f, j, a[j] / diag)
        if m == 0.0:
            continue
        fj = f[j]
        for p in range(indptr[j], indptr[j + 1]):
            i = indices[p]
            if i < j:
                _add(a, f, i, -data[p] * m, fj)


@njit(**_opts)
def _upper_rows(indptr, indices, data, diag, a, f):
    """Back substitution with ``U = diag(u) L^T`` (the factor of a symmetric
    matrix factored symmetrically), row by row from the columns of ``L``:
    :math:`x_i = z_i / u_i - \\sum_{j > i} L_{ji} x_j`, gathering the
    terms in a local accumulator."""
    n = a.size
    for i in range(n - 1, -1, -1):
        s = a[i] / diag[i]
        fs = f[i]
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j <= i:
                continue
            t = -data[p] * a[j]
            if t == 0.0:
                continue
            te = f[j]
            if te == fs:
                s += t
            elif s == 0.0:
                s = t
                fs = te
            elif te > fs:
                s = (s * _DOWN if te - fs == _STEP else 0.0) + t
                fs = te
            elif fs - te == _STEP:
                s += t * _DOWN
        f[i] = fs
        _normalise(a, f, i, s)


#: The block arithmetic is exact to rounding while every coefficient and
#: right-hand side entry lies in this range (a term then sits within about 400
#: bits of the top of its block); outside it :func:`extended_lu_solve` declines.
COEFF_RANGE = (2.0 ** -400, 2.0 ** 100)


@njit(**_opts)
def _abs_range(values):
    """Smallest and largest non-zero ``|v|`` (``inf, 0`` if there is none; NaN
    gives ``nan`` as the largest)."""
    lo = np.inf
    hi = 0.0
    for v in values:
        a = abs(v)
        if a != a:
            return lo, np.nan
        if a == 0.0:
            continue
        if a < lo:
            lo = a
        if a > hi:
            hi = a
    return lo, hi


def _in_range(values: np.ndarray) -> bool:
    lo, hi = _abs_range(np.ascontiguousarray(values, dtype=np.float64))
    return lo == np.inf or (lo >= COEFF_RANGE[0] and hi <= COEFF_RANGE[1])


def coefficients_in_range(*arrays: np.ndarray) -> bool:
    """Whether every non-zero entry of ``arrays`` lies in :data:`COEFF_RANGE`
    (in magnitude), where the extended substitutions are exact to rounding."""
    return all(_in_range(a) for a in arrays)


def _extended_ldl_solve(f, b: np.ndarray) -> np.ndarray | None:
    """:func:`extended_lu_solve` for an :class:`LDLFactor`: ``L z = P b``,
    then ``x = L^{-T} D^{-1} z``, both in the extended range."""
    if not coefficients_in_range(b, f.data, f.diagonal):
        return None
    a = np.ascontiguousarray(b[f.order])
    ex = np.zeros(a.size, dtype=np.int64)
    _lower(f.indptr, f.indices, f.data, a, ex)
    _upper_rows(f.indptr, f.indices, f.data, f.diagonal, a, ex)
    out = np.full(a.size, -np.inf)
    pos = a > 0
    m, e2 = np.frexp(a[pos])
    out[pos] = np.log(m) + (ex[pos] + e2) * math.log(2.0)
    res = np.empty_like(out)
    res[f.order] = out
    return res


def extended_lu_solve(lu, b: np.ndarray, *, symmetric: bool = True) -> np.ndarray | None:
    """``ln x`` for ``A x = b`` from SuperLU factors of an M-matrix ``A``, ``b >= 0``.

    Parameters
    ----------
    lu : scipy.sparse.linalg.SuperLU or LDLFactor
        Factors ``Pr A Pc = L U`` of a matrix whose factors have non-positive
        off-diagonal entries (an M-matrix factored without pivoting), or
        :class:`~resistgrid.solvers._ldl.LDLFactor`'s ``P A P^T = L D L^T``.
    b : ndarray
        Non-negative right-hand side.
    symmetric : bool, keyword-only
        Whether ``A`` is symmetric (then, with equal row and column
        permutations, the back substitution reads ``L`` only).

    Returns
    -------
    ndarray or None
        ``ln x`` (``-inf`` where ``x = 0``), with no underflow: values far
        below 1e-308 come out finite.  None where an entry of ``b`` or of the
        factors lies outside ``COEFF_RANGE`` (about 1e-120 to 1e30), where the
        block arithmetic could drop a term that matters; use the float64
        level scheme there.

    Notes
    -----
    With :math:`c = P_r b`, :math:`y = U^{-1} L^{-1} c` and
    :math:`x = P_c y`.  Column-oriented substitutions scatter
    :math:`-L_{ij} z_j \\ge 0` and :math:`-U_{ij} y_j \\ge 0` into
    accumulators ``a * 2**f`` whose exponent ``f`` moves in blocks of 512
    bits and follows the largest term; only a term below :math:`2^{-512}`
    of the running sum (far under its rounding) is ever dropped.
    """
    b = np.asarray(b, dtype=np.float64)
    if isinstance(lu, LDLFactor):
        return _extended_ldl_solve(lu, b)
    n = b.size
    # scipy hands the factors out as copies (values and row indices, L and U)
    check_memory("the extended-range substitutions (a copy of the LU factors)",
                 12.0 * float(lu.nnz))
    L = lu.L.tocsc()
    U = lu.U.tocsc()
    if not (_in_range(b) and _in_range(L.data) and _in_range(U.data)):
        return None
    a = np.empty(n)
    a[lu.perm_r] = b
    f = np.zeros(n, dtype=np.int64)
    _lower(L.indptr, L.indices, L.data, a, f)
    if symmetric and np.array_equal(lu.perm_r, lu.perm_c):
        # a symmetric matrix factored symmetrically: U = diag(U) L^T, and the
        # rows of U are the columns of L (gathers instead of scatters)
        _upper_rows(L.indptr, L.indices, L.data, U.diagonal(), a, f)
    else:
        _upper(U.indptr, U.indices, U.data, a, f)
    out = np.full(n, -np.inf)
    pos = a > 0
    m, ex = np.frexp(a[pos])  # ln of a mantissa in [0.5, 1): no cancellation against f
    out[pos] = np.log(m) + (f[pos] + ex) * math.log(2.0)
    return out[lu.perm_c]
