"""Harmonic velocity control of the two-link arm, equipotential following, map updates.

The arm is driven through its configuration space by the potential of a
solved c-space grid (Connolly & Grupen 1992, sections 3.4, 5-7):

* velocity control: the joint velocity command is the scaled descent
  :math:`v_\\psi = -c\\,\\nabla\\phi`, speed-limited, integrated in time;
* admittance control: :math:`V = V_0 + \\mathcal{A} F`;
* equipotential following: when the links touch an obstacle that the map
  did not hold, the sensed force (as joint torques, whole-arm sensing) is
  projected onto the equipotential surface through the current
  configuration, :math:`v_\\phi = c\\,(v_\\psi \\times (f \\times v_\\psi))`,
  which moves the arm onto another streamline; once the streamline command
  is free again the arm follows it;
* map updates: persistent contacts become new c-space obstacle cells, and
  the field is re-solved warm-started from the previous one.

Configurations are in radians; the field's grid is the torus of
:meth:`resistgrid.arm.TwoLinkArm.cspace` (cell ``i`` centred at
``-pi + (i + 1/2) 2 pi / N``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._validation import check_choice, check_finite_positive
from .arm import (
    TwoLinkArm,
    angles_to_index,
    check_rects,
    segment_hits_rect_scalar,
    segment_rect_closest,
    wrap_angle,
)
from .exceptions import GridError
from .field import Field
from .grid import FREE, GOAL, OBSTACLE, Grid
from .paths import goal_connected, sample_gradient

__all__ = [
    "CONTROL_MODES",
    "STATUSES",
    "ContactEvent",
    "MapUpdate",
    "Trajectory",
    "admittance_velocity",
    "contact_torque",
    "equipotential_velocity",
    "map_update",
    "resolve_field",
    "simulate",
    "streamline_velocity",
    "update_map",
]

#: ``Trajectory.status`` values.
STATUSES = ("reached", "stuck", "no_path")
#: Reactions to a contact: equipotential following, admittance, none (stop).
CONTROL_MODES = ("equipotential", "admittance", "none")


# -- the control laws (n-D) ------------------------------------------------------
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
    n = np.linalg.norm(g, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(n > 0, speed / np.where(n > 0, n, 1.0), 0.0)
    if gain is not None:
        scale = np.minimum(scale, gain)
    return -g * scale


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
        raise GridError(f"admittance must be a scalar or a {v0.shape[-1]}x{v0.shape[-1]} "
                        f"matrix; got shape {a.shape}")
    return v0 + f @ a.T


def contact_torque(arm: TwoLinkArm, q: npt.ArrayLike, *, link: int, point: npt.ArrayLike,
                   force: npt.ArrayLike) -> np.ndarray:
    """Joint torques of a workspace force on a link: ``tau = J_p(q)^T f``.

    Parameters
    ----------
    arm : TwoLinkArm
    q : (theta1, theta2)
    link : {0, 1}
        The link touched (0: base-elbow, 1: elbow-tip).
    point : (x, y)
        Contact point on that link (m).
    force : (fx, fy)
        Force on the link at that point (N).

    Returns
    -------
    ndarray, shape (2,), N m

    Notes
    -----
    By virtual work, :math:`\\tau\\cdot\\dot q = f\\cdot\\dot p` for every
    joint velocity, with :math:`\\dot p = J_p \\dot q` the velocity of the
    contact point; so :math:`\\tau = J_p^T f`.

    >>> import numpy as np
    >>> from resistgrid.arm import TwoLinkArm
    >>> from resistgrid.control import contact_torque
    >>> tau = contact_torque(TwoLinkArm(), [0.0, 0.0], link=1, point=[2.0, 0.0], force=[0, 1])
    >>> tau.tolist()   # a unit upward push at the tip of the stretched arm
    [2.0, 1.0]
    """
    q = np.asarray(q, dtype=np.float64)
    p = np.asarray(point, dtype=np.float64)
    start = np.asarray(arm.base) if link == 0 else arm.elbow(q)
    s = float(np.linalg.norm(p - start))
    J = arm.point_jacobian(q, link=link, s=s)
    return J.T @ np.asarray(force, dtype=np.float64)


# -- records ---------------------------------------------------------------------
@dataclass(frozen=True)
class ContactEvent:
    """One control step during which a link touched an obstacle.

    Attributes
    ----------
    step : int
        Index into the trajectory's samples (the configuration at contact).
    time : float
        Seconds since the start.
    q : ndarray (2,)
        Configuration at contact (rad).
    link : int
        0 for link 1, 1 for link 2.
    point : ndarray (2,)
        Contact point on the link (m).
    normal : ndarray (2,)
        Unit normal at the contact, pointing out of the obstacle.
    force : ndarray (2,)
        Sensed force on the link (normal part and Coulomb friction).
    torque : ndarray (2,)
        The force as joint torques, ``J_p^T f``.
    obstacle : int
        Index into the run's physical obstacles (known first, then unexpected).
    expected : bool
        Whether that obstacle was in the map.
    v_command : ndarray (2,)
        The streamline command that was blocked.
    v_follow : ndarray (2,)
        The velocity taken instead (equipotential or admittance).
    """

    step: int
    time: float
    q: np.ndarray
    link: int
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    obstacle: int
    expected: bool
    v_command: np.ndarray
    v_follow: np.ndarray


@dataclass(eq=False)
class Trajectory:
    """A simulated control run.

    Attributes
    ----------
    status : {"reached", "stuck", "no_path"}
    message : str
        Why the run ended.
    t : ndarray (T,)
        Sample times (s).
    q : ndarray (T, 2)
        Configurations (rad, wrapped to ``[-pi, pi)``).
    tip, elbow : ndarray (T, 2)
        Workspace positions (m).
    in_contact : bool ndarray (T,)
        Whether the step that ended at each sample touched an obstacle.
    contacts : list of ContactEvent
    arm : TwoLinkArm
    grid : Grid
        The c-space map the field was computed on.
    field : Field
    obstacles, unexpected : ndarray (R, 4)
        Known (mapped) and unexpected workspace obstacles.
    goals : ndarray (G, 4)
        Goal rectangles, if given (for plotting).
    mode : str
        The contact reaction.
    """

    status: str
    message: str
    t: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    elbow: np.ndarray
    in_contact: np.ndarray
    contacts: list
    arm: TwoLinkArm
    grid: Grid
    field: Field = dataclasses.field(repr=False)
    obstacles: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))
    unexpected: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))
    goals: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))
    mode: str = "equipotential"

    @property
    def reached(self) -> bool:
        return self.status == "reached"

    @property
    def duration(self) -> float:
        """Seconds from start to the end of the run."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def length(self) -> float:
        """Joint-space path length (rad), across the wrap."""
        if len(self.q) < 2:
            return 0.0
        d = wrap_angle(np.diff(self.q, axis=0))
        return float(np.linalg.norm(d, axis=1).sum())

    @property
    def tip_length(self) -> float:
        """Length of the end-effector path (m)."""
        if len(self.tip) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.tip, axis=0), axis=1).sum())

    def plot(self, ax=None, **kwargs):
        """Workspace and c-space of the run (poses, tip path, contacts); returns the two Axes."""
        from .plotting._arm import plot_trajectory

        return plot_trajectory(self, axes=ax, **kwargs)

    def __repr__(self) -> str:
        return (f"Trajectory(status={self.status!r}, steps={len(self.t)}, "
                f"duration={self.duration:.2f} s, length={self.length:.3f} rad, "
                f"contacts={len(self.contacts)}, mode={self.mode!r})")


