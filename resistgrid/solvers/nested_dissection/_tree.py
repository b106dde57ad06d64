"""The dissection tree (numba): a box of cells cut in half, recursively,
along its longer side by the one-cell line that holds the fewest unknowns."""

from __future__ import annotations

import numpy as np
from numba import njit

from .._jit import JIT

__all__ = ["column_counts", "dissection_tree"]


@njit(inline="always", **JIT)
def _fewest(csum, a, b, p, q):
    """The offset ``m`` of the column ``b + m`` of the box (rows ``a`` to
    ``a + p``, ``q`` columns) with the fewest unknowns, within an eighth of
    ``q`` from the middle (nearest the middle on ties); ``csum[i, j]``
    counts the unknowns of column ``j`` in rows ``< i``."""
    r = q // 8
    mid = (q - 1) // 2
    best, best_n = mid, csum[a + p, b + mid] - csum[a, b + mid]
    for m in range(max(1, mid - r), min(q - 2, mid + r) + 1):
        c = csum[a + p, b + m] - csum[a, b + m]
        if c < best_n or (c == best_n and abs(m - mid) < abs(best - mid)):
            best, best_n = m, c
    return best


@njit(**JIT)
def column_counts(unk):
    """``colsum[i, j]``: the unknowns of column ``j`` in rows ``< i``, and
    ``rowsum_t[j, i]``: those of row ``i`` in columns ``< j`` (the counts
    :func:`dissection_tree` reads), in one pass."""
    h, w = unk.shape
    colsum = np.zeros((h + 1, w), np.int64)
    rowsum_t = np.zeros((w + 1, h), np.int64)
    for i in range(h):
        run = 0
        for j in range(w):
            u = 1 if unk[i, j] else 0
            colsum[i + 1, j] = colsum[i, j] + u
            run += u
            rowsum_t[j + 1, i] = run
    return colsum, rowsum_t


@njit(**JIT)
def dissection_tree(h, w, leaf, colsum, rowsum_t):
    """Recursive bisection of an ``h`` x ``w`` box; returns node arrays in
    pre-order (a parent before its children).

    A box is cut across its longer side by the line, within an eighth of
    the side from the middle, that holds the fewest unknowns, so walls
    become separators (``colsum``: the column counts of :func:`_fewest`;
    ``rowsum_t``: the same for the transposed mask)."""
    cap = h * w + 1  # every node owns at least one cell
    y0 = np.empty(cap, np.int64)
    x0 = np.empty(cap, np.int64)
    hy = np.empty(cap, np.int64)
    hx = np.empty(cap, np.int64)
    axis = np.empty(cap, np.int64)   # -1 leaf, 0 a row separator, 1 a column separator
    cut = np.empty(cap, np.int64)    # separator offset inside the box
    kids = np.full((cap, 2), -1, np.int64)
    depth = np.empty(cap, np.int64)
    y0[0], x0[0], hy[0], hx[0], depth[0] = 0, 0, h, w, 0
    n = 1
    stack = np.empty(cap, np.int64)
    stack[0] = 0
    top = 1
    while top:
        top -= 1
        k = stack[top]
        a, b, p, q = y0[k], x0[k], hy[k], hx[k]
        if p * q <= leaf or (p < 3 and q < 3):
            axis[k] = -1
            cut[k] = -1
            continue
        if q >= p:
            m = _fewest(colsum, a, b, p, q)
            axis[k], cut[k] = 1, m
            boxes = ((a, b, p, m), (a, b + m + 1, p, q - m - 1))
        else:
            m = _fewest(rowsum_t, b, a, q, p)
            axis[k], cut[k] = 0, m
            boxes = ((a, b, m, q), (a + m + 1, b, p - m - 1, q))
        for s in range(2):
            by, bx, bh, bw = boxes[s]
            if bh <= 0 or bw <= 0:
                continue
            y0[n], x0[n], hy[n], hx[n], depth[n] = by, bx, bh, bw, depth[k] + 1
            kids[k, s] = n
            stack[top] = n
            top += 1
            n += 1
    return y0[:n], x0[:n], hy[:n], hx[:n], axis[:n], cut[:n], kids[:n], depth[:n]

