"""The precision-robust field: :math:`\\ln u` beside the rounded potential."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..connectivity._pairs import axis_slice, pair_views
from ..field import Field
from ..grid import GOAL
from ..network import Network
from ._levels import DEFAULT_THRESHOLD

__all__ = ["RobustField", "goal_conductance", "relative_residual"]


@dataclass(eq=False, repr=False)
class RobustField(Field):
    """A field that carries :math:`\\ln u` next to the (rounded) potential.

    Attributes
    ----------
    log_u : ndarray of float64
        :math:`\\ln u`, :math:`u = (V_{high} - \\phi)/(V_{high} - V_{low})`:
        0 at goals, :math:`-\\infty` at obstacles, sources and cells with no
        path to a goal, finite (however small :math:`u`) elsewhere.
    phi : ndarray of float64
        :math:`V_{high} - (V_{high} - V_{low})\\,u`, rounded to float64 as
        usual (so it is flat far from the goal; use ``log_u``).
    levels : int
        Number of solves: 1 with the extended scheme, one per level with
        the level scheme.
    level_sizes : list of int
        Unknowns of each level's solve.
    threshold : float
        The acceptance threshold of the level scheme.

    Streamlines, the current read-out and gradient sampling of
    :mod:`resistgrid.paths` use ``log_u`` whenever it is present.
    """

    log_u: np.ndarray | None = None
    levels: int = 1
    level_sizes: list = field(default_factory=list)
    threshold: float = DEFAULT_THRESHOLD

    @property
    def representation(self) -> str:
        return "log_u"

    @property
    def log10_u(self) -> np.ndarray:
        """:math:`\\log_{10} u` (-inf where u = 0)."""
        return self.log_u / np.log(10.0)

    def image(self, *, log: bool | None = None) -> tuple[np.ndarray, str]:
        """``log10 u`` at every goal-connected cell (the representation the
        robust paths descend); ``log=False`` gives the rounded ``phi``."""
        if log is False:
            return super().image(log=False)
        shown = np.where(np.isfinite(self.log_u) & (self.grid.labels == 0), self.log10_u, np.nan)
        return shown, "log10 u,  u = (V_high - phi) / (V_high - V_low)"

    @property
    def relative_residual(self) -> float:
        """Largest Kirchhoff residual at a goal-connected cell relative to the
        current through that node, evaluated in the log domain.

        At unknown :math:`i`, :math:`r_i = |a_{ii} - \\sum_j g_{ij}
        e^{\\ln u_j - \\ln u_i} - b_i e^{-\\ln u_i}| / a_{ii}`, with
        :math:`b_i` the conductance to goal nodes: zero for the exact
        :math:`u`, of order the float64 epsilon for a faithful one.
        """
        return relative_residual(self.network, self.log_u)

    def __repr__(self) -> str:
        lu = self.log10_u[np.isfinite(self.log_u)]
        lo = float(lu.min()) if lu.size else 0.0
        return (
            f"RobustField(shape={self.shape}, bc={self.bc!r}, levels={self.levels}, "
            f"min log10 u={lo:.1f}, floating={int(self.floating.sum())})"
        )


def goal_conductance(net: Network) -> np.ndarray:
    """Per cell: the conductance of its edges into goal cells."""
    goal = net.labels == GOAL
    out = np.zeros(net.shape)
    for a in range(net.ndim):
        ga = net.g[a]
        glo, ghi = pair_views(goal, a, net.periodic[a])
        to_lo = np.where(ghi & (ga > 0), ga, 0.0)   # the pair's low cell, a goal above it
        to_hi = np.where(glo & (ga > 0), ga, 0.0)
        if net.periodic[a]:
            out += to_lo
            out += np.roll(to_hi, 1, axis=a)
        else:
            out[axis_slice(net.ndim, a, slice(0, -1))] += to_lo
            out[axis_slice(net.ndim, a, slice(1, None))] += to_hi
    return out.ravel()


def relative_residual(net: Network, log_u: np.ndarray) -> float:
    A, _ = net.reduced_system()
    unk = net.unknown.ravel()
    L = np.asarray(log_u, dtype=np.float64).ravel()[unk]
    bg = goal_conductance(net)[unk]
    live = np.isfinite(L)
    if not live.any():
        return 0.0
    C = A.tocoo()
    off = C.row != C.col
    r, c, v = C.row[off], C.col[off], C.data[off]
    keep = live[r]
    r, c, v = r[keep], c[keep], v[keep]
    with np.errstate(invalid="ignore"):
        ratio = np.where(live[c], np.exp(L[c] - L[r]), 0.0)
    s = np.bincount(r, weights=-v * ratio, minlength=L.size)
    diag = A.diagonal()
    gterm = np.zeros_like(L)
    near = (bg > 0) & live
    gterm[near] = bg[near] * np.exp(-L[near])
    res = np.abs(diag - s - gterm) / diag
    return float(res[live].max())
