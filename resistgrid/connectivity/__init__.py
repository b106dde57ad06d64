"""Graph connectivity of grids: which cells are joined to what.

A grid's cells are joined along every axis by its cell pairs (cell ``i``
and ``i + e_a``, wrapping on periodic axes); a pair *conducts* where its
conductance is positive.  Everything here works on
masks of cells and per-axis pair conductances, any number of axes: grids of
up to three axes go through compiled union-find and anchor kernels (one
pass each over the pairs), more axes through a sparse graph and
``scipy.sparse.csgraph``.

* :func:`components` -- the conducting components of the cells of a mask;
* :func:`anchors` -- what every cell is joined to among fixed cells (their
  conductance, injected current and voltage range);
* :func:`goal_connected` -- the free cells of a network that a chain of
  conducting free edges joins to a goal (the graph side of the no-path
  decision);
* :func:`edge_components` -- components of a graph given by its edges (a
  netlist's nodes);
* :func:`component_boxes` -- every component's size and bounding box.

Components are numbered 0, 1, ... in the order of their first cell (C
order), and cells outside the mask are labelled -1.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .._validation import check_integer, check_per_axis
from ..exceptions import ParameterError
from ..grid import FREE, GOAL
from ._graph import edge_components, graph_anchors, graph_components
from ._kernels import component_boxes as _component_boxes
from ._kernels import grid3, grid_anchors, grid_components
from ._pairs import pair_shapes

__all__ = ["anchors", "component_boxes", "components", "edge_components", "goal_connected"]


def _check_pairs(conductances, shape: tuple[int, ...], periodic: tuple[bool, ...]) -> tuple:
    """``conductances`` as one float array per axis of the pair layout of a
    grid of ``shape`` (``n - 1`` pairs along a bounded axis, ``n`` along a
    periodic one), or ParameterError."""
    want = pair_shapes(shape, periodic)
    try:
        gs = tuple(np.asarray(g, dtype=np.float64) for g in conductances)
    except (TypeError, ValueError):
        gs = None
    if gs is None or len(gs) != len(shape) or any(g.shape != w for g, w in zip(gs, want)):
        got = "" if gs is None else f"; got shapes {[g.shape for g in gs]}"
        raise ParameterError(f"conductances must be {len(shape)} arrays of the pair shapes "
                             f"{want} for a grid of shape {shape} with periodic={periodic}{got}")
    return gs


def _view(shape: tuple[int, ...], periodic: tuple[bool, ...], conductances):
    """``_kernels.grid3`` of the pairs, every pair conducting where
    ``conductances`` is None."""
    if conductances is None:
        conductances = tuple(np.ones(s) for s in pair_shapes(shape, periodic))
    return grid3(shape, periodic, conductances)


def components(
    mask: npt.ArrayLike,
    conductances: tuple[np.ndarray, ...] | None = None,
    *,
    periodic: bool | tuple[bool, ...] = False,
) -> tuple[int, np.ndarray]:
    """The connected components of the cells of ``mask``.

    Two cells of ``mask`` are joined where the pair between them conducts.

    Parameters
    ----------
    mask : bool array_like, any number of axes
        The cells that can be joined (free cells, say).
    conductances : tuple of arrays, optional
        Per-axis pair conductances (the :attr:`resistgrid.network.Network.g`
        layout); a pair joins its cells where it is positive.  Default: every
        pair joins.
    periodic : bool or sequence of bool, keyword-only
        Whether each axis wraps around.

    Returns
    -------
    ncomp : int
        The number of components.
    labels : ndarray of int64, the mask's shape
        The component of every cell of ``mask``, numbered 0, 1, ... in the
        order of its first cell (C order); -1 outside ``mask``.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.connectivity import components
    >>> mask = np.array([[1, 1, 0, 1], [0, 0, 0, 1], [1, 0, 1, 1]], bool)
    >>> ncomp, labels = components(mask)
    >>> ncomp, labels.tolist()
    (3, [[0, 0, -1, 1], [-1, -1, -1, 1], [2, -1, 1, 1]])
    >>> components(mask, periodic=True)[0]        # the wrapped pairs join them all
    1
    """
    mask = np.asarray(mask, dtype=bool)
    per = check_per_axis("periodic", periodic, mask.ndim, kind=bool)
    if conductances is not None:
        conductances = _check_pairs(conductances, mask.shape, per)
    if mask.ndim > 3:
        ncomp, comp = graph_components(mask, conductances, per)
    else:
        shape3, per3, gs = _view(mask.shape, per, conductances)
        ncomp, comp = grid_components(np.ascontiguousarray(~mask).reshape(shape3), *gs, *per3)
    return int(ncomp), comp.reshape(mask.shape)


def component_boxes(labels: np.ndarray, ncomp: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every component's number of cells and bounding box, in one pass.

    Parameters
    ----------
    labels : int ndarray, any number of axes
        Component labels ``0 .. ncomp - 1``, -1 outside every component
        (as :func:`components` gives them).
    ncomp : int
        The number of components.

    Returns
    -------
    sizes : ndarray of int64, shape (ncomp,)
    lo, hi : ndarrays of int64, shape (ncomp, ndim)
        The first and one-past-last index of each component's cells along
        every axis (a box that does not wrap, also on a periodic grid); a
        component with no cells has ``lo`` the shape and ``hi`` 0.

    Raises
    ------
    ParameterError
        If ``ncomp`` is not a non-negative integer, ``labels`` not an integer
        array, or a label lies outside ``-1 .. ncomp - 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.connectivity import component_boxes, components
    >>> mask = np.array([[1, 1, 0, 0], [0, 0, 0, 1], [1, 0, 0, 1]], bool)
    >>> sizes, lo, hi = component_boxes(*components(mask)[::-1])
    >>> sizes.tolist(), lo.tolist(), hi.tolist()
    ([2, 2, 1], [[0, 0], [1, 3], [2, 0]], [[1, 2], [3, 4], [3, 1]])
    """
    ncomp = check_integer("ncomp", ncomp, minimum=0)
    labels = np.asarray(labels)
    if labels.dtype.kind not in "iu" or labels.ndim == 0:
        raise ParameterError("labels must be an integer array of at least one axis; got "
                             f"dtype {labels.dtype} and shape {labels.shape}")
    if labels.size and (labels.min() < -1 or labels.max() >= ncomp):
        raise ParameterError(f"labels must lie in -1 .. ncomp - 1 = {ncomp - 1}; got "
                             f"{labels.min()} .. {labels.max()}")
    flat = np.ascontiguousarray(labels, dtype=np.int64).reshape(-1)
    return _component_boxes(flat, np.asarray(labels.shape, dtype=np.int64), ncomp)


