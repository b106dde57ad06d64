"""The face representation of a field: descent velocities across every cell face.

Per cell and axis, the descent velocity across the low and the high face is
the potential difference across that resistor (0 where the edge is open);
for a precision-robust field, the relative difference of ``u`` seen from the
cell.  Every path follower reads a field through these faces.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..connectivity import goal_connected
from ..connectivity._pairs import axis_slice, pair_views
from ..grid import GOAL, OBSTACLE, SOURCE
from ..network import Network

if TYPE_CHECKING:  # pragma: no cover
    from ..field import Field

__all__ = ["NOISE", "Faces", "descent_faces", "descent_network", "field_cache", "has_descent"]


@dataclass(frozen=True, eq=False)
class Faces:
    """Descent velocities across the faces of every cell (flattened, C order).

    ``vplus[a, i]`` / ``vminus[a, i]``: the component along ``+e_a`` of the
    descent velocity on the high / low face of cell ``i``, in potential
    difference units (0 on open edges).  ``representation`` says whether
    they are plain differences of ``phi`` or relative differences of ``u``.

    Both are views of ``values``, one row of ``2 ndim`` per cell (its low
    faces, then its high ones): a walk reads a cell's faces from one or two
    cache lines instead of ``2 ndim`` places far apart.
    """

    values: np.ndarray
    shape: np.ndarray
    strides: np.ndarray
    periodic: np.ndarray
    spacing: np.ndarray
    goal: np.ndarray
    blocked: np.ndarray
    connected: np.ndarray
    representation: str

    @property
    def vplus(self) -> np.ndarray:
        """The high faces, shape ``(ndim, size)`` (a view of ``values``)."""
        return self.values[:, self.shape.shape[0]:].T

    @property
    def vminus(self) -> np.ndarray:
        """The low faces, shape ``(ndim, size)`` (a view of ``values``)."""
        return self.values[:, :self.shape.shape[0]].T


def _interleave(vminus, vplus):
    """``values`` of :class:`Faces` from (ndim, size) arrays of the low and
    the high faces (allocated by numpy, whose large arrays ask the kernel for
    huge pages: allocated inside the compiled loop, the same interleave took
    54 ms on rooms 96^3 instead of 9 ms)."""
    nd, size = vminus.shape
    out = np.empty((size, 2 * nd))
    _interleave_into(np.ascontiguousarray(vminus), np.ascontiguousarray(vplus), out)
    return out


@njit(cache=True, nogil=True)
def _interleave_into(vminus, vplus, out):  # pragma: no cover - compiled
    nd, size = vminus.shape
    for i in range(size):
        for a in range(nd):
            out[i, a] = vminus[a, i]
            out[i, nd + a] = vplus[a, i]


_FACE_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def field_cache(fld) -> dict:
    """What the paths keep about one field (its faces per representation,
    its currents, its robust companion), dropped with the field."""
    return _FACE_CACHE.setdefault(fld, {})


#: Potential differences below this fraction of the rail voltages are rounding noise.
NOISE = 1e-13


def _conducts(net: Network) -> tuple[list[np.ndarray], list]:
    """Per axis, pair masks of conducting edges and (lo, hi) wall masks."""
    pairs = [ga > 0 for ga in net.g]
    walls = []
    for a in range(net.ndim):
        w = net.g_wall[a]
        walls.append(None if w is None else (w[0] > 0, w[1] > 0))
    return pairs, walls


def _faces_from_differences(diff_pairs, wall_lo, wall_hi, shape, periodic):
    """Assemble (vplus, vminus) of shape (ndim, *shape) from per-pair descent
    differences along each axis plus the wall faces of non-periodic axes."""
    nd = len(shape)
    vplus = np.zeros((nd,) + tuple(shape))
    vminus = np.zeros((nd,) + tuple(shape))
    for a in range(nd):
        d = diff_pairs[a]
        if periodic[a]:
            vplus[a] = d
            vminus[a] = np.roll(d, 1, axis=a)
        else:
            vplus[a][axis_slice(nd, a, slice(0, -1))] = d
            vminus[a][axis_slice(nd, a, slice(1, None))] = d
            vplus[a][axis_slice(nd, a, slice(-1, None))] = wall_hi[a]
            vminus[a][axis_slice(nd, a, slice(0, 1))] = wall_lo[a]
    return vplus, vminus


def _phi_faces(phi: np.ndarray, net: Network, sign: float):
    """Descent differences of a potential: ``sign * (phi_i - phi_{i+1})``."""
    pairs, walls = _conducts(net)
    nd = phi.ndim
    diffs, wlo, whi = [], [], []
    for a in range(nd):
        lo, hi = pair_views(phi, a, net.periodic[a])
        diffs.append(np.where(pairs[a], sign * (lo - hi), 0.0))
        if walls[a] is None:
            wlo.append(None)
            whi.append(None)
            continue
        first = phi[axis_slice(nd, a, slice(0, 1))]
        last = phi[axis_slice(nd, a, slice(-1, None))]
        wlo.append(np.where(walls[a][0], sign * (net.v_wall - first), 0.0))
        whi.append(np.where(walls[a][1], sign * (last - net.v_wall), 0.0))
    return _faces_from_differences(diffs, wlo, whi, phi.shape, net.periodic)


def _log_faces(log_u: np.ndarray, net: Network):
    """Relative descent velocities of ``u`` seen from each cell:
    ``(u_j - u_i) / u_i = expm1(log u_j - log u_i)`` towards neighbour ``j``.

    Obstacles, sources and the wall have ``u = 0`` (relative value -1); cells
    with ``u = 0`` themselves carry no velocity.
    """
    pairs, walls = _conducts(net)
    nd = log_u.ndim
    shape = log_u.shape
    vplus = np.zeros((nd,) + shape)
    vminus = np.zeros((nd,) + shape)
    live = np.isfinite(log_u)
    his, los = [], []
    with np.errstate(invalid="ignore"):
        for a in range(nd):
            per = net.periodic[a]
            nb_hi = np.roll(log_u, -1, axis=a)
            nb_lo = np.roll(log_u, 1, axis=a)
            c_hi = np.zeros(shape, dtype=bool)
            c_lo = np.zeros(shape, dtype=bool)
            if per:
                c_hi[...] = pairs[a]
                c_lo[...] = np.roll(pairs[a], 1, axis=a)
            else:
                c_hi[axis_slice(nd, a, slice(0, -1))] = pairs[a]
                c_lo[axis_slice(nd, a, slice(1, None))] = pairs[a]
                nb_hi[axis_slice(nd, a, slice(-1, None))] = -np.inf
                nb_lo[axis_slice(nd, a, slice(0, 1))] = -np.inf
                if walls[a] is not None:
                    c_lo[axis_slice(nd, a, slice(0, 1))] = walls[a][0]
                    c_hi[axis_slice(nd, a, slice(-1, None))] = walls[a][1]
            vp = np.expm1(nb_hi - log_u)
            vm = -np.expm1(nb_lo - log_u)
            vplus[a] = np.where(c_hi & live, vp, 0.0)
            vminus[a] = np.where(c_lo & live, vm, 0.0)
            his.append(np.where(c_hi, nb_hi, -np.inf))
            los.append(np.where(c_lo, nb_lo, -np.inf))
    # a source (u = 0) has only outflow, u_j - 0; scale it by its largest neighbour
    src = net.labels == SOURCE
    if src.any():
        top = np.max([*his, *los], axis=0)
        ok = src & np.isfinite(top)
        with np.errstate(invalid="ignore", over="ignore"):
            for a in range(nd):
                vplus[a] = np.where(ok, np.exp(his[a] - top), vplus[a])
                vminus[a] = np.where(ok, -np.exp(los[a] - top), vminus[a])
    return vplus, vminus


def descent_network(fld) -> Network:
    """The network whose edges the streamline may cross (Neumann for a blend:
    its open edges are the obstacle faces; conducting free edges agree)."""
    return fld.neumann.network if fld.is_blend else fld.network


def _blend_faces(fld, representation: str, sign: float):
    """(vplus, vminus) of a k-blend of two circuits; ``"blend_log"``: the
    Dirichlet part in the relative form where the Neumann part is still."""
    net = fld.network
    k = fld.k
    dp, dm = _phi_faces(fld.dirichlet.phi, fld.dirichlet.network, sign)
    npl, nm = _phi_faces(fld.neumann.phi, fld.neumann.network, sign)
    vplus, vminus = k * dp + (1 - k) * npl, k * dm + (1 - k) * nm
    if representation != "blend_log":
        return vplus, vminus
    # where the Neumann circuit carries no current (dead ends; everywhere for
    # k = 1) the descent is the Dirichlet part's alone: take it in the
    # relative form.  Neumann differences at the rounding level of the rails
    # count as no current.
    tol = NOISE * max(abs(net.high), abs(net.low), abs(net.high - net.low))
    npl = np.where(np.abs(npl) <= tol, 0.0, npl)
    nm = np.where(np.abs(nm) <= tol, 0.0, nm)
    vplus, vminus = k * dp + (1 - k) * npl, k * dm + (1 - k) * nm
    rob = fld.robust_dirichlet
    rp, rm = _log_faces(np.asarray(rob.log_u, dtype=np.float64), rob.network)
    shape = tuple(fld.phi.shape)
    still = ((npl == 0) & (nm == 0)).all(axis=0) if k < 1 else np.ones(shape, bool)
    return np.where(still, rp, vplus), np.where(still, rm, vminus)


def _build_faces(fld, representation: str) -> Faces:
    net = fld.network
    shape = tuple(fld.phi.shape)
    sign = 1.0 if net.high >= net.low else -1.0
    if representation == "log_u":
        vplus, vminus = _log_faces(np.asarray(fld.log_u, dtype=np.float64), net)
    elif fld.is_blend:
        vplus, vminus = _blend_faces(fld, representation, sign)
    else:
        vplus, vminus = _phi_faces(fld.phi, net, sign)
    labels = fld.grid.labels
    nd = len(shape)
    strides = np.array([int(np.prod(shape[a + 1 :])) for a in range(nd)], dtype=np.int64)
    return Faces(
        values=_interleave(vminus.reshape(nd, -1), vplus.reshape(nd, -1)),
        shape=np.array(shape, dtype=np.int64),
        strides=strides,
        periodic=np.array(fld.grid.periodic, dtype=np.bool_),
        spacing=np.array(fld.grid.spacing, dtype=np.float64),
        goal=(labels == GOAL).ravel(),
        blocked=((labels == OBSTACLE) | (labels == SOURCE)).ravel(),
        connected=goal_connected(descent_network(fld)).ravel(),
        representation=representation,
    )


def descent_faces(fld: Field, *, representation: str | None = None) -> Faces:
    """The (cached) face velocities of a field, see the module notes."""
    rep = representation or fld.representation
    per_field = field_cache(fld)
    if rep not in per_field:
        per_field[rep] = _build_faces(fld, rep)
    return per_field[rep]


def has_descent(fld: Field, *, representation: str | None = None) -> np.ndarray:
    """Cells with at least one face that leads strictly downhill.

    In exact arithmetic every goal-connected free cell of a harmonic field
    has one (the discrete maximum principle); in floating point a Dirichlet
    potential loses it where ``phi`` rounds to the high rail.

    Examples
    --------
    >>> import resistgrid as rg
    >>> f = rg.solve(rg.gallery.corridor(60), method="direct")
    >>> bool(rg.paths.has_descent(f)[1, 50])   # phi == 1.0 exactly there
    False
    """
    fc = descent_faces(fld, representation=representation)
    out = ((fc.vplus > 0) | (fc.vminus < 0)).any(axis=0)
    return out.reshape(tuple(fc.shape))
