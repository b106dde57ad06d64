"""Figures of the two-link arm: the workspace on the left, the c-space on the right.

The layout follows Connolly & Grupen (1992): light grey obstacles, black
goals; tip paths in the workspace, the matching configuration-space
trajectories on the torus.  The c-space figures need the 2-D c-space of two
joints (``_arm3`` draws arms of more links).  matplotlib is imported inside
the functions.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..grid import FREE, GOAL, OBSTACLE, SOURCE

__all__ = [
    "arm_axes",
    "contact_plane",
    "draw_arm",
    "draw_cspace",
    "draw_workspace",
    "plot_anytime_starts",
    "plot_arm_paths",
    "plot_contact",
    "plot_map_update",
    "plot_rewired_run",
    "plot_trajectory",
]

_OBSTACLE = (0.78, 0.78, 0.78)
_UNEXPECTED = (0.85, 0.45, 0.25)
_GOAL = (0.0, 0.0, 0.0)
_SOURCE = (0.55, 0.1, 0.1)
_PATH_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
                 "#8c564b", "#e377c2")


def _check_planar(grid, what: str) -> None:
    """These figures draw the c-space of two joints as one image."""
    ndim = np.ndim(grid.labels)
    if ndim != 2:
        raise ParameterError(
            f"{what} draws the 2-D c-space of a two-link arm; got a {ndim}-D grid (use "
            "plot_arm_slices or plot_trajectory_slices for arms of more links)")


def arm_axes(axes=None, *, figsize=(11.5, 6.0)):
    """Two Axes, workspace (left) and c-space (right), of a new figure unless given."""
    if axes is not None:
        axes = np.asarray(axes, dtype=object).ravel()
        if axes.size != 2:
            raise ParameterError(
                f"axes must be a pair (workspace, c-space); got {axes.size} Axes")
        return axes
    from ._core import new_figure

    # a fixed layout (room for the legends below and a colour bar on the right):
    # constrained layout would cost a second or more per figure
    fig, axes = new_figure(1, 2, figsize=figsize, gridspec_kw={"width_ratios": [1, 1.08]})
    fig.subplots_adjust(left=0.06, right=0.97, bottom=0.2, top=0.89, wspace=0.22)
    return np.asarray(axes, dtype=object)


def _pi_ticks(ax, which="both"):
    ticks = np.array([-np.pi, -np.pi / 2, 0.0, np.pi / 2, np.pi])
    names = [r"$-\pi$", r"$-\pi/2$", "0", r"$\pi/2$", r"$\pi$"]
    if which in ("x", "both"):
        ax.set_xticks(ticks, names)
    if which in ("y", "both"):
        ax.set_yticks(ticks, names)


def _rects(ax, rects, *, color, label=None, hatch=None, zorder=2, edge=None):
    from matplotlib.patches import Rectangle

    rects = np.asarray(rects, dtype=float).reshape(-1, 4)
    for i, (x0, y0, x1, y1) in enumerate(rects):
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=color,
                               edgecolor=edge or color, hatch=hatch, lw=1.0,
                               zorder=zorder, label=label if i == 0 else None))


def _legend_below(ax, handles=None, *, ncol=3):
    """A legend under the Axes, out of the way of the paths."""
    kw = dict(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=ncol, fontsize=8,
              frameon=False)
    if handles is None:
        return ax.legend(**kw)
    return ax.legend(handles=handles, **kw)


def draw_arm(ax, arm, q, *, color="0.15", alpha=1.0, lw=2.5, joints=True, zorder=5,
             label=None, colour=None):
    """Draw the arm at configuration ``q`` on a workspace Axes.

    ``arm`` is asked for its joints, base to tip (``arm.links(q)``), so an
    arm of any number of links is drawn; ``colour`` is an alias of ``color``.
    """
    if colour is not None:
        color = colour
    pts = arm.links(np.asarray(q, dtype=float))
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    ax.plot(xs, ys, "-", color=color, lw=lw, alpha=alpha, zorder=zorder,
            solid_capstyle="round", label=label)
    if joints:
        ax.plot(xs[:-1], ys[:-1], "o", color=color, ms=4, alpha=alpha, zorder=zorder + 1)


def draw_workspace(ax, arm, *, obstacles=(), goals=(), unexpected=(), legend=True,
                   title="workspace"):
    """Obstacles, goals, the reach circle and the base on a workspace Axes."""
    r = arm.reach
    bx, by = arm.base
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(bx + r * np.cos(th), by + r * np.sin(th), ":", color="0.55", lw=0.9,
            label="reach")
    _rects(ax, obstacles, color=_OBSTACLE, label="obstacle", edge="0.5")
    if len(unexpected):
        _rects(ax, unexpected, color=_UNEXPECTED, label="unexpected obstacle",
               hatch="///", edge="0.3")
    _rects(ax, goals, color=_GOAL, label="goal")
    ax.plot([bx], [by], "s", color="0.1", ms=6, zorder=6)
    pad = 0.15 * r
    ax.set_xlim(bx - r - pad, bx + r + pad)
    ax.set_ylim(by - r - pad, by + r + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.25)


def draw_cspace(ax, grid, *, field=None, potential=False, contours=False, colorbar=True,
                title="configuration space", highlight=None, highlight_label=None):
    """The c-space labels (theta1 across, theta2 up), optionally the potential.

    ``potential=True`` fills free cells with ``phi`` and adds a colour bar;
    ``contours=True`` draws equipotential lines.  ``highlight`` is a boolean
    mask of cells to tint (e.g. a region with no path).
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    _check_planar(grid, "draw_cspace")
    labels = np.asarray(grid.labels)
    ext = (-np.pi, np.pi, -np.pi, np.pi)
    handles = []
    if potential and field is not None:
        # log10(V_high - phi): the far field of a Dirichlet-heavy potential, which
        # crowds at the high rail, stays visible
        gap = float(field.high) - np.asarray(field.phi)
        ok = (labels == FREE) & (gap > 0)
        shown = np.where(ok, np.log10(np.where(ok, gap, 1.0)), np.nan)
        im = ax.imshow(shown.T, origin="lower", extent=ext, cmap="viridis_r",
                       interpolation="nearest", aspect="auto")
        if colorbar:
            ax.figure.colorbar(im, ax=ax, label=r"$\log_{10}(V_{high} - \phi)$", shrink=0.85)
    if highlight is not None:
        hl = np.where(np.asarray(highlight, bool), 1.0, np.nan)
        ax.imshow(hl.T, origin="lower", extent=ext, interpolation="nearest", aspect="auto",
                  cmap=ListedColormap([(1.0, 0.85, 0.55)]), vmin=0, vmax=1)
        handles.append(Patch(color=(1.0, 0.85, 0.55), label=highlight_label or "highlight"))
    over = np.full(labels.shape, np.nan)
    over[labels == OBSTACLE] = 0
    over[labels == SOURCE] = 1
    over[labels == GOAL] = 2
    cmap = ListedColormap([_OBSTACLE, _SOURCE, _GOAL])
    ax.imshow(over.T, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=2,
              interpolation="nearest", aspect="auto")
    if contours and field is not None:
        th = -np.pi + (np.arange(labels.shape[0]) + 0.5) * 2 * np.pi / labels.shape[0]
        th2 = -np.pi + (np.arange(labels.shape[1]) + 0.5) * 2 * np.pi / labels.shape[1]
        free = labels == FREE
        gap = np.where(free, float(field.high) - np.asarray(field.phi), np.nan)
        ok = free & (gap > 0)
        if ok.sum() > 3:
            # equal steps of log(V_high - phi): the far field of a Dirichlet-heavy
            # potential gets as many lines as the neighbourhood of the goal
            lg = np.where(ok, np.log10(np.where(ok, gap, 1.0)), np.nan)
            lo, hi = np.nanpercentile(lg, [3, 97])
            if hi > lo:
                ax.contour(th, th2, lg.T, levels=np.linspace(lo, hi, 14), colors="#4a90c2",
                           linestyles="solid", linewidths=0.5, alpha=0.6)
                from matplotlib.lines import Line2D

                handles.append(Line2D([], [], color="#4a90c2", lw=0.8, label="equipotential"))
    counts = np.bincount(labels.ravel(), minlength=4)
    handles.append(Patch(color=_OBSTACLE, label="c-space obstacle"))
    if counts[SOURCE]:
        handles.append(Patch(color=_SOURCE, label=r"virtual obstacle ($\sin\theta_2=0$)"))
    handles.append(Patch(color=_GOAL, label="goal"))
    ax.set_xlim(-np.pi, np.pi)
    ax.set_ylim(-np.pi, np.pi)
    _pi_ticks(ax)
    ax.set_xlabel(r"$\theta_1$ (rad)")
    ax.set_ylabel(r"$\theta_2$ (rad)")
    ax.set_title(title)
    return handles


