"""The grid level's operator (numba): ``q = A p`` and ``p . q``, on one thread
and on several (chunks of rows)."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..._jit import JIT, PARALLEL

__all__ = ["apply_rows", "grid_apply", "grid_apply_par"]


@njit(**JIT)
def apply_rows(p, q, d, g0, g1, g2, p0, p1, p2, span, r_lo, r_hi):
    """``q = A p`` over rows ``r_lo .. r_hi - 1`` (row ``r`` is ``(r // n1, r % n1)``);
    returns ``p . q`` there.  Outside a row's span of unknowns (``span[i, j]``,
    see :func:`~resistgrid.solvers.multigrid._kernels.relax_rows`) ``q`` is
    set to 0 without reading the stencil."""
    n0, n1, n2 = p.shape
    dot = 0.0
    for r in range(r_lo, r_hi):
        i = r // n1
        j = r - i * n1
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
        jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
        kind = 2
        if jp >= 0 and jm >= 0:
            kind = 0 if ip < 0 and im < 0 else (1 if ip >= 0 and im >= 0 else 2)
        # clamped: indices the compiler knows are >= 0 need no wrap-around
        # check, and the loops below vectorise as with constant bounds
        k0 = max(span[i, j, 0], 0)
        klast = min(span[i, j, 1], n2) - 1
        for k in range(k0):
            q[i, j, k] = 0.0
        for k in range(max(klast + 1, k0), n2):
            q[i, j, k] = 0.0
        if klast < k0:
            continue
        first = k0 == 0
        last = klast == n2 - 1 and klast > 0
        k_first = k0 + 1 if first else k0
        k_end = klast - 1 if last else klast
        cnt = (k_end - k_first) // 1 + 1 if k_end >= k_first else 0
        pre = 0 if first else -1
        post = klast if last else -1
        if pre >= 0:
            k = pre
            s = d[i, j, k] * p[i, j, k]
            if k + 1 < n2:
                s -= g2[i, j, k] * p[i, j, k + 1]
            elif p2:
                s -= g2[i, j, k] * p[i, j, 0]
            if k > 0:
                s -= g2[i, j, k - 1] * p[i, j, k - 1]
            elif p2:
                s -= g2[i, j, n2 - 1] * p[i, j, n2 - 1]
            if jp >= 0:
                s -= g1[i, j, k] * p[i, jp, k]
            if jm >= 0:
                s -= g1[i, jm, k] * p[i, jm, k]
            if ip >= 0:
                s -= g0[i, j, k] * p[ip, j, k]
            if im >= 0:
                s -= g0[im, j, k] * p[im, j, k]
            if d[i, j, k] == 0.0:
                s = 0.0
            q[i, j, k] = s
            dot += s * p[i, j, k]
        if kind == 0:
            for u in range(cnt):
                k = k_first + u
                s = d[i, j, k] * p[i, j, k] - (
                    g2[i, j, k] * p[i, j, k + 1] + g2[i, j, k - 1] * p[i, j, k - 1]
                    + g1[i, j, k] * p[i, jp, k] + g1[i, jm, k] * p[i, jm, k])
                if d[i, j, k] == 0.0:
                    s = 0.0
                q[i, j, k] = s
                dot += s * p[i, j, k]
        elif kind == 1:
            for u in range(cnt):
                k = k_first + u
                s = d[i, j, k] * p[i, j, k] - (
                    g2[i, j, k] * p[i, j, k + 1] + g2[i, j, k - 1] * p[i, j, k - 1]
                    + g1[i, j, k] * p[i, jp, k] + g1[i, jm, k] * p[i, jm, k]
                    + g0[i, j, k] * p[ip, j, k] + g0[im, j, k] * p[im, j, k])
                if d[i, j, k] == 0.0:
                    s = 0.0
                q[i, j, k] = s
                dot += s * p[i, j, k]
        else:
            for u in range(cnt):
                k = k_first + u
                s = d[i, j, k] * p[i, j, k]
                s -= g2[i, j, k] * p[i, j, k + 1]
                s -= g2[i, j, k - 1] * p[i, j, k - 1]
                if jp >= 0:
                    s -= g1[i, j, k] * p[i, jp, k]
                if jm >= 0:
                    s -= g1[i, jm, k] * p[i, jm, k]
                if ip >= 0:
                    s -= g0[i, j, k] * p[ip, j, k]
                if im >= 0:
                    s -= g0[im, j, k] * p[im, j, k]
                if d[i, j, k] == 0.0:
                    s = 0.0
                q[i, j, k] = s
                dot += s * p[i, j, k]
        if post >= 0:
            k = post
            s = d[i, j, k] * p[i, j, k]
            if k + 1 < n2:
                s -= g2[i, j, k] * p[i, j, k + 1]
            elif p2:
                s -= g2[i, j, k] * p[i, j, 0]
            if k > 0:
                s -= g2[i, j, k - 1] * p[i, j, k - 1]
            elif p2:
                s -= g2[i, j, n2 - 1] * p[i, j, n2 - 1]
            if jp >= 0:
                s -= g1[i, j, k] * p[i, jp, k]
            if jm >= 0:
                s -= g1[i, jm, k] * p[i, jm, k]
            if ip >= 0:
                s -= g0[i, j, k] * p[ip, j, k]
            if im >= 0:
                s -= g0[im, j, k] * p[im, j, k]
            if d[i, j, k] == 0.0:
                s = 0.0
            q[i, j, k] = s
            dot += s * p[i, j, k]
    return dot


@njit(**JIT)
def grid_apply(p, q, d, g0, g1, g2, p0, p1, p2, span):
    """``q = A p`` at the unknowns (``d > 0``), 0 elsewhere; returns ``p . q``."""
    return apply_rows(p, q, d, g0, g1, g2, p0, p1, p2, span, 0, p.shape[0] * p.shape[1])


@njit(**PARALLEL)
def grid_apply_par(p, q, d, g0, g1, g2, p0, p1, p2, span, nt):
    """:func:`grid_apply` on ``nt`` threads (chunks of rows); returns ``p . q``."""
    rows = p.shape[0] * p.shape[1]
    part = np.zeros(nt)
    for c in prange(nt):
        part[c] = apply_rows(p, q, d, g0, g1, g2, p0, p1, p2, span,
                             (rows * c) // nt, (rows * (c + 1)) // nt)
    return part.sum()
