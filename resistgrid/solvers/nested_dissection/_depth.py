"""How far the unknowns reach from the goal (numba breadth-first search)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ...exceptions import ParameterError
from .._jit import JIT

__all__ = ["goal_depth", "goal_depth_nd", "goal_order", "search_depth"]


def goal_depth(unk: np.ndarray, seeds: np.ndarray) -> int:
    """Largest number of steps from a ``seeds`` cell to an unknown reached
    from it through unknowns of a 2-D grid (4-neighbour breadth-first
    search); -1 if no seed is an unknown.

    Examples
    --------
    >>> import numpy as np
    >>> goal_depth(np.ones((2, 3), bool), np.array([[True, False, False], [False] * 3]))
    3
    """
    unk = np.ascontiguousarray(unk, dtype=bool)
    seeds = np.ascontiguousarray(seeds, dtype=bool)
    if unk.ndim != 2 or seeds.shape != unk.shape:
        raise ParameterError(f"unk and seeds must be masks of one 2-D shape; got {unk.shape} "
                             f"and {seeds.shape}")
    return int(_goal_depth(unk, seeds))


@njit(**JIT)
def _goal_depth(unk, seeds):
    """:func:`goal_depth`'s search."""
    h, w = unk.shape
    dist = np.full(h * w, -1, np.int64)
    queue = np.empty(h * w, np.int64)
    flat_seeds = seeds.ravel()
    flat_unk = unk.ravel()
    n = 0
    for c in range(h * w):
        if flat_seeds[c] and flat_unk[c]:
            dist[c] = 0
            queue[n] = c
            n += 1
    head = 0
    far = -1 if n == 0 else 0
    while head < n:
        c = queue[head]
        head += 1
        i, j = c // w, c % w
        for d in range(4):
            if d == 0:
                ii, jj = i + 1, j
            elif d == 1:
                ii, jj = i - 1, j
            elif d == 2:
                ii, jj = i, j + 1
            else:
                ii, jj = i, j - 1
            if ii < 0 or ii >= h or jj < 0 or jj >= w or not unk[ii, jj]:
                continue
            e = ii * w + jj
            if dist[e] < 0:
                dist[e] = dist[c] + 1
                far = max(far, dist[e])
                queue[n] = e
                n += 1
    return far



def goal_depth_nd(unk: np.ndarray, seeds: np.ndarray, periodic=None) -> int:
    """:func:`goal_depth` on a grid of any dimension, periodic axes wrapping
    (2n-neighbour breadth-first search through the unknowns)."""
    queue, hops = goal_order(unk, seeds, periodic)
    return int(hops[queue[-1]]) if queue.size else -1


def search_depth(unk, seeds, shape, periodic, rate, deep, enough, too_many, given,
                 queue, hops):
    """The breadth-first search from ``seeds`` through the unknowns ``unk``
    (flat, C order; periodic axes wrap), with an estimate accumulated along
    its layers: a cell's value is the cheapest over its neighbours one step
    nearer the seeds of theirs plus ``rate`` at both cells (``rate`` at a
    seed), taken as it leaves the queue (the layer before it is final by
    then).  With ``given``, ``queue`` and ``hops`` are that search, made
    before; otherwise it is made as it goes (:func:`goal_order`'s order).

    Returns as soon as ``enough`` cells are estimated at most ``deep``, and
    stops estimating (the search goes on) once ``too_many`` lie beyond it;
    ``too_many=0``: the search alone (``rate`` is not read).  Returns the
    queue, the steps (-1 where not reached), the estimates (inf where none),
    the cells within and beyond ``deep``, and whether the queue was run to
    its end.  The estimate is written out here rather than in a helper: a
    compiled call per cell would pay numba's reference counting of its
    array arguments (three times the search's time).

    The cell-sized arrays are numpy's (which asks the kernel for huge pages
    for them; a compiled allocation faults page by page, about three times
    as long here); the search itself is compiled.
    """
    size = unk.size
    if not given:
        queue = np.empty(size, np.int64)
        hops = np.full(size, -1, np.int64)
    depth = np.full(size if too_many > 0 else 0, np.inf)
    return _search_depth(unk, seeds, shape, periodic, rate, deep, enough, too_many, given,
                         queue, hops, depth)


@njit(**JIT)
def _search_depth(unk, seeds, shape, periodic, rate, deep, enough, too_many, given,
                  queue, hops, depth):  # pragma: no cover - compiled
    nd = shape.size
    strides = np.ones(nd, np.int64)
    for a in range(nd - 2, -1, -1):
        strides[a] = strides[a + 1] * shape[a + 1]
    if given:
        n = queue.size
    else:
        first = np.flatnonzero(unk & seeds)
        n = first.size
        queue[:n] = first
        hops[first] = 0
    coord = np.empty(nd, np.int64)
    head = 0
    shallow = 0
    over = 0
    while head < n:
        c = queue[head]
        head += 1
        h = hops[c]
        r = c  # the coordinates by nd - 1 divisions (a division costs tens of cycles)
        for a in range(nd - 1):
            coord[a] = r // strides[a]
            r -= coord[a] * strides[a]
        coord[nd - 1] = r
        est = over < too_many
        d = rate[c] if est and h == 0 else np.inf
        for a in range(nd):
            i = coord[a]
            for s in (-1, 1):
                j = i + s
                if j < 0 or j >= shape[a]:
                    if not periodic[a]:
                        continue
                    j = j % shape[a]
                e = c + (j - i) * strides[a]
                if est and h > 0 and hops[e] == h - 1:
                    d = min(d, depth[e] + rate[e] + rate[c])
                if not given and unk[e] and hops[e] < 0:
                    hops[e] = h + 1
                    queue[n] = e
                    n += 1
        if est:
            depth[c] = d
            if d > deep:
                over += 1
            else:
                shallow += 1
                if shallow >= enough:
                    return queue[:n], hops, depth, shallow, over, False
    return queue[:n], hops, depth, shallow, over, True


def goal_order(unk: np.ndarray, seeds: np.ndarray, periodic=None) -> tuple[np.ndarray, np.ndarray]:
    """The unknowns reached from ``seeds`` in breadth-first order (flat cell
    indices, C order), and every cell's number of steps from a seed (-1 where
    none is reached): the search of :func:`goal_depth_nd`, kept.

    Examples
    --------
    >>> import numpy as np
    >>> order, hops = goal_order(np.ones((1, 4), bool), np.array([[False, True, False, False]]))
    >>> order.tolist(), hops.tolist()
    ([1, 0, 2, 3], [1, 0, 1, 2])
    """
    unk = np.ascontiguousarray(unk, dtype=bool)
    seeds = np.asarray(seeds)
    if seeds.shape != unk.shape:
        raise ParameterError(f"seeds must have the shape of unk, {unk.shape}; got {seeds.shape}")
    per = np.zeros(unk.ndim, bool) if periodic is None else np.asarray(periodic, bool)
    if per.shape != (unk.ndim,):
        raise ParameterError(f"periodic must give one flag per axis of unk ({unk.ndim}); "
                             f"got {periodic!r}")
    none = np.zeros(0, np.int64)
    queue, hops, *_ = search_depth(unk.ravel(), np.ascontiguousarray(seeds, dtype=bool).ravel(),
                                   np.asarray(unk.shape, np.int64), per, np.zeros(0), 0.0, 1, 0,
                                   False, none, none)
    return queue, hops
