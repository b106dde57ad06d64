"""The two-link planar arm of Connolly & Grupen (1992) and its configuration space.

A revolute arm with joint angles ``q = (theta1, theta2)``: ``theta1`` is the
angle of link 1 from the workspace x axis, ``theta2`` the angle of link 2
relative to link 1.  Its configuration space is a torus, discretised as an
``N x N`` periodic :class:`~resistgrid.grid.Grid` (axis 0 is ``theta1``,
axis 1 is ``theta2``, each over ``[-pi, pi)``; the centre of cell ``i`` is
at ``theta = -pi + (i + 1/2) 2 pi / N``).  Workspace obstacles and goals are
closed axis-aligned rectangles ``(xmin, ymin, xmax, ymax)`` in metres.

The geometry is exact and vectorised: a configuration collides iff one of
its two link segments meets a rectangle (Liang-Barsky clipping), and a
safety margin uses the exact segment-rectangle distance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .exceptions import GridError
from .grid import FREE, GOAL, OBSTACLE, SOURCE, Grid

__all__ = [
    "ArmProblem",
    "Rect",
    "TwoLinkArm",
    "angles_to_index",
    "check_rects",
    "index_to_angles",
    "point_rect_distance",
    "problem_a",
    "problem_b",
    "problem_chair",
    "segment_rect_closest",
    "segment_hits_rect_scalar",
    "segment_rect_distance",
    "segments_hit_rects",
    "wrap_angle",
]

#: An axis-aligned workspace rectangle ``(xmin, ymin, xmax, ymax)`` in metres.
Rect = tuple[float, float, float, float]

TWO_PI = 2.0 * np.pi


# -- angles <-> cells ---------------------------------------------------------
def wrap_angle(theta: npt.ArrayLike) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``.

    >>> import numpy as np
    >>> from resistgrid.arm import wrap_angle
    >>> np.round(wrap_angle([np.pi, -np.pi, 3 * np.pi / 2]), 6).tolist()
    [-3.141593, -3.141593, -1.570796]
    """
    t = np.asarray(theta, dtype=np.float64)
    return (t + np.pi) % TWO_PI - np.pi


def angles_to_index(q: npt.ArrayLike, n: int | Sequence[int]) -> np.ndarray:
    """Continuous array-index coordinates of configurations (radians).

    The centre of cell ``i`` of an axis with ``n`` cells is at
    ``theta = -pi + (i + 0.5) * 2 pi / n``, so cell centres map to integers.
    Angles are wrapped first; the result lies in ``[-0.5, n - 0.5)``.

    >>> import numpy as np
    >>> from resistgrid.arm import angles_to_index
    >>> angles_to_index([-np.pi + np.pi / 8, 0.0], 8).tolist()
    [0.0, 3.5]
    """
    q = wrap_angle(q)
    nn = np.broadcast_to(np.asarray(n, dtype=np.float64), q.shape[-1:] if q.ndim else ())
    x = (q + np.pi) * nn / TWO_PI - 0.5
    return np.where(x >= nn - 0.5, x - nn, x)


def index_to_angles(idx: npt.ArrayLike, n: int | Sequence[int]) -> np.ndarray:
    """Configurations (radians, wrapped to ``[-pi, pi)``) of array-index coordinates."""
    idx = np.asarray(idx, dtype=np.float64)
    nn = np.broadcast_to(np.asarray(n, dtype=np.float64), idx.shape[-1:] if idx.ndim else ())
    return wrap_angle(-np.pi + (idx + 0.5) * TWO_PI / nn)


