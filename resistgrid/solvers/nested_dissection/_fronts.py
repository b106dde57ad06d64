"""The fronts of the dissection tree (numba): each node's cells (interior
first, then its boundary), its Kirchhoff entries and where its children's
boundaries sit in it."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .._jit import JIT, PARALLEL
from ._substitute import balanced_chunks

__all__ = ["front_cells", "front_links"]

@njit(**JIT)
def _front_of(unk, a, b, p, q, axis, cut, out, start, write):
    """Count (and with ``write`` store at ``out[start:]``) a node's front
    cells: its interior, then the unknowns on the row above, the row below,
    the column to the left and the column to the right of its box."""
    h, w = unk.shape
    # the interior: the whole box of a leaf, the separator's column or row
    ia, ja, ip, iq = a, b, p, q
    if axis == 1:
        ja, iq = b + cut, 1
    elif axis == 0:
        ia, ip = a + cut, 1
    c = 0
    for i in range(ia, ia + ip):
        for j in range(ja, ja + iq):
            if unk[i, j]:
                if write:
                    out[start + c] = i * w + j
                c += 1
    ni = c
    for side in range(4):
        if side == 0:
            ok, fix, lo, hi, col = a > 0, a - 1, b, b + q, False
        elif side == 1:
            ok, fix, lo, hi, col = a + p < h, a + p, b, b + q, False
        elif side == 2:
            ok, fix, lo, hi, col = b > 0, b - 1, a, a + p, True
        else:
            ok, fix, lo, hi, col = b + q < w, b + q, a, a + p, True
        if not ok:
            continue
        for t in range(lo, hi):
            yy = t if col else fix
            xx = fix if col else t
            if unk[yy, xx]:
                if write:
                    out[start + c] = yy * w + xx
                c += 1
    return ni, c


def front_cells(unk, y0, x0, hy, hx, axis, cut, workers=1):
    """Front cells of every node (flat cell indices, interior first) and the
    interior sizes (on ``workers`` threads, the same result)."""
    n = y0.size
    count = np.empty(n, np.int64)
    nint = np.empty(n, np.int64)
    dummy = np.empty(0, np.int64)
    ptr = np.zeros(n + 1, np.int64)
    kern = _fronts_par if workers > 1 else _fronts_serial
    kern(unk, y0, x0, hy, hx, axis, cut, dummy, ptr, count, nint, False)
    np.cumsum(count, out=ptr[1:])
    cells = np.empty(ptr[n], np.int64)
    kern(unk, y0, x0, hy, hx, axis, cut, cells, ptr, count, nint, True)
    return ptr, cells, nint


@njit(**JIT)
def _fronts_serial(unk, y0, x0, hy, hx, axis, cut, out, ptr, count, nint, write):
    for k in range(y0.size):
        nint[k], count[k] = _front_of(unk, y0[k], x0[k], hy[k], hx[k], axis[k], cut[k], out,
                                      ptr[k], write)


@njit(**PARALLEL)
def _fronts_par(unk, y0, x0, hy, hx, axis, cut, out, ptr, count, nint, write):
    for k in prange(y0.size):
        nint[k], count[k] = _front_of(unk, y0[k], x0[k], hy[k], hx[k], axis[k], cut[k], out,
                                      ptr[k], write)


def front_links(unk, diag, gx, gy, ptr, cells, nint, kids, workers=1):
    """Per node: its Kirchhoff entries (front positions and values) and the
    positions of each child's boundary cells in its front, on ``workers``
    threads (each with a map of cells to front positions of its own; the
    result does not depend on their number)."""
    eptr, mptr = _link_offsets(ptr, nint, kids)
    n = nint.size
    er = np.empty(eptr[n], np.int64)
    ec = np.empty(eptr[n], np.int64)
    ev = np.empty(eptr[n])
    ecount = np.zeros(n, np.int64)
    maps = np.empty(mptr[n], np.int64)
    args = (unk, diag, gx, gy, ptr, cells, nint, kids, eptr, er, ec, ev, ecount, mptr, maps)
    chunks = balanced_chunks(np.diff(ptr), int(workers))   # about equal front cells
    if chunks.size == 2:
        _links_chunk(0, n, np.full(unk.size, -1, np.int64), *args)
    else:
        _links_par(chunks, np.full((chunks.size - 1, unk.size), -1, np.int64), *args)
    return eptr, ecount, er, ec, ev, mptr, maps


@njit(**JIT)
def _link_offsets(ptr, nint, kids):
    """Offsets of each node's entries (a diagonal and up to four neighbours
    per interior cell) and of its children's boundary positions."""
    n = nint.size
    eptr = np.zeros(n + 1, np.int64)
    mptr = np.zeros(n + 1, np.int64)
    for k in range(n):
        eptr[k + 1] = eptr[k] + 5 * nint[k]
        m = 0
        for s in range(2):
            c = kids[k, s]
            if c >= 0:
                m += ptr[c + 1] - ptr[c] - nint[c]
        mptr[k + 1] = mptr[k] + m
    return eptr, mptr


@njit(**PARALLEL)
def _links_par(chunks, pos, unk, diag, gx, gy, ptr, cells, nint, kids, eptr, er, ec, ev,
               ecount, mptr, maps):
    for t in prange(chunks.size - 1):
        _links_chunk(chunks[t], chunks[t + 1], pos[t], unk, diag, gx, gy, ptr, cells, nint,
                     kids, eptr, er, ec, ev, ecount, mptr, maps)


@njit(**JIT)
def _links_chunk(lo, hi, pos, unk, diag, gx, gy, ptr, cells, nint, kids, eptr, er, ec, ev,
                 ecount, mptr, maps):
    """:func:`front_links` for nodes ``lo`` to ``hi``; ``pos``: -1 over the
    cells, and so again on return."""
    h, w = unk.shape
    for k in range(lo, hi):
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        for t in range(f):
            pos[cells[f0 + t]] = t
        e = eptr[k]
        for t in range(nint[k]):
            cell = cells[f0 + t]
            i = cell // w
            j = cell - i * w
            er[e], ec[e], ev[e] = t, t, diag[i, j]
            e += 1
            for d in range(4):
                if d == 0 and i + 1 < h:
                    ii, jj, g = i + 1, j, gy[i, j]
                elif d == 1 and i > 0:
                    ii, jj, g = i - 1, j, gy[i - 1, j]
                elif d == 2 and j + 1 < w:
                    ii, jj, g = i, j + 1, gx[i, j]
                elif d == 3 and j > 0:
                    ii, jj, g = i, j - 1, gx[i, j - 1]
                else:
                    continue
                if g <= 0 or not unk[ii, jj]:
                    continue
                p = pos[ii * w + jj]
                if p < 0 or (p < nint[k] and p < t):
                    continue  # eliminated below, or an interior pair already taken
                er[e], ec[e], ev[e] = t, p, -g
                e += 1
        ecount[k] = e - eptr[k]
        m = mptr[k]
        for s in range(2):
            c = kids[k, s]
            if c < 0:
                continue
            for t in range(ptr[c] + nint[c], ptr[c + 1]):
                maps[m] = pos[cells[t]]
                m += 1
        for t in range(f):
            pos[cells[f0 + t]] = -1
