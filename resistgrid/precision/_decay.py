"""A cheap estimate of how deep :math:`\\ln u` falls, cell by cell, from the
geometry alone: what ``factorization="auto"`` reads to tell a large 2-D grid
that a few multigrid levels resolve from one that needs a direct solve."""

from __future__ import annotations

import numpy as np
from numba import njit

from .._validation import check_mask, check_number, check_positive
from ..network import Network
from ..solvers._jit import JIT
from ..solvers.nested_dissection._depth import search_depth
from ._field import goal_conductance

__all__ = ["SHALLOW_DECADES", "SHALLOW_SHARE", "decay_depth", "leaking_cells", "shallow_route",
           "shallow_share"]

#: A cell counts as shallow where the estimate puts ``u`` above
#: ``10**-SHALLOW_DECADES`` (a multigrid level accepts the cells above
#: 1e-12, and the estimate overstates the depth: its share above 1e-16
#: tracks the solved share above 1e-12 on the shared maps).
SHALLOW_DECADES = 16.0
#: The share of the goal-connected cells that must be shallow before
#: ``factorization="auto"`` takes the multigrid levels on a large 2-D grid.
#: The levels then cost a few multigrid solves, linear in the cells, where
#: the nested dissection grows as :math:`n^{3/2}` (and SuperLU on a large
#: open map faster still): on the shared maps the estimate reads 0.96 and
#: 0.64 for the two warehouses, 0.07 and below for every other large map.
SHALLOW_SHARE = 0.5


