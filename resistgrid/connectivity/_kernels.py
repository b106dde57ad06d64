"""Compiled connectivity and anchoring of a grid of at most three axes (numba).

The cells seen as a 3-D array ``(n0, n1, n2)`` (1-D and 2-D grids get
leading axes of length 1), with per-axis pair conductances ``g0, g1, g2``
(pair ``i <-> i+1``, wrapping where the axis is periodic).  One pass over the
pairs labels the conducting components of the cells that are not blocked
(union-find) and another sums each cell's conductance and injected current
to its fixed neighbours: what a network needs to find floating regions and
assemble the reduced system, without building a sparse graph.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["component_boxes", "component_extrema", "grid3", "grid_anchors", "grid_components"]

_opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")


def grid3(shape, periodic, g) -> tuple[tuple[int, int, int], tuple[bool, ...], tuple]:
    """The 3-D view of a grid of at most three axes: its shape, periodic flags
    (false on axes of length 1) and C-contiguous float64 pair conductances
    (an empty array along axes of length 1)."""
    nd = len(shape)
    shape3 = (1,) * (3 - nd) + tuple(int(n) for n in shape)
    per = (False,) * (3 - nd) + tuple(bool(p) for p in periodic)
    per = tuple(p and n > 1 for p, n in zip(per, shape3))
    gs = []
    for a3 in range(3):
        a = a3 - (3 - nd)
        if a < 0 or shape3[a3] == 1:
            ps = list(shape3)
            ps[a3] = 0
            gs.append(np.zeros(ps))
        else:
            ga = np.ascontiguousarray(g[a], dtype=np.float64)
            if not ga.flags.writeable:  # one compiled variant: writeable arrays
                ga = ga.copy()
            gs.append(ga.reshape(shape3[:a3] + (ga.shape[a],) + shape3[a3 + 1:]))
    return shape3, per, tuple(gs)


@njit(inline="always", **_opts)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(inline="always", **_opts)
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@njit(**_opts)
def grid_components(fixed, g0, g1, g2, p0, p1, p2):
    """Components of the non-fixed cells joined by conducting pairs.

    Returns ``(ncomp, comp)``: ``comp`` (flat, C order) numbers the
    components 0, 1, ... in the order of their first cell, and is -1 at
    every fixed cell.
    """
    n0, n1, n2 = fixed.shape
    n = n0 * n1 * n2
    parent = np.arange(n)
    for i in range(n0):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        for j in range(n1):
            jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
            for k in range(n2):
                if fixed[i, j, k]:
                    continue
                c = (i * n1 + j) * n2 + k
                kp = k + 1 if k + 1 < n2 else (0 if p2 else -1)
                if kp >= 0 and g2[i, j, k] > 0.0 and not fixed[i, j, kp]:
                    _union(parent, c, (i * n1 + j) * n2 + kp)
                if jp >= 0 and g1[i, j, k] > 0.0 and not fixed[i, jp, k]:
                    _union(parent, c, (i * n1 + jp) * n2 + k)
                if ip >= 0 and g0[i, j, k] > 0.0 and not fixed[ip, j, k]:
                    _union(parent, c, (ip * n1 + j) * n2 + k)
    comp = np.empty(n, dtype=np.int64)
    ncomp = 0
    c = 0
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                if fixed[i, j, k]:
                    comp[c] = -1
                else:
                    r = _find(parent, c)
                    if r == c:  # roots are the smallest cell of their component
                        comp[c] = ncomp
                        ncomp += 1
                    else:
                        comp[c] = comp[r]
                c += 1
    return ncomp, comp


@njit(inline="always", **_opts)
def _acc(g, fixed_nb, v, s, e, lo, hi):
    """Add a pair of conductance ``g`` to a neighbour (if fixed, at ``v``)."""
    if g > 0.0 and fixed_nb:
        return s + g, e + g * v, min(lo, v), max(hi, v)
    return s, e, lo, hi


@njit(**_opts)
def grid_anchors(fixed, vf, g0, g1, g2, p0, p1, p2, gsum, inj, vmin, vmax):
    """Per non-fixed cell (flat outputs, C order): the conductance to its fixed
    neighbours, the current they inject (sum of g v), and their lowest and
    highest voltage (``+inf`` / ``-inf`` where there are none).  Wall rails
    are added by the caller."""
    n0, n1, n2 = fixed.shape
    for i in range(n0):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        for j in range(n1):
            jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
            jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
            for k in range(n2):
                s, e, lo, hi = 0.0, 0.0, np.inf, -np.inf
                if not fixed[i, j, k]:
                    kp = k + 1 if k + 1 < n2 else (0 if p2 else -1)
                    km = k - 1 if k > 0 else (n2 - 1 if p2 else -1)
                    if kp >= 0:
                        s, e, lo, hi = _acc(g2[i, j, k], fixed[i, j, kp], vf[i, j, kp],
                                            s, e, lo, hi)
                    if km >= 0:
                        s, e, lo, hi = _acc(g2[i, j, km], fixed[i, j, km], vf[i, j, km],
                                            s, e, lo, hi)
                    if jp >= 0:
                        s, e, lo, hi = _acc(g1[i, j, k], fixed[i, jp, k], vf[i, jp, k],
                                            s, e, lo, hi)
                    if jm >= 0:
                        s, e, lo, hi = _acc(g1[i, jm, k], fixed[i, jm, k], vf[i, jm, k],
                                            s, e, lo, hi)
                    if ip >= 0:
                        s, e, lo, hi = _acc(g0[i, j, k], fixed[ip, j, k], vf[ip, j, k],
                                            s, e, lo, hi)
                    if im >= 0:
                        s, e, lo, hi = _acc(g0[im, j, k], fixed[im, j, k], vf[im, j, k],
                                            s, e, lo, hi)
                c = (i * n1 + j) * n2 + k
                gsum[c] = s
                inj[c] = e
                vmin[c] = lo
                vmax[c] = hi


@njit(**_opts)
def component_extrema(comp, mask, vmin, vmax, ncomp):
    """Per component of ``comp`` (over the cells where ``mask``): the smallest
    ``vmin``, the largest ``vmax`` and the number of cells."""
    cmin = np.full(ncomp, np.inf)
    cmax = np.full(ncomp, -np.inf)
    sizes = np.zeros(ncomp, dtype=np.int64)
    for i in range(comp.size):
        if not mask[i]:
            continue
        c = comp[i]
        sizes[c] += 1
        if vmin[i] < cmin[c]:
            cmin[c] = vmin[i]
        if vmax[i] > cmax[c]:
            cmax[c] = vmax[i]
    return cmin, cmax, sizes


@njit(**_opts)
def component_boxes(comp, shape, ncomp):
    """Per component of the flat C-order ``comp`` (-1: no component) of a
    grid of ``shape``: its cells, and the first and one-past-last index of
    its cells along every axis (its bounding box), in one pass."""
    nd = shape.shape[0]
    sizes = np.zeros(ncomp, dtype=np.int64)
    lo = np.empty((ncomp, nd), dtype=np.int64)
    hi = np.zeros((ncomp, nd), dtype=np.int64)
    for c in range(ncomp):
        for a in range(nd):
            lo[c, a] = shape[a]
    idx = np.zeros(nd, dtype=np.int64)
    for i in range(comp.size):
        c = comp[i]
        if c >= 0:
            sizes[c] += 1
            for a in range(nd):
                if idx[a] < lo[c, a]:
                    lo[c, a] = idx[a]
                if idx[a] + 1 > hi[c, a]:
                    hi[c, a] = idx[a] + 1
        a = nd - 1  # the next cell's index, C order
        idx[a] += 1
        while a > 0 and idx[a] == shape[a]:
            idx[a] = 0
            a -= 1
            idx[a] += 1
    return sizes, lo, hi
