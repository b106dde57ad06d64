"""A precision-robust potential: the logarithm of the hitting probability.

Far from the goal a Dirichlet potential crowds against the high rail: along a
1-cell corridor :math:`V_{high} - \\phi` shrinks by a factor 0.268 per cell,
so after ~27 cells float64 rounds :math:`\\phi` to the rail and the descent
is lost.  The complementary form :math:`u = (V_{high} - \\phi)/(V_{high} -
V_{low})` -- the probability that a random walk from the cell reaches a goal
before an obstacle -- keeps its relative precision much longer but underflows
below 1e-308.  :func:`solve_robust` computes :math:`\\ln u` without either
loss -- one factorisation and substitutions in an extended exponent range,
or level by level in float64 -- and returns a :class:`RobustField`.  On 2-D
grids the first solve is a compiled nested dissection
(:mod:`resistgrid.solvers.nested_dissection`), SuperLU's factors serve the extended
substitutions.  On grids of three or more axes (3-D worlds, an arm's
configuration space) the levels are multigrid solves
(:func:`multigrid_levels`): memory linear in the cells, where SuperLU's
factors of open 3-D space would not fit.
"""

from __future__ import annotations

from ._decay import SHALLOW_DECADES, SHALLOW_SHARE, decay_depth, shallow_route, shallow_share
from ._field import RobustField
from ._levels import DEFAULT_THRESHOLD, level_scheme
from ._multigrid import MG_THRESHOLD, multigrid_levels
from ._solve import (
    FACTORIZATIONS,
    MG_SHALLOW_MIN,
    MG_TORTUOSITY,
    ND_DEPTH_LIMIT,
    ORDER_FILL,
    SCHEMES,
    corridor_order,
    solve_robust,
)

__all__ = ["DEFAULT_THRESHOLD", "FACTORIZATIONS", "MG_SHALLOW_MIN", "MG_THRESHOLD", "MG_TORTUOSITY",
           "ND_DEPTH_LIMIT", "ORDER_FILL", "SCHEMES", "SHALLOW_DECADES", "SHALLOW_SHARE",
           "RobustField", "corridor_order", "decay_depth", "level_scheme", "multigrid_levels",
           "shallow_route", "shallow_share", "solve_robust"]
