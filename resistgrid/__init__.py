"""resistgrid: an analogue resistive-grid path planner, emulated.

Harmonic potentials on n-D grids computed as the node voltages of a
resistor network (Kirchhoff's equations), with direct, relaxation and
multigrid solvers, and the tools to turn them into robot paths.
"""

from importlib.metadata import PackageNotFoundError, version

from . import exceptions, gallery, solvers
from .exceptions import (
    ConvergenceWarning,
    FlatFieldWarning,
    GridError,
    MapFormatError,
    NetlistError,
    ProblemTooLargeError,
    ResistGridError,
    ResistGridWarning,
    SimulatorError,
    SimulatorNotFoundError,
    SingularNetworkError,
)
from .field import Field, node_gradient
from .grid import FREE, GOAL, OBSTACLE, SOURCE, Grid
from .network import Network, build_network, circuit_conductances
from .solvers import METHODS, solve
from .superposition import BlendedField, blend

#: Submodules loaded on first attribute access (keeps ``import resistgrid`` light).
_LAZY_MODULES = ("arm", "control", "io", "nonideal", "normals", "paths", "plotting",
                 "precision", "spice", "study")

#: Public names re-exported from those submodules, loaded on first access.
_LAZY_NAMES = {
    "Path": "paths",
    "current_path": "paths",
    "streamline": "paths",
    "Scenario": "io",
    "cell_to_world": "io",
    "load_map": "io",
    "load_scenarios": "io",
    "world_to_cell": "io",
    "surface_normals": "normals",
    "RobustField": "precision",
    "solve_robust": "precision",
}


def __getattr__(name):
    import importlib

    if name in _LAZY_MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY_NAMES:
        mod = importlib.import_module(f"{__name__}.{_LAZY_NAMES[name]}")
        return getattr(mod, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY_MODULES) | set(_LAZY_NAMES))


try:
    __version__ = version("resistgrid")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "FREE",
    "GOAL",
    "METHODS",
    "OBSTACLE",
    "SOURCE",
    "BlendedField",
    "ConvergenceWarning",
    "Field",
    "FlatFieldWarning",
    "Grid",
    "GridError",
    "MapFormatError",
    "NetlistError",
    "Network",
    "ProblemTooLargeError",
    "ResistGridError",
    "ResistGridWarning",
    "SimulatorError",
    "SimulatorNotFoundError",
    "SingularNetworkError",
    "__version__",
    "blend",
    "build_network",
    "circuit_conductances",
    "exceptions",
    "gallery",
    "node_gradient",
    "solve",
    "solvers",
]
