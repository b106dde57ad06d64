"""Every figure resistgrid draws.

matplotlib is imported inside these functions only, never at import time
of the library, and resistgrid never selects a matplotlib backend: figures
are drawn on the user's own backend, or, inside :func:`offscreen` (what the
command line uses), as bare figures outside pyplot that are only written to
files.  Each family of figures has its own private module; result
objects' ``.plot()`` methods delegate here.
"""

from ._arm import (
    arm_axes,
    contact_plane,
    draw_arm,
    draw_cspace,
    draw_workspace,
    plot_anytime_starts,
    plot_arm_paths,
    plot_contact,
    plot_map_update,
    plot_rewired_run,
    plot_trajectory,
)
from ._arm3 import (
    draw_cspace_projection,
    draw_cspace_slice,
    plot_arm_slices,
    plot_trajectory_slices,
)
from ._core import new_axes, new_figure, offscreen, plot_field, plot_labels, save_figure
from ._paths import plot_normals, plot_path, plot_paths
from ._spice import (
    plot_angle_histogram,
    plot_angle_map,
    plot_comparison,
    plot_depth,
    plot_transient_agreement,
)
from ._study import plot_error_map, plot_sweep, plot_trial, plot_walks
from ._transient import plot_settling, plot_transient

__all__ = [
    "arm_axes",
    "contact_plane",
    "draw_arm",
    "draw_cspace",
    "draw_cspace_projection",
    "draw_cspace_slice",
    "draw_workspace",
    "new_axes",
    "new_figure",
    "offscreen",
    "plot_angle_histogram",
    "plot_angle_map",
    "plot_anytime_starts",
    "plot_arm_paths",
    "plot_arm_slices",
    "plot_comparison",
    "plot_contact",
    "plot_depth",
    "plot_error_map",
    "plot_field",
    "plot_labels",
    "plot_map_update",
    "plot_normals",
    "plot_path",
    "plot_paths",
    "plot_rewired_run",
    "plot_settling",
    "plot_sweep",
    "plot_trajectory",
    "plot_trajectory_slices",
    "plot_transient",
    "plot_transient_agreement",
    "plot_trial",
    "plot_walks",
    "save_figure",
]
