"""The cell pairs of a grid: which two cells every edge along an axis joins.

Pair ``p`` along axis ``a`` joins cell ``i`` and cell ``i + e_a``; on a
periodic axis the last pair wraps to cell 0, so an axis of length ``n`` has
``n`` pairs there and ``n - 1`` otherwise.  Per-axis arrays over the pairs
(conductances, currents) have that axis shortened accordingly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_slice", "pair_indices", "pair_shapes", "pair_views"]


def axis_slice(ndim: int, axis: int, sl: slice) -> tuple:
    """The index ``(:, ..., sl, ..., :)`` that applies ``sl`` along ``axis`` only.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.arange(6).reshape(2, 3)
    >>> a[axis_slice(2, 1, slice(0, -1))].tolist()
    [[0, 1], [3, 4]]
    """
    out = [slice(None)] * ndim
    out[axis] = sl
    return tuple(out)


def pair_shapes(shape: tuple[int, ...], periodic) -> list[tuple[int, ...]]:
    """The shape of the per-axis pair arrays of a grid of ``shape``.

    Examples
    --------
    >>> pair_shapes((3, 4), (False, True))
    [(2, 4), (3, 4)]
    """
    return [tuple(shape[:a]) + (n if p else n - 1,) + tuple(shape[a + 1:])
            for a, (n, p) in enumerate(zip(shape, periodic))]


def pair_indices(
    shape: tuple[int, ...], axis: int, periodic: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the two cells of every pair along ``axis``.

    Returns arrays of the pair shape (axis length ``n - 1``, or ``n`` when
    periodic): ``lo[p]`` and ``hi[p]`` are the cells ``i`` and ``i + 1``
    (mod ``n``) of pair ``p``.

    Examples
    --------
    >>> lo, hi = pair_indices((3,), 0, True)
    >>> lo.tolist(), hi.tolist()
    ([0, 1, 2], [1, 2, 0])
    """
    idx = np.arange(int(np.prod(shape)), dtype=np.int64).reshape(shape)
    return pair_views(idx, axis, periodic)


def pair_views(arr: np.ndarray, axis: int, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """Views (or a roll) of ``arr`` at the low and high cell of every pair."""
    nd = arr.ndim
    if periodic:
        return arr, np.roll(arr, -1, axis=axis)
    return arr[axis_slice(nd, axis, slice(0, -1))], arr[axis_slice(nd, axis, slice(1, None))]
