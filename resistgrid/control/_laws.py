"""The control laws of harmonic velocity control (n-D) and the arm's contact torques.

Velocity control :math:`v_\\psi = -c\\,\\nabla\\phi` (speed-limited),
equipotential following :math:`v_\\phi \\propto P f` (the sensed force
projected onto the equipotential surface), admittance control
:math:`V = V_0 + \\mathcal{A} F`, and the joint torques :math:`\\tau = J_p^T f`
of a force on a link (Connolly & Grupen 1992, sections 3.4, 5-7).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .._validation import check_integer
from ..arm import PlanarArm
from ..exceptions import ParameterError

__all__ = [
    "admittance_velocity",
    "contact_jacobian",
    "contact_torque",
    "equipotential_velocity",
    "streamline_velocity",
]


def streamline_velocity(grad: npt.ArrayLike, *, speed: float, gain: float | None = None
                        ) -> np.ndarray:
    """The speed-limited descent command ``v = -c grad phi``.

    Parameters
    ----------
    grad : array_like, shape ``(..., n)``
        Gradient of the potential (V per radian).
    speed : float, keyword-only
        Largest joint-space speed (rad/s).
    gain : float, optional, keyword-only
        ``c`` in V^-1 rad^2/s.  ``None`` (default): always at ``speed`` along
        the descent direction (the limit of a large gain), which is what a
        Dirichlet field's tiny far-field gradients need.

    Returns
    -------
    ndarray, shape ``(..., n)``; zero where the gradient vanishes.

    Notes
    -----
    :math:`v = -\\nabla\\phi\\,\\min(c, s / \\lVert\\nabla\\phi\\rVert)`.

    >>> import numpy as np
    >>> from resistgrid.control import streamline_velocity
    >>> np.round(streamline_velocity([3.0, 4.0], speed=1.0), 12).tolist()
    [-0.6, -0.8]
    >>> np.round(streamline_velocity([3.0, 4.0], speed=1.0, gain=0.1), 12).tolist()
    [-0.3, -0.4]
    """
    g = np.asarray(grad, dtype=np.float64)
    unit, big = _scaled(g)
    n = np.linalg.norm(unit, axis=-1, keepdims=True)  # |g| / big, in [1, sqrt(n)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        direction = np.where(n > 0, unit / np.where(n > 0, n, 1.0), 0.0)
        if gain is None:
            return -speed * direction
        # the gain caps the speed at gain * |g|, |g| = big * n (it may underflow to 0)
        return -np.minimum(speed, gain * big * n) * direction


def _scaled(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``g`` over its largest absolute component, and that component (per
    vector, keepdims): a direction whose squares neither underflow (a
    gradient of 1e-200) nor overflow; zero vectors stay zero."""
    big = np.max(np.abs(g), axis=-1, keepdims=True)
    unit = np.divide(g, big, out=np.zeros(np.broadcast_shapes(g.shape, big.shape)),
                     where=big > 0)
    return unit, big