# -- simulation ------------------------------------------------------------------
def _check_config(name: str, q) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise GridError(f"{name} must be a configuration (theta1, theta2) in radians; got {q!r}")
    return wrap_angle(arr)


def _check_positive(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise GridError(f"{name} must be a positive number; got {v!r}") from None
    check_finite_positive(name, x)
    return x


class _World:
    """The physical workspace: every obstacle the links can touch."""

    def __init__(self, arm: TwoLinkArm, known: np.ndarray, unexpected: np.ndarray):
        self.arm = arm
        self.rects = np.concatenate([known, unexpected]) if len(unexpected) else known
        self.n_known = len(known)
        self._rl = [tuple(float(v) for v in r) for r in self.rects]

    def hits(self, q: np.ndarray) -> np.ndarray:
        """Per rectangle, whether the arm at q meets it (closed)."""
        t1, t2 = float(q[0]), float(q[1])
        bx, by = self.arm.base
        ex = bx + self.arm.l1 * math.cos(t1)
        ey = by + self.arm.l1 * math.sin(t1)
        tx = ex + self.arm.l2 * math.cos(t1 + t2)
        ty = ey + self.arm.l2 * math.sin(t1 + t2)
        return np.array([segment_hits_rect_scalar(bx, by, ex, ey, r)
                         or segment_hits_rect_scalar(ex, ey, tx, ty, r) for r in self._rl],
                        dtype=bool)

    def free(self, q: np.ndarray) -> bool:
        return not self.hits(q).any()

    def closest(self, q: np.ndarray, which: np.ndarray):
        """(distance, link, rect, point on link, point on rect) of the closest
        link-rectangle pair among the rectangles ``which``."""
        b, e, t = self.arm.links(q)
        r = self.rects[which]
        d1, _, s1, o1 = segment_rect_closest(b, e, r)
        d2, _, s2, o2 = segment_rect_closest(e, t, r)
        d = np.stack([d1, d2])  # (2, R)
        link, k = np.unravel_index(int(np.argmin(d)), d.shape)
        seg = (s1, s2)[link][k]
        box = (o1, o2)[link][k]
        return float(d[link, k]), int(link), int(np.flatnonzero(which)[k]), seg, box


def simulate(
    arm: TwoLinkArm,
    field: Field,
    start: Sequence[float],
    *,
    obstacles=(),
    unexpected=(),
    goals=(),
    mode: str = "equipotential",
    speed: float = 0.6,
    gain: float | None = None,
    dt: float = 0.04,
    t_max: float = 120.0,
    friction: float = 0.3,
    stiffness: float = 100.0,
    admittance=0.05,
    stall_time: float = 4.0,
    release: float = 0.2,
) -> Trajectory:
    """Drive the arm by the field's gradient, reacting to unexpected contacts.

    Parameters
    ----------
    arm : TwoLinkArm
    field : Field
        A solved c-space grid of ``arm`` (from :meth:`TwoLinkArm.cspace`);
        k = 0.98 blends (:func:`resistgrid.solve` with ``k=0.98``) avoid the
        flat regions of a plain Dirichlet field, as in the paper.
    start : (theta1, theta2)
        Start configuration (rad).
    obstacles : rectangles, keyword-only
        The mapped workspace obstacles (the links can touch them too).
    unexpected : rectangles, keyword-only
        Obstacles present in the workspace but not in the map.
    goals : rectangles, keyword-only
        Goal rectangles, only recorded for plots (arrival is decided by the
        grid's goal cells).
    mode : {"equipotential", "admittance", "none"}, keyword-only
        The reaction to a contact: follow the equipotential surface in the
        direction of the sensed torques; admittance control
        ``V = V0 + A tau``; or none (the arm stops against the obstacle).
    speed : float, keyword-only
        Joint-space speed limit (rad/s).
    gain : float, optional, keyword-only
        Velocity gain ``c`` (see :func:`streamline_velocity`).
    dt : float, keyword-only
        Control period (s).
    t_max : float, keyword-only
        Time limit (s); a run that has not arrived by then is "stuck".
    friction : float, keyword-only
        Coulomb coefficient of the contacts.
    stiffness : float, keyword-only
        Contact damping (N per m/s of approach): the normal force is
        ``stiffness`` times the speed at which the command drives the contact
        point into the surface.
    admittance : float or (2, 2) array, keyword-only
        ``A`` of ``mode="admittance"`` (rad/s per N m).
    stall_time : float, keyword-only
        A run whose net displacement over this many seconds is less than
        one cell is "stuck" (it also catches an arm that oscillates against
        an obstacle).
    release : float, keyword-only
        Seconds of contact-free streamline motion after which a contact
        episode is over (see Notes).

    Returns
    -------
    Trajectory

    Raises
    ------
    GridError
        If the grid is not a 2-D periodic c-space, the start collides with an
        obstacle, or an option is invalid.

    Notes
    -----
    Each control step: the streamline command :math:`v_\\psi` (from the
    face-interpolated gradient, :func:`resistgrid.paths.sample_gradient`) is
    integrated for ``dt``.  If the links would meet an obstacle, the arm
    moves to the contact (bisection of the step), the contact point and the
    outward normal :math:`n` come from the closest link-rectangle pair, and
    the link feels :math:`f = \\lambda (n - \\mu \\hat t)` with
    :math:`\\lambda` proportional to the approach speed and :math:`\\hat t`
    the sliding direction; the torques :math:`\\tau = J_p^T f`
    (:func:`contact_torque`) give the equipotential velocity
    :math:`v_\\phi \\propto P\\tau` (:func:`equipotential_velocity`), taken
    for the rest of the step.  The next step tries the streamline again, so
    the arm is deflected from streamline to streamline and returns to free
    streamline motion as soon as one is clear.  Within one contact episode
    (until ``release`` seconds of free motion) the search keeps the
    direction along the equipotential it started with, and a search
    direction that would push into the contact, or only graze it, gets a
    separating part of a quarter of the speed along the joint-space contact
    normal :math:`J_p^T n`, so that the arm slides along the obstacle rather
    than dithering in a concave pocket of it; an
    episode that makes no progress for a quarter of ``stall_time`` searches
    the other way (twice at most).

    The start has no path (status ``"no_path"``) when, as in the paper,
    the potential there is at the high rail, so that its gradient vanishes
    (Connolly & Grupen 1992, conjecture 1), and graph connectivity agrees
    that no goal is joined to the start cell
    (:func:`resistgrid.paths.goal_connected`); round-off leaves gradients of
    1e-16 in such a region, which must not be followed.

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.arm import problem_a
    >>> from resistgrid.control import simulate
    >>> p = problem_a()
    >>> f = rg.solve(p.cspace(96), k=0.98)
    >>> run = simulate(p.arm, f, p.control_start, obstacles=p.obstacles,
    ...                unexpected=p.unexpected)
    >>> run.status, len(run.contacts) > 0
    ('reached', True)
    """
    check_choice("mode", mode, CONTROL_MODES)
    grid = field.grid
    if grid.ndim != 2 or not all(grid.periodic):
        raise GridError("field must be solved on a 2-D periodic c-space grid "
                        f"(TwoLinkArm.cspace); got shape {grid.shape}, periodic {grid.periodic}")
    speed = _check_positive("speed", speed)
    dt = _check_positive("dt", dt)
    t_max = _check_positive("t_max", t_max)
    stall_time = _check_positive("stall_time", stall_time)
    release = _check_positive("release", release)
    if gain is not None:
        gain = _check_positive("gain", gain)
    stiffness = _check_positive("stiffness", stiffness)
    try:
        mu = float(friction)
    except (TypeError, ValueError):
        mu = -1.0
    if not np.isfinite(mu) or mu < 0:
        raise GridError(f"friction must be a coefficient >= 0; got {friction!r}")
    known = check_rects("obstacles", obstacles)
    unexp = check_rects("unexpected", unexpected)
    goal_rects = check_rects("goals", goals)
    world = _World(arm, known, unexp)
    q = _check_config("start", start)
    hit = world.hits(q)
    if hit.any():
        i = int(np.argmax(hit))
        kind = "obstacle" if i < world.n_known else "unexpected obstacle"
        j = i if i < world.n_known else i - world.n_known
        raise GridError(f"start {tuple(np.round(q, 4).tolist())} collides with {kind} {j} "
                        f"{tuple(world.rects[i].tolist())}")
    shape = grid.shape
    labels = grid.labels
    phi = field.phi
    high, low = field.high, field.low
    h = 2 * np.pi / np.asarray(shape, dtype=float)

    def cell_of(qq):
        c = np.floor(angles_to_index(qq, shape) + 0.5).astype(int) % np.asarray(shape)
        return tuple(int(v) for v in c)

    def grad_at(qq):
        return sample_gradient(field, angles_to_index(qq, shape))

    ts, qs, contact_flags, events = [0.0], [q.copy()], [False], []
    t = 0.0
    status, message = None, ""
    window = max(2, round(stall_time / dt))
    n_steps = int(np.ceil(t_max / dt))
    c0 = cell_of(q)
    if labels[c0] == OBSTACLE:
        raise GridError(f"start {tuple(np.round(q, 4).tolist())} lies in c-space obstacle "
                        f"cell {c0} of the map")

    connected = goal_connected(field.network)
    flat_tol = 1e-9 * abs(high - low)

    def no_path_here(cc):
        """The paper's test (phi at the high rail, so grad phi = 0 around it),
        agreeing with graph connectivity."""
        return (not connected[cc]) and (bool(field.floating[cc])
                                        or abs(phi[cc] - high) <= flat_tol)

    locked = None  # search direction along the equipotential during a contact episode
    free_run, flips, episode_start, stall_ref = 0, 0, 0, 0
    release_steps = max(1, round(release / dt))
    flip_steps = max(2, window // 4)
    for _ in range(n_steps):
        c = cell_of(q)
        if labels[c] == GOAL:
            status, message = "reached", f"arrived in goal cell {c}"
            break
        if no_path_here(c):
            status = "no_path"
            message = (f"no goal is reachable from cell {c}: the potential is at the high rail "
                       "with zero gradient")
            break
        g = grad_at(q)
        v0 = streamline_velocity(g, speed=speed, gain=gain)
        if not np.any(v0):
            status, message = "stuck", f"the gradient vanishes at cell {c}"
            break
        q_new, frac, blocked = _advance(world, q, v0, dt)
        touched = False
        if blocked is None:
            free_run += 1
            if free_run >= release_steps:
                locked, flips = None, 0  # back on a free streamline: the search is over
        else:
            touched = True
            free_run = 0
            if locked is None:
                episode_start = len(qs) - 1
            elif (flips < 2 and len(qs) - 1 - episode_start >= flip_steps and np.linalg.norm(
                    wrap_angle(q - qs[-flip_steps])) < h.min()):
                locked, flips = -locked, flips + 1  # a dead end: search the other way
                episode_start = stall_ref = len(qs) - 1
            ev, v_follow = _react(arm, world, q_new, v0, blocked, g, mode=mode, mu=mu,
                                  stiffness=stiffness, admittance=admittance, speed=speed,
                                  locked=locked)
            if mode == "equipotential" and np.any(v_follow):
                locked = v_follow
            rest = (1.0 - frac) * dt
            if rest > 0 and np.any(v_follow):
                q_new, _, _ = _advance(world, q_new, v_follow, rest)
            events.append(ContactEvent(step=len(qs), time=t + dt, v_follow=v_follow, **ev))
        q = wrap_angle(q_new)
        t += dt
        ts.append(t)
        qs.append(q.copy())
        contact_flags.append(touched)
        if len(qs) - stall_ref > window:
            moved = float(np.linalg.norm(wrap_angle(qs[-1] - qs[-window - 1])))
            if moved < h.min():
                status = "stuck"
                message = (f"moved less than one cell in {stall_time:g} s, at configuration "
                           f"{tuple(np.round(q, 3).tolist())}"
                           + (" against an obstacle" if touched else ""))
                break
    if status is None:
        c = cell_of(q)
        if labels[c] == GOAL:
            status, message = "reached", f"arrived in goal cell {c}"
        else:
            status, message = "stuck", f"no goal within t_max = {t_max:g} s"
    qa = np.asarray(qs)
    return Trajectory(
        status=status, message=message, t=np.asarray(ts), q=qa, tip=arm.tip(qa),
        elbow=arm.elbow(qa), in_contact=np.asarray(contact_flags, dtype=bool),
        contacts=events, arm=arm, grid=grid, field=field, obstacles=known, unexpected=unexp,
        goals=goal_rects, mode=mode,
    )


def _advance(world: _World, q: np.ndarray, v: np.ndarray, duration: float, *, iters: int = 16):
    """Move along ``v`` for ``duration`` or until contact.

    Returns ``(q_end, fraction, blocked)`` where ``blocked`` is the boolean
    mask of rectangles met by the full step (None if the step is free).
    """
    q1 = q + v * duration
    hit = world.hits(q1)
    if not hit.any():
        return q1, 1.0, None
    lo, hi = 0.0, 1.0  # free at lo, colliding at hi
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if world.free(q + mid * v * duration):
            lo = mid
        else:
            hi = mid
    return q + lo * v * duration, lo, hit


def _separate(v: np.ndarray, m: np.ndarray, speed: float, *, beta: float = 0.25) -> np.ndarray:
    """``v`` with at least ``beta * speed`` along the joint-space contact normal ``m``.

    A command tangent to the contact (or into it) would be blocked by the
    curvature of the links' motion at once; a small separating part lets
    the arm slide, touching again on the next streamline step.
    """
    mn = float(np.linalg.norm(m))
    if mn == 0 or not np.any(v):
        return v
    mh = m / mn
    a = float(v @ mh)
    if a < beta * speed:
        v = v + (beta * speed - a) * mh
        v = v * (speed / float(np.linalg.norm(v)))
    return v


def _react(arm, world, q, v0, blocked, grad, *, mode, mu, stiffness, admittance, speed,
           locked=None):
    """Sense the contact at ``q`` and choose the velocity for the rest of the step."""
    _, link, k, p_link, p_box = world.closest(q, blocked)
    n = p_link - p_box
    nn = float(np.linalg.norm(n))
    if nn > 0:
        n = n / nn
    else:  # touching exactly: the normal of the nearest face
        r = world.rects[k]
        gaps = np.array([p_link[0] - r[0], r[2] - p_link[0], p_link[1] - r[1], r[3] - p_link[1]])
        face = int(np.argmin(np.abs(gaps)))
        n = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]][face])
    start = np.asarray(arm.base) if link == 0 else arm.elbow(q)
    s = float(np.linalg.norm(p_link - start))
    J = arm.point_jacobian(q, link=link, s=s)
    vp = J @ v0
    approach = max(-float(vp @ n), 0.0)
    if approach == 0.0:
        approach = float(np.linalg.norm(vp))
    lam = stiffness * approach
    vt = vp - (vp @ n) * n
    vtn = float(np.linalg.norm(vt))
    force = lam * n - (mu * lam * vt / vtn if vtn > 1e-12 else 0.0)
    tau = J.T @ force
    if mode == "equipotential":
        v_follow = equipotential_velocity(grad, tau, speed=speed)
        if locked is not None and float(v_follow @ locked) < 0:
            v_follow = -v_follow  # keep searching the way this contact episode started
        v_follow = _separate(v_follow, J.T @ n, speed)
    elif mode == "admittance":
        v_follow = admittance_velocity(v0, tau, admittance)
        nv = float(np.linalg.norm(v_follow))
        if nv > speed:
            v_follow = v_follow * (speed / nv)
    else:
        v_follow = np.zeros(2)
    ev = dict(q=q.copy(), link=link, point=p_link.copy(), normal=n, force=np.asarray(force),
              torque=tau, obstacle=k, expected=bool(k < world.n_known), v_command=v0.copy())
    return ev, v_follow


