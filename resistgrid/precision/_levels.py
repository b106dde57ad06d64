"""The level scheme: :math:`\\ln u` below float64's range, level by level.

Each level solves again, in float64, for the cells where the previous level
fell below the acceptance threshold, its boundary data the accepted
neighbours rescaled to order one (see :func:`resistgrid.solve_robust`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .._validation import check_number
from ..exceptions import GridError, ParameterError
from ..solvers._direct import factorize
from ._extended import extended_lu_solve

__all__ = ["DEFAULT_THRESHOLD", "check_threshold", "level_scheme"]

#: Acceptance threshold of the level scheme: each level reaches about 280
#: decades deeper, 28 decades above float64's underflow.
DEFAULT_THRESHOLD = 1e-280


def check_threshold(threshold) -> float:
    """The level scheme's acceptance threshold, a number in ``[1e-290, 1e-3]``."""
    return check_number("threshold", threshold, low=1e-290, high=1e-3,
                        what="a number in [1e-290, 1e-3]")


def level_scheme(A, x, candidates, threshold: float, *, ndim: int = 2, extended: bool = False):
    """Continue a first solve ``x`` of ``A u = b`` into ``ln u`` at every
    candidate, solving again where ``x`` fell below ``threshold``.

    Parameters
    ----------
    A : sparse matrix (an M-matrix), or None
        None only where ``x`` exceeds ``threshold`` at every candidate (no
        second level).
    x : ndarray
        The first level's solution (entries of relative accuracy wherever
        they exceed ``threshold``).
    candidates : bool ndarray
        Unknowns that are connected to the data (the goal); others get
        ``-inf``.
    threshold : float
        In ``[1e-290, 1e-3]``.
    ndim : int, keyword-only
        Grid dimension (for the memory estimate of the factorisations).
    extended : bool, keyword-only
        Solve everything left after the first level at once, with
        extended-exponent substitutions (one more factorisation in all),
        instead of level by level in float64.

    Returns
    -------
    log_u : ndarray
    sizes : list of int
        Unknowns of each level, the first one included.

    Raises
    ------
    ParameterError
        If the arrays do not fit together or ``threshold`` lies outside its range.

    Notes
    -----
    See :func:`solve_robust`.
    """
    x = np.asarray(x, dtype=np.float64)
    candidates = np.asarray(candidates)
    if x.ndim != 1 or candidates.dtype != bool or candidates.shape != x.shape:
        raise ParameterError(f"x must be a vector and candidates a boolean mask of its length; "
                             f"got shapes {x.shape} and {candidates.shape} (dtype "
                             f"{candidates.dtype})")
    if A is not None and (not sp.issparse(A) or A.shape != (x.size, x.size)):
        raise ParameterError(f"A must be a sparse {x.size} x {x.size} matrix or None; got "
                             f"{type(A).__name__} of shape {getattr(A, 'shape', None)}")
    threshold = check_threshold(threshold)
    nu = x.size
    Lr = np.full(nu, -np.inf)
    acc = candidates & (x > threshold)
    Lr[acc] = np.log(x[acc])
    sizes = [nu]
    rest = np.flatnonzero(candidates & ~acc)
    prev_idx, prev_val = np.flatnonzero(acc), x[acc]
    offset = 0.0
    Acsr = None
    while rest.size:
        if Acsr is None:
            Acsr = A.tocsr()
        rows = Acsr[rest]
        rhs = -(rows[:, prev_idx] @ prev_val)
        s = float(rhs.max()) if rhs.size else 0.0
        if not s > 0 or not np.isfinite(s):  # pragma: no cover - impossible for M-matrices
            raise GridError("the level scheme found no boundary data for the remaining "
                            f"{rest.size} goal-connected cells")
        rhs /= s
        offset += np.log(s)
        lu = factorize(rows[:, rest], ndim)
        ext = extended_lu_solve(lu, rhs) if extended else None
        if ext is not None:
            Lr[rest] = ext + offset
            sizes.append(int(rest.size))
            break
        y = lu.solve(rhs)
        sizes.append(int(rest.size))
        ok = y > threshold
        if not ok.any():  # pragma: no cover - impossible for M-matrices
            raise GridError("the level scheme made no progress; try a larger threshold")
        Lr[rest[ok]] = np.log(y[ok]) + offset
        prev_idx, prev_val = rest[ok], y[ok]
        rest = rest[~ok]
    return Lr, sizes
