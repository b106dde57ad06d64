"""resistgrid: an analogue resistive-grid path planner, emulated.

Harmonic potentials on n-D grids computed as the node voltages of a
resistor network (Kirchhoff's equations), with direct, relaxation and
multigrid solvers, and the tools to turn them into robot paths.
"""

from . import exceptions, gallery, solvers
from ._version import __version__
from .exceptions import (
    ConvergenceWarning,
    FlatFieldWarning,
    GridError,
    MapFormatError,
    NetlistError,
    NetlistWarning,
    ParameterError,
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
from .solvers import METHODS, resolve, solve
from .superposition import BlendedField, blend

#: Submodules loaded on first attribute access (keeps ``import resistgrid`` light).
_LAZY_MODULES = ("arm", "control", "demo", "dynamics", "io", "nonideal", "normals", "paths",
                 "plotting", "precision", "spice", "study")

#: Public names re-exported from those submodules, loaded on first access.
_LAZY_NAMES = {
    "Path": "paths",
    "Planner": "paths",
    "current_path": "paths",
    "plan": "paths",
    "streamline": "paths",
    "Scenario": "io",
    "cell_to_world": "io",
    "load_map": "io",
    "load_scenarios": "io",
    "world_to_cell": "io",
    "SurfaceNormals": "normals",
    "surface_normals": "normals",
    "RobustField": "precision",
    "solve_robust": "precision",
    "TwoLinkArm": "arm",
    "Trajectory": "control",
    "simulate": "control",
    "Transient": "dynamics",
    "transient": "dynamics",
}


def __getattr__(name):
    import importlib

    if name in _LAZY_MODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    elif name in _LAZY_NAMES:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY_NAMES[name]}"), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # resolved once: later lookups are plain attribute reads
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY_MODULES) | set(_LAZY_NAMES))


__all__ = [
    "BlendedField",
    "ConvergenceWarning",
    "FREE",
    "Field",
    "FlatFieldWarning",
    "GOAL",
    "Grid",
    "GridError",
    "METHODS",
    "MapFormatError",
    "NetlistError",
    "NetlistWarning",
    "Network",
    "OBSTACLE",
    "ParameterError",
    "Path",
    "Planner",
    "ProblemTooLargeError",
    "ResistGridError",
    "ResistGridWarning",
    "RobustField",
    "SOURCE",
    "Scenario",
    "SimulatorError",
    "SimulatorNotFoundError",
    "SingularNetworkError",
    "SurfaceNormals",
    "Trajectory",
    "Transient",
    "TwoLinkArm",
    "__version__",
    "arm",
    "blend",
    "build_network",
    "cell_to_world",
    "circuit_conductances",
    "control",
    "current_path",
    "demo",
    "dynamics",
    "exceptions",
    "gallery",
    "io",
    "load_map",
    "load_scenarios",
    "node_gradient",
    "nonideal",
    "normals",
    "paths",
    "plan",
    "plotting",
    "precision",
    "resolve",
    "simulate",
    "solve",
    "solve_robust",
    "solvers",
    "spice",
    "streamline",
    "study",
    "surface_normals",
    "transient",
    "world_to_cell",
]
