"""Multigrid-preconditioned conjugate gradients: the solve loop, the fine
level's right-hand side and start, and the window solved first after an edit."""

from __future__ import annotations

import warnings

import numpy as np

from ...exceptions import ConvergenceWarning
from ...network import Network, window_network
from .._threads import thread_budget
from . import _kernels as K
from ._diagonal import add_walls, shape_3d
from ._grid_level import runs_threaded
from ._hierarchy import build_hierarchy, fine_level

__all__ = ["WINDOW_MAXITER", "WINDOW_TOL_SHARE", "fine_vectors", "solve_multigrid",
           "start_vector"]


def fine_vectors(net: Network, F, x0, shift: float):
    """Right-hand side, start vector and leak in the layout of the fine level
    ``F``, for the unknowns ``y = phi - shift``."""
    if net.ndim <= 3:
        shape3 = shape_3d(net.shape)
        box = F.box
        rhs = F.rhs
        if rhs is not None and rhs[0] is net.v_fixed and rhs[1] == shift == net.v_wall:
            b = rhs[2]  # read only: kept on the level for the next solve
        else:
            b = np.empty(F.shape3)
            fixed = np.ascontiguousarray(net.fixed.reshape(shape3)[box])
            vf = np.ascontiguousarray(np.asarray(net.v_fixed, dtype=np.float64)
                                      .reshape(shape3)[box])
            K.grid_fixed_rhs(F.unknown, fixed, vf, shift, *F.g, *F.per, b)
            if net.v_wall != shift:
                wall = np.zeros(net.shape)
                add_walls(net, wall, np.zeros(net.shape))
                b += (wall * (net.v_wall - shift)).reshape(shape3)[box]
            else:
                b.setflags(write=False)
                F.rhs = (net.v_fixed, shift, b)
    else:
        _, bphi = net.reduced_system()
        b = bphi - shift * F.leak
    y = F.vec()
    if x0 is not None:
        start_vector(net, F, x0, shift, y)
    return b, y, F.leak


def start_vector(net: Network, F, x0: np.ndarray, shift: float, y: np.ndarray) -> None:
    """``y = x0 - shift`` at the unknowns of the fine level ``F`` (its layout)."""
    if net.ndim <= 3:
        np.subtract(x0.reshape(shape_3d(net.shape))[F.box], shift, out=y, where=F.unknown)
    else:
        y[:] = x0[net.unknown] - shift


def solve_multigrid(
    net: Network,
    *,
    tol: float,
    maxiter: int | None,
    x0: np.ndarray | None = None,
    floor: float | None = None,
    workers: int = 1,
    window: tuple | None = None,
) -> tuple[np.ndarray, dict]:
    """Multigrid-preconditioned conjugate gradients for the reduced system.

    Parameters
    ----------
    net : Network
    tol : float, keyword-only
        Relative residual ``||b - A x|| / ||b||`` of the reduced system at
        which to stop, checked on the true residual at the end.
    maxiter : int or None, keyword-only
        Iteration cap (default 200); a :class:`ConvergenceWarning` if reached.
    x0 : ndarray, optional, keyword-only
        Full-grid start (values at the unknowns are used).
    floor : float, optional, keyword-only
        Keep iterating past ``tol`` towards this smaller relative residual
        while it still falls (by half over three iterations); stop without
        a warning where rounding stops it first.
    workers : int, keyword-only
        Threads for the grid levels of at least ``PAR_MIN`` cells (the
        sweeps, the operator and the CG updates); the iterates are the same
        as on one thread up to the order of the sums.  One thread is used in
        a forked child process, and while another Python thread runs a
        threaded solve.
    window : (lo, hi), optional, keyword-only
        A box of cells (per-axis bounds) that holds the start's residual:
        the cells an edit changed, with a margin.  Where the start misses
        the tolerance, the box is solved first with the rest of the grid
        held at ``x0`` (:func:`resistgrid.network.window_network`), then the
        whole grid from there.  It changes the start only: the result meets
        the same tolerance.

    Returns
    -------
    phi : ndarray
        Full-grid potential (fixed nodes at their voltage, floating cells at
        the high rail).
    info : dict
        ``iterations``, ``history`` (relative residual per iteration),
        ``converged``, ``levels`` (the hierarchy's sizes; the fine level's
        alone where the start met the tolerance and no coarse level was
        built), ``workers`` (the threads used).

    Notes
    -----
    The unknowns are solved as :math:`y = \\phi - V_{high}`.  Starting from
    :math:`y = 0` puts every cell at the high rail, which is already close
    for the far field (the start's relative residual is the goal's share of
    :math:`b`), and the iterate's rounding is relative to the small
    :math:`|y|` there.
    """
    with thread_budget(workers) as nt:
        return _solve(net, tol=tol, maxiter=maxiter, x0=x0, floor=floor, workers=nt,
                      window=window)


#: A window's solve aims at this fraction of the whole grid's tolerance (its
#: residual adds to that of the cells around it), in at most this many cycles.
WINDOW_TOL_SHARE = 0.3
WINDOW_MAXITER = 25


#: ``b + shift * leak`` at most this many ulps of ``shift * leak`` may be
#: rounding only (a few terms per cell, each rounded once).
_CANCELLED = 64 * np.finfo(np.float64).eps