def equipotential_velocity(grad: npt.ArrayLike, force: npt.ArrayLike, *,
                           speed: float | None = None) -> np.ndarray:
    """The projection of a sensed force onto the equipotential surface.

    Parameters
    ----------
    grad : array_like, shape ``(..., n)``
        Gradient of the potential at the configuration.
    force : array_like, shape ``(..., n)``
        Sensed generalised force (joint torques).
    speed : float, optional, keyword-only
        If given, the result is scaled to this speed (where it is not zero).

    Returns
    -------
    ndarray, shape ``(..., n)``
        :math:`v_\\phi`, orthogonal to ``grad``.

    Notes
    -----
    In three dimensions the paper's law is
    :math:`v_\\phi = c\\,(v_\\psi \\times (f \\times v_\\psi))` with
    :math:`v_\\psi \\parallel \\nabla\\phi`; by the triple-product identity
    :math:`a \\times (b \\times a) = \\lVert a\\rVert^2 b - (a\\cdot b)\\,a`,
    this is :math:`c \\lVert v_\\psi\\rVert^2 P f` with the projector
    :math:`P = I - \\hat g \\hat g^T`, :math:`\\hat g = \\nabla\\phi /
    \\lVert\\nabla\\phi\\rVert`, which is defined in any dimension, and in
    particular for the arm's two joints.  Where the gradient vanishes, the
    force itself is returned (every direction is then equipotential).  When
    the force is parallel to the gradient the projection is zero: the
    singular case that equipotential following cannot resolve.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid.control import equipotential_velocity
    >>> v = equipotential_velocity([1.0, 1.0], [2.0, 0.0])
    >>> v.tolist(), float(np.dot(v, [1.0, 1.0]))
    ([1.0, -1.0], 0.0)
    """
    g = np.asarray(grad, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    g, _ = _scaled(g)  # only its direction matters, and g . g must not underflow
    gg = np.einsum("...k,...k->...", g, g)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        coef = np.where(gg > 0, np.einsum("...k,...k->...", g, f)[..., None]
                        / np.where(gg > 0, gg, 1.0), 0.0)
    v = f - coef * g
    # remove the round-off left along g (one more projection)
    with np.errstate(divide="ignore", invalid="ignore"):
        coef2 = np.where(gg > 0, np.einsum("...k,...k->...", g, v)[..., None]
                         / np.where(gg > 0, gg, 1.0), 0.0)
    v = v - coef2 * g
    if speed is not None:
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        tiny = 1e-12 * np.maximum(np.linalg.norm(f, axis=-1, keepdims=True), 1e-300)
        v = np.where(n > tiny, v * (speed / np.where(n > 0, n, 1.0)), 0.0)
    return v


def admittance_velocity(v0: npt.ArrayLike, force: npt.ArrayLike, admittance) -> np.ndarray:
    """Admittance control ``V = V0 + A F``.

    ``admittance`` is a scalar or an ``(n, n)`` matrix.

    >>> from resistgrid.control import admittance_velocity
    >>> admittance_velocity([1.0, 0.0], [0.0, 2.0], 0.5).tolist()
    [1.0, 1.0]
    """
    v0 = np.asarray(v0, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    a = np.asarray(admittance, dtype=np.float64)
    if a.ndim == 0:
        return v0 + a * f
    if a.shape != (v0.shape[-1], v0.shape[-1]):
        raise ParameterError(f"admittance must be a scalar or a {v0.shape[-1]}x{v0.shape[-1]} "
                        f"matrix; got shape {a.shape}")
    return v0 + f @ a.T


def contact_torque(arm: PlanarArm, q: npt.ArrayLike, *, link: int, point: npt.ArrayLike,
                   force: npt.ArrayLike) -> np.ndarray:
    """Joint torques of a workspace force on a link: ``tau = J_p(q)^T f``.

    Parameters
    ----------
    arm : PlanarArm
        A :class:`~resistgrid.arm.PlanarArm` of ``n`` joints, such as a
        :class:`~resistgrid.arm.TwoLinkArm`.
    q : array_like, shape (n,)
        The configuration (rad).
    link : int, keyword-only
        The link touched, 0 at the base (for a two-link arm, 0: base-elbow,
        1: elbow-tip).
    point : (x, y), keyword-only
        Contact point on that link (m).
    force : (fx, fy), keyword-only
        Force on the link at that point (N).

    Returns
    -------
    ndarray, shape (n,), N m

    Notes
    -----
    By virtual work, :math:`\\tau\\cdot\\dot q = f\\cdot\\dot p` for every
    joint velocity, with :math:`\\dot p = J_p \\dot q` the velocity of the
    contact point; so :math:`\\tau = J_p^T f`.

    >>> import numpy as np
    >>> from resistgrid.arm import PlanarArm, TwoLinkArm
    >>> from resistgrid.control import contact_torque
    >>> tau = contact_torque(TwoLinkArm(), [0.0, 0.0], link=1, point=[2.0, 0.0], force=[0, 1])
    >>> tau.tolist()   # a unit upward push at the tip of the stretched arm
    [2.0, 1.0]
    >>> contact_torque(PlanarArm([1.0, 1.0, 1.0]), [0.0, 0.0, 0.0], link=1,
    ...                point=[1.5, 0.0], force=[0, 1]).tolist()   # joint 2 feels nothing
    [1.5, 0.5, 0.0]
    """
    J = contact_jacobian(arm, q, link=link, point=point)
    return J.T @ np.asarray(force, dtype=np.float64)


def contact_jacobian(arm: PlanarArm, q: npt.ArrayLike, *, link: int,
                     point: npt.ArrayLike) -> np.ndarray:
    """The Jacobian ``J_p(q)`` of the point ``point`` of link ``link``, shape (2, n).

    The point's distance from the link's proximal joint (the base for link
    0, the elbow for link 1 of a two-link arm) picks the point of
    :meth:`~resistgrid.arm.PlanarArm.point_jacobian`.
    """
    q = np.asarray(q, dtype=np.float64)
    p = np.asarray(point, dtype=np.float64)
    link = check_integer("link", link, minimum=0)
    if link >= arm.n_joints:
        raise ParameterError(f"link must be an integer in [0, {arm.n_joints - 1}] (0 is the "
                             f"link at the base); got {link!r}")
    start = arm.links(q)[link]
    s = float(np.linalg.norm(p - start))
    return arm.point_jacobian(q, link=link, s=s)