# -- map updates -------------------------------------------------------------------
def update_map(grid: Grid, trajectory: Trajectory, *, min_contacts: int = 1,
               depth: float = 0.5) -> tuple[Grid, np.ndarray]:
    """New c-space obstacle cells from the persistent contacts of a run.

    Parameters
    ----------
    grid : Grid
        The c-space map the run used.
    trajectory : Trajectory
    min_contacts : int, keyword-only
        Contacts needed in a cell before it is believed an obstacle.
    depth : float, keyword-only
        How far beyond the contact configuration, along the blocked command,
        the obstacle is put (cells).

    Returns
    -------
    grid : Grid
        The updated map (only free cells change).
    new_cells : ndarray of int, shape (M, 2)

    Notes
    -----
    A contact at configuration :math:`q_c` blocked the command
    :math:`v_\\psi`: the configurations just beyond, :math:`q_c + d\\,h\\,
    \\hat v_\\psi`, are in collision.  Their cell becomes an obstacle once
    ``min_contacts`` contacts point into it.
    """
    if isinstance(min_contacts, bool) or int(min_contacts) != min_contacts or min_contacts < 1:
        raise GridError(f"min_contacts must be a positive integer; got {min_contacts!r}")
    shape = np.asarray(grid.shape)
    h = 2 * np.pi / shape
    hits = np.zeros(grid.shape, dtype=np.int64)
    for ev in trajectory.contacts:
        v = np.asarray(ev.v_command, dtype=float)
        nv = float(np.linalg.norm(v))
        if nv == 0:
            continue
        qb = np.asarray(ev.q) + depth * h * v / nv
        c = np.floor(angles_to_index(qb, grid.shape) + 0.5).astype(int) % shape
        hits[tuple(c)] += 1
    new = (hits >= int(min_contacts)) & (grid.labels == FREE)
    cells = np.argwhere(new)
    return grid.with_obstacles(new), cells


