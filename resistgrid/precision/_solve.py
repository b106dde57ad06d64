"""Solving for the precision-robust potential: :func:`solve_robust`."""

from __future__ import annotations

import time

import numpy as np

from .._validation import check_choice, check_mask, check_workers
from ..connectivity import goal_connected
from ..exceptions import ParameterError
from ..grid import GOAL, Grid
from ..network import BCS, WALLS, Network, build_network
from ..solvers._direct import cached_factorization
from ..solvers._ldl import LDLFactor
from ..solvers.nested_dissection import goal_depth, goal_depth_nd, goal_order, solve_network_nd
from ._decay import shallow_route
from ._extended import coefficients_in_range, extended_lu_solve
from ._field import RobustField, goal_conductance
from ._levels import DEFAULT_THRESHOLD, check_threshold, level_scheme
from ._multigrid import multigrid_levels

__all__ = ["FACTORIZATIONS", "MG_MIN_DEGREE", "MG_SHALLOW_MIN", "MG_TORTUOSITY", "ND_DEPTH_LIMIT",
           "ORDER_FILL", "SCHEMES", "corridor_order", "corridors", "mean_degree", "seed_cells",
           "solve_robust"]

#: The ways :func:`solve_robust` reaches below float64's range.
SCHEMES = ("extended", "levels")

#: The factorisations :func:`solve_robust` can use for its first solve.
FACTORIZATIONS = ("auto", "nested-dissection", "superlu", "multigrid")

#: ``factorization="auto"`` starts with the nested dissection only where every
#: goal-connected cell is at most this many steps from a goal: deeper grids
#: (mazes) tend to fall below float64's range, which only the SuperLU factors'
#: extended substitutions reach, and SuperLU factors them cheaply.
ND_DEPTH_LIMIT = 2000

#: ``factorization="auto"`` on grids of three or more axes uses the multigrid
#: levels unless the grid is made of corridors: the farthest goal-connected
#: cell is more than this many times the sum of the grid's sides away from a
#: goal, or an unknown has fewer than :data:`MG_MIN_DEGREE` unknown neighbours
#: on average.  Along a corridor the potential falls a fixed factor per cell, a
#: multigrid level resolves only a few dozen cells of it, and SuperLU factors
#: such a grid cheaply.
MG_TORTUOSITY = 4
MG_MIN_DEGREE = 3.0

#: ``factorization="auto"`` on a 2-D grid of at least this many unknowns
#: takes the multigrid levels instead of the nested dissection (or SuperLU)
#: where the geometric estimate of the depth
#: (:func:`resistgrid.precision.shallow_share`) puts
#: :data:`~resistgrid.precision.SHALLOW_SHARE` of the goal-connected cells
#: within one level's reach: a few multigrid solves, linear in the cells,
#: then SuperLU on the cells left, against the dissection's
#: :math:`O(n^{3/2})`.  On smaller grids the dissection is as fast.
MG_SHALLOW_MIN = 65536


#: The corridor order (:func:`corridor_order`) serves where ``L`` holds at
#: most this many entries per unknown: 4-11 on the shared and gallery mazes
#: (2-D and 3-D), about 120 on an open 120^2 map and thousands on larger
#: ones, where the order fills in like a band as wide as the grid; SuperLU's
#: minimum degree takes those (about 10-40 entries per unknown).
ORDER_FILL = 24


