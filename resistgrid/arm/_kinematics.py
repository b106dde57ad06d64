"""The two-link planar arm of Connolly & Grupen (1992): kinematics and collisions.

A revolute arm with joint angles ``q = (theta1, theta2)``: ``theta1`` is the
angle of link 1 from the workspace x axis, ``theta2`` the angle of link 2
relative to link 1.  Its links are the segments base-elbow and elbow-tip; a
configuration collides iff one of them meets a closed workspace rectangle.
It is the two-joint case of :class:`~resistgrid.arm.PlanarArm`, with the
arm's own names (``l1``, ``l2``, the elbow) and its closed-form inverse.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .._validation import check_choice, check_positive
from ..exceptions import ParameterError
from ._angles import wrap_angle
from ._chain import check_base
from ._planar import PlanarArm

__all__ = ["TwoLinkArm"]


@dataclass(frozen=True)
class TwoLinkArm(PlanarArm):
    """A planar revolute arm with two links: the two-joint :class:`PlanarArm`.

    Its ``lengths`` are ``(l1, l2)``; every method of :class:`PlanarArm`
    applies, with joint angles ``(theta1, theta2)``.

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
    >>> g = arm.cspace([(0.8, -0.4, 1.3, 0.3)], (0.8, 0.5, 1.2, 0.8), resolution=32)
    >>> g.shape, g.periodic, g.counts()["goal"] > 0       # the 2-torus of (theta1, theta2)
    ((32, 32), (True, True), True)
    """

    l1: float = 1.0
    l2: float = 1.0
    base: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for name in ("l1", "l2"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        base = check_base(self.base)
        object.__setattr__(self, "base", base)
        self._freeze((self.l1, self.l2), base)

    def elbow(self, q: npt.ArrayLike) -> np.ndarray:
        """Workspace position of joint 2, shape ``(..., 2)``."""
        return np.ascontiguousarray(self.joints(q)[..., 1, :])

    def forward(self, q: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(elbow, tip)`` workspace positions."""
        p = self.joints(q)
        return np.ascontiguousarray(p[..., 1, :]), np.ascontiguousarray(p[..., 2, :])

    def inverse(self, point: Sequence[float], *, elbow: str | None = None,
                q0: npt.ArrayLike | None = None) -> np.ndarray:
        """Joint angles that put the tip at ``point`` (closed form).

        Parameters
        ----------
        point : (x, y)
        elbow : {"up", "down"}, optional
            ``"up"``: ``theta2 >= 0`` ... the elbow on the left of base-tip;
            ``"down"``: ``theta2 <= 0``.  Default: the one nearer ``q0`` on
            the torus where ``q0`` is given, ``"up"`` otherwise.
        q0 : (theta1, theta2), optional
            A configuration to stay near (the current one, say), as for
            :meth:`PlanarArm.inverse`.

        Raises
        ------
        ParameterError
            If the point is out of reach.

        Examples
        --------
        >>> import numpy as np
        >>> from resistgrid.arm import TwoLinkArm
        >>> arm = TwoLinkArm(l1=1.0, l2=1.0)
        >>> up = arm.inverse((1.0, 1.0))
        >>> np.round(up, 6).tolist(), np.round(arm.tip(up), 12).tolist()
        ([0.0, 1.570796], [1.0, 1.0])
        >>> np.round(arm.inverse((1.0, 1.0), q0=(1.5, -1.5)), 6).tolist()   # elbow down
        [1.570796, -1.570796]
        """
        if elbow is None and q0 is not None:
            q0 = self._q0(q0)
            both = np.stack([self.inverse(point, elbow=e) for e in ("up", "down")])
            gap = np.abs(wrap_angle(both - q0)).sum(axis=1)
            return both[int(np.argmin(gap))]
        elbow = "up" if elbow is None else elbow
        check_choice("elbow", elbow, ("up", "down"))
        x, y = (np.asarray(point, dtype=np.float64) - np.asarray(self.base)).tolist()
        r2 = x * x + y * y
        c2 = (r2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        if not -1.0 - 1e-12 <= c2 <= 1.0 + 1e-12:
            raise ParameterError(
                f"point must be within reach ({abs(self.l1 - self.l2):g} <= |p - base| <= "
                f"{self.reach:g} m); got {tuple(point)} at {np.sqrt(r2):.4g} m"
            )
        t2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "down":
            t2 = -t2
        t1 = np.arctan2(y, x) - np.arctan2(self.l2 * np.sin(t2), self.l1 + self.l2 * np.cos(t2))
        return wrap_angle(np.array([t1, t2]))
