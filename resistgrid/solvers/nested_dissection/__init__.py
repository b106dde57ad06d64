"""Nested dissection of a 2-D grid Laplacian with dense Schur complements (numba).

The box of unknowns is cut in half, recursively, along its longer side by a
one-cell-wide line (the separator) until the pieces are small.  Each piece's
*front* holds its interior cells (a leaf's cells, or a separator's) followed
by the unknowns just outside it (its boundary, on the separators of its
ancestors).  Bottom-up, a front adds its Kirchhoff couplings and its
children's Schur complements (extend-add), inverts its interior block and
passes the Schur complement on its boundary to its parent: the multifrontal
factorisation of the reduced system in a geometric order, every step a dense
block.  The nodes of one level of the tree are independent, so a level is
factored (and back-substituted) in chunks on several threads.

For the M-matrices of resistor networks every off-diagonal entry of every
front, inverse and Schur complement keeps its sign, so both substitutions
add non-negative terms only: each entry of the solution keeps its relative
precision however small it is (see :func:`resistgrid.solve_robust`).

The modules follow the factorisation: the dissection tree (``_tree``), the
fronts' cells and Kirchhoff entries (``_fronts``), the compiled kernels that
factor the fronts and substitute through them (``_frontal``, one file because
they share the factor's layout and call each other), the substitutions level
by level (``_substitute``), and the factorisation itself with the factor
object (``_factorization``); ``_depth`` measures how far the unknowns reach
from the goal, which decides whether this factor serves.
"""

from ._depth import goal_depth, goal_depth_nd, goal_order
from ._factorization import NDFactor, factor_network, nd_factor, nd_solve, solve_network_nd

__all__ = ["NDFactor", "factor_network", "goal_depth", "goal_depth_nd", "goal_order", "nd_factor",
           "nd_solve", "solve_network_nd"]