@njit(**JIT)
def _clearance(sinks, shape):  # pragma: no cover - compiled
    """1 + the city-block distance to the nearest ``sinks`` cell, in the
    cells' flat C order: one forward and one backward pass along each axis
    (the metric is a sum over axes); periodic axes do not wrap."""
    size = sinks.size
    d = np.empty(size, np.int32)
    far = min(size + 1, 2**31 - 2)
    for c in range(size):
        d[c] = 1 if sinks[c] else far
    inner = size
    for a in range(shape.size):
        n = shape[a]
        inner //= n
        for o in range(size // (n * inner)):
            base = o * n * inner
            for i in range(1, n):
                row = base + i * inner
                for k in range(row, row + inner):
                    d[k] = min(d[k], d[k - inner] + 1)
            for i in range(n - 2, -1, -1):
                row = base + i * inner
                for k in range(row, row + inner):
                    d[k] = min(d[k], d[k + inner] + 1)
    return d


def leaking_cells(net: Network, *, goal_g: np.ndarray | None = None) -> np.ndarray:
    """The unknowns with a conducting edge to a node held at 0 V in the
    hitting-probability network (a fixed node other than a goal, or the
    wall rail where it is fixed), as a grid mask.  ``goal_g``: the cells'
    conductance into goals (:func:`goal_conductance`), if already known."""
    gsum = net.connectivity.gsum
    leak = gsum - (goal_conductance(net) if goal_g is None else goal_g.ravel())
    return (net.unknown.ravel() & (leak > 1e-9 * gsum)).reshape(net.shape)


def _rate(net, goal_g) -> np.ndarray:
    """Half the estimate's decay a step, at every cell: pi / (4 c), ``c - 1``
    the city-block steps to the nearest leaking cell (0 without one)."""
    shape = np.asarray(net.shape, np.int64)
    clear = _clearance(leaking_cells(net, goal_g=goal_g).ravel(), shape)
    rate = (np.pi / 4.0) / clear
    rate[clear > clear.size] = 0.0        # no leaking cell at all: u = 1
    return rate


#: The share by which :func:`shallow_route` must be certain before it stops.
_MARGIN = 1e-9


def shallow_route(net: Network, seeds: np.ndarray, *, share: float = SHALLOW_SHARE,
                  decades: float = SHALLOW_DECADES, goal_g: np.ndarray | None = None):
    """Whether :func:`shallow_share` is at least ``share``, and where it is
    not, the most steps from a seed and the search (as
    :func:`~resistgrid.solvers.nested_dissection.goal_order` gives it);
    ``(True, -1, None)`` otherwise.  ``seeds`` as for :func:`decay_depth`.

    The same numbers as :func:`shallow_share` followed by the search, in one
    pass that stops as soon as the answer is certain: once the shallow cells
    reach ``share`` of the unknowns (which the cells reached do not exceed),
    or, for the estimate, once the deep ones pass the rest.  On
    nav2_depot (shallow share 0.96) it returns after about half the cells.

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.corridor(60))
    >>> seeds = goal_conductance(net).reshape(net.shape) > 0
    >>> shallow_route(net, seeds)[:2]                   # 23 of 59 within 1e-16
    (False, 58)
    >>> shallow_route(net, seeds, share=0.3)
    (True, -1, None)
    """
    share = check_number("share", share, low=np.finfo(np.float64).tiny, high=1.0,
                         what="a number in (0, 1]")
    seeds = check_mask("seeds", seeds, net.shape)
    deep = check_positive("decades", decades) * np.log(10.0)
    nu = int(np.count_nonzero(net.unknown))
    # certain with a margin (the cells reached are at most nu), so that the
    # answer is shallow_share's own comparison, rounding included
    enough = max(int(np.ceil((share + _MARGIN) * nu)), 1)
    too_many = int(np.floor((1.0 - share + _MARGIN) * nu)) + 1
    _, reached, over, far, search, complete = _run(net, seeds, goal_g, deep,
                                                    enough=enough, too_many=too_many)
    if not complete or reached == 0 or (over < too_many and 1.0 - over / reached >= share):
        return True, -1, None
    return False, far, search


def _run(net, seeds, goal_g, deep, search=None, enough=None, too_many=None):
    """The estimate, the cells reached, those above ``deep``, the most steps
    from a seed, the search and whether it ran to its end (``search``:
    :func:`~resistgrid.solvers.nested_dissection.goal_order`'s, if known;
    ``enough``, ``too_many``: as for
    :func:`~resistgrid.solvers.nested_dissection._depth.search_depth`,
    default never)."""
    big = np.iinfo(np.int64).max
    given = search is not None
    queue, hops = search if given else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    queue, hops, depth, _, over, complete = search_depth(
        np.ascontiguousarray(net.unknown).ravel(), np.ascontiguousarray(seeds).ravel(),
        np.asarray(net.shape, np.int64), np.asarray(net.periodic, bool), _rate(net, goal_g),
        float(deep), big if enough is None else enough, big if too_many is None else too_many,
        given, queue, hops)
    far = int(hops[queue[-1]]) if queue.size else -1
    return depth, int(queue.size), int(over), far, (queue, hops), complete


def decay_depth(net: Network, seeds: np.ndarray, *,
                goal_g: np.ndarray | None = None) -> np.ndarray:
    """An estimate of :math:`-\\ln u` at every unknown reached from ``seeds``
    (a grid mask of the unknowns next to a goal) through unknowns; ``inf``
    elsewhere.  ``goal_g`` as for :func:`leaking_cells`.  A ``seeds`` that is
    not a boolean mask of the network's shape is a
    :class:`~resistgrid.exceptions.ParameterError`.

    Notes
    -----
    Between two absorbing walls a distance :math:`W` apart, the hitting
    probability of a far goal decays like :math:`e^{-\\pi x / W}` along the
    channel (its cross-section's lowest mode).  A cell whose nearest leaking
    cell (:func:`leaking_cells`) is :math:`c - 1` steps away in the
    city-block metric lies in a channel about :math:`2c` cells wide, so the
    estimate sums :math:`\\pi / (2c)` along a path from a seed (half of it at
    either end of every step): the cheapest path whose every step leads one
    breadth-first layer further from the seeds.  On the shared maps it
    overstates the deepest :math:`-\\ln u` by 1.2 to 6 times (a path through
    the layers can be longer than the cheapest one), and its share of the
    cells above :math:`10^{-16}` stays within 0.1 of the solved share above
    :math:`10^{-12}` but on one house map (0.70 against 0.98;
    ``docs/planning.md``).
    Without a leaking cell :math:`u = 1` and the estimate is 0.  Two raster
    passes and one breadth-first search: linear in the cells.

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.corridor(30))      # a 1-cell corridor
    >>> seeds = goal_conductance(net).reshape(net.shape) > 0
    >>> d = decay_depth(net, seeds)
    >>> round(float(d[1, 30] - d[1, 29]), 3)   # pi / 2 a cell (exact: ln(2 + sqrt 3) = 1.317)
    1.571
    """
    return _run(net, check_mask("seeds", seeds, net.shape), goal_g, np.inf)[0].reshape(net.shape)


def shallow_share(net: Network, seeds: np.ndarray, *, decades: float = SHALLOW_DECADES,
                  goal_g: np.ndarray | None = None,
                  search: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, int]:
    """The share of the unknowns reached from ``seeds`` whose estimated
    :math:`u` (:func:`decay_depth`) stays above ``10**-decades`` (1 where
    none is reached), and the most steps from a seed to one of them (-1
    where none; as :func:`~resistgrid.solvers.nested_dissection.goal_depth_nd`).
    ``search``: :func:`~resistgrid.solvers.nested_dissection.goal_order` of
    ``seeds``, if already made.  ``seeds`` as for :func:`decay_depth`;
    ``decades`` a finite number > 0.

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.corridor(60))
    >>> seeds = goal_conductance(net).reshape(net.shape) > 0
    >>> share, far = shallow_share(net, seeds)
    >>> round(share * 59), far          # of its 59 unknowns, 23 within 1e-16
    (23, 58)
    """
    decades = check_positive("decades", decades)
    seeds = check_mask("seeds", seeds, net.shape)
    _, reached, over, far, _, _ = _run(net, seeds, goal_g, decades * np.log(10.0), search)
    return (1.0 if reached == 0 else 1.0 - over / reached), int(far)
