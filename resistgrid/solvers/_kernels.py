"""Compiled kernels of the matrix-free multigrid (numba).

Two kinds of level:

* the *grid level*, matrix-free on the cell array seen as 3-D ``(n0, n1, n2)``
  (1-D and 2-D grids get leading axes of length 1): per-axis pair
  conductances ``g0, g1, g2`` (pair ``i <-> i+1``, wrapping where the axis is
  periodic), the diagonal ``d`` and its inverse ``w`` (0 at cells that are
  not unknowns, so that they stay 0);
* *graph levels*, the aggregated coarse networks, in CSR form: the
  off-diagonal conductances (positive; the matrix entry is their negative),
  the diagonal and its inverse.

Every kernel is written for the operator ``(A x)_i = d_i x_i - sum_j g_ij x_j``.
The Gauss-Seidel sweeps are sequential in-place updates in a fixed order; a
backward sweep visits exactly the reverse order, so that a forward sweep,
the coarse correction and a backward sweep make a symmetric cycle, valid as
a conjugate-gradient preconditioner.

The grid sweep is red-black and *fused*: it updates the red cells of plane
(or row) ``s`` and then the black cells of plane ``s - 1``, so each array
streams through the cache once per sweep; the residual and its restriction
ride along two planes behind, and the prolongation two planes ahead of the
backward sweep.  The stencil is written out inside each loop (numba would
otherwise pay a call with reference counting per cell), the end cells of a
row included: one inlined helper for those made the 1024^2 solve about 10 %
slower.

The ``*_par`` kernels run the same updates on several threads (numba
``prange`` over chunks of slabs), for the grid levels large enough to pay for
starting them; see the comment above :func:`grid_sweep_restrict_par`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = [
    "aggregate_graph",
    "aggregate_sum",
    "block_aggregate",
    "block_sum",
    "coarsen_blocks",
    "csr_apply",
    "csr_prolong_sweep",
    "csr_sweep",
    "csr_sweep_restrict",
    "edges_to_csr",
    "grid_apply",
    "grid_apply_par",
    "grid_fixed_rhs",
    "grid_prolong_sweep",
    "grid_prolong_sweep_par",
    "grid_open_edges",
    "grid_setup",
    "grid_sweep_restrict",
    "grid_sweep_restrict_par",
    "update_p",
    "update_p_par",
    "update_xr",
    "update_xr_par",
]

_opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")


# -- the grid level -----------------------------------------------------------
@njit(**_opts)
def grid_setup(unknown, g0, g1, g2, p0, p1, p2, d, leak):
    """Diagonal ``d`` and leak (conductance to non-unknown cells) of every
    unknown, from the pair conductances (wall conductances are added by the
    caller); 0 at other cells.  Both are sums of positive terms."""
    n0, n1, n2 = unknown.shape
    for i in range(n0):
        has_ip = i + 1 < n0 or p0
        ip = i + 1 if i + 1 < n0 else 0
        has_im = i > 0 or p0
        im = i - 1 if i > 0 else n0 - 1
        for j in range(n1):
            has_jp = j + 1 < n1 or p1
            jp = j + 1 if j + 1 < n1 else 0
            has_jm = j > 0 or p1
            jm = j - 1 if j > 0 else n1 - 1
            for k in range(n2):
                if not unknown[i, j, k]:
                    d[i, j, k] = 0.0
                    leak[i, j, k] = 0.0
                    continue
                s = 0.0
                e = 0.0
                if k + 1 < n2 or p2:
                    kk = k + 1 if k + 1 < n2 else 0
                    g = g2[i, j, k]
                    s += g
                    if not unknown[i, j, kk]:
                        e += g
                if k > 0 or p2:
                    kk = k - 1 if k > 0 else n2 - 1
                    g = g2[i, j, kk]
                    s += g
                    if not unknown[i, j, kk]:
                        e += g
                if has_jp:
                    g = g1[i, j, k]
                    s += g
                    if not unknown[i, jp, k]:
                        e += g
                if has_jm:
                    g = g1[i, jm, k]
                    s += g
                    if not unknown[i, jm, k]:
                        e += g
                if has_ip:
                    g = g0[i, j, k]
                    s += g
                    if not unknown[ip, j, k]:
                        e += g
                if has_im:
                    g = g0[im, j, k]
                    s += g
                    if not unknown[im, j, k]:
                        e += g
                d[i, j, k] = s
                leak[i, j, k] = e


@njit(**_opts)
def grid_fixed_rhs(unknown, fixed, vf, shift, g0, g1, g2, p0, p1, p2, b):
    """``b_i = sum_j g_ij (v_j - shift)`` over the fixed neighbours ``j`` of
    every unknown ``i`` (0 elsewhere): the right-hand side of the unknowns
    ``phi - shift`` without the wall terms.  The terms are summed in the
    order of :func:`grid_apply`.  (The network's anchors hold ``sum g v``;
    subtracting ``shift`` times their conductance sum afterwards would leave
    rounding residue next to obstacles at the rail, where this gives 0.)"""
    n0, n1, n2 = unknown.shape
    for i in range(n0):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        for j in range(n1):
            jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
            jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
            for k in range(n2):
                if not unknown[i, j, k]:
                    b[i, j, k] = 0.0
                    continue
                kp = k + 1 if k + 1 < n2 else (0 if p2 else -1)
                km = k - 1 if k > 0 else (n2 - 1 if p2 else -1)
                s = 0.0
                if kp >= 0 and fixed[i, j, kp]:
                    s += g2[i, j, k] * (vf[i, j, kp] - shift)
                if km >= 0 and fixed[i, j, km]:
                    s += g2[i, j, km] * (vf[i, j, km] - shift)
                if jp >= 0 and fixed[i, jp, k]:
                    s += g1[i, j, k] * (vf[i, jp, k] - shift)
                if jm >= 0 and fixed[i, jm, k]:
                    s += g1[i, jm, k] * (vf[i, jm, k] - shift)
                if ip >= 0 and fixed[ip, j, k]:
                    s += g0[i, j, k] * (vf[ip, j, k] - shift)
                if im >= 0 and fixed[im, j, k]:
                    s += g0[im, j, k] * (vf[im, j, k] - shift)
                b[i, j, k] = s


@njit(**_opts)
def grid_open_edges(unknown, g0, g1, g2, p0, p1, p2):
    """Whether a pair with an unknown at one end or both has conductance <= 0."""
    n0, n1, n2 = unknown.shape
    for i in range(n0):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        for j in range(n1):
            jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
            for k in range(n2):
                kp = k + 1 if k + 1 < n2 else (0 if p2 else -1)
                u = unknown[i, j, k]
                if kp >= 0 and (u or unknown[i, j, kp]) and not g2[i, j, k] > 0:
                    return True
                if jp >= 0 and (u or unknown[i, jp, k]) and not g1[i, j, k] > 0:
                    return True
                if ip >= 0 and (u or unknown[ip, j, k]) and not g0[i, j, k] > 0:
                    return True
    return False


@njit(**_opts)
def _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, j_lo, j_hi, c, rev):
    """Gauss-Seidel update of the colour-``c`` cells ((i + j + k) % 2 == c) of
    rows ``j_lo .. j_hi - 1`` of plane ``i``, in order or in exact reverse order;
    returns the sum of ``b x`` over the updated cells.

    The two ends of a row take every boundary case (periodic wrap); the cells
    between them run a branch-free loop.  Those are two apart, so none reads
    another's update and their loop runs forward in both directions.
    """
    n0, n1, n2 = x.shape
    dot = 0.0
    for t in range(j_hi - j_lo):
        j = j_hi - 1 - t if rev else j_lo + t
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
        jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
        kind = 2
        if jp >= 0 and jm >= 0:
            kind = 0 if ip < 0 and im < 0 else (1 if ip >= 0 and im >= 0 else 2)
        k0 = (i + j + c) & 1
        klast = k0 + ((n2 - 1 - k0) // 2) * 2  # < k0: the row has no such cell
        first = k0 == 0
        last = klast == n2 - 1 and klast > 0
        k_first = k0 + 2 if first else k0
        k_end = klast - 2 if last else klast
        cnt = (k_end - k_first) // 2 + 1 if k_end >= k_first else 0
        pre = -1
        post = -1
        if rev:
            pre = klast if last else -1
            post = 0 if first else -1
        else:
            pre = 0 if first else -1
            post = klast if last else -1
        if pre >= 0:
            k = pre
            s = b[i, j, k]
            if k + 1 < n2:
                s += g2[i, j, k] * x[i, j, k + 1]
            elif p2:
                s += g2[i, j, k] * x[i, j, 0]
            if k > 0:
                s += g2[i, j, k - 1] * x[i, j, k - 1]
            elif p2:
                s += g2[i, j, n2 - 1] * x[i, j, n2 - 1]
            if jp >= 0:
                s += g1[i, j, k] * x[i, jp, k]
            if jm >= 0:
                s += g1[i, jm, k] * x[i, jm, k]
            if ip >= 0:
                s += g0[i, j, k] * x[ip, j, k]
            if im >= 0:
                s += g0[im, j, k] * x[im, j, k]
            v = w[i, j, k] * s
            x[i, j, k] = v
            dot += b[i, j, k] * v
        if kind == 0:
            for u in range(cnt):
                k = k_first + 2 * u
                v = w[i, j, k] * (
                    b[i, j, k] + g2[i, j, k] * x[i, j, k + 1] + g2[i, j, k - 1] * x[i, j, k - 1]
                    + g1[i, j, k] * x[i, jp, k] + g1[i, jm, k] * x[i, jm, k])
                x[i, j, k] = v
                dot += b[i, j, k] * v
        elif kind == 1:
            for u in range(cnt):
                k = k_first + 2 * u
                v = w[i, j, k] * (
                    b[i, j, k] + g2[i, j, k] * x[i, j, k + 1] + g2[i, j, k - 1] * x[i, j, k - 1]
                    + g1[i, j, k] * x[i, jp, k] + g1[i, jm, k] * x[i, jm, k]
                    + g0[i, j, k] * x[ip, j, k] + g0[im, j, k] * x[im, j, k])
                x[i, j, k] = v
                dot += b[i, j, k] * v
        else:
            for u in range(cnt):
                k = k_first + 2 * u
                s = b[i, j, k]
                s += g2[i, j, k] * x[i, j, k + 1]
                s += g2[i, j, k - 1] * x[i, j, k - 1]
                if jp >= 0:
                    s += g1[i, j, k] * x[i, jp, k]
                if jm >= 0:
                    s += g1[i, jm, k] * x[i, jm, k]
                if ip >= 0:
                    s += g0[i, j, k] * x[ip, j, k]
                if im >= 0:
                    s += g0[im, j, k] * x[im, j, k]
                v = w[i, j, k] * s
                x[i, j, k] = v
                dot += b[i, j, k] * v
        if post >= 0:
            k = post
            s = b[i, j, k]
            if k + 1 < n2:
                s += g2[i, j, k] * x[i, j, k + 1]
            elif p2:
                s += g2[i, j, k] * x[i, j, 0]
            if k > 0:
                s += g2[i, j, k - 1] * x[i, j, k - 1]
            elif p2:
                s += g2[i, j, n2 - 1] * x[i, j, n2 - 1]
            if jp >= 0:
                s += g1[i, j, k] * x[i, jp, k]
            if jm >= 0:
                s += g1[i, jm, k] * x[i, jm, k]
            if ip >= 0:
                s += g0[i, j, k] * x[ip, j, k]
            if im >= 0:
                s += g0[im, j, k] * x[im, j, k]
            v = w[i, j, k] * s
            x[i, j, k] = v
            dot += b[i, j, k] * v
    return dot


@njit(**_opts)
def _resid_rows(x, b, d, g0, g1, g2, p0, p1, p2, i, j_lo, j_hi, colour, agg, rc):
    """``rc[agg] += b - A x`` over the colour-``colour`` cells of rows
    ``j_lo .. j_hi - 1`` of plane ``i``."""
    n0, n1, n2 = x.shape
    for j in range(j_lo, j_hi):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
        jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
        kind = 2
        if jp >= 0 and jm >= 0:
            kind = 0 if ip < 0 and im < 0 else (1 if ip >= 0 and im >= 0 else 2)
        k0 = (i + j + colour) & 1
        klast = k0 + ((n2 - 1 - k0) // 2) * 2  # < k0: the row has no such cell
        first = k0 == 0
        last = klast == n2 - 1 and klast > 0
        k_first = k0 + 2 if first else k0
        k_end = klast - 2 if last else klast
        cnt = (k_end - k_first) // 2 + 1 if k_end >= k_first else 0
        pre = 0 if first else -1
        post = klast if last else -1
        if pre >= 0:
            k = pre
            s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
            if k + 1 < n2:
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
            elif p2:
                s += float(g2[i, j, k]) * float(x[i, j, 0])
            if k > 0:
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
            elif p2:
                s += float(g2[i, j, n2 - 1]) * float(x[i, j, n2 - 1])
            if jp >= 0:
                s += float(g1[i, j, k]) * float(x[i, jp, k])
            if jm >= 0:
                s += float(g1[i, jm, k]) * float(x[i, jm, k])
            if ip >= 0:
                s += float(g0[i, j, k]) * float(x[ip, j, k])
            if im >= 0:
                s += float(g0[im, j, k]) * float(x[im, j, k])
            a = agg[i, j, k]
            if a >= 0:
                rc[a] += s
        if kind == 0:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += (float(g2[i, j, k]) * float(x[i, j, k + 1])
                    + float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                    + float(g1[i, j, k]) * float(x[i, jp, k])
                    + float(g1[i, jm, k]) * float(x[i, jm, k]))
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        elif kind == 1:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += (float(g2[i, j, k]) * float(x[i, j, k + 1])
                    + float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                    + float(g1[i, j, k]) * float(x[i, jp, k])
                    + float(g1[i, jm, k]) * float(x[i, jm, k])
                    + float(g0[i, j, k]) * float(x[ip, j, k])
                    + float(g0[im, j, k]) * float(x[im, j, k]))
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        else:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                if jp >= 0:
                    s += float(g1[i, j, k]) * float(x[i, jp, k])
                if jm >= 0:
                    s += float(g1[i, jm, k]) * float(x[i, jm, k])
                if ip >= 0:
                    s += float(g0[i, j, k]) * float(x[ip, j, k])
                if im >= 0:
                    s += float(g0[im, j, k]) * float(x[im, j, k])
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        if post >= 0:
            k = post
            s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
            if k + 1 < n2:
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
            elif p2:
                s += float(g2[i, j, k]) * float(x[i, j, 0])
            if k > 0:
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
            elif p2:
                s += float(g2[i, j, n2 - 1]) * float(x[i, j, n2 - 1])
            if jp >= 0:
                s += float(g1[i, j, k]) * float(x[i, jp, k])
            if jm >= 0:
                s += float(g1[i, jm, k]) * float(x[i, jm, k])
            if ip >= 0:
                s += float(g0[i, j, k]) * float(x[ip, j, k])
            if im >= 0:
                s += float(g0[im, j, k]) * float(x[im, j, k])
            a = agg[i, j, k]
            if a >= 0:
                rc[a] += s


@njit(**_opts)
def _apply_rows(p, q, d, g0, g1, g2, p0, p1, p2, r_lo, r_hi):
    """``q = A p`` over rows ``r_lo .. r_hi - 1`` (row ``r`` is ``(r // n1, r % n1)``);
    returns ``p . q`` there."""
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
        k0 = 0
        klast = k0 + ((n2 - 1 - k0) // 1) * 1  # < k0: the row has no such cell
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


@njit(**_opts)
def grid_apply(p, q, d, g0, g1, g2, p0, p1, p2):
    """``q = A p`` at the unknowns (``d > 0``), 0 elsewhere; returns ``p . q``."""
    return _apply_rows(p, q, d, g0, g1, g2, p0, p1, p2, 0, p.shape[0] * p.shape[1])



@njit(**_opts)
def _prolong_rows(x, agg, ec, alpha, i, j_lo, j_hi, colour):
    """``x += alpha ec[agg]`` over the rows where ``agg >= 0`` (branch-free): every
    cell (``colour < 0``) or the cells of one colour."""
    n2 = x.shape[2]
    step = 1 if colour < 0 else 2
    for j in range(j_lo, j_hi):
        k0 = 0 if colour < 0 else (i + j + colour) & 1
        for u in range((n2 - k0 + step - 1) // step):
            k = k0 + step * u
            a = agg[i, j, k]
            x[i, j, k] += (alpha * (a >= 0)) * ec[max(a, 0)]


@njit(**_opts)
def _zero_rows(x, i, j_lo, j_hi):
    for j in range(j_lo, j_hi):
        for k in range(x.shape[2]):
            x[i, j, k] = 0.0


@njit(inline="always", **_opts)
def _slab(t, planes, n1):
    """Plane ``t`` (when lagging along axis 0) or row ``t`` of plane 0."""
    if planes:
        return t, 0, n1
    return 0, t, t + 1


@njit(**_opts)
def grid_sweep_restrict(x, b, w, d, g0, g1, g2, p0, p1, p2, agg, rc, colour, zero):
    """A forward sweep, then ``rc = P^T (b - A x)``, in one pass.

    The residual of plane (row) ``t`` is taken once planes ``t - 1 .. t + 1``
    are final: two steps behind the sweep, and at the end for plane 0 of a
    periodic axis (whose neighbour is the last plane).  With ``colour=0``
    only the red cells' residuals are summed: when red-black is a proper
    colouring the black cells, updated last from final red values, have
    none.  ``colour=-1`` sums every cell.  ``zero``: start from ``x = 0``,
    clearing each plane just before the sweep first reads it.

    With ``colour=0`` and a periodic slab axis the red cells of the last
    plane go first, so that the black cells of plane 0 read their new
    values: every red cell is updated before any black neighbour, as
    without the wrap (and as in :func:`grid_sweep_restrict_par`).
    """
    n0, n1 = x.shape[0], x.shape[1]
    planes = n0 > 1
    m = n0 if planes else n1
    wrap = p0 if planes else p1
    first = wrap and colour == 0  # the last plane's red cells first
    rc[:] = 0.0
    if zero:
        for t in (0, 1, m - 2, m - 1):
            if 0 <= t < m:
                i, jl, jh = _slab(t, planes, n1)
                _zero_rows(x, i, jl, jh)
    if first:
        i, jl, jh = _slab(m - 1, planes, n1)
        _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, False)
    for s in range(m + 3):
        if zero and 2 <= s + 1 < m - 2:
            i, jl, jh = _slab(s + 1, planes, n1)
            _zero_rows(x, i, jl, jh)
        for c in range(2):
            t = s - c
            if s <= m and 0 <= t < m and not (first and c == 0 and t == m - 1):
                i, jl, jh = _slab(t, planes, n1)
                _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, c, False)
        # which plane's residual is due now
        if s <= m:
            t = s - 2 if s >= 2 and not (wrap and s == 2) else -1
        elif s == m + 1:
            t = m - 1
        else:
            t = 0 if wrap and m > 1 else -1
        if t < 0:
            continue
        i, jl, jh = _slab(t, planes, n1)
        for col in range(2 if colour < 0 else 1):
            _resid_rows(x, b, d, g0, g1, g2, p0, p1, p2, i, jl, jh, col, agg, rc)


@njit(**_opts)
def grid_prolong_sweep(x, b, w, g0, g1, g2, p0, p1, p2, agg, ec, alpha, colour):
    """``x += alpha P ec``, then a backward sweep, in one pass; returns ``b . x``.

    The prolongation runs two planes ahead of the sweep (plane 0 of a
    periodic axis first).  With ``colour=0`` (red-black a proper colouring)
    only the red cells are corrected: the backward sweep overwrites every
    black cell before any red update reads it.  ``b . x`` is summed as each
    cell takes its final value.  The sweep is the exact reverse of
    :func:`grid_sweep_restrict`'s (the last plane's red cells last, on a
    periodic slab axis with ``colour=0``).
    """
    n0, n1 = x.shape[0], x.shape[1]
    planes = n0 > 1
    m = n0 if planes else n1
    wrap = p0 if planes else p1
    last = wrap and colour == 0
    for t in range(m - 1, max(m - 3, -1), -1):
        i, jl, jh = _slab(t, planes, n1)
        _prolong_rows(x, agg, ec, alpha, i, jl, jh, colour)
    if wrap and m > 2:
        i, jl, jh = _slab(0, planes, n1)
        _prolong_rows(x, agg, ec, alpha, i, jl, jh, colour)
    dot = 0.0
    for s in range(m, -1, -1):
        t = s - 2
        if 0 <= t < m - 2 and not (wrap and t == 0):
            i, jl, jh = _slab(t, planes, n1)
            _prolong_rows(x, agg, ec, alpha, i, jl, jh, colour)
        for c in range(1, -1, -1):
            t = s - c
            if 0 <= t < m and not (last and c == 0 and t == m - 1):
                i, jl, jh = _slab(t, planes, n1)
                dot += _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, c, True)
    if last:
        i, jl, jh = _slab(m - 1, planes, n1)
        dot += _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, True)
    return dot


@njit(**_opts)
def update_xr(x, r, p, q, a):
    """``x += a p``, ``r -= a q``; returns ``||r||^2`` (flat arrays)."""
    rr = 0.0
    for n in range(x.size):
        x[n] += a * p[n]
        v = r[n] - a * q[n]
        r[n] = v
        rr += v * v
    return rr


@njit(**_opts)
def update_p(p, z, beta):
    """``p = z + beta p`` (flat arrays)."""
    for n in range(p.size):
        p[n] = z[n] + beta * p[n]


@njit(**_opts)
def block_aggregate(unknown, g0, g1, g2, p0, p1, p2, agg, cap):
    """Aggregate the unknowns by 2 x 2 x 2 blocks *and connectivity*.

    Each aggregate is one connected component, through conducting pairs, of
    the unknowns inside one block, so cells on the two sides of a wall or of
    an open edge are never lumped together.  Aggregates are numbered block
    by block in C order.  Fills ``agg`` (-1 at non-unknowns) and returns the
    number of aggregates and the (flat) block of each; ``cap`` bounds their
    number (the count of unknowns will do).
    """
    n0, n1, n2 = unknown.shape
    m0, m1, m2 = (n0 + 1) // 2, (n1 + 1) // 2, (n2 + 1) // 2
    block_of = np.empty(max(cap, 1), dtype=np.int64)
    label = np.empty(8, dtype=np.int64)
    number = np.empty(8, dtype=np.int64)
    count = 0
    for bi in range(m0):
        for bj in range(m1):
            for bk in range(m2):
                # slot s = 4 di + 2 dj + dk; label = smallest slot reachable
                for s in range(8):
                    i, j, k = 2 * bi + (s >> 2), 2 * bj + ((s >> 1) & 1), 2 * bk + (s & 1)
                    inside = i < n0 and j < n1 and k < n2
                    label[s] = s if inside and unknown[i, j, k] else -1
                    if inside:
                        agg[i, j, k] = -1
                for _ in range(3):  # a 2 x 2 x 2 block has diameter 3
                    for s in range(8):
                        if label[s] < 0:
                            continue
                        i, j, k = 2 * bi + (s >> 2), 2 * bj + ((s >> 1) & 1), 2 * bk + (s & 1)
                        for ax in range(3):
                            bit = 4 >> ax
                            if s & bit or label[s + bit] < 0:
                                continue
                            # the pair to the next cell, plus the wrap pair on a 2-cell axis
                            if ax == 0:
                                g = g0[i, j, k] + (g0[1, j, k] if p0 and n0 == 2 else 0.0)
                            elif ax == 1:
                                g = g1[i, j, k] + (g1[i, 1, k] if p1 and n1 == 2 else 0.0)
                            else:
                                g = g2[i, j, k] + (g2[i, j, 1] if p2 and n2 == 2 else 0.0)
                            if g > 0.0:
                                low = min(label[s], label[s + bit])
                                label[s] = low
                                label[s + bit] = low
                for s in range(8):
                    number[s] = -1
                for s in range(8):
                    if label[s] < 0:
                        continue
                    root = label[s]
                    if number[root] < 0:
                        number[root] = count
                        block_of[count] = (bi * m1 + bj) * m2 + bk
                        count += 1
                    i, j, k = 2 * bi + (s >> 2), 2 * bj + ((s >> 1) & 1), 2 * bk + (s & 1)
                    agg[i, j, k] = number[root]
    return count, block_of[:count].copy()


@njit(**_opts)
def coarsen_blocks(unknown, g0, g1, g2, p0, p1, p2, leak, agg, c0, c1, c2, unknown_c, leak_c):
    """Aggregation by 2 x 2 x 2 blocks in one pass: ``agg`` (the block of every
    unknown, -1 elsewhere), the coarse pair conductances ``c0, c1, c2`` (sums
    of the conductances between unknowns that cross a block face; the coarse
    arrays come zeroed), which blocks hold an unknown, and the block sums
    of the leaks."""
    n0, n1, n2 = unknown.shape
    m0, m1, m2 = unknown_c.shape
    w0 = p0 and m0 > 1
    w1 = p1 and m1 > 1
    w2 = p2 and m2 > 1
    for i in range(n0):
        bi = i // 2
        # the pair (i, i + 1) crosses a block face at odd i, and the wrap pair
        x0 = (i % 2 == 1 and i + 1 < n0) or (w0 and i == n0 - 1)
        ip = i + 1 if i + 1 < n0 else 0
        for j in range(n1):
            bj = j // 2
            x1 = (j % 2 == 1 and j + 1 < n1) or (w1 and j == n1 - 1)
            jp = j + 1 if j + 1 < n1 else 0
            for k in range(n2):
                if not unknown[i, j, k]:
                    agg[i, j, k] = -1
                    continue
                bk = k // 2
                agg[i, j, k] = (bi * m1 + bj) * m2 + bk
                unknown_c[bi, bj, bk] = True
                leak_c[bi, bj, bk] += leak[i, j, k]
                if x0 and unknown[ip, j, k]:
                    c0[bi, bj, bk] += g0[i, j, k]
                if x1 and unknown[i, jp, k]:
                    c1[bi, bj, bk] += g1[i, j, k]
                if (k % 2 == 1 and k + 1 < n2) or (w2 and k == n2 - 1):
                    kp = k + 1 if k + 1 < n2 else 0
                    if unknown[i, j, kp]:
                        c2[bi, bj, bk] += g2[i, j, k]


@njit(**_opts)
def block_sum(arr, s0, s1, s2):
    """Sums of ``arr`` (3-D) over blocks of up to 2 cells along each axis where
    ``s_a`` is true (1 cell where false): the shape halves (rounding up) there."""
    n0, n1, n2 = arr.shape
    m0 = (n0 + 1) // 2 if s0 else n0
    m1 = (n1 + 1) // 2 if s1 else n1
    m2 = (n2 + 1) // 2 if s2 else n2
    out = np.zeros((m0, m1, m2), dtype=arr.dtype)
    for i in range(n0):
        bi = i // 2 if s0 else i
        for j in range(n1):
            bj = j // 2 if s1 else j
            for k in range(n2):
                out[bi, bj, k // 2 if s2 else k] += arr[i, j, k]
    return out


@njit(**_opts)
def edges_to_csr(ea, eb, eg, n):
    """Symmetric CSR (off-diagonal conductances) of ``n`` nodes from an edge
    list ``(ea[e], eb[e], eg[e])``, ``ea != eb``; duplicate pairs are summed."""
    ne = ea.size
    start = np.zeros(n + 1, dtype=np.int64)
    for e in range(ne):
        start[ea[e] + 1] += 1
        start[eb[e] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    cols = np.empty(2 * ne, dtype=np.int32)
    vals = np.empty(2 * ne, dtype=np.float64)
    for e in range(ne):
        u, v, g = ea[e], eb[e], eg[e]
        cols[fill[u]] = v
        vals[fill[u]] = g
        fill[u] += 1
        cols[fill[v]] = u
        vals[fill[v]] = g
        fill[v] += 1
    # merge duplicates row by row, compacting in place
    indptr = np.zeros(n + 1, dtype=np.int32)
    marker = np.full(n, -1, dtype=np.int64)
    pos = np.zeros(n, dtype=np.int64)
    nnz = 0
    for i in range(n):
        for q in range(start[i], start[i + 1]):
            j = cols[q]
            if marker[j] == i:
                vals[pos[j]] += vals[q]
            else:
                marker[j] = i
                pos[j] = nnz
                cols[nnz] = j
                vals[nnz] = vals[q]
                nnz += 1
        indptr[i + 1] = nnz
    return indptr, cols[:nnz].copy(), vals[:nnz].copy()


@njit(**_opts)
def aggregate_sum(agg, values, n):
    """``out[agg[c]] += values[c]`` over cells with ``agg >= 0`` (flat arrays)."""
    out = np.zeros(n)
    for c in range(agg.size):
        a = agg[c]
        if a >= 0:
            out[a] += values[c]
    return out


@njit(**_opts)
def aggregate_graph(indptr, indices, key):
    """Aggregate graph nodes by block (nodes of equal ``key``) and connectivity.

    Each aggregate is a connected component of the nodes of one block
    through the graph's edges.  Aggregates are numbered in key order, then
    node order.  Returns ``(agg, rep)``: the aggregate of every node and one
    node of each aggregate.
    """
    n = key.size
    nkey = key.max() + 1 if n else 1
    start = np.zeros(nkey + 1, dtype=np.int64)
    for i in range(n):
        start[key[i] + 1] += 1
    for q in range(nkey):
        start[q + 1] += start[q]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[start[key[i]]] = i
        start[key[i]] += 1
    parent = np.arange(n)
    for i in range(n):
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            if j > i and key[j] == key[i]:
                ra = i
                while parent[ra] != ra:
                    parent[ra] = parent[parent[ra]]
                    ra = parent[ra]
                rb = j
                while parent[rb] != rb:
                    parent[rb] = parent[parent[rb]]
                    rb = parent[rb]
                if ra < rb:
                    parent[rb] = ra
                elif rb < ra:
                    parent[ra] = rb
    label = np.full(n, -1, dtype=np.int64)
    agg = np.empty(n, dtype=np.int32)
    rep = np.empty(n, dtype=np.int64)
    nc = 0
    for q in range(n):
        i = order[q]
        r = i
        while parent[r] != r:
            r = parent[r]
        if label[r] < 0:
            label[r] = nc
            rep[nc] = i
            nc += 1
        agg[i] = label[r]
    return agg, rep[:nc].copy()


# -- graph levels ---------------------------------------------------------------
@njit(**_opts)
def csr_sweep(indptr, indices, data, w, x, b, forward):
    """One Gauss-Seidel sweep in node order (``forward``) or its reverse."""
    n = x.size
    for t in range(n):
        i = t if forward else n - 1 - t
        s = b[i]
        for e in range(indptr[i], indptr[i + 1]):
            s += data[e] * x[indices[e]]
        x[i] = w[i] * s


@njit(**_opts)
def csr_sweep_restrict(indptr, indices, data, w, d, x, b, agg, rc):
    """A forward sweep, then ``rc = P^T (b - A x)``."""
    csr_sweep(indptr, indices, data, w, x, b, True)
    rc[:] = 0.0
    for i in range(x.size):
        s = b[i] - d[i] * x[i]
        for e in range(indptr[i], indptr[i + 1]):
            s += data[e] * x[indices[e]]
        rc[agg[i]] += s


@njit(**_opts)
def csr_prolong_sweep(indptr, indices, data, w, x, b, agg, ec, alpha):
    """``x += alpha P ec``, then a backward sweep."""
    for i in range(x.size):
        x[i] += alpha * ec[agg[i]]
    csr_sweep(indptr, indices, data, w, x, b, False)


@njit(**_opts)
def csr_apply(indptr, indices, data, d, p, q):
    """``q = A p``; returns ``p . q``."""
    dot = 0.0
    for i in range(p.size):
        s = d[i] * p[i]
        for e in range(indptr[i], indptr[i + 1]):
            s -= data[e] * p[indices[e]]
        q[i] = s
        dot += s * p[i]
    return dot


# -- two or more threads on the grid level -------------------------------------
# The slabs (planes, or rows of a 2-D grid) are cut into chunks at even
# indices, so that no 2 x 2 x 2 aggregate straddles two chunks.  Red-black is a
# proper colouring here (the callers check), so a forward sweep is "every red
# cell from the old black values, then every black cell from the new red
# ones" whatever the order inside a colour: the threaded sweeps give the same
# iterate as the single-threaded ones.  The cells next to a cut are done
# before the chunks start (the red cells of the two slabs beside it, for the
# forward sweep; the black ones for the backward sweep) and their residuals
# after the chunks end, so no chunk reads a value that another is writing.
# A periodic slab axis (``wrap``) has one more cut, between the last slab and
# the first.
_popts = dict(_opts, parallel=True)


@njit(**_opts)
def _fwd_chunk(x, b, w, d, g0, g1, g2, p0, p1, p2, agg, rc, zero, planes, lo, hi, m, wrap):
    """The forward sweep and red residuals of slabs ``lo .. hi - 1``, less
    what :func:`grid_sweep_restrict_par` does at the cuts."""
    n1 = x.shape[1]
    cut_lo = lo > 0 or wrap
    cut_hi = hi < m or wrap
    if zero and not cut_lo:
        i, jl, jh = _slab(lo, planes, n1)
        _zero_rows(x, i, jl, jh)
    for s in range(lo, hi + 2):
        t = s + 1
        if zero and t < hi and not (cut_lo and t < lo + 2) and not (cut_hi and t >= hi - 2):
            i, jl, jh = _slab(t, planes, n1)
            _zero_rows(x, i, jl, jh)
        if s < hi and not (cut_lo and s == lo) and not (cut_hi and s == hi - 1):
            i, jl, jh = _slab(s, planes, n1)
            _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, False)
        t = s - 1
        if lo <= t < hi:
            i, jl, jh = _slab(t, planes, n1)
            _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 1, False)
        t = s - 2
        if lo <= t < hi and not (cut_lo and t == lo) and not (cut_hi and t == hi - 1):
            i, jl, jh = _slab(t, planes, n1)
            _resid_rows(x, b, d, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, agg, rc)


@njit(**_popts)
def grid_sweep_restrict_par(x, b, w, d, g0, g1, g2, p0, p1, p2, agg, rc, zero, cuts):
    """:func:`grid_sweep_restrict` (``colour=0``) on ``cuts.size - 1``
    threads; ``cuts`` are the chunk bounds (even,
    ``0 = cuts[0] < ... < cuts[-1] = m``, at least 4 slabs apart)."""
    n1 = x.shape[1]
    planes = x.shape[0] > 1
    m = x.shape[0] if planes else n1
    wrap = p0 if planes else p1
    nt = cuts.size - 1
    for n in range(rc.size):
        rc[n] = 0.0
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        if zero:
            for t in range(cut - 2, cut + 2):
                i, jl, jh = _slab(t % m, planes, n1)
                _zero_rows(x, i, jl, jh)
        for t in range(cut - 1, cut + 1):
            i, jl, jh = _slab(t % m, planes, n1)
            _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, False)
    for c in prange(nt):
        _fwd_chunk(x, b, w, d, g0, g1, g2, p0, p1, p2, agg, rc, zero, planes,
                   cuts[c], cuts[c + 1], m, wrap)
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        for t in range(cut - 1, cut + 1):
            i, jl, jh = _slab(t % m, planes, n1)
            _resid_rows(x, b, d, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, agg, rc)


@njit(**_opts)
def _bwd_chunk(x, b, w, g0, g1, g2, p0, p1, p2, agg, ec, alpha, planes, lo, hi, m, wrap):
    """The prolongation and backward sweep of slabs ``lo .. hi - 1``, less
    what :func:`grid_prolong_sweep_par` does at the cuts; returns ``b . x``
    over the cells it updates."""
    n1 = x.shape[1]
    cut_lo = lo > 0 or wrap
    cut_hi = hi < m or wrap
    if not cut_hi:
        for t in range(hi - 1, hi - 3, -1):
            i, jl, jh = _slab(t, planes, n1)
            _prolong_rows(x, agg, ec, alpha, i, jl, jh, 0)
    dot = 0.0
    for s in range(hi, lo - 1, -1):
        t = s - 2
        if lo <= t < hi - 2 and not (cut_lo and t < lo + 2):
            i, jl, jh = _slab(t, planes, n1)
            _prolong_rows(x, agg, ec, alpha, i, jl, jh, 0)
        t = s - 1
        if lo <= t < hi and not (cut_lo and t == lo) and not (cut_hi and t == hi - 1):
            i, jl, jh = _slab(t, planes, n1)
            dot += _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 1, True)
        if s < hi:
            i, jl, jh = _slab(s, planes, n1)
            dot += _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 0, True)
    return dot


@njit(**_popts)
def grid_prolong_sweep_par(x, b, w, g0, g1, g2, p0, p1, p2, agg, ec, alpha, cuts):
    """:func:`grid_prolong_sweep` (``colour=0``) on ``cuts.size - 1`` threads
    (``cuts`` as for :func:`grid_sweep_restrict_par`); returns ``b . x``."""
    n1 = x.shape[1]
    planes = x.shape[0] > 1
    m = x.shape[0] if planes else n1
    wrap = p0 if planes else p1
    nt = cuts.size - 1
    dot = 0.0
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        for t in range(cut - 2, cut + 2):
            i, jl, jh = _slab(t % m, planes, n1)
            _prolong_rows(x, agg, ec, alpha, i, jl, jh, 0)
        for t in range(cut, cut - 2, -1):
            i, jl, jh = _slab(t % m, planes, n1)
            dot += _rows(x, b, w, g0, g1, g2, p0, p1, p2, i, jl, jh, 1, True)
    part = np.zeros(nt)
    for c in prange(nt):
        part[c] = _bwd_chunk(x, b, w, g0, g1, g2, p0, p1, p2, agg, ec, alpha, planes,
                             cuts[c], cuts[c + 1], m, wrap)
    return dot + part.sum()


@njit(**_popts)
def grid_apply_par(p, q, d, g0, g1, g2, p0, p1, p2, nt):
    """:func:`grid_apply` on ``nt`` threads (chunks of rows); returns ``p . q``."""
    rows = p.shape[0] * p.shape[1]
    part = np.zeros(nt)
    for c in prange(nt):
        part[c] = _apply_rows(p, q, d, g0, g1, g2, p0, p1, p2,
                              (rows * c) // nt, (rows * (c + 1)) // nt)
    return part.sum()


@njit(**_popts)
def update_xr_par(x, r, p, q, a, nt):
    """:func:`update_xr` on ``nt`` threads."""
    size = x.size
    part = np.zeros(nt)
    for c in prange(nt):
        rr = 0.0
        for n in range((size * c) // nt, (size * (c + 1)) // nt):
            x[n] += a * p[n]
            v = r[n] - a * q[n]
            r[n] = v
            rr += v * v
        part[c] = rr
    return part.sum()


@njit(**_popts)
def update_p_par(p, z, beta, nt):
    """:func:`update_p` on ``nt`` threads."""
    size = p.size
    for c in prange(nt):
        for n in range((size * c) // nt, (size * (c + 1)) // nt):
            p[n] = z[n] + beta * p[n]