@dataclass(eq=False)
class MapUpdate:
    """A map update and its incremental re-solve.

    Attributes
    ----------
    grid : Grid
        The updated c-space.
    field : Field
        The warm-started solution on it.
    cold_field : Field or None
        The cold solve it was compared with.
    new_cells : ndarray (M, 2)
        Cells that became obstacles.
    method : str
    warm_iterations, cold_iterations : int
    warm_time, cold_time : float
        Seconds.
    max_difference : float
        Largest ``|phi_warm - phi_cold|`` (V), NaN when not compared.
    """

    grid: Grid
    field: Field
    cold_field: Field | None
    new_cells: np.ndarray
    method: str
    warm_iterations: int
    cold_iterations: int
    warm_time: float
    cold_time: float
    max_difference: float

    @property
    def speedup(self) -> float:
        """Cold time over warm time."""
        return self.cold_time / self.warm_time if self.warm_time > 0 else float("inf")

    def plot(self, ax=None, **kwargs):
        """The updated c-space with the new cells circled; returns the two Axes."""
        from .plotting._arm import plot_map_update

        return plot_map_update(self, axes=ax, **kwargs)

    def __repr__(self) -> str:
        return (f"MapUpdate(new_cells={len(self.new_cells)}, method={self.method!r}, "
                f"warm={self.warm_iterations} it / {self.warm_time * 1e3:.1f} ms, "
                f"cold={self.cold_iterations} it / {self.cold_time * 1e3:.1f} ms, "
                f"max_difference={self.max_difference:.2g})")