def _solve(net: Network, *, tol, maxiter, x0, floor, workers: int, window=None,
           norm: float | None = None, warn: bool = True) -> tuple[np.ndarray, dict]:
    """:func:`solve_multigrid` on exactly ``workers`` threads.  ``norm``, if
    given, replaces ``||b||`` as the residual's scale (a window's solve is
    measured against the whole grid's); ``warn=False`` keeps a missed
    tolerance quiet."""
    F = fine_level(net)
    shift = float(net.high)
    b, y, leak = fine_vectors(net, F, x0, shift)
    r = np.empty_like(b)
    q = np.empty_like(b)
    z = np.empty_like(b)
    p = np.empty_like(b)
    np.multiply(leak, shift, out=q)  # b of the potential itself: b + shift * leak
    q += b
    if norm is None:
        bphi_norm = float(np.linalg.norm(q))
        if bphi_norm <= _CANCELLED * abs(shift) * float(np.linalg.norm(leak)):
            # b + shift * leak is rounding noise where every node that feeds the
            # unknowns is at 0 V: the network's own b (the reduced system's) is exact
            bphi_norm = float(np.linalg.norm(net.connectivity.inj[net.unknown.ravel()]))
        if bphi_norm == 0:  # then the potential is 0 exactly (A is SPD)
            phi = np.full(net.shape, shift)  # floating cells at the high rail, as below
            phi[net.unknown] = 0.0
            np.copyto(phi, net.v_fixed, where=net.fixed)
            return phi, {"iterations": 0, "history": [0.0], "converged": True,
                         "levels": [F.n], "workers": workers}
        norm = bphi_norm
    target = tol * norm
    goal = min(tol, floor) * norm if floor is not None else target
    if maxiter is None:
        maxiter = 200

    def true_residual() -> float:  # r = b - A y
        F.apply(y, q, workers)
        np.subtract(b, q, out=r)
        return float(np.linalg.norm(r))

    if x0 is None:  # y = 0: the residual is b
        np.copyto(r, b)
        rn = float(np.linalg.norm(r))
    else:
        rn = true_residual()
    local = 0
    if window is not None and x0 is not None and rn > goal:
        x0 = _solve_window(net, x0, window, tol=tol, floor=floor, workers=workers, norm=norm)
        local = 1
        start_vector(net, F, x0, shift, y)
        rn = true_residual()
    history = [rn / norm]
    yf, rf, pf, qf, zf = (v.reshape(-1) for v in (y, r, p, q, z))
    it = 0
    threaded = runs_threaded(workers, yf.size)

    def update_xr(a):
        if threaded:
            return K.update_xr_par(yf, rf, pf, qf, a, workers)
        return K.update_xr(yf, rf, pf, qf, a)

    def update_p(beta):
        if threaded:
            K.update_p_par(pf, zf, beta, workers)
        else:
            K.update_p(pf, zf, beta)

    def stalled():  # past tol, and the last three iterations did not halve it
        return rn <= target and len(history) > 3 and rn > 0.5 * history[-4] * norm

    h = None
    for _restart in range(4):
        if rn <= goal or it >= maxiter or stalled():
            break
        if h is None:  # built only once a cycle is needed
            h = build_hierarchy(net)
        rz = h.precondition(r, z, workers=workers)
        p[...] = z
        while it < maxiter:
            pq = F.apply(p, q, workers)
            if not pq > 0:
                break
            rn = float(np.sqrt(update_xr(rz / pq)))
            it += 1
            history.append(rn / norm)
            if rn <= goal or stalled():
                break
            rz_new = h.precondition(r, z, workers=workers)
            update_p(rz_new / rz)
            rz = rz_new
        # the recursive residual can drift from the true one at tight tolerances
        rn = true_residual()
        history[-1] = rn / norm
    converged = rn <= target
    if not converged and warn:
        warnings.warn(
            f"multigrid stopped after {it} iterations at relative residual "
            f"{rn / norm:.3g} > tol={tol:.3g}",
            ConvergenceWarning,
            stacklevel=4,
        )
    structured = net.ndim <= 3
    if structured and F.n == net.size:  # y is 0 away from the unknowns
        phi = y.reshape(net.shape)
        phi += shift
    elif structured:
        phi = np.full(net.shape, shift)
        phi.reshape(shape_3d(net.shape))[F.box] += y
    else:
        phi = np.full(net.shape, shift)
        phi[net.unknown] += y
    np.copyto(phi, net.v_fixed, where=net.fixed)
    info = {
        "iterations": it,
        "history": history,
        "converged": converged,
        "levels": [F.n] if h is None else h.sizes,
        "workers": workers,
    }
    if window is not None:
        info["window_solves"] = local
    return phi, info


def _solve_window(net: Network, x0: np.ndarray, window, *, tol, floor, workers, norm):
    """``x0`` with the cells of ``window`` solved for, the rest held (to a
    share of the whole grid's absolute tolerance ``tol * norm``)."""
    lo, hi = window
    sub, where = window_network(net, x0, lo, hi)
    phi, _ = _solve(sub, tol=WINDOW_TOL_SHARE * tol, maxiter=WINDOW_MAXITER, x0=x0[where],
                    floor=None if floor is None else WINDOW_TOL_SHARE * floor, workers=workers,
                    norm=norm, warn=False)
    out = x0.copy()
    out[where] = phi
    return out
