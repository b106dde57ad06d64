"""Shared figure helpers and the potential map."""

from __future__ import annotations

import numpy as np

from ..grid import GOAL, OBSTACLE, SOURCE

__all__ = ["new_axes", "plot_field", "plot_labels", "save_figure"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        import os

        if not os.environ.get("DISPLAY"):
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_axes(ax=None, *, figsize=(6, 5)):
    """``ax`` if given, else the Axes of a new figure."""
    if ax is not None:
        return ax
    plt = _plt()
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def save_figure(fig_or_ax, path, *, dpi: int = 120) -> None:
    """Save a figure (or an Axes' figure) as a PNG, atomically, and close it."""
    from .._atomic import atomic_write

    fig = getattr(fig_or_ax, "figure", fig_or_ax)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    _plt().close(fig)


def _slice2d(arr, labels):
    """A 2-D view of an n-D array: the middle slice of the leading axes."""
    while arr.ndim > 2:
        mid = arr.shape[0] // 2
        arr, labels = arr[mid], labels[mid]
    return arr, labels


def plot_labels(labels, ax=None, *, alpha_obstacles: float = 1.0):
    """Overlay obstacles (grey), sources (dark red) and goals (black) on ``ax``."""
    from matplotlib.colors import ListedColormap

    ax = new_axes(ax)
    labels = np.asarray(labels)
    over = np.full(labels.shape, np.nan)
    over[labels == OBSTACLE] = 0
    over[labels == SOURCE] = 1
    over[labels == GOAL] = 2
    cmap = ListedColormap([(0.55, 0.55, 0.55, alpha_obstacles), (0.5, 0.0, 0.0, 1.0), (0, 0, 0, 1)])
    ax.imshow(over, cmap=cmap, vmin=0, vmax=2, origin="upper", interpolation="nearest")
    return ax


def plot_field(field, ax=None, *, log: bool | None = None, title: str | None = None,
               colorbar: bool = True, cmap: str = "viridis"):
    """Potential of a solved grid with obstacles, goals and a colour bar.

    For a Dirichlet field, whose values crowd at the high rail far from the
    goal, ``log=True`` (the default when the field is Dirichlet) shows
    ``log10(high - phi)`` so that the far field stays visible.
    """
    ax = new_axes(ax)
    phi = np.asarray(field.phi, dtype=float)
    labels = field.grid.labels
    if phi.ndim == 1:
        x = np.arange(phi.size)
        ax.plot(x, phi, marker="o", ms=3)
        ax.set_xlabel("cell index")
        ax.set_ylabel("potential (V)")
        ax.set_title(title or f"{field.bc} potential ({field.method})")
        ax.grid(True, alpha=0.3)
        return ax
    phi2, lab2 = _slice2d(phi, labels)
    if log is None:
        log = field.bc == "dirichlet"
    free = lab2 == 0
    if log:
        gap = field.high - phi2
        with np.errstate(divide="ignore"):
            shown = np.where(free & (gap > 0), np.log10(np.where(gap > 0, gap, 1.0)), np.nan)
        label = "log10(V_high - phi)"
    else:
        shown = np.where(free, phi2, np.nan)
        label = "potential phi (V)"
    im = ax.imshow(shown, cmap=cmap, origin="upper", interpolation="nearest")
    plot_labels(lab2, ax)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=label, shrink=0.85)
    ax.set_xlabel("column (axis 1)")
    ax.set_ylabel("row (axis 0)")
    extra = " (middle slice)" if phi.ndim > 2 else ""
    ax.set_title(title or f"{field.bc} potential, {field.method} solve{extra}")
    return ax