def _components(previous: Field):
    """(k, [(bc, phi0), ...]) of a plain or blended field."""
    k = getattr(previous, "k", None)
    if k is not None and getattr(previous, "dirichlet", None) is not None:
        return float(k), [("dirichlet", previous.dirichlet.phi),
                          ("neumann", previous.neumann.phi)]
    return None, [(previous.bc, previous.phi)]


def resolve_field(previous: Field, grid: Grid, *, method: str = "amg", tol: float = 1e-10,
                  compare: bool = True, new_cells=None) -> MapUpdate:
    """Re-solve a field on an updated map, warm-started from the previous one.

    Parameters
    ----------
    previous : Field or BlendedField
        The field before the update (a blend is re-solved component by
        component, each from its own previous potential).
    grid : Grid
        The updated grid (same shape).
    method : str, keyword-only
        An iterative method of :func:`resistgrid.solve` (``"sor"``, ``"amg"``,
        ``"gauss-seidel"``, ``"jacobi"``).
    tol : float, keyword-only
        Relative residual of the solves.
    compare : bool, keyword-only
        Also run the cold solve (same method, no warm start) and record its
        iterations, time and the largest difference.
    new_cells : array, optional, keyword-only
        Recorded on the result.

    Returns
    -------
    MapUpdate

    Notes
    -----
    New obstacles raise a few nodes to the high rail; the change of the
    solution is harmonic away from them and decays with distance, so the
    previous potential is a start whose residual is confined to their
    neighbourhood (the wave fronts of the paper's section 8).  The warm
    solve is :func:`resistgrid.resolve` (the previous network rewired, not
    built again); the cold one builds the updated grid's network.  Both
    stop at the same relative residual, so the two solutions agree to the
    solver's tolerance.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> from resistgrid.control import resolve_field
    >>> g = rg.gallery.room(24)
    >>> f = rg.solve(g, method="sor")
    >>> mask = np.zeros(g.shape, bool); mask[10:14, 10] = True
    >>> up = resolve_field(f, g.with_obstacles(mask), method="sor")
    >>> up.warm_iterations < up.cold_iterations, up.max_difference < 1e-8
    (True, True)
    """
    from .solvers import METHODS, resolve, solve
    from .superposition import blend

    check_choice("method", method, [m for m in METHODS if m not in ("auto", "direct")])
    if tuple(grid.shape) != tuple(previous.grid.shape):
        raise GridError(f"grid must have the previous field's shape {previous.grid.shape}; "
                        f"got {grid.shape}")
    net = previous.network
    k, parts = _components(previous)
    opts = dict(method=method, tol=tol, wall=net.wall, high=net.high, low=net.low)

    def run():
        fields, its = [], 0
        t0 = time.perf_counter()
        for bc, _ in parts:
            f = solve(grid, bc=bc, **opts)
            fields.append(f)
            its += f.iterations
        out = fields[0] if k is None else blend(fields[0], fields[1], k)
        return out, its, time.perf_counter() - t0

    if method == "amg":
        import pyamg  # noqa: F401  (import time is not solve time)

    t0 = time.perf_counter()
    warm = resolve(previous, grid, method=method, tol=tol)
    warm_t = time.perf_counter() - t0
    warm_it = sum(f.iterations for f in ((warm,) if k is None else (warm.dirichlet, warm.neumann)))
    cold, cold_it, cold_t, diff = None, 0, 0.0, float("nan")
    if compare:
        cold, cold_it, cold_t = run()
        diff = float(np.abs(warm.phi - cold.phi).max())
    cells = np.zeros((0, 2), dtype=np.int64) if new_cells is None else np.asarray(new_cells)
    return MapUpdate(grid=grid, field=warm, cold_field=cold, new_cells=cells, method=method,
                     warm_iterations=warm_it, cold_iterations=cold_it, warm_time=warm_t,
                     cold_time=cold_t, max_difference=diff)


def map_update(field: Field, trajectory: Trajectory, *, method: str = "amg",
               tol: float = 1e-10, min_contacts: int = 1, compare: bool = True) -> MapUpdate:
    """:func:`update_map` then :func:`resolve_field`: the paper's figure 19.

    Parameters
    ----------
    field : Field
        The field the run was driven by.
    trajectory : Trajectory
    method, tol, compare : see :func:`resolve_field`
    min_contacts : see :func:`update_map`

    Returns
    -------
    MapUpdate
    """
    grid, cells = update_map(field.grid, trajectory, min_contacts=min_contacts)
    return resolve_field(field, grid, method=method, tol=tol, compare=compare, new_cells=cells)
