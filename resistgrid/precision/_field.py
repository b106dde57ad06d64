"""The precision-robust field: :math:`\\ln u` beside the rounded potential."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
    """Per cell: the conductance of its edges into goal cells.

    Read at the goal cells' neighbours only, each cell's edges added axis
    by axis, the one from below and then the one from above, as a sum over
    the whole grid adds them (the values are the same to the bit).

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.network import build_network
    >>> net = build_network(rg.gallery.corridor(3))
    >>> goal_conductance(net).reshape(net.shape)[1].tolist()   # the goal at (1, 1)
    [1.0, 0.0, 1.0, 0.0, 0.0]
    """
    out = np.zeros(net.size)
    goals = np.flatnonzero(net.labels == GOAL)
    if goals.size == 0:
        return out
    coords = np.unravel_index(goals, net.shape)
    for a in range(net.ndim):
        n, ga, per = net.shape[a], net.g[a], net.periodic[a]
        stride = int(np.prod(net.shape[a + 1:], dtype=np.int64))
        k = coords[a]
        for below in (True, False):
            # below: the pair whose high cell is the goal (its low cell gains
            # the edge); otherwise the pair whose low cell is the goal
            j = k - 1 if below else k + 1
            ok = np.ones(k.size, bool) if per else (j >= 0) & (j < n)
            j = j % n
            pair = list(coords)
            pair[a] = j if below else k
            g = ga[tuple(c[ok] for c in pair)]
            cells = (goals + (j - k) * stride)[ok]
            live = g > 0
            out[cells[live]] += g[live]
    return out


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
