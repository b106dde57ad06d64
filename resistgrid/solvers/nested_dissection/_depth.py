"""How far the unknowns reach from the goal (numba breadth-first search)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ...exceptions import ParameterError
from .._jit import JIT

__all__ = ["goal_depth", "goal_depth_nd", "goal_order"]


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


@njit(**JIT)
def _order_nd(unk, seeds, shape, periodic):  # pragma: no cover - compiled
    size = unk.size
    nd = shape.size
    strides = np.ones(nd, np.int64)
    for a in range(nd - 2, -1, -1):
        strides[a] = strides[a + 1] * shape[a + 1]
    hops = np.full(size, -1, np.int64)
    queue = np.empty(size, np.int64)
    first = np.flatnonzero(unk & seeds)
    n = first.size
    queue[:n] = first
    hops[first] = 0
    head = 0
    while head < n:
        c = queue[head]
        head += 1
        r = c  # the coordinates by nd - 1 divisions (a division costs tens of cycles)
        for a in range(nd):
            if a + 1 < nd:
                i = r // strides[a]
                r -= i * strides[a]
            else:
                i = r
            for s in (-1, 1):
                j = i + s
                if j < 0 or j >= shape[a]:
                    if not periodic[a]:
                        continue
                    j = j % shape[a]
                e = c + (j - i) * strides[a]
                if unk[e] and hops[e] < 0:
                    hops[e] = hops[c] + 1
                    queue[n] = e
                    n += 1
    return queue[:n], hops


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
    return _order_nd(unk.ravel(), np.ascontiguousarray(seeds, dtype=bool).ravel(),
                     np.asarray(unk.shape, np.int64), per)
