"""Figures of robot paths and of obstacle surface normals."""

from __future__ import annotations

import numpy as np

from ._core import _slice2d, new_axes, plot_field, plot_labels

__all__ = ["plot_normals", "plot_path", "plot_paths"]


def _segments(points: np.ndarray, shape, periodic):
    """Split a polyline where it wraps around a periodic axis."""
    if len(points) < 2:
        return [points]
    jump = np.zeros(len(points) - 1, dtype=bool)
    for a, (n, per) in enumerate(zip(shape, periodic)):
        if per:
            jump |= np.abs(np.diff(points[:, a])) > n / 2
    cuts = np.flatnonzero(jump) + 1
    return np.split(points, cuts)


def plot_paths(paths, ax=None, *, field=None, title: str | None = None, background: bool = True,
               colors=None, labels=None):
    """Draw several paths over one field (or the grid's labels); returns the Axes.

    Reached paths are solid with a round marker at the goal; paths that did
    not reach a goal are dashed and end in a cross.
    """
    paths = list(paths)
    if not paths:
        raise ValueError("plot_paths needs at least one path")
    fld = field if field is not None else paths[0].field
    grid = fld.grid if fld is not None else None
    ax = new_axes(ax)
    if background and fld is not None and fld.phi.ndim == 2:
        plot_field(fld, ax=ax, title=title or "")
    elif grid is not None and grid.ndim >= 2:
        _, lab2 = _slice2d(np.zeros(grid.shape), grid.labels)
        plot_labels(lab2, ax)
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("tab10")
    for k, p in enumerate(paths):
        pts = np.asarray(p.points, dtype=float)
        color = colors[k] if colors is not None else ("white" if len(paths) == 1 else cmap(k % 10))
        style = "-" if p.reached else "--"
        lbl = labels[k] if labels is not None else None
        if pts.shape[1] == 1:
            ax.plot(pts[:, 0], np.zeros(len(pts)), style, color=color, lw=1.6, label=lbl)
            continue
        shape = p.field.grid.shape if p.field is not None else (np.inf,) * pts.shape[1]
        per = p.field.grid.periodic if p.field is not None else (False,) * pts.shape[1]
        for j, seg in enumerate(_segments(pts[:, -2:], shape[-2:], per[-2:])):
            ax.plot(seg[:, 1], seg[:, 0], style, color=color, lw=1.6,
                    label=lbl if j == 0 else None)
        ax.plot(pts[0, -1], pts[0, -2], "o", ms=6, mfc="none", mec=color, mew=1.5)
        ax.plot(pts[-1, -1], pts[-1, -2], "o" if p.reached else "x", ms=5, color=color)
    if labels is not None:
        ax.legend(loc="best", fontsize="small")
    if title is not None:
        ax.set_title(title)
    ax.set_xlabel("column (axis 1)")
    ax.set_ylabel("row (axis 0)")
    return ax


def plot_path(path, ax=None, **kwargs):
    """Draw one path over its field; returns the Axes."""
    if "title" not in kwargs:
        kwargs["title"] = (f"{path.method} ({path.representation}): {path.status}, "
                           f"length {path.length:.1f} cells")
    return plot_paths([path], ax=ax, **kwargs)


def plot_normals(normals, ax=None, *, title: str | None = None, every: int = 1):
    """Arrows of the outward surface normals over the obstacles (2-D, or the
    middle slice of an n-D grid); returns the Axes."""
    ax = new_axes(ax)
    grid = normals.grid
    cells = np.asarray(normals.cells)
    vec = np.asarray(normals.normals)
    if grid.ndim == 1:
        raise ValueError("plot_normals draws 2-D or higher grids; got a 1-D grid")
    labels = grid.labels
    if grid.ndim > 2:
        lead = tuple(n // 2 for n in grid.shape[:-2])
        keep = (cells[:, :-2] == np.array(lead)).all(axis=1)
        cells, vec = cells[keep], vec[keep]
        labels = labels[lead]
    plot_labels(labels, ax)
    cells, vec = cells[::every], vec[::every]
    ok = np.isfinite(vec).all(axis=1)
    # quiver in (x = column, y = row) with rows growing downwards
    ax.quiver(cells[ok, -1], cells[ok, -2], vec[ok, -1], -vec[ok, -2], color="tab:red",
              angles="xy", scale_units="xy", scale=0.6, width=0.004)
    ax.set_xlim(-0.5, labels.shape[1] - 0.5)
    ax.set_ylim(labels.shape[0] - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("column (axis 1)")
    ax.set_ylabel("row (axis 0)")
    extra = " (middle slice)" if grid.ndim > 2 else ""
    ax.set_title(title or f"outward surface normals from the Dirichlet gradient{extra}")
    return ax
