"""A planar revolute arm with any number of links: kinematics and collisions.

Joint ``k`` turns link ``k`` by ``theta_k`` relative to link ``k - 1`` (link 0
relative to the workspace x axis), so the absolute angle of link ``k`` is
``phi_k = theta_0 + ... + theta_k``.  The links are the segments between
consecutive joints; a configuration collides iff one of them meets a closed
workspace rectangle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .._validation import check_integer, check_positive
from ..exceptions import ParameterError, SolverError
from ..grid import Grid
from ._angles import wrap_angle
from ._chain import chain_joints, check_base, check_lengths, check_point
from ._cspace import cell_configurations, cspace_grid
from ._geometry import check_margin, check_rects, segment_rect_distance, segments_hit_rects

__all__ = ["PlanarArm"]


class PlanarArm:
    """A planar arm of revolute joints, each angle relative to the previous link.

    Parameters
    ----------
    lengths : sequence of float
        Link lengths (m), from the base out; one link per joint.
    base : (float, float)
        Workspace position of joint 0 (m).

    Attributes
    ----------
    lengths : tuple of float
    base : (float, float)

    Raises
    ------
    ParameterError
        If ``lengths`` is empty or holds a length that is not a finite
        number > 0, or ``base`` is not a finite point.

    Notes
    -----
    With absolute link angles :math:`\\varphi_k = \\sum_{j \\le k} \\theta_j`
    the joints are :math:`p_0 = b` and :math:`p_{k+1} = p_k + l_k (\\cos
    \\varphi_k, \\sin\\varphi_k)`; the tip is :math:`p_n`, so
    :math:`\\lVert p_n - b\\rVert \\le \\sum_k l_k` (the triangle inequality).
    Joint :math:`j` turns every link from :math:`j` on about :math:`p_j`, so
    column :math:`j` of the Jacobian of a point :math:`p` on link :math:`m
    \\ge j` is the perpendicular of its lever arm,

    .. math::

        \\frac{\\partial p}{\\partial \\theta_j} = \\begin{pmatrix}
        -(p - p_j)_y \\\\ (p - p_j)_x \\end{pmatrix}
        = \\sum_{k=j}^{m} w_k \\begin{pmatrix} -\\sin\\varphi_k \\\\
        \\cos\\varphi_k \\end{pmatrix},

    with :math:`w_k = l_k` for :math:`k < m` and :math:`w_m = s`, the
    point's distance from :math:`p_m`; columns :math:`j > m` are zero.  The
    tip Jacobian (:math:`m = n - 1`, :math:`s = l_{n-1}`) loses rank exactly
    where every link is aligned with the previous one
    (:math:`\\sin\\theta_k = 0` for :math:`k \\ge 1`).  The configuration space
    is the n-torus :math:`[-\\pi, \\pi)^n`.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.arm import PlanarArm
    >>> arm = PlanarArm([1.0, 1.0, 0.5])
    >>> np.round(arm.tip([0.0, np.pi / 2, np.pi / 2]), 12).tolist()
    [0.5, 1.0]
    >>> arm.joints(np.zeros((4, 3))).shape   # base, two joints and the tip of each
    (4, 4, 2)
    >>> arm.jacobian([0.0, 0.0, 0.0])[1].tolist()   # d tip_y / d theta_j, stretched
    [2.5, 1.5, 0.5]
    """

    def __init__(self, lengths: Sequence[float], base: Sequence[float] = (0.0, 0.0)):
        self._freeze(check_lengths(lengths), check_base(base))

    def _freeze(self, lengths: tuple[float, ...], base: tuple[float, float]) -> None:
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "base", base)

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable; cannot set {name!r}")

    def __delattr__(self, name):
        raise AttributeError(f"{type(self).__name__} is immutable; cannot delete {name!r}")

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return (self.lengths, self.base) == (other.lengths, other.base)

    def __hash__(self):
        return hash((type(self).__name__, self.lengths, self.base))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(lengths={self.lengths!r}, base={self.base!r})"

    @property
    def n_joints(self) -> int:
        """The number of joints (and links), the c-space's dimension."""
        return len(self.lengths)

    @property
    def reach(self) -> float:
        """Largest distance of the tip from the base, the sum of the lengths."""
        return math.fsum(self.lengths)

    def _q0(self, q0) -> np.ndarray:
        """One configuration of finite angles, the start of :meth:`inverse`."""
        q0 = self._q(q0)
        if q0.shape != (self.n_joints,) or not np.isfinite(q0).all():
            raise ParameterError(f"q0 must be {self.n_joints} finite angles (rad); got "
                                 f"{q0.tolist()!r}")
        return q0

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        n = self.n_joints
        if q.shape[-1:] != (n,):
            raise ParameterError(
                f"q must have shape (..., {n}) (one angle per joint, rad); got {q.shape}")
        return q

    # -- kinematics ---------------------------------------------------------------
    def joints(self, q: npt.ArrayLike) -> np.ndarray:
        """Workspace positions of the base, every joint and the tip, ``(..., n + 1, 2)``.

        Row 0 is the base, row ``k`` joint ``k`` (the proximal end of link
        ``k``), row ``n`` the tip.
        """
        return chain_joints(self.base, self.lengths, self._q(q))

    def tip(self, q: npt.ArrayLike) -> np.ndarray:
        """Workspace position of the end effector, shape ``(..., 2)``."""
        return np.ascontiguousarray(self.joints(q)[..., -1, :])

    def links(self, q: npt.ArrayLike) -> tuple[np.ndarray, ...]:
        """The ``n + 1`` joint positions as a tuple of ``(..., 2)`` arrays.

        Link ``k`` is the segment from entry ``k`` to entry ``k + 1``; entry
        0 is the base, the last the tip.
        """
        p = self.joints(q)
        return tuple(np.ascontiguousarray(p[..., k, :]) for k in range(p.shape[-2]))

    def jacobian(self, q: npt.ArrayLike) -> np.ndarray:
        """Tip Jacobian ``d tip / d q``, shape ``(..., 2, n)``."""
        return self.point_jacobian(q, link=self.n_joints - 1, s=self.lengths[-1])

    def _check_link(self, link) -> int:
        n = self.n_joints
        whole = isinstance(link, (int, np.integer)) and not isinstance(link, (bool, np.bool_))
        if not whole or not 0 <= link < n:
            raise ParameterError(
                f"link must be an integer in [0, {n - 1}] (0 is the link at the base); "
                f"got {link!r}")
        return int(link)

    def point_jacobian(self, q: npt.ArrayLike, *, link: int, s: npt.ArrayLike) -> np.ndarray:
        """Jacobian of a point on a link, ``(..., 2, n)``.

        Parameters
        ----------
        q : array_like ``(..., n)``
        link : int, keyword-only
            The link the point lies on, 0 at the base.
        s : float or array, keyword-only
            Distance of the point from the link's proximal joint (m).

        Notes
        -----
        See the class Notes for the columns.  A force :math:`f` at that point
        is felt as the joint torques :math:`\\tau = J_p^T f` (virtual work:
        :math:`\\tau \\cdot \\dot q = f \\cdot \\dot p`).

        Examples
        --------
        >>> from resistgrid.arm import PlanarArm
        >>> J = PlanarArm([1.0, 2.0, 3.0]).point_jacobian([0.0, 0.0, 0.0], link=1, s=0.5)
        >>> J.shape, J[1].tolist()   # joint 2 does not move a point on link 1
        ((2, 3), [1.5, 0.5, 0.0])
        """
        q = self._q(q)
        m = self._check_link(link)
        s = np.asarray(s, dtype=np.float64)
        n = self.n_joints
        phi = np.cumsum(q, axis=-1)
        lead = np.broadcast_shapes(q.shape[:-1], s.shape)
        w = np.broadcast_to(np.asarray(self.lengths), lead + (n,)).copy()
        w[..., m] = s
        on = np.arange(n) <= m  # the links that carry the point
        terms = np.stack([np.where(on, w * -np.sin(phi), 0.0),
                          np.where(on, w * np.cos(phi), 0.0)], axis=-2)  # (..., 2, n)
        # column j sums the terms of links j .. m: a cumulative sum from the point in
        return np.ascontiguousarray(np.flip(np.cumsum(np.flip(terms, axis=-1), axis=-1), axis=-1))

    @property
    def inner_reach(self) -> float:
        """Smallest distance of the tip from the base: ``max(0, 2 l_max - sum l)``."""
        return max(0.0, 2.0 * max(self.lengths) - self.reach)

    def inverse(self, point: Sequence[float], *, q0: npt.ArrayLike | None = None,
                tol: float = 1e-12, maxiter: int = 500) -> np.ndarray:
        """Joint angles that put the tip at ``point``.

        Parameters
        ----------
        point : (x, y)
            Workspace target (m), within the annulus
            :attr:`inner_reach` ``<= |point - base| <=`` :attr:`reach`.
        q0 : array_like of n angles, optional, keyword-only
            Start of the iteration (rad); the answer is the solution it
            reaches, near ``q0`` where the target is near ``tip(q0)``.  By
            default each joint after the first bends by ``pi / (n + 1)``,
            the first points the arm at the target.
        tol : float, keyword-only
            Distance of the tip from the target to stop at, relative to
            :attr:`reach`.
        maxiter : int, keyword-only
            Iterations per start.

        Returns
        -------
        ndarray, shape (n,)
            Angles wrapped into ``[-pi, pi)``.

        Raises
        ------
        ParameterError
            If ``point`` is not a finite point within reach, or on malformed
            options.
        SolverError
            If the iteration does not reach the target from ``q0`` or from
            eight seeded random starts after it.

        Notes
        -----
        With more than two joints the arm is redundant: every target inside
        the annulus is reached by a family of configurations.  The iteration
        is damped least squares (Levenberg-Marquardt) on the tip error
        :math:`e = p - \\mathrm{tip}(q)`,

        .. math::

            \\Delta q = J^T (J J^T + \\lambda^2 I)^{-1} e ,

        a step kept only where it shortens :math:`\\lVert e\\rVert`, with
        :math:`\\lambda` (m) divided by 3 after a kept step and multiplied by
        10 after a refused one: the least-norm Gauss-Newton step away from
        singular configurations, a short gradient step near them (where
        :math:`J` loses rank).  On the annulus' rims (within ``tol``) the
        configuration is unique and singular, and is returned directly: every
        link along the target's direction on the outer rim; on the inner
        rim, the longest link along it and the others against it.

        Examples
        --------
        >>> import numpy as np
        >>> from resistgrid.arm import PlanarArm
        >>> arm = PlanarArm([1.0, 1.0, 0.5])
        >>> q = arm.inverse((1.2, 0.9))
        >>> np.round(arm.tip(q), 10).tolist()
        [1.2, 0.9]
        >>> q_near = arm.inverse((1.2, 0.95), q0=q)        # a small move, a small change
        >>> bool(np.abs(q_near - q).max() < 0.2)
        True
        """
        target = check_point("point", point)
        tol = check_positive("tol", tol)
        maxiter = check_integer("maxiter", maxiter, minimum=1)
        n = self.n_joints
        d = math.dist(target, self.base)
        slack = 1e-12 * self.reach
        if not self.inner_reach - slack <= d <= self.reach + slack:
            raise ParameterError(
                f"point must be within reach ({self.inner_reach:g} <= |point - base| <= "
                f"{self.reach:g} m); got ({target[0]:g}, {target[1]:g}) at {d:.6g} m")
        edge = _boundary_configuration(self, target, d, tol)
        if edge is not None:
            return wrap_angle(edge)
        if q0 is None:  # a curled arm, turned so that its tip points at the target
            q0 = np.full(n, np.pi / (n + 1))
            q0[0] = 0.0
            aim = float(np.angle(np.exp(1j * np.cumsum(q0)) @ np.asarray(self.lengths)))
            q0[0] = math.atan2(target[1] - self.base[1], target[0] - self.base[0]) - aim
        else:
            q0 = self._q0(q0)
        rng = np.random.default_rng(0)
        starts = [np.asarray(q0, dtype=np.float64)] + [rng.uniform(-np.pi, np.pi, n)
                                                        for _ in range(8)]
        p = np.asarray(target)
        goal = tol * self.reach
        for q in starts:
            q = _damped_least_squares(self, q, p, goal, maxiter)
            if q is not None:
                return wrap_angle(q)
        raise SolverError(f"inverse kinematics did not bring the tip within {goal:.3g} m of "
                          f"({target[0]:g}, {target[1]:g}) in {maxiter} iterations from q0 "
                          "or 8 other starts")

    # -- collisions ---------------------------------------------------------------
    def link_distances(self, q: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
        """Exact distance of each link to each rectangle, shape ``(..., n, R)``."""
        p = self.joints(q)
        r = check_rects("rects", rects)
        return np.stack([segment_rect_distance(p[..., k, :], p[..., k + 1, :], r)
                         for k in range(self.n_joints)], axis=-2)

    def collides(
        self, q: npt.ArrayLike, rects: npt.ArrayLike, *, margin: float = 0.0
    ) -> np.ndarray:
        """Whether the arm at ``q`` (``(..., n)``) meets any rectangle (closed).

        With ``margin > 0``, whether a link comes within ``margin`` of one
        (exact segment-rectangle distance).

        >>> import numpy as np
        >>> from resistgrid.arm import PlanarArm
        >>> arm = PlanarArm([1.0, 1.0, 1.0])
        >>> arm.collides([[0.0, 0.0, 0.0], [0.0, np.pi / 2, 0.0]], [(2.5, -0.1, 3.5, 0.1)]
        ...              ).tolist()
        [True, False]
        """
        r = check_rects("rects", rects)
        q = self._q(q)
        margin = check_margin(margin)
        if r.shape[0] == 0:
            return np.zeros(q.shape[:-1], dtype=bool)
        p = self.joints(q)
        hit = np.zeros(q.shape[:-1] + (r.shape[0],), dtype=bool)
        for k in range(self.n_joints):
            a, b = p[..., k, :], p[..., k + 1, :]
            if margin == 0.0:
                hit |= segments_hit_rects(a, b, r)
            else:
                hit |= segment_rect_distance(a, b, r) <= margin
        return hit.any(axis=-1)

    def tip_in(self, q: npt.ArrayLike, rects: npt.ArrayLike) -> np.ndarray:
        """Whether the tip at ``q`` lies in any of the (closed) rectangles."""
        r = check_rects("rects", rects)
        p = self.tip(q)[..., None, :]
        inside = ((p >= r[:, :2]) & (p <= r[:, 2:])).all(axis=-1)
        return inside.any(axis=-1)

    # -- configuration space ------------------------------------------------------
    def configurations(self, resolution: int | Sequence[int]) -> np.ndarray:
        """Cell-centre configurations of the c-space grid, ``(N_0, ..., N_{n-1}, n)``."""
        return cell_configurations(resolution, self.n_joints)

    def cspace(
        self,
        obstacles=(),
        goal=None,
        *,
        resolution: int | Sequence[int] = 128,
        singular_sources: bool = False,
        margin: float = 0.0,
    ) -> Grid:
        """The configuration-space grid of a workspace of rectangles, an n-torus.

        Parameters
        ----------
        obstacles : sequence of (xmin, ymin, xmax, ymax)
            Closed workspace rectangles (m).
        goal : rectangle or sequence of rectangles
            Free configurations whose tip lies in one of them are goals.
        resolution : int or sequence of n ints, keyword-only
            Cells per joint axis over ``[-pi, pi)``.
        singular_sources : bool, keyword-only
            Label the free cells on the tip Jacobian's singular set, every
            joint after the first at ``0`` or ``-pi`` (the arm stretched or
            folded, all links on one line), ``SOURCE``: held at the high
            rail under every boundary condition.  For two joints these are
            the two bands ``sin theta_1 = 0`` (``theta2`` of
            :class:`TwoLinkArm`), which split the torus; for more joints,
            lines, which split nothing (for one joint, every cell: its
            tip Jacobian never has rank 2).
        margin : float, keyword-only
            Safety margin (m): a cell is an obstacle when a link comes within
            ``margin`` of a rectangle (exact distance).

        Returns
        -------
        Grid
            Periodic on every axis, spacing ``2 pi / N_k`` (radians), origin
            ``(-pi, ..., -pi)``.

        Raises
        ------
        ParameterError
            On malformed rectangles, resolution or margin.
        ProblemTooLargeError
            If the grid would not fit in memory.
        GridError
            When no goal cell is free.

        Notes
        -----
        Each cell is classified at its centre configuration
        :math:`\\theta_i = -\\pi + (i + \\tfrac12) 2\\pi/N`.  A cell is an
        obstacle iff a link segment at that configuration meets a closed
        rectangle (Liang-Barsky clipping), or with a margin comes within
        ``margin`` of one.  Link :math:`k` depends on the first :math:`k+1`
        angles only, so it is tested once per cell of the
        :math:`(k+1)`-dimensional prefix grid, and only where the links
        before it are free; a link is clipped only against the rectangles
        its bounding box comes near.  The work is dominated by the last link
        on the free cells.  Each prefix grid is swept in chunks of a bounded
        number of cells in C order (the leading axis outermost), so the
        memory beyond the labels is bounded.  A singular cell that is an
        obstacle stays an obstacle; a goal cell stays a goal.

        Examples
        --------
        >>> from resistgrid.arm import PlanarArm
        >>> arm = PlanarArm([1.0, 0.8, 0.5])
        >>> g = arm.cspace([(1.0, -0.3, 1.4, 0.3)], (-1.2, 0.6, -0.6, 1.2), resolution=16)
        >>> g.shape, g.periodic, g.counts()["goal"] > 0, g.counts()["obstacle"] > 0
        ((16, 16, 16), (True, True, True), True, True)
        """
        return cspace_grid(self, obstacles, goal, resolution=resolution,
                           singular_sources=singular_sources, margin=margin)


def _boundary_configuration(arm: PlanarArm, target, d: float, tol: float):
    """The one configuration of a target on the annulus' rim (within ``tol *
    reach``): every link along the target's direction (the outer rim), or the
    longest one along it and every other against it (the inner rim); None
    inside.  The least-squares iteration converges only linearly there,
    where the tip Jacobian loses rank."""
    slack = tol * arm.reach
    outer = d >= arm.reach - slack
    inner = arm.inner_reach > 0 and d <= arm.inner_reach + slack
    if not (outer or inner):
        return None
    alpha = math.atan2(target[1] - arm.base[1], target[0] - arm.base[0])
    phi = np.full(arm.n_joints, alpha)  # absolute link angles
    if inner:
        phi += np.pi
        phi[int(np.argmax(arm.lengths))] = alpha
    return np.diff(phi, prepend=0.0)


def _damped_least_squares(arm: PlanarArm, q: np.ndarray, p: np.ndarray, goal: float,
                          maxiter: int) -> np.ndarray | None:
    """Levenberg-Marquardt on the tip error from ``q`` (see
    :meth:`PlanarArm.inverse`); None if it stalls or runs out of iterations."""
    lam = 1e-3 * arm.reach
    e = p - arm.tip(q)
    err = float(np.hypot(*e))
    for _ in range(maxiter):
        if err <= goal:
            return q
        J = arm.jacobian(q)
        step = J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(2), e)
        qn = q + step
        en = p - arm.tip(qn)
        errn = float(np.hypot(*en))
        if errn < err:
            q, e, err = qn, en, errn
            lam = max(lam / 3.0, 1e-12 * arm.reach)
        else:
            lam *= 10.0
            if lam > 1e6 * arm.reach:
                return None
    return q if err <= goal else None