def _break_wraps(q):
    """A configuration path with NaN rows where it wraps across +-pi."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    if len(q) < 2:
        return q
    jump = (np.abs(np.diff(q, axis=0)) > np.pi).any(axis=1)
    if not jump.any():
        return q
    idx = np.flatnonzero(jump) + 1
    return np.insert(q, idx, np.nan, axis=0)


def _cell_angles(cells, shape):
    """Joint angles of the centres of c-space cells (the torus of ``shape`` cells
    per axis over ``[-pi, pi)``)."""
    n = np.asarray(shape, dtype=float)
    return -np.pi + (np.asarray(cells, dtype=float) + 0.5) * (2 * np.pi / n)


def plot_arm_paths(arm, grid, *, obstacles=(), goals=(), unexpected=(), paths=(),
                   labels=None, starts=None, field=None, potential=False, contours=False,
                   highlight=None, highlight_label=None, poses=(), title=None,
                   annotation=None, axes=None, legend=True):
    """Workspace and c-space with configuration paths (radians) and their tip paths.

    Parameters
    ----------
    arm : TwoLinkArm
    grid : Grid
        The c-space grid (from :meth:`TwoLinkArm.cspace`).
    obstacles, goals, unexpected : rectangles
    paths : sequence of ``(T, 2)`` arrays of configurations (radians)
    labels : sequence of str, optional
        Legend text of each path.
    starts : sequence of configurations, optional
        Marked "S" in both panes (default: the first point of each path).
    poses : sequence of configurations
        Arm configurations drawn faintly in the workspace.
    annotation : str, optional
        A boxed note in the c-space pane (e.g. "no path").

    Returns
    -------
    ndarray of two Axes

    Raises
    ------
    ParameterError
        If ``grid`` is not 2-D (see :func:`plot_arm_slices` for more links).
    """
    _check_planar(grid, "plot_arm_paths")
    ax_w, ax_c = arm_axes(axes)
    draw_workspace(ax_w, arm, obstacles=obstacles, goals=goals, unexpected=unexpected)
    handles = draw_cspace(ax_c, grid, field=field, potential=potential, contours=contours,
                          highlight=highlight, highlight_label=highlight_label)
    paths = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths]
    if starts is None:
        starts = [p[0] for p in paths if len(p)]
    for q in poses:
        draw_arm(ax_w, arm, q, color="0.35", alpha=0.25, lw=1.6, joints=False, zorder=3)
    from matplotlib.lines import Line2D

    for i, p in enumerate(paths):
        if not len(p):
            continue
        col = _PATH_COLORS[i % len(_PATH_COLORS)]
        lab = labels[i] if labels is not None else f"path {i + 1}"
        tip = arm.tip(p)
        ax_w.plot(tip[:, 0], tip[:, 1], "-", color=col, lw=1.6, zorder=7, label=lab)
        ax_w.plot(*tip[-1], "o", color=col, ms=4, zorder=8)
        qb = _break_wraps(p)
        ax_c.plot(qb[:, 0], qb[:, 1], "-", color=col, lw=1.6, zorder=7)
        ax_c.plot(*p[-1], "o", color=col, ms=4, zorder=8)
        handles.append(Line2D([], [], color=col, lw=1.6, label=lab))
    many = len(starts) > 1
    for q in starts:
        q = np.asarray(q, dtype=float)
        draw_arm(ax_w, arm, q, color="0.1", lw=1.6 if many else 2.2,
                 alpha=0.45 if many else 1.0)
        tip = arm.tip(q)
        ax_w.annotate("S", tip, xytext=(5, 5), textcoords="offset points", fontsize=12,
                      fontweight="bold", zorder=9)
        ax_c.plot(*q, "o", mfc="white", mec="k", ms=7, zorder=9)
        ax_c.annotate("S", q, xytext=(5, 5), textcoords="offset points", fontsize=12,
                      fontweight="bold", zorder=9)
    if annotation:
        ax_c.text(0.03, 0.97, annotation, transform=ax_c.transAxes, va="top", ha="left",
                  fontsize=10, zorder=10,
                  bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.4", alpha=0.92))
    if legend:
        _legend_below(ax_w)
        _legend_below(ax_c, handles)
    if title:
        ax_w.figure.suptitle(title, fontsize=13)
    return np.array([ax_w, ax_c], dtype=object)


def plot_trajectory(traj, axes=None, *, title=None, every=None, field=None):
    """A control run: arm poses along the way, contacts marked, both spaces.

    For a two-link arm; :func:`plot_trajectory_slices` draws runs of more
    links (and ``Trajectory.plot()`` picks it for them).
    """
    _check_planar(traj.grid, "plot_trajectory")
    q = np.asarray(traj.q)
    n = len(q)
    if every is None:
        every = max(1, n // 25)
    poses = q[::every]
    status = traj.status
    note = f"status: {status}\n{len(traj.contacts)} contact steps, t = {traj.t[-1]:.1f} s"
    axes = plot_arm_paths(traj.arm, traj.grid, obstacles=traj.obstacles, goals=(),
                          unexpected=traj.unexpected, paths=[q],
                          labels=[f"tip path ({status})"], starts=[q[0]], poses=poses,
                          field=field, contours=field is not None, title=title,
                          annotation=note, axes=axes, legend=False)
    ax_w, ax_c = axes
    if len(traj.goals):
        _rects(ax_w, traj.goals, color=_GOAL, label="goal")
    if traj.contacts:
        pts = np.array([c.point for c in traj.contacts])
        qs = np.array([c.q for c in traj.contacts])
        ax_w.plot(pts[:, 0], pts[:, 1], "x", color="#d62728", ms=5, mew=1.2, zorder=9,
                  label="contact point")
        ax_c.plot(qs[:, 0], qs[:, 1], "x", color="#d62728", ms=5, mew=1.2, zorder=9)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    _legend_below(ax_w)
    h = [Patch(color=_OBSTACLE, label="c-space obstacle (mapped)"),
         Patch(color=_GOAL, label="goal"),
         Line2D([], [], color=_PATH_COLORS[0], lw=1.6, label="configuration"),
         Line2D([], [], ls="", marker="x", color="#d62728", label="contact")]
    if np.any(traj.grid.labels == SOURCE):
        h.insert(1, Patch(color=_SOURCE, label=r"virtual obstacle ($\sin\theta_2=0$)"))
    if field is not None:
        h.append(Line2D([], [], color="#4a90c2", lw=0.8, label="equipotential"))
    _legend_below(ax_c, h)
    return axes


def plot_contact(event, grad, axes=None, *, arm=None, obstacle=None, title=None):
    """The forces and velocities at one contact (the paper's figure 14).

    Left: the arm touching the obstacle, the contact point, the normal force
    and its friction part.  Right: joint space, the streamline command
    ``v_psi``, the sensed torque ``f`` and its projection ``v_phi`` onto the
    equipotential (the line orthogonal to ``grad``), as the control law
    recorded them on the event (``v_command``, ``torque``,
    ``v_equipotential``, and the command taken, ``v_follow``).

    A two-joint event is drawn on the axes :math:`(\\dot\\theta_1,
    \\dot\\theta_2)`.  With more joints the equipotential is a hyperplane, so
    the right panel is a plane through ``grad`` (:func:`contact_plane`): its
    axes are the unit gradient and the part of ``v_psi`` orthogonal to it
    (of the sensed torque where ``v_psi`` is along the gradient, as the
    descent command is), the equipotential's direction within that plane.
    Each vector is drawn as its projection, the fraction of it that lies
    in the plane given in the legend.
    """
    from ._core import new_figure

    if axes is None:
        fig, axes = new_figure(1, 2, figsize=(11, 5))
        fig.subplots_adjust(left=0.07, right=0.97, bottom=0.11, top=0.88, wspace=0.25)
    ax_w, ax_j = axes
    if arm is not None:
        draw_arm(ax_w, arm, event.q, color="0.2")
        if obstacle is not None:
            _rects(ax_w, [obstacle], color=_UNEXPECTED, hatch="///", edge="0.3",
                   label="obstacle")
        p = np.asarray(event.point)
        f = np.asarray(event.force)
        fn = np.asarray(event.normal) * float(np.dot(f, event.normal))
        ff = f - fn
        s = 0.45 / max(np.linalg.norm(f), 1e-12)
        for vec, col, lab in ((f, "#d62728", "f (sensed)"), (fn, "#1f77b4", r"$f_n$"),
                              (ff, "#2ca02c", r"$f_f$ (friction)")):
            if np.linalg.norm(vec) > 1e-12:
                ax_w.annotate("", p + s * vec, p, arrowprops=dict(arrowstyle="->", color=col,
                                                                  lw=2))
                ax_w.plot([], [], color=col, lw=2, label=lab)
        ax_w.plot(*p, "o", color="k", ms=5, label="contact point")
        pts = np.vstack([np.asarray(arm.links(np.asarray(event.q, dtype=float))), p[None]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        c = 0.5 * (lo + hi)
        half = 0.6 * max(hi - lo) + 0.3
        ax_w.set_xlim(c[0] - half, c[0] + half)
        ax_w.set_ylim(c[1] - half, c[1] + half)
        ax_w.set_aspect("equal")
        ax_w.set_xlabel("x (m)")
        ax_w.set_ylabel("y (m)")
        ax_w.set_title(f"contact on link {event.link + 1} (workspace)")
        ax_w.legend(loc="best", fontsize=8)
        ax_w.grid(True, alpha=0.25)
    g = np.asarray(grad, dtype=float)
    gn = g / max(np.linalg.norm(g), 1e-300)
    vpsi = np.asarray(event.v_command, dtype=float)
    tau = np.asarray(event.torque, dtype=float)
    vphi = np.asarray(event.v_equipotential, dtype=float)
    cmd = np.asarray(event.v_follow, dtype=float)

    def unit(v):
        n = np.linalg.norm(v)
        return v / n if n > 0 else v

    vectors = ((vpsi, "#1f77b4", r"$v_\psi$ (streamline command)", "-"),
               (tau, "#d62728", r"$f$ (sensed joint torques)", "-"),
               (vphi, "#2ca02c", r"$v_\phi = v_\psi \times (f \times v_\psi)$", "-"),
               (cmd, "#9467bd", "command taken (sliding part kept)", ":"))
    if gn.size == 2:
        basis = None
        eq = np.array([-gn[1], gn[0]])
        xlabel, ylabel = r"$\dot\theta_1$ direction (normalised)", \
            r"$\dot\theta_2$ direction (normalised)"
        title_j = "joint space at the contact"
    else:
        basis = contact_plane(gn, vpsi, tau)
        eq = np.array([1.0, 0.0])
        xlabel = "along the equipotential, in the plane (normalised)"
        ylabel = r"along $\nabla\phi$ (normalised)"
        title_j = f"joint space at the contact ({gn.size} joints, one plane)"
    ax_j.plot([-1.3 * eq[0], 1.3 * eq[0]], [-1.3 * eq[1], 1.3 * eq[1]], "--", color="0.5",
              label="equipotential (tangent)")
    for vec, col, lab, ls in vectors:
        u = unit(vec)
        if basis is not None:
            u = basis @ u
            lab = f"{lab}, {100 * float(np.linalg.norm(u)):.0f} % in the plane"
        ax_j.annotate("", u, (0, 0), arrowprops=dict(arrowstyle="->", color=col, lw=2.2,
                                                     ls=ls))
        ax_j.plot([], [], color=col, lw=2.2, ls=ls, label=lab)
    ax_j.plot(0, 0, "ko", ms=5)
    ax_j.set_xlim(-1.5, 1.5)
    ax_j.set_ylim(-1.5, 1.5)
    ax_j.set_aspect("equal")
    ax_j.set_xlabel(xlabel)
    ax_j.set_ylabel(ylabel)
    ax_j.set_title(title_j)
    ax_j.legend(loc="lower left", fontsize=8)
    ax_j.grid(True, alpha=0.25)
    if title:
        ax_w.figure.suptitle(title, fontsize=13)
    return np.asarray([ax_w, ax_j], dtype=object)


def contact_plane(grad, v_command, torque) -> np.ndarray:
    """Rows: an orthonormal basis ``(t, n)`` of the joint-space plane drawn by
    :func:`plot_contact` for three or more joints.

    ``n`` is the unit gradient; ``t`` the part of ``v_command`` orthogonal to
    it, normalised (the equipotential's direction in the plane), or of
    ``torque`` where the command is parallel to the gradient, or a unit axis
    where both are.
    """
    g = np.asarray(grad, dtype=float)
    n = g / max(np.linalg.norm(g), 1e-300)
    for v in (v_command, torque, *np.eye(n.size)):
        v = np.asarray(v, dtype=float)
        t = v - (v @ n) * n
        norm = np.linalg.norm(t)
        if norm > 1e-9 * max(np.linalg.norm(v), 1e-300):
            return np.vstack([t / norm, n])
    raise AssertionError("unreachable: some unit axis is not parallel to grad")


def plot_map_update(update, axes=None, *, arm=None, obstacles=(), unexpected=(), goals=(),
                    trajectory=None, rerun=None, title=None):
    """The c-space after a map update: new obstacle cells circled (figure 19)."""
    from matplotlib.lines import Line2D

    _check_planar(update.grid, "plot_map_update")
    if axes is None:
        axes = arm_axes()
    ax_w, ax_c = axes
    if arm is not None:
        draw_workspace(ax_w, arm, obstacles=obstacles, goals=goals, unexpected=unexpected)
        if trajectory is not None and trajectory.contacts:
            pts = np.array([c.point for c in trajectory.contacts])
            ax_w.plot(pts[:, 0], pts[:, 1], "x", color="#d62728", ms=5, label="sensed contact")
        _legend_below(ax_w)
    handles = draw_cspace(ax_c, update.grid, title="configuration space after the update")
    cells = np.asarray(update.new_cells).reshape(-1, 2)
    if len(cells):
        q = _cell_angles(cells, update.grid.shape)
        ax_c.plot(q[:, 0], q[:, 1], "o", mfc="none", mec="#d62728", ms=9, mew=1.4, zorder=8)
        handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="#d62728",
                              label=f"new obstacle cells ({len(cells)})"))
    for run, col, lab in ((trajectory, _PATH_COLORS[0], "run that sensed the contacts"),
                          (rerun, _PATH_COLORS[2], "run on the re-solved field")):
        if run is None:
            continue
        qb = _break_wraps(run.q)
        ax_c.plot(qb[:, 0], qb[:, 1], "-", color=col, lw=1.4, alpha=0.9)
        handles.append(Line2D([], [], color=col, lw=1.4,
                              label=f"{lab} ({run.status}, {len(run.contacts)} contacts)"))
        if arm is not None:
            tip = arm.tip(run.q)
            ax_w.plot(tip[:, 0], tip[:, 1], "-", color=col, lw=1.4, alpha=0.9)
    _legend_below(ax_c, handles, ncol=2)
    note = (f"warm re-solve: {update.warm_iterations} it, {update.warm_time * 1e3:.0f} ms\n"
            f"cold solve:    {update.cold_iterations} it, {update.cold_time * 1e3:.0f} ms\n"
            f"max |warm - cold| = {update.max_difference:.1e}")
    ax_c.text(0.03, 0.97, note, transform=ax_c.transAxes, va="top", ha="left", fontsize=9,
              family="monospace",
              bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.4", alpha=0.92))
    if title:
        ax_c.figure.suptitle(title, fontsize=13)
    return np.asarray([ax_w, ax_c], dtype=object)


def plot_anytime_starts(grid, field, paths, labels, *, run_times, times, error, start_times,
                        grid_scale, axes=None, title=None):
    """Runs started at stages of the grid's settling (anytime control).

    Left: the paths over the c-space, coloured over the settled potential
    (with its colour bar); the last path is the settled field's run.
    Middle: the first joint (unwrapped) against arm time, where a run that
    started early lingers while the field forms.  Right: the grid's voltage
    error against the circuit's time, each start marked and the circuit time
    its run spanned shaded.

    Parameters
    ----------
    grid : Grid
        The c-space grid.
    field : Field
        The settled field (drawn as the potential).
    paths : sequence of ``(T, 2)`` configuration arrays (rad)
        One per start, then the settled field's run.
    labels : sequence of str
    run_times : sequence of ``(T,)`` arrays
        Arm times (s) of each path's samples.
    times, error : arrays
        The transient's sample times (s) and its largest voltage error (V).
    start_times : sequence of float
        Circuit time (s) of each start (one fewer than ``paths``).
    grid_scale : float
        Circuit seconds per arm second.

    Returns
    -------
    ndarray of three Axes
    """
    from matplotlib.lines import Line2D

    from ._core import new_figure

    _check_planar(grid, "plot_anytime_starts")
    if axes is None:
        fig, axes = new_figure(1, 3, figsize=(17.0, 5.9),
                               gridspec_kw={"width_ratios": [1.15, 1, 1]})
        fig.subplots_adjust(left=0.05, right=0.98, bottom=0.25, top=0.88, wspace=0.3)
    ax_c, ax_q, ax_t = axes
    handles = draw_cspace(ax_c, grid, field=field, potential=True,
                          title="paths over the configuration space")
    n = len(paths)
    colors = ["k" if i == n - 1 else _PATH_COLORS[i % len(_PATH_COLORS)] for i in range(n)]
    for i, (q, tq, lab, col) in enumerate(zip(paths, run_times, labels, colors)):
        q = np.asarray(q, dtype=float)
        ls = "--" if i == n - 1 else "-"
        qb = _break_wraps(q)
        ax_c.plot(qb[:, 0], qb[:, 1], ls, color=col, lw=1.5, zorder=7)
        ax_c.plot(*q[-1], "o", color=col, ms=4, zorder=8)
        ax_q.plot(tq, np.unwrap(q[:, 0]), ls, color=col, lw=1.5)
        handles.append(Line2D([], [], color=col, ls=ls, lw=1.5, label=lab))
    if n:
        q0 = np.asarray(paths[0])[0]
        ax_c.plot(*q0, "o", mfc="white", mec="k", ms=7, zorder=9)
        ax_c.annotate("S", q0, xytext=(5, 5), textcoords="offset points", fontsize=12,
                      fontweight="bold", zorder=9)
    _legend_below(ax_c, handles, ncol=2)
    ax_q.set_xlabel("arm time (s)")
    ax_q.set_ylabel(r"$\theta_1$, unwrapped (rad)")
    ax_q.set_title("the first joint against time", fontsize=10)
    ax_q.grid(True, alpha=0.25)
    t = np.asarray(times, dtype=float)
    err = np.asarray(error, dtype=float)
    pos = (t > 0) & (err > 0)
    ax_t.loglog(t[pos], err[pos], "-", color="0.2", lw=1.5, label="largest voltage error")
    for i, t0 in enumerate(start_times):
        t1 = t0 + grid_scale * float(np.asarray(run_times[i])[-1])
        ax_t.axvspan(t0, t1, ymin=0.02 + 0.05 * i, ymax=0.06 + 0.05 * i, color=colors[i],
                     alpha=0.8)
        ax_t.axvline(t0, color=colors[i], lw=1.2, label=f"start: {labels[i].split(' (')[0]}")
    ax_t.set_xlabel("circuit time since the rails switched on (s)")
    ax_t.set_ylabel(r"$\max_i |V_i(t) - V_{i,\infty}|$ (V)")
    ax_t.set_title(f"the grid settling\n(bars: the circuit time each run spans, "
                   f"{grid_scale:.2g} circuit s per arm s)", fontsize=10)
    ax_t.grid(True, which="both", alpha=0.25)
    ax_t.legend(loc="center left", fontsize=8)
    if title:
        ax_c.figure.suptitle(title, fontsize=13)
    return np.asarray([ax_c, ax_q, ax_t], dtype=object)


def plot_rewired_run(traj, axes=None, *, field=None, reference=None, title=None):
    """A map update in hardware: the run, the cells switched to the rail mid-run.

    Left: the workspace, the tip path (and the run without the update,
    ``reference``, dashed) and the contact points.  Right: the c-space as
    rewired, coloured by ``field`` (a Field on it, e.g. the settled
    potential after the last switch) with its colour bar, the switched cells
    circled, the path before the first switch and after it, the switches
    starred.

    Returns
    -------
    ndarray of two Axes
    """
    from matplotlib.lines import Line2D

    grid = traj.rewires[-1].transient.grid if traj.rewires else traj.grid
    _check_planar(grid, "plot_rewired_run")
    ax_w, ax_c = arm_axes(axes, figsize=(11.5, 7.2))
    if axes is None:  # room for four rows of legend below
        ax_w.figure.subplots_adjust(bottom=0.25, top=0.9)
    draw_workspace(ax_w, traj.arm, obstacles=traj.obstacles, goals=traj.goals,
                   unexpected=traj.unexpected)
    handles = draw_cspace(ax_c, grid, field=field, potential=field is not None,
                          title="configuration space, rewired in the run")
    q = np.asarray(traj.q)
    split = traj.rewires[0].step if traj.rewires else len(q) - 1
    parts = ((q[: split + 1], _PATH_COLORS[0], "before the first switch"),
             (q[split:], _PATH_COLORS[2], "after it (the grid re-settling)"))
    for part, col, lab in parts:
        if len(part) < 2:
            continue
        qb = _break_wraps(part)
        ax_c.plot(qb[:, 0], qb[:, 1], "-", color=col, lw=1.6, zorder=7)
        tip = traj.arm.tip(part)
        ax_w.plot(tip[:, 0], tip[:, 1], "-", color=col, lw=1.6, zorder=7, label=lab)
        handles.append(Line2D([], [], color=col, lw=1.6, label=lab))
    if reference is not None:
        qr = _break_wraps(reference.q)
        ax_c.plot(qr[:, 0], qr[:, 1], "--", color="0.3", lw=1.1, zorder=6)
        tip = traj.arm.tip(np.asarray(reference.q))
        ax_w.plot(tip[:, 0], tip[:, 1], "--", color="0.3", lw=1.1, zorder=6,
                  label=f"no map update ({len(reference.contacts)} contact steps)")
        handles.append(Line2D([], [], color="0.3", ls="--", lw=1.1, label="no map update"))
    ax_c.plot(*q[0], "o", mfc="white", mec="k", ms=7, zorder=9)
    ax_c.annotate("S", q[0], xytext=(5, 5), textcoords="offset points", fontsize=12,
                  fontweight="bold", zorder=9)
    for qq in q[:: max(1, len(q) // 20)]:
        draw_arm(ax_w, traj.arm, qq, color="0.35", alpha=0.25, lw=1.6, joints=False, zorder=3)
    if traj.contacts:
        pts = np.array([c.point for c in traj.contacts])
        ax_w.plot(pts[:, 0], pts[:, 1], "x", color="#d62728", ms=5, mew=1.2, zorder=9,
                  label="contact point")
    cells = [np.asarray(r.cells).reshape(-1, 2) for r in traj.rewires]
    if cells:
        qc = _cell_angles(np.concatenate(cells), grid.shape)
        ax_c.plot(qc[:, 0], qc[:, 1], "o", mfc="none", mec="#d62728", ms=9, mew=1.4, zorder=8)
        qs = q[[r.step for r in traj.rewires]]
        ax_c.plot(qs[:, 0], qs[:, 1], "*", color="#ff7f0e", ms=11, mec="k", zorder=9)
        handles += [Line2D([], [], ls="", marker="o", mfc="none", mec="#d62728",
                           label=f"cells switched to the rail ({len(qc)})"),
                    Line2D([], [], ls="", marker="*", color="#ff7f0e", mec="k",
                           label="where the arm was at each switch")]
    _legend_below(ax_w, ncol=2)
    _legend_below(ax_c, handles, ncol=2)
    when = ", ".join(f"{r.time:.2f} s" for r in traj.rewires) or "none"
    note = (f"status: {traj.status}, {traj.length:.2f} rad\n{len(traj.contacts)} contact steps"
            f"\nswitches at t = {when}")
    ax_c.text(0.03, 0.97, note, transform=ax_c.transAxes, va="top", ha="left", fontsize=9,
              bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.4", alpha=0.92),
              zorder=10)
    if title:
        ax_c.figure.suptitle(title, fontsize=13)
    return np.asarray([ax_w, ax_c], dtype=object)