# -- rectangles -----------------------------------------------------------------
def check_rects(name: str, rects, *, allow_empty: bool = True) -> np.ndarray:
    """Validate rectangles; returns a float array of shape ``(R, 4)``.

    One rectangle may be given flat, ``(xmin, ymin, xmax, ymax)``.
    """
    if rects is None:
        rects = []
    try:
        arr = np.asarray(rects, dtype=np.float64)
    except (TypeError, ValueError):
        raise GridError(
            f"{name} must be rectangles (xmin, ymin, xmax, ymax); got {rects!r}"
        ) from None
    if arr.size == 0:
        if not allow_empty:
            raise GridError(f"{name} must hold at least one rectangle; got none")
        return np.zeros((0, 4))
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise GridError(
            f"{name} must be rectangles (xmin, ymin, xmax, ymax), shape (R, 4); "
            f"got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise GridError(f"{name} must be finite; got NaN or inf")
    bad = (arr[:, 2] < arr[:, 0]) | (arr[:, 3] < arr[:, 1])
    if bad.any():
        i = int(np.argmax(bad))
        raise GridError(
            f"{name}[{i}] must have xmin <= xmax and ymin <= ymax; got {tuple(arr[i].tolist())}"
        )
    return arr


def segments_hit_rects(p0: npt.ArrayLike, p1: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
    """Whether segments ``p0 -> p1`` meet closed rectangles (Liang-Barsky).

    Parameters
    ----------
    p0, p1 : array_like, shape ``(..., 2)``
        Segment end points.
    rects : array_like, shape ``(R, 4)``

    Returns
    -------
    bool ndarray, shape ``(..., R)``

    Notes
    -----
    The segment is :math:`p(t) = p_0 + t\\,d`, :math:`t \\in [0, 1]`.  Per
    axis the slab :math:`lo_k \\le p_k(t) \\le hi_k` is the interval between
    :math:`(lo_k - p_{0k})/d_k` and :math:`(hi_k - p_{0k})/d_k` (all of
    :math:`t` or none when :math:`d_k = 0`); the segment meets the box iff
    the intersection of both slab intervals with :math:`[0, 1]` is not empty.

    Examples
    --------
    >>> from resistgrid.arm import segments_hit_rects
    >>> segments_hit_rects([[0, 0], [0, 0]], [[2, 2], [2, 0]], [(1, 1.5, 3, 3)]).ravel().tolist()
    [True, False]
    """
    p0 = np.asarray(p0, dtype=np.float64)[..., None, :]
    p1 = np.asarray(p1, dtype=np.float64)[..., None, :]
    r = np.asarray(rects, dtype=np.float64)
    lo, hi = r[:, :2], r[:, 2:]
    d = p1 - p0
    tmin = np.zeros(np.broadcast_shapes(p0.shape, r[:, :2].shape)[:-1])
    tmax = np.ones_like(tmin)
    for k in range(2):
        dk = d[..., k]
        pk = p0[..., k]
        par = dk == 0.0
        safe = np.where(par, 1.0, dk)
        ta = (lo[:, k] - pk) / safe
        tb = (hi[:, k] - pk) / safe
        inside = (pk >= lo[:, k]) & (pk <= hi[:, k])
        t_enter = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        t_leave = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        tmin = np.maximum(tmin, t_enter)
        tmax = np.minimum(tmax, t_leave)
    return tmin <= tmax


def segment_hits_rect_scalar(x0: float, y0: float, x1: float, y1: float,
                             rect: Sequence[float]) -> bool:
    """:func:`segments_hit_rects` for one segment and one rectangle, in plain floats.

    The same Liang-Barsky test without array overhead, for control loops that
    test one configuration at a time.

    >>> from resistgrid.arm import segment_hits_rect_scalar
    >>> segment_hits_rect_scalar(0.0, 0.0, 2.0, 2.0, (1.0, 1.5, 3.0, 3.0))
    True
    """
    tmin, tmax = 0.0, 1.0
    for p, d, lo, hi in ((x0, x1 - x0, rect[0], rect[2]), (y0, y1 - y0, rect[1], rect[3])):
        if d == 0.0:
            if p < lo or p > hi:
                return False
            continue
        ta = (lo - p) / d
        tb = (hi - p) / d
        if ta > tb:
            ta, tb = tb, ta
        if ta > tmin:
            tmin = ta
        if tb < tmax:
            tmax = tb
        if tmin > tmax:
            return False
    return tmin <= tmax


def point_rect_distance(p: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
    """Euclidean distance from points ``(..., 2)`` to closed rectangles, ``(..., R)``."""
    p = np.asarray(p, dtype=np.float64)[..., None, :]
    r = np.asarray(rects, dtype=np.float64)
    gap = np.maximum(np.maximum(r[:, :2] - p, p - r[:, 2:]), 0.0)
    return np.hypot(gap[..., 0], gap[..., 1])


def _corners(rects: np.ndarray) -> np.ndarray:
    """The four corners of each rectangle, shape ``(R, 4, 2)``."""
    x0, y0, x1, y1 = rects.T
    return np.stack(
        [np.stack([x0, y0], -1), np.stack([x1, y0], -1),
         np.stack([x1, y1], -1), np.stack([x0, y1], -1)], axis=1
    )


def segment_rect_closest(p0: npt.ArrayLike, p1: npt.ArrayLike, rects: npt.ArrayLike):
    """Closest points between segments and closed rectangles.

    Parameters
    ----------
    p0, p1 : array_like, shape ``(..., 2)``
    rects : array_like, shape ``(R, 4)``

    Returns
    -------
    distance : ndarray ``(..., R)``
        0 where the segment meets the rectangle.
    t : ndarray ``(..., R)``
        Segment parameter in ``[0, 1]`` of the closest point on the segment.
    on_segment, on_rect : ndarray ``(..., R, 2)``
        The closest points (where they intersect, a point of the overlap).

    Notes
    -----
    For a segment and a convex polygon that do not meet, the distance is
    attained at an end point of the segment or at a corner of the polygon
    (the distance between two segments is attained at an end point of one
    of them), so six candidate pairs suffice: each end point clamped to the
    box, and each corner projected onto the segment.
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    r = np.asarray(rects, dtype=np.float64)
    lo, hi = r[:, :2], r[:, 2:]
    a = p0[..., None, :]
    b = p1[..., None, :]
    d = b - a
    dd = np.einsum("...k,...k->...", d, d)
    # candidates 0, 1: the segment's end points against the box
    ca = np.clip(a, lo, hi)
    cb = np.clip(b, lo, hi)
    # candidates 2..5: the corners against the segment
    cor = _corners(r)  # (R, 4, 2)
    rel = cor - a[..., None, :]
    safe_dd = np.where(dd > 0, dd, 1.0)[..., None]
    tc = np.clip(np.einsum("...ck,...k->...c", rel, d) / safe_dd, 0.0, 1.0)
    tc = np.where(dd[..., None] > 0, tc, 0.0)
    pc = a[..., None, :] + tc[..., None] * d[..., None, :]
    seg_pts = np.concatenate([np.broadcast_to(a, ca.shape)[..., None, :],
                              np.broadcast_to(b, cb.shape)[..., None, :], pc], axis=-2)
    box_pts = np.concatenate([ca[..., None, :], cb[..., None, :],
                              np.broadcast_to(cor, pc.shape)], axis=-2)
    ts = np.concatenate([np.zeros(tc.shape[:-1] + (1,)), np.ones(tc.shape[:-1] + (1,)), tc],
                        axis=-1)
    dist = np.linalg.norm(seg_pts - box_pts, axis=-1)
    k = np.argmin(dist, axis=-1)
    take = k[..., None]
    best = np.take_along_axis(dist, take, -1)[..., 0]
    t = np.take_along_axis(ts, take, -1)[..., 0]
    on_seg = np.take_along_axis(seg_pts, take[..., None], -2)[..., 0, :]
    on_box = np.take_along_axis(box_pts, take[..., None], -2)[..., 0, :]
    hit = segments_hit_rects(p0, p1, r)
    if hit.any():
        # a point of the overlap: the clipped segment's mid point
        mid = _clip_midpoint(a, d, lo, hi)
        tm = mid[1]
        pm = a + tm[..., None] * d
        best = np.where(hit, 0.0, best)
        t = np.where(hit, tm, t)
        on_seg = np.where(hit[..., None], pm, on_seg)
        on_box = np.where(hit[..., None], pm, on_box)
    return best, t, on_seg, on_box


def _clip_midpoint(a, d, lo, hi):
    """Liang-Barsky entry/exit parameters and their mid point (where they meet)."""
    tmin = np.zeros(np.broadcast_shapes(a.shape, lo.shape)[:-1])
    tmax = np.ones_like(tmin)
    for k in range(2):
        dk = d[..., k]
        par = dk == 0.0
        safe = np.where(par, 1.0, dk)
        ta = (lo[:, k] - a[..., k]) / safe
        tb = (hi[:, k] - a[..., k]) / safe
        tmin = np.where(par, tmin, np.maximum(tmin, np.minimum(ta, tb)))
        tmax = np.where(par, tmax, np.minimum(tmax, np.maximum(ta, tb)))
    return tmin, np.clip(0.5 * (tmin + tmax), 0.0, 1.0)


def segment_rect_distance(p0: npt.ArrayLike, p1: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
    """Exact distance between segments ``(..., 2)`` and closed rectangles, ``(..., R)``.

    >>> from resistgrid.arm import segment_rect_distance
    >>> segment_rect_distance([0, 0], [0, 2], [(1, 0, 2, 1)]).tolist()
    [1.0]
    """
    return segment_rect_closest(p0, p1, rects)[0]


# -- the arm --------------------------------------------------------------------
@dataclass(frozen=True)
class TwoLinkArm:
    """A planar revolute arm with two links.

    Parameters
    ----------
    l1, l2 : float
        Link lengths (m).
    base : (float, float)
        Workspace position of joint 1 (m).

    Notes
    -----
    With :math:`c_1 = \\cos\\theta_1`, :math:`c_{12} = \\cos(\\theta_1 +
    \\theta_2)` and so on, the elbow is at :math:`b + l_1 (c_1, s_1)`, the tip
    at :math:`b + l_1 (c_1, s_1) + l_2 (c_{12}, s_{12})`, and the tip
    Jacobian is

    .. math::

        J = \\begin{pmatrix} -l_1 s_1 - l_2 s_{12} & -l_2 s_{12} \\\\
                             l_1 c_1 + l_2 c_{12} & l_2 c_{12} \\end{pmatrix},
        \\qquad \\det J = l_1 l_2 \\sin\\theta_2,

    singular where :math:`\\sin\\theta_2 = 0` (arm stretched or folded).

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.arm import TwoLinkArm
    >>> arm = TwoLinkArm()
    >>> np.round(arm.tip([np.pi / 2, -np.pi / 2]), 12).tolist()
    [1.0, 1.0]
    """

    l1: float = 1.0
    l2: float = 1.0
    base: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for name in ("l1", "l2"):
            v = getattr(self, name)
            try:
                ok = np.isfinite(float(v)) and float(v) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise GridError(f"{name} must be a finite link length > 0 (m); got {v!r}")
            object.__setattr__(self, name, float(v))
        try:
            b = tuple(float(x) for x in self.base)
        except (TypeError, ValueError):
            b = ()
        if len(b) != 2 or not np.isfinite(b).all():
            raise GridError(f"base must be a finite workspace point (x, y); got {self.base!r}")
        object.__setattr__(self, "base", b)

    @property
    def reach(self) -> float:
        """Largest distance of the tip from the base, ``l1 + l2``."""
        return self.l1 + self.l2

    @staticmethod
    def _q(q) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        if q.shape[-1:] != (2,):
            raise GridError(f"q must have shape (..., 2) (theta1, theta2); got {q.shape}")
        return q

    def elbow(self, q: npt.ArrayLike) -> np.ndarray:
        """Workspace position of joint 2, shape ``(..., 2)``."""
        q = self._q(q)
        t1 = q[..., 0]
        return np.stack([self.base[0] + self.l1 * np.cos(t1),
                         self.base[1] + self.l1 * np.sin(t1)], axis=-1)

    def tip(self, q: npt.ArrayLike) -> np.ndarray:
        """Workspace position of the end effector, shape ``(..., 2)``."""
        q = self._q(q)
        t12 = q[..., 0] + q[..., 1]
        e = self.elbow(q)
        return e + self.l2 * np.stack([np.cos(t12), np.sin(t12)], axis=-1)

    def forward(self, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(elbow, tip)`` workspace positions."""
        return self.elbow(q), self.tip(q)

    def links(self, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(base, elbow, tip)`` arrays ``(..., 2)``: link 1 is base-elbow, link 2 elbow-tip."""
        e, t = self.forward(q)
        b = np.broadcast_to(np.asarray(self.base), e.shape)
        return b, e, t

    def jacobian(self, q: npt.ArrayLike) -> np.ndarray:
        """Tip Jacobian ``d tip / d q``, shape ``(..., 2, 2)``."""
        return self.point_jacobian(q, link=1, s=self.l2)

    def point_jacobian(self, q: npt.ArrayLike, *, link: int, s: npt.ArrayLike) -> np.ndarray:
        """Jacobian of a point on a link, ``(..., 2, 2)``.

        Parameters
        ----------
        q : array_like ``(..., 2)``
        link : {0, 1}
            0 for link 1 (base-elbow), 1 for link 2 (elbow-tip).
        s : float or array
            Distance of the point from the link's proximal joint (m).

        Notes
        -----
        A force :math:`f` at that point is felt as the joint torques
        :math:`\\tau = J_p^T f` (virtual work: :math:`\\tau \\cdot \\dot q =
        f \\cdot \\dot p`).
        """
        q = self._q(q)
        if link not in (0, 1):
            raise GridError(f"link must be 0 (link 1) or 1 (link 2); got {link!r}")
        s = np.asarray(s, dtype=np.float64)
        t1 = q[..., 0]
        t12 = t1 + q[..., 1]
        out = np.zeros(np.broadcast_shapes(q.shape[:-1], s.shape) + (2, 2))
        if link == 0:
            out[..., 0, 0] = -s * np.sin(t1)
            out[..., 1, 0] = s * np.cos(t1)
        else:
            out[..., 0, 0] = -self.l1 * np.sin(t1) - s * np.sin(t12)
            out[..., 1, 0] = self.l1 * np.cos(t1) + s * np.cos(t12)
            out[..., 0, 1] = -s * np.sin(t12)
            out[..., 1, 1] = s * np.cos(t12)
        return out

    def inverse(self, point: Sequence[float], *, elbow: str = "up") -> np.ndarray:
        """Joint angles that put the tip at ``point``.

        Parameters
        ----------
        point : (x, y)
        elbow : {"up", "down"}
            ``"up"``: ``theta2 >= 0`` ... the elbow on the left of base-tip;
            ``"down"``: ``theta2 <= 0``.

        Raises
        ------
        GridError
            If the point is out of reach.
        """
        if elbow not in ("up", "down"):
            raise GridError(f"elbow must be one of 'up', 'down'; got {elbow!r}")
        x, y = (np.asarray(point, dtype=np.float64) - np.asarray(self.base)).tolist()
        r2 = x * x + y * y
        c2 = (r2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        if not -1.0 - 1e-12 <= c2 <= 1.0 + 1e-12:
            raise GridError(
                f"point must be within reach ({abs(self.l1 - self.l2):g} <= |p - base| <= "
                f"{self.reach:g} m); got {tuple(point)} at {np.sqrt(r2):.4g} m"
            )
        t2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "down":
            t2 = -t2
        t1 = np.arctan2(y, x) - np.arctan2(self.l2 * np.sin(t2), self.l1 + self.l2 * np.cos(t2))
        return wrap_angle(np.array([t1, t2]))

    # -- collisions ---------------------------------------------------------
    def link_distances(self, q: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
        """Exact distance of each link to each rectangle, shape ``(..., 2, R)``."""
        b, e, t = self.links(q)
        r = check_rects("rects", rects)
        d1 = segment_rect_distance(b, e, r)
        d2 = segment_rect_distance(e, t, r)
        return np.stack([d1, d2], axis=-2)

    def collides(
        self, q: npt.ArrayLike, rects: npt.ArrayLike, *, margin: float = 0.0
    ) -> np.ndarray:
        """Whether the arm at ``q`` (``(..., 2)``) meets any rectangle (closed).

        With ``margin > 0``, whether a link comes within ``margin`` of one.

        >>> import numpy as np
        >>> from resistgrid.arm import TwoLinkArm
        >>> TwoLinkArm().collides([[0.0, 0.0], [np.pi, 0.0]], [(1.5, -0.1, 2.5, 0.1)]).tolist()
        [True, False]
        """
        r = check_rects("rects", rects)
        q = self._q(q)
        margin = _check_margin(margin)
        if r.shape[0] == 0:
            return np.zeros(q.shape[:-1], dtype=bool)
        b, e, t = self.links(q)
        if margin == 0.0:
            hit = segments_hit_rects(b, e, r) | segments_hit_rects(e, t, r)
        else:
            hit = (segment_rect_distance(b, e, r) <= margin) | (
                segment_rect_distance(e, t, r) <= margin
            )
        return hit.any(axis=-1)

    def tip_in(self, q: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
        """Whether the tip at ``q`` lies in any of the (closed) rectangles."""
        r = check_rects("rects", rects)
        p = self.tip(q)[..., None, :]
        inside = ((p >= r[:, :2]) & (p <= r[:, 2:])).all(axis=-1)
        return inside.any(axis=-1)

    # -- configuration space --------------------------------------------------
    def configurations(self, resolution: int | Sequence[int]) -> np.ndarray:
        """Cell-centre configurations of the c-space grid, shape ``(N1, N2, 2)``."""
        n1, n2 = _check_resolution(resolution)
        t1 = index_to_angles(np.arange(n1), n1)
        t2 = index_to_angles(np.arange(n2), n2)
        return np.stack(np.meshgrid(t1, t2, indexing="ij"), axis=-1)

    def cspace(
        self,
        obstacles=(),
        goal=None,
        *,
        resolution: int | Sequence[int] = 128,
        singular_sources: bool = False,
        margin: float = 0.0,
    ) -> Grid:
        """The configuration-space grid of a workspace of rectangles.

        Parameters
        ----------
        obstacles : sequence of (xmin, ymin, xmax, ymax)
            Closed workspace rectangles (m).
        goal : rectangle or sequence of rectangles
            Free configurations whose tip lies in one of them are goals.
        resolution : int or (int, int), keyword-only
            Cells per joint axis over ``[-pi, pi)``.
        singular_sources : bool, keyword-only
            Label the cells on the Jacobian singularities ``theta2 = 0`` and
            ``theta2 = -pi`` (``sin theta2 = 0``) ``SOURCE`` (the paper's
            "virtual obstacle"): held at the high rail under every boundary
            condition, so a Neumann solve on the torus has a rail to flow
            from, and paths keep the elbow on one side.
        margin : float, keyword-only
            Safety margin (m): a cell is an obstacle when a link comes within
            ``margin`` of a rectangle (exact distance).

        Returns
        -------
        Grid
            Periodic on both axes, spacing ``2 pi / N`` (radians), origin
            ``(-pi, -pi)``.

        Raises
        ------
        GridError
            On malformed rectangles or resolution, or when no goal cell is free.

        Notes
        -----
        Each cell is classified at its centre configuration
        :math:`\\theta_i = -\\pi + (i + \\tfrac12) 2\\pi/N`.  A cell is an
        obstacle iff a link segment at that configuration meets a closed
        rectangle (or comes within ``margin``).  A singular cell that is an
        obstacle stays an obstacle; a goal cell stays a goal.

        Examples
        --------
        >>> from resistgrid.arm import TwoLinkArm
        >>> g = TwoLinkArm().cspace([(0.8, -0.4, 1.3, 0.3)], (0.8, 0.5, 1.2, 0.8),
        ...                         resolution=32)
        >>> g.shape, g.periodic, g.counts()["goal"] > 0
        ((32, 32), (True, True), True)
        """
        n1, n2 = _check_resolution(resolution)
        margin = _check_margin(margin)
        obs = check_rects("obstacles", obstacles)
        goals = check_rects("goal", goal)
        q = self.configurations((n1, n2))
        blocked = self.collides(q, obs, margin=margin)
        labels = np.where(blocked, OBSTACLE, FREE).astype(np.int8)
        if singular_sources:
            sing = np.zeros((n1, n2), dtype=bool)
            for theta in (0.0, -np.pi):
                j = int(np.floor((theta + np.pi) * n2 / TWO_PI)) % n2
                sing[:, j] = True
            labels[sing & ~blocked] = SOURCE
        if goals.shape[0]:
            at_goal = self.tip_in(q, goals) & ~blocked
            labels[at_goal] = GOAL
            if not at_goal.any():
                raise GridError(
                    "goal: no collision-free configuration puts the tip in the goal "
                    f"rectangle(s) at resolution {(n1, n2)}; got {goals.tolist()}"
                )
        return Grid(labels, periodic=True, spacing=(TWO_PI / n1, TWO_PI / n2),
                    origin=(-np.pi, -np.pi))


def _check_resolution(resolution) -> tuple[int, int]:
    vals = (resolution, resolution) if np.ndim(resolution) == 0 else tuple(resolution)
    out = []
    for v in vals:
        if isinstance(v, bool) or not float(v).is_integer() or int(v) < 4:
            raise GridError(f"resolution must be an integer >= 4 (cells per joint); got {v!r}")
        out.append(int(v))
    if len(out) != 2:
        raise GridError(f"resolution must be one int or two (theta1, theta2); got {resolution!r}")
    return out[0], out[1]


def _check_margin(margin) -> float:
    try:
        m = float(margin)
    except (TypeError, ValueError):
        raise GridError(f"margin must be a distance >= 0 (m); got {margin!r}") from None
    if not np.isfinite(m) or m < 0:
        raise GridError(f"margin must be a finite distance >= 0 (m); got {margin!r}")
    return m


# -- gallery problems ---------------------------------------------------------------
@dataclass(frozen=True)
class ArmProblem:
    """A two-link arm scenario: workspace, goals and suggested starts.

    Attributes
    ----------
    name : str
    arm : TwoLinkArm
    obstacles, goals : tuple of Rect
        Known workspace obstacles and goal rectangles (m).
    starts : tuple of (theta1, theta2)
        Start configurations (radians) that have a path to a goal.
    no_path_starts : tuple of (theta1, theta2)
        Start configurations isolated from every goal.
    unexpected : tuple of Rect
        Obstacles present in the workspace but not in the map, for control runs.
    control_start : (theta1, theta2) or None
        The start of the control runs.
    singular_sources : bool
        Whether :meth:`cspace` places the virtual obstacles at ``sin theta2 = 0``.
    description : str
    """

    name: str
    arm: TwoLinkArm
    obstacles: tuple
    goals: tuple
    starts: tuple = ()
    no_path_starts: tuple = ()
    unexpected: tuple = ()
    control_start: tuple | None = None
    singular_sources: bool = True
    description: str = field(default="", repr=False)

    def cspace(self, resolution: int = 128, *, margin: float = 0.0,
               obstacles=None) -> Grid:
        """The c-space grid of the known obstacles (or of ``obstacles`` if given)."""
        obs = self.obstacles if obstacles is None else obstacles
        return self.arm.cspace(obs, self.goals, resolution=resolution,
                               singular_sources=self.singular_sources, margin=margin)

    @property
    def all_obstacles(self) -> np.ndarray:
        """Known and unexpected obstacles together, shape ``(R, 4)``: the real workspace."""
        return np.concatenate([check_rects("obstacles", self.obstacles),
                               check_rects("unexpected", self.unexpected)])


def problem_a(*, two_goals: bool = False) -> ArmProblem:
    """Problem A: a box beside a unit two-link arm, a smaller goal just above it.

    Both links are 1 m, the base at the origin.  The obstacle
    ``(1.2, -0.9, 1.7, 0.3)`` stands to the right of the base, within reach
    of link 2 only, and the goal ``(1.15, 0.45, 1.55, 0.8)`` sits just above
    it.  In c-space the box is a slanted blob with the goal cells on its rim,
    so streamlines from most starts have to pass the obstacle closely: the
    Dirichlet field keeps them clear of it, the Neumann field lets them graze.
    The unexpected obstacle of the control runs, a post
    ``(-1.05, 0.85, -0.75, 1.15)`` up and to the left of the base, stands in
    the way of the tip on the streamline from
    :attr:`ArmProblem.control_start` ``(-2.2, 0.6)``.  With ``two_goals=True`` a second goal
    ``(-1.45, 0.55, -1.05, 0.95)`` is added on the left (the paper's
    several-goal figures).

    The virtual obstacles at the singularities are on (``singular_sources``),
    which splits the torus into the half ``0 < theta2 < pi`` and the half
    ``-pi < theta2 < 0``; both halves reach the goal.

    At resolutions below about 96 cells per joint the upper goal region is
    pinched into a pocket that touches only obstacles, and a Neumann solve
    warns that it is flat (:class:`~resistgrid.exceptions.FlatFieldWarning`).

    >>> from resistgrid.arm import problem_a
    >>> p = problem_a()
    >>> p.name, len(p.obstacles), len(p.goals), len(p.starts) > 0
    ('A', 1, 1, True)
    """
    goals = [(1.15, 0.45, 1.55, 0.8)]
    starts = [(-2.5, 1.5), (2.4, 1.9), (-1.2, -1.4), (2.6, -1.0), (-0.5, -2.6), (-2.0, 0.5)]
    if two_goals:
        goals.append((-1.45, 0.55, -1.05, 0.95))
        starts = [(-2.5, 1.5), (0.5, -2.8), (-1.0, -0.8)]
    return ArmProblem(
        name="A" if not two_goals else "A (two goals)",
        arm=TwoLinkArm(1.0, 1.0),
        obstacles=((1.2, -0.9, 1.7, 0.3),),
        goals=tuple(goals),
        starts=tuple(starts),
        unexpected=((-1.05, 0.85, -0.75, 1.15),),
        control_start=(-2.2, 0.6),
        description="a box beside the arm, a smaller goal just above it",
    )


def problem_b() -> ArmProblem:
    """Problem B: two goals, two obstacles, and configurations cut off from both.

    Two bars ``(0.2, 0.3, 1.6, 0.5)`` and ``(-1.6, 0.3, -0.2, 0.5)`` either
    side of the base block link 1 over ``18 deg <~ theta1 <~ 68 deg`` and
    ``112 deg <~ theta1 <~ 162 deg`` whatever ``theta2`` is: two walls across
    the torus.  The arm pointing up between them (``theta1`` near 90 deg)
    keeps its tip above ``y = -0.07`` m and can never reach the goals
    ``(-1.3, -1.1, -0.9, -0.7)`` and ``(0.9, -1.1, 1.3, -0.7)`` below the
    base: :attr:`no_path_starts` lie there.

    >>> from resistgrid.arm import problem_b
    >>> p = problem_b()
    >>> len(p.obstacles), len(p.goals), len(p.no_path_starts)
    (2, 2, 2)
    """
    return ArmProblem(
        name="B",
        arm=TwoLinkArm(1.0, 1.0),
        obstacles=((0.2, 0.3, 1.6, 0.5), (-1.6, 0.3, -0.2, 0.5)),
        goals=((-1.3, -1.1, -0.9, -0.7), (0.9, -1.1, 1.3, -0.7)),
        starts=((-0.6, -2.8), (-2.2, 2.8)),
        no_path_starts=((np.pi / 2, 0.7), (1.45, -1.2)),
        unexpected=(),
        control_start=None,
        description="two goals, two obstacles; configurations isolated from both goals",
    )


def problem_chair() -> ArmProblem:
    """The paper's "Problem 2": a chair-like obstacle and a goal on its seat.

    The chair faces the arm: back ``(1.3, -1.2, 1.4, 0.0)``, seat
    ``(0.7, -0.7, 1.4, -0.6)``, front leg ``(0.7, -1.2, 0.8, -0.7)``; the goal
    ``(0.85, -0.55, 1.2, -0.35)`` lies on the seat.  From
    :attr:`ArmProblem.control_start` ``(1.9, 0.6)`` (the arm up and to the
    left) the streamline swings the arm down round the left and in over the
    seat.  The unexpected box ``(-0.95, -1.4, -0.55, -0.95)`` below-left of
    the base is met by link 2, not by the end effector: the link slides over
    its top (the paper's figure 18).

    >>> from resistgrid.arm import problem_chair
    >>> p = problem_chair()
    >>> len(p.obstacles), p.control_start
    (3, (1.9, 0.6))
    """
    return ArmProblem(
        name="chair",
        arm=TwoLinkArm(1.0, 1.0),
        obstacles=((1.3, -1.2, 1.4, 0.0), (0.7, -0.7, 1.4, -0.6), (0.7, -1.2, 0.8, -0.7)),
        goals=((0.85, -0.55, 1.2, -0.35),),
        starts=((1.9, 0.6), (-2.6, 1.2), (2.6, -1.5)),
        unexpected=((-0.95, -1.4, -0.55, -0.95),),
        control_start=(1.9, 0.6),
        description="a chair-like obstacle, the goal on its seat",
    )