def anchors(
    fixed: npt.ArrayLike,
    v_fixed: npt.ArrayLike,
    conductances: tuple[np.ndarray, ...],
    *,
    periodic: bool | tuple[bool, ...] = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What every cell that is not fixed is joined to among the fixed cells.

    Parameters
    ----------
    fixed : bool array_like, any number of axes
        The fixed cells (held at a voltage).
    v_fixed : float array_like, the same shape
        Their voltages (read at the fixed cells only).
    conductances : tuple of arrays
        Per-axis pair conductances; a pair joins where it is positive.
    periodic : bool or sequence of bool, keyword-only

    Returns
    -------
    gsum, inj, vmin, vmax : ndarrays of float64, flat (C order)
        Per cell that is not fixed: the conductance of its pairs into fixed
        cells, the current they inject (:math:`\\sum g v`), and their lowest
        and highest voltage (``+inf`` / ``-inf`` where there are none).  At
        the fixed cells themselves 0, 0, ``+inf`` and ``-inf``.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.connectivity import anchors
    >>> fixed = np.array([True, False, False, True])
    >>> gsum, inj, vmin, vmax = anchors(fixed, [0.0, 0, 0, 1.0], (np.ones(3),))
    >>> gsum.tolist(), inj.tolist(), vmin.tolist()
    ([0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0], [inf, 0.0, 1.0, inf])
    """
    fixed = np.asarray(fixed, dtype=bool)
    per = check_per_axis("periodic", periodic, fixed.ndim, kind=bool)
    v_fixed = np.asarray(v_fixed, dtype=np.float64)
    if v_fixed.shape != fixed.shape:
        raise ParameterError(f"v_fixed must have the shape of fixed, {fixed.shape}; got "
                             f"{v_fixed.shape}")
    conductances = _check_pairs(conductances, fixed.shape, per)
    if fixed.ndim > 3:
        return graph_anchors(fixed, v_fixed, conductances, per)
    shape3, per3, gs = grid3(fixed.shape, per, conductances)
    out = tuple(np.empty(fixed.size) for _ in range(4))
    grid_anchors(np.ascontiguousarray(fixed).reshape(shape3),
                 np.ascontiguousarray(v_fixed, dtype=np.float64).reshape(shape3),
                 *gs, *per3, *out)
    return out


def goal_connected(network) -> np.ndarray:
    """Free cells joined to some goal cell by a chain of conducting free edges.

    This is the graph-connectivity side of the no-path decision: a robot at
    any other free cell has no path to a goal.

    Parameters
    ----------
    network : Network
        Its ``labels``, pair conductances ``g`` and ``periodic`` axes are read.

    Returns
    -------
    bool ndarray of the grid's shape

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> grid = rg.Grid(np.array([[2, 0, 1, 0]]))
    >>> rg.paths.goal_connected(rg.build_network(grid)).tolist()
    [[False, True, False, False]]
    """
    labels = np.asarray(network.labels)
    free = labels == FREE
    fixed = getattr(network, "fixed", None)
    if fixed is not None and np.array_equal(~np.asarray(fixed), free):
        # the network's own components of its non-fixed cells are those of
        # the free cells: no second pass over the pairs
        ncomp, comp = network.connectivity.ncomp, network.connectivity.comp
        touch = _next_to(labels == GOAL, network.g, network.periodic)
    else:
        goal = (labels == GOAL).astype(np.float64)
        ncomp, comp = components(free, network.g, periodic=network.periodic)
        comp = comp.ravel()
        touch = anchors(~free, goal, network.g, periodic=network.periodic)[3] == 1.0
    good = np.zeros(ncomp + 1, dtype=bool)  # the last entry: cells that are not free
    good[comp[touch & free.ravel()]] = True  # a conducting pair into a goal cell
    return good[comp].reshape(labels.shape)


def _next_to(mask: np.ndarray, conductances, periodic) -> np.ndarray:
    """Flat: the cells with a conducting pair into a cell of ``mask``."""
    out = np.zeros(mask.shape, dtype=bool)
    for a, (g, per) in enumerate(zip(conductances, periodic)):
        on = g > 0
        if per:
            out |= np.roll(mask, -1, axis=a) & on      # the pair to i + 1 (mod n)
            out |= np.roll(mask & on, 1, axis=a)        # the pair from i - 1
        else:
            lo = tuple(slice(0, -1) if b == a else slice(None) for b in range(mask.ndim))
            hi = tuple(slice(1, None) if b == a else slice(None) for b in range(mask.ndim))
            out[lo] |= mask[hi] & on
            out[hi] |= mask[lo] & on
    return out.ravel()
