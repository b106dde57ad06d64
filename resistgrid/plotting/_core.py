"""Shared figure helpers and the potential map."""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

from ..exceptions import ParameterError
from ..grid import GOAL, OBSTACLE, SOURCE

__all__ = ["new_axes", "new_figure", "offscreen", "plot_field", "plot_labels", "save_figure"]

#: Whether new figures are bare ``matplotlib.figure.Figure`` objects (drawn for a
#: file, outside pyplot) rather than pyplot figures on the user's backend.
_OFFSCREEN: ContextVar[bool] = ContextVar("resistgrid_offscreen_figures", default=False)


@contextmanager
def offscreen():
    """Draw new figures outside pyplot, for writing to files.

    Inside the ``with`` block every figure that resistgrid creates is a bare
    :class:`matplotlib.figure.Figure`: pyplot's list of figures, its current
    figure and the user's backend are left untouched, and nothing is shown.
    Outside it, figures are pyplot's, on whatever backend the user chose
    (resistgrid never selects one).

    Examples
    --------
    >>> import resistgrid as rg
    >>> from resistgrid.plotting import offscreen
    >>> field = rg.solve(rg.gallery.corridor(8))
    >>> with offscreen():
    ...     ax = field.plot()
    >>> ax.figure.canvas.manager is None     # not registered with pyplot
    True
    """
    token = _OFFSCREEN.set(True)
    try:
        yield
    finally:
        _OFFSCREEN.reset(token)


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize=(6, 5), **kwargs):
    """A new figure and its Axes, like ``pyplot.subplots``.

    Inside :func:`offscreen`, a bare ``Figure`` unknown to pyplot; otherwise
    a pyplot figure on the user's current backend.
    """
    if _OFFSCREEN.get():
        from matplotlib.figure import Figure

        layout = kwargs.pop("layout", None)
        fig = Figure(figsize=figsize, layout=layout)
        return fig, fig.subplots(nrows, ncols, **kwargs)
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, figsize=figsize, **kwargs)


def new_axes(ax=None, *, figsize=(6, 5)):
    """``ax`` if given, else the Axes of a new figure (see :func:`new_figure`)."""
    if ax is not None:
        return ax
    _, ax = new_figure(figsize=figsize, layout="constrained")
    return ax


def save_figure(fig_or_ax, path, *, dpi: int = 120) -> None:
    """Save a figure (or the figure of an Axes, or of an array of Axes) as a
    PNG, atomically, and close it.

    A pyplot figure is closed (removed from pyplot's list); a bare figure
    made inside :func:`offscreen` needs no closing.
    """
    from .._atomic import atomic_write

    if isinstance(fig_or_ax, (list, tuple)) or hasattr(fig_or_ax, "flat"):
        fig_or_ax = next(iter(np.asarray(fig_or_ax, dtype=object).flat))
    fig = getattr(fig_or_ax, "figure", fig_or_ax)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    if getattr(fig.canvas, "manager", None) is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)


def _slice2d(arr, labels):
    """A 2-D view of an n-D array: the middle slice of the leading axes."""
    while arr.ndim > 2:
        mid = arr.shape[0] // 2
        arr, labels = arr[mid], labels[mid]
    return arr, labels


def plot_labels(labels, ax=None, *, alpha_obstacles: float = 1.0):
    """Overlay obstacles (grey), sources (dark red) and goals (black) on ``ax``."""
    from matplotlib.colors import ListedColormap

    labels = np.asarray(labels)
    if labels.ndim != 2:
        raise ParameterError(f"labels must be a 2-D array of cell labels; got shape {labels.shape}")
    ax = new_axes(ax)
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
    image, label = field.image(log=log)
    shown, lab2 = _slice2d(image, labels)
    im = ax.imshow(shown, cmap=cmap, origin="upper", interpolation="nearest")
    plot_labels(lab2, ax)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=label, shrink=0.85)
    ax.set_xlabel("column (axis 1)")
    ax.set_ylabel("row (axis 0)")
    extra = " (middle slice)" if phi.ndim > 2 else ""
    ax.set_title(title or f"{field.bc} potential, {field.method} solve{extra}")
    return ax