def corridor_order(net: Network, seeds: np.ndarray, *,
                   search: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """An elimination order of the unknowns for the direct solve of a grid
    of corridors (:class:`~resistgrid.solvers._ldl.LDLFactor`): farthest
    from the goal first (the cells no goal reaches before them), by
    breadth-first steps through the unknowns (``search``:
    :func:`~resistgrid.solvers.nested_dissection.goal_order` of ``seeds``,
    if already made).

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.corridor(5))    # goal at the left end, 4 unknowns
    >>> corridor_order(net, net.unknown & (goal_conductance(net).reshape(net.shape) > 0))
    array([3, 2, 1, 0])
    """
    seeds = check_mask("seeds", seeds, net.shape)
    queue, _ = goal_order(net.unknown, seeds, net.periodic) if search is None else search
    rows = net.index_map[queue]
    reached = np.zeros(net.n_unknowns, dtype=bool)
    reached[rows] = True
    return np.concatenate([np.flatnonzero(~reached), rows[::-1]])


def _corridor_factor(net: Network, A, seeds: np.ndarray, search=None):
    """:class:`~resistgrid.solvers._ldl.LDLFactor` in the corridor order, or
    None where it would fill in beyond :data:`ORDER_FILL`, or where an
    entry of its factors lies outside what the extended substitutions read
    exactly (:data:`~resistgrid.precision._extended.COEFF_RANGE`: fill that
    joins two cells along a long chain of cells eliminated before them
    underflows), so that SuperLU's order serves instead."""
    f = LDLFactor.within(A, corridor_order(net, seeds, search=search), ORDER_FILL * A.shape[0])
    # an M-matrix's factors do not cancel: an entry of L that is 0 underflowed
    ok = f is not None and coefficients_in_range(f.data, f.diagonal) and f.data.all()
    return f if ok else None


def mean_degree(net: Network) -> float:
    """Unknown neighbours per unknown, across conducting edges."""
    unk = net.unknown
    edges = 0
    for a in range(net.ndim):
        up = np.roll(unk, -1, axis=a)
        both = unk & up
        if not net.periodic[a]:
            sl = [slice(None)] * net.ndim
            sl[a] = slice(0, net.shape[a] - 1)
            both = both[tuple(sl)]
        edges += int((both & (net.g[a] > 0)).sum())
    return 2.0 * edges / max(int(unk.sum()), 1)


def corridors(net: Network, seeds: np.ndarray) -> bool:
    """Whether ``net`` is made of corridors (see :data:`MG_TORTUOSITY`)."""
    return (mean_degree(net) < MG_MIN_DEGREE
            or goal_depth_nd(net.unknown, seeds, net.periodic) > MG_TORTUOSITY * sum(net.shape))


def seed_cells(net: Network, bu: np.ndarray) -> np.ndarray:
    """The unknowns joined to a goal, as a grid mask."""
    seeds = np.zeros(net.size, dtype=bool)
    seeds[np.flatnonzero(net.unknown.ravel())[bu > 0]] = True
    return seeds.reshape(net.shape)


def solve_robust(
    grid: Grid,
    *,
    bc: str = "dirichlet",
    wall: str = "fixed",
    high: float = 1.0,
    low: float = 0.0,
    threshold: float = DEFAULT_THRESHOLD,
    network: Network | None = None,
    scheme: str = "extended",
    factorization: str = "auto",
    workers: int | None = None,
) -> RobustField:
    """Solve for :math:`\\ln u`, keeping every digit however small ``u`` gets.

    Parameters
    ----------
    grid : Grid
        The labelled cells; at least one goal.
    bc : {"dirichlet", "neumann"}, keyword-only
    wall : {"fixed", "open"}, keyword-only
    high, low : float, keyword-only
        Rails; ``u = (high - phi) / (high - low)``.
    threshold : float, keyword-only
        Acceptance threshold of the level scheme (``scheme="levels"``, see
        Notes), in ``[1e-290, 1e-3]``.  The result does not depend on it
        beyond rounding; smaller values need fewer levels.
    network : Network, optional, keyword-only
        A network already built from ``grid`` with these options (its LU
        factorisation, if cached, is reused).
    scheme : {"extended", "levels"}, keyword-only
        ``"extended"`` (default): one factorisation and substitutions in an
        extended exponent range (the level scheme instead where an entry of
        the factors falls outside about 1e-120 to 1e30, beyond what its block
        arithmetic keeps exact).  ``"levels"``: the level scheme, one
        factorisation per level (an independent route to the same numbers).
    factorization : {"auto", "nested-dissection", "superlu", "multigrid"}, keyword-only
        The factorisation of the first, whole-grid solve (``"multigrid"``:
        none, see below).
        ``"nested-dissection"`` (2-D grids without periodic axes): dense
        Schur complements over a geometric dissection, on ``workers``
        threads (:func:`resistgrid.solvers.nested_dissection.nd_solve`).  ``"superlu"``:
        SuperLU's sparse LU, whose factors the extended substitutions read.
        ``"multigrid"``: the level scheme with a multigrid solve per level
        (:func:`resistgrid.precision.multigrid_levels`; ``scheme`` and
        ``threshold`` do not apply), memory linear in the cells, for 3-D
        worlds and configuration spaces whose open space makes SuperLU's
        factors large.  ``"auto"``: on 2-D grids the nested dissection where
        it applies and every goal-connected cell is at most
        :data:`ND_DEPTH_LIMIT` steps from a goal, SuperLU otherwise, except
        that a grid of :data:`MG_SHALLOW_MIN` unknowns or more whose cells a
        geometric estimate mostly puts within one multigrid level's reach
        (:func:`~resistgrid.precision.shallow_share`; with the default
        ``scheme``) takes the multigrid levels, however far its cells lie
        from a goal; on grids
        of three or more axes the multigrid levels, unless the grid is a
        grid of corridors (:data:`MG_TORTUOSITY`, :data:`MG_MIN_DEGREE`),
        then SuperLU.  Where
        the nested dissection's solve falls below the threshold,
        ``scheme="extended"`` factors with SuperLU as well.
    workers : int, optional, keyword-only
        Threads for the nested dissection (default: every numba thread).

    Returns
    -------
    RobustField

    Raises
    ------
    ParameterError
        On invalid options.
    GridError
        On a grid without goals.
    ProblemTooLargeError
        If the sparse LU factorisation (and, with the extended scheme, the
        copy of its factors the substitutions read) would not fit in memory.

    Notes
    -----
    :math:`u` solves the Kirchhoff system :math:`A u = b` of the same
    network with the goals at 1 V and obstacles, sources and wall at 0 V.
    :math:`A` is an M-matrix and :math:`b \\ge 0`, so a direct solve adds
    only non-negative terms and gives every entry of :math:`u` to a small
    *relative* error, until it underflows.  The factors of an M-matrix
    factored without pivoting have non-positive off-diagonal entries, so
    both substitutions add non-negative terms only; ``scheme="extended"``
    runs them with every value held as :math:`a\\,2^f` (a double and an
    integer exponent), where nothing underflows, and reads :math:`\\ln u`
    off at the end: one factorisation, any depth.  Both schemes first solve
    in plain float64; where every goal-connected :math:`u` stays above the
    threshold (most maps: a random 512^2 map bottoms out near 1e-87), that
    solve is already the answer.

    ``scheme="levels"`` stays inside float64.  Level 1 solves the whole system
    and accepts the goal-connected cells with :math:`u > \\tau` (the
    threshold).  The rejected cells :math:`R` are the unknowns of level 2:
    their boundary data are the accepted neighbours,
    :math:`b_R = -A_{RA} u_A`, rescaled by their largest value :math:`s`
    (so :math:`\\ln u = \\ln y + \\ln s` for the level's solution :math:`y`).
    A cell next to an accepted cell has :math:`u` within a factor
    :math:`\\max_i a_{ii}/g_{ij}` of it, so every level accepts the whole
    next band, and each level adds about :math:`-\\ln\\tau` to the depth
    reached; :math:`\\ln u` of a 161x161 maze with 1-cell corridors reaches
    :math:`10^{-2755}`.  Cells not connected to a goal have
    :math:`u = 0` (:math:`\\ln u = -\\infty`).

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> g = rg.gallery.corridor(1200)           # u ~ 0.268**n along it (2 - sqrt 3)
    >>> f = rg.solve_robust(g)
    >>> f.levels, bool(np.isfinite(f.log_u[1, 1:1201]).all())
    (1, True)
    >>> rg.solve_robust(g, scheme="levels").levels     # three float64 levels
    3
    >>> round(float(f.log10_u[1, 1200]), 1)
    -685.8
    >>> float(f.phi[1, 1200])                   # the plain potential is flat there
    1.0
    """
    check_choice("bc", bc, BCS)
    check_choice("wall", wall, WALLS)
    check_choice("scheme", scheme, SCHEMES)
    check_choice("factorization", factorization, FACTORIZATIONS)
    workers = check_workers(workers)
    tau = check_threshold(threshold)
    t0 = time.perf_counter()
    net = network if network is not None else build_network(grid, bc=bc, wall=wall, high=high,
                                                            low=low)
    if network is not None and (network.bc != bc or network.shape != grid.shape):
        raise ParameterError(f"network was built with bc={network.bc!r} for shape {network.shape}; "
                        f"got bc={bc!r} and a grid of shape {grid.shape}")
    unk = net.unknown.ravel()
    nu = int(unk.sum())
    log_u = np.full(net.size, -np.inf)
    log_u[(net.labels == GOAL).ravel()] = 0.0
    sizes: list[int] = []
    used = "none"
    mg = None
    if nu:
        goal_g = goal_conductance(net)
        bu = goal_g[unk]
        joined = goal_connected(net)
        conn = joined.ravel()[unk]
        flat = net.ndim == 2 and not any(net.periodic)
        seeds = seed_cells(net, bu)
        search = None
        # the corridor order where auto sends a grid of corridors to a direct solve
        deep = (factorization == "auto" and net.ndim >= 3 and net.cache.lu is None
                and corridors(net, seeds))
        use_mg = factorization == "multigrid" or (
            factorization == "auto" and net.ndim >= 3 and net.cache.lu is None and not deep)
        if factorization == "nested-dissection" and not flat:
            raise ParameterError("factorization='nested-dissection' needs a 2-D grid without "
                            f"periodic axes; got shape {net.shape} with periodic={net.periodic}")
        if factorization == "auto":
            use_nd = net.cache.lu is None and flat
            if use_nd and scheme == "extended" and nu >= MG_SHALLOW_MIN:
                # one search gives the estimate, the depth in steps and the corridor order
                shallow, far, search = shallow_route(net, seeds, goal_g=goal_g)
                if shallow:
                    use_nd, use_mg = False, True
                else:
                    use_nd = far <= ND_DEPTH_LIMIT
            elif use_nd:
                use_nd = goal_depth(net.unknown, seeds) <= ND_DEPTH_LIMIT
            deep = deep or (flat and net.cache.lu is None and not (use_nd or use_mg))
        else:
            use_nd = factorization == "nested-dissection"
        # the multigrid levels and the dissection assemble no matrix of the
        # whole grid (a first solve that reaches every cell needs none)
        A = None if use_mg or use_nd else net.reduced_system()[0]
        if use_mg:
            mg_log_u, sizes, mg = multigrid_levels(
                net, joined & net.unknown, workers=workers)
            used = "multigrid" + ("+superlu" if mg["superlu"] else "")
        elif use_nd:
            x = solve_network_nd(net, bu, workers=workers)
            used = "nested-dissection"
        else:
            if deep:
                net.cache.lu = _corridor_factor(net, A, seeds, search)
            lu = cached_factorization(A, net.cache, net.ndim)
            x = lu.solve(bu)
            used = "ldl" if isinstance(lu, LDLFactor) else "superlu"
        Lr = None
        if use_mg:
            Lr = mg_log_u.ravel()[unk]
        else:
            reached = bool((x[conn] > tau).all())
            if A is None and not reached:
                A = net.reduced_system()[0]
            if scheme == "extended" and not reached:
                if use_nd and net.cache.lu is None:
                    # the dissection fell below float64's range: a maze
                    net.cache.lu = _corridor_factor(net, A, seeds, search)
                lu = cached_factorization(A, net.cache, net.ndim)
                Lr = extended_lu_solve(lu, bu)
                if use_nd:
                    used += "+ldl" if isinstance(lu, LDLFactor) else "+superlu"
        if Lr is None:
            # float64 reaches every connected cell (the first level of both
            # schemes is then the whole answer), the level scheme was asked
            # for, or the conductances are too far apart for the block arithmetic
            Lr, sizes = level_scheme(A, x, conn, tau, ndim=net.ndim)
        elif not use_mg:
            Lr[~conn] = -np.inf
            sizes = [nu]
        log_u[unk] = Lr
    log_u = log_u.reshape(net.shape)
    with np.errstate(under="ignore"):
        u = np.exp(log_u)
    phi = np.where(net.fixed, net.v_fixed, net.high - (net.high - net.low) * u)
    phi = np.where(net.unknown | net.fixed, phi, net.high)
    dt = time.perf_counter() - t0
    return RobustField(
        phi=phi,
        grid=grid,
        network=net,
        bc=bc,
        method="robust-direct",
        iterations=0,
        residual_history=[],
        info={"levels": len(sizes), "level_sizes": sizes, "time": dt, "threshold": tau,
              "factorization": used, "workers": workers,
              **({} if mg is None else {"multigrid_iterations": mg["iterations"],
                                        "multigrid_windows": mg["windows"]})},
        log_u=log_u,
        levels=max(len(sizes), 1),
        level_sizes=sizes,
        threshold=tau,
    )
