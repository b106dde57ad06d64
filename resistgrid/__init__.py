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
