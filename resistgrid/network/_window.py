"""The circuit of a box of cells, its surroundings held at a potential."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ._network import Network

__all__ = ["window_network"]


def window_network(net: Network, phi: np.ndarray, lo, hi) -> tuple[Network, tuple]:
    """The circuit of the cells in the box ``[lo, hi)``, its surroundings held
    at ``phi``.

    Parameters
    ----------
    net : Network
    phi : ndarray of the network's shape
        The potential that the layer of cells around the box is held at.
    lo, hi : sequences of int
        The box ``[lo, hi)``, per axis, with ``0 <= lo < hi <= n``; a
        periodic axis must be covered whole.

    Returns
    -------
    window : Network
        The box and the layer of cells around it (where the grid has one),
        that layer fixed at ``phi``; the grid's own fixed nodes keep their
        voltages, and the wall stays where the box meets it.
    where : tuple of slices
        Where the window's cells sit in the network's cells.

    Raises
    ------
    ParameterError
        If the box is not one integer pair per axis inside the grid (or
        does not cover a periodic axis whole), or ``phi`` has another shape.

    Notes
    -----
    At the box's unknowns the window's Kirchhoff equations are the
    network's, with the neighbours outside the box known: solving it
    corrects ``phi`` inside the box, the rest of the grid held still.
    """
    nd = net.ndim
    lo, hi = _bounds("lo", lo, nd), _bounds("hi", hi, nd)
    for a, (a0, a1, n) in enumerate(zip(lo, hi, net.shape)):
        if not 0 <= a0 < a1 <= n:
            raise ParameterError(f"the window must satisfy 0 <= lo < hi <= {n} along axis {a}; "
                                 f"got lo={a0}, hi={a1}")
    phi = np.asarray(phi, dtype=np.float64)
    if phi.shape != net.shape:
        raise ParameterError(f"phi must have the network's shape {net.shape}; got {phi.shape}")
    where, inner = [], []
    for a in range(nd):
        n = net.shape[a]
        if net.periodic[a] and (lo[a] > 0 or hi[a] < n):
            raise ParameterError(f"the window must cover periodic axis {a} whole; got "
                            f"[{lo[a]}, {hi[a]}) of {n}")
        start, stop = max(int(lo[a]) - 1, 0), min(int(hi[a]) + 1, n)
        where.append(slice(start, stop))
        inner.append(slice(int(lo[a]) - start, int(hi[a]) - start))
    where, inner = tuple(where), tuple(inner)
    shape = tuple(s.stop - s.start for s in where)
    frame = np.ones(shape, dtype=bool)
    frame[inner] = False
    own = net.fixed[where]
    fixed = own | frame
    v_fixed = np.where(own, net.v_fixed[where], np.where(frame, phi[where], 0.0))
    g, g_wall = [], []
    for a in range(nd):
        cut = list(where)
        if not net.periodic[a]:
            cut[a] = slice(where[a].start, where[a].stop - 1)
        g.append(np.ascontiguousarray(net.g[a][tuple(cut)]))
        pair = net.g_wall[a]
        if pair is None:
            g_wall.append(None)
            continue
        face = list(where)
        face[a] = slice(0, 1)
        none = np.zeros(shape[:a] + (1,) + shape[a + 1:])
        g_wall.append((pair[0][tuple(face)] if where[a].start == 0 else none,
                       pair[1][tuple(face)] if where[a].stop == net.shape[a] else none))
    window = Network(shape=shape, periodic=net.periodic, g=tuple(g), g_wall=tuple(g_wall),
                     fixed=fixed, v_fixed=v_fixed, v_wall=net.v_wall, labels=net.labels[where],
                     bc=net.bc, wall=net.wall, high=net.high, low=net.low, nominal=False)
    return window, where


def _bounds(name: str, value, nd: int) -> tuple[int, ...]:
    """``value`` as ``nd`` integers, or ParameterError."""
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.size != nd or not np.isfinite(arr).all() or (arr != np.round(arr)).any():
        raise ParameterError(f"{name} must be {nd} integers, one per axis; got {value!r}")
    return tuple(int(v) for v in arr)
