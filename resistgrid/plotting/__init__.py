"""Every figure resistgrid draws.

matplotlib is imported inside these functions only, never at import time
of the library.  Each family of figures has its own private module; result
objects' ``.plot()`` methods delegate here.
"""

from ._core import new_axes, plot_field, plot_labels, save_figure

__all__ = ["new_axes", "plot_field", "plot_labels", "save_figure"]
