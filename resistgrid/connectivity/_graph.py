"""Connectivity through a sparse graph and ``csgraph`` (any number of axes).

The reference for the compiled kernels of ``_kernels``, and the route
for grids of more than three axes and for graphs given by their edges.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .._validation import check_integer
from ..exceptions import ParameterError
from ._pairs import pair_indices

__all__ = ["edge_components", "graph_anchors", "graph_components", "masked_labels"]


def edge_components(n: int, i: np.ndarray, j: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of the graph of nodes ``0 .. n-1`` with edges ``(i[k], j[k])``.

    Returns ``(ncomp, labels)``, every node labelled (a node without edges
    is a component of its own).  ParameterError where an edge names a node
    outside ``0 .. n - 1`` or ``i`` and ``j`` differ in length.
    """
    n = check_integer("n", n, minimum=0)
    i = np.asarray(i, dtype=np.int64).ravel()
    j = np.asarray(j, dtype=np.int64).ravel()
    if i.size != j.size:
        raise ParameterError(f"i and j must hold one node each per edge; got {i.size} and {j.size}")
    for name, ends in (("i", i), ("j", j)):
        if ends.size and (ends.min() < 0 or ends.max() >= n):
            raise ParameterError(f"{name} must hold nodes 0 .. n - 1 = {n - 1}; got "
                                 f"{ends.min()} .. {ends.max()}")
    adj = sp.coo_matrix((np.ones(i.size, dtype=np.int8), (i, j)), shape=(n, n))
    ncomp, labels = connected_components(adj, directed=False)
    return int(ncomp), labels


def masked_labels(labels: np.ndarray, mask: np.ndarray) -> tuple[int, np.ndarray]:
    """``labels`` renumbered 0, 1, ... over the cells of ``mask`` in the order
    of their first cell, -1 elsewhere (flat arrays)."""
    inside = labels[mask]
    uniq, first, inv = np.unique(inside, return_index=True, return_inverse=True)
    rank = np.empty(uniq.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(uniq.size)
    out = np.full(labels.size, -1, dtype=np.int64)
    out[mask] = rank[inv.ravel()]
    return int(uniq.size), out


def graph_components(mask: np.ndarray, conductances, periodic) -> tuple[int, np.ndarray]:
    """Components of the cells of ``mask`` joined by pairs that conduct
    (``conductances[a] > 0``; every pair when ``conductances`` is None):
    ``(ncomp, comp)``, ``comp`` flat, -1 outside ``mask``."""
    shape = mask.shape
    ok = np.asarray(mask, dtype=bool).ravel()
    ii, jj = [], []
    for a in range(len(shape)):
        lo, hi = pair_indices(shape, a, periodic[a])
        lo, hi = lo.ravel(), hi.ravel()
        keep = ok[lo] & ok[hi] & (lo != hi)
        if conductances is not None:
            keep &= np.asarray(conductances[a]).ravel() > 0
        ii.append(lo[keep])
        jj.append(hi[keep])
    _, labels = edge_components(ok.size, np.concatenate(ii), np.concatenate(jj))
    return masked_labels(labels, ok)


def graph_anchors(fixed: np.ndarray, v_fixed: np.ndarray, conductances, periodic
                  ) -> tuple[np.ndarray, ...]:
    """Per cell (flat): the conductance of its conducting pairs into fixed
    cells, the current they inject (sum of g v), and their lowest and
    highest voltage (``+inf`` / ``-inf`` where there are none); zero and
    the infinities at the fixed cells themselves."""
    shape = fixed.shape
    n = fixed.size
    gsum = np.zeros(n)
    inj = np.zeros(n)
    vmin = np.full(n, np.inf)
    vmax = np.full(n, -np.inf)
    fx = np.asarray(fixed, dtype=bool).ravel()
    vf = np.asarray(v_fixed, dtype=np.float64).ravel()
    for a in range(len(shape)):
        lo, hi = pair_indices(shape, a, periodic[a])
        lo, hi, ga = lo.ravel(), hi.ravel(), np.asarray(conductances[a]).ravel()
        for me, other in ((lo, hi), (hi, lo)):
            m = (ga > 0) & ~fx[me] & fx[other]
            cells, g, v = me[m], ga[m], vf[other[m]]
            gsum[:] += np.bincount(cells, weights=g, minlength=n)
            inj[:] += np.bincount(cells, weights=g * v, minlength=n)
            np.minimum.at(vmin, cells, v)
            np.maximum.at(vmax, cells, v)
    return gsum, inj, vmin, vmax
