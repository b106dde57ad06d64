"""The hardware view against the software one: circuit currents vs relaxation.

Two questions about a resistive-grid planner built from real resistors:

1. Does the circuit compute the same potential as resistgrid?  ngspice's
   node voltages against the direct (sparse LU) solve: max and RMS ``|dV|``.
2. Does a digital relaxation stopped after ``K`` sweeps, or the circuit read
   through an ADC, point the robot the same way as the ideal circuit?  Per
   cell, the current vector against the reference circuit's: the angle
   between them, the relative error of their magnitudes, and whether the
   steepest-descent neighbour is the same.

The second question is only asked where it has an answer: at the cells
whose reference current stands above the noise floor of the comparison
(the float64 rounding of the reference solve, or a read-out's noise), the
*resolved* cells.  The other cells are counted, and reported apart.  The
reference is the float64 direct solve, or the exact currents from the
precision-robust ``ln u`` (defined at every goal-connected cell); rows by
decades of ``u`` say how deep into the map each side points the right way.

:func:`check` runs the whole comparison through ngspice; :func:`compare_circuit`
does it for circuit voltages obtained any other way (e.g. from
:meth:`NetlistNetwork.solve`).
"""

from __future__ import annotations

import tempfile
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import check_choice, check_integer, check_nonnegative, check_positive
from ..exceptions import ConvergenceWarning, ParameterError
from ..grid import Grid, check_grid
from ..network import BCS, WALLS, Network, build_network
from ..nonideal import Readout, current_vectors, exact_current_vectors, float64_floor
from ..nonideal._descent import angle_between, steepest_direction
from ..precision import solve_robust
from ..solvers import solve
from ._agreement import (
    MARGIN,
    agreement,
    depth_edges,
    direct_reference,
    exact_reference,
    stats,
)
from ._ngspice import NgSpice, OperatingPoint
from ._writer import voltages_to_grid, write_netlist

__all__ = [
    "CONVERGED_TOL",
    "MARGIN",
    "REFERENCES",
    "RELAXATIONS",
    "ComparisonReport",
    "angle_between",
    "check",
    "compare_circuit",
    "current_vectors",
    "exact_current_vectors",
    "float64_floor",
    "steepest_neighbour",
]

#: Relaxation methods the circuit is compared with.
RELAXATIONS = ("jacobi", "gauss-seidel", "sor")

#: The references a comparison can be scored against.
REFERENCES = ("direct", "exact")

#: The relative residual of a relaxation "run to convergence": Gauss-Seidel
#: reaches it on the 32x32 and 64x64 MovingAI maps in 70 to 500 sweeps with
#: every voltage within 7 eps of the exact one; Jacobi and SOR stall a little
#: above it at their float64 fixed point and stop at their sweep limit there.
CONVERGED_TOL = 1e-16


def steepest_neighbour(network: Network, phi: np.ndarray, *, spacing=None) -> np.ndarray:
    """Index ``0 .. 2*ndim - 1`` of every cell's steepest-descent neighbour.

    Direction ``2a`` is ``+1`` along axis ``a``, ``2a + 1`` is ``-1``; only
    passable neighbours joined by a conducting edge count, and only a
    strictly lower one: -1 where no neighbour is lower, and at obstacles
    and sources (no robot stands there).  The choice is
    :func:`resistgrid.nonideal.steepest_neighbor` on the network with the
    drops per unit length (ties go to the first axis, lower side first),
    given here as a direction code instead of a cell.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> net = rg.build_network(rg.Grid(np.array([2, 0, 0, 3])))
    >>> steepest_neighbour(net, np.array([0.0, 0.3, 0.7, 1.0])).tolist()
    [-1, 1, 1, -1]
    """
    spacing = (1.0,) * network.ndim if spacing is None else spacing
    k = steepest_direction(np.asarray(phi, dtype=np.float64), network, spacing=spacing)
    return np.where(k >= 0, k ^ 1, -1)


@dataclass(eq=False)
class ComparisonReport:
    """The circuit against resistgrid: voltages, and directions on the resolved cells.

    Attributes
    ----------
    shape, bc, wall : the grid and its boundary conditions.
    method : str
        The relaxation compared (``"jacobi"``, ``"gauss-seidel"``, ``"sor"``).
    relaxation_iterations : int
        Sweeps the relaxation ran.
    relaxation_residual : float
        Its final relative residual ``||b - Ax|| / ||b||``.
    n_cells : int
        Free cells compared (floating cells excluded).
    max_abs_dv, rms_dv : float
        Circuit node voltages against the direct solve (V), over free cells.
    relaxation_max_abs_dv : float
        The relaxed potential against the circuit's (V).
    angle_deg : dict
        ``median``, ``p95``, ``max``, ``mean`` of the angle (degrees) between
        the relaxed potential's current vector and the reference's, over
        the resolved cells (a resolved cell where the relaxed potential has
        no current counts as 180 degrees).
    magnitude_rel_error : dict
        The same statistics of ``| |r| - |c| | / |c|`` over the resolved cells.
    steepest_mismatch : float
        Fraction of the resolved cells whose steepest-descent neighbour
        under the relaxed potential is not (one of) the reference's.
    undefined_cells : int
        Resolved cells where the relaxed potential has no current.
    simulator : str
        Where the circuit voltages came from (``"ngspice 39"``, ``"given"``).
    seconds : dict
        Wall times: ``circuit``, ``direct``, ``exact``, ``relaxation``.
    reference : {"direct", "exact"}
        What the directions are scored against.
    noise_floor_v : float
        The voltage floor of the comparison (V).
    floor : {"float64", "readout", "given"}
        Where it came from.
    margin : float
        How many times a current must exceed its floor to be resolved.
    resolved_cells : int
    unresolved : dict
        ``cells`` (compared but not resolved) and the relaxation's
        ``angle_deg`` there, apart from the resolved statistics.
    circuit : dict
        The circuit's own voltages (through the read-out, if one was
        given) scored the same way: ``angle_deg``, ``magnitude_rel_error``,
        ``steepest_mismatch``, ``undefined_cells``, and ``readout``.
    depth : dict
        ``relaxation`` and ``circuit``: rows by decades of the exact ``u``
        (:meth:`~resistgrid.spice._agreement.Agreement.depth`).
    labels, phi_circuit, phi_direct, phi_relaxed, angle, unknown, resolved, log10_u : ndarray
        The grids behind the numbers (angle NaN outside compared cells).
    """

    shape: tuple
    bc: str
    wall: str
    method: str
    relaxation_iterations: int
    relaxation_residual: float
    n_cells: int
    max_abs_dv: float
    rms_dv: float
    relaxation_max_abs_dv: float
    angle_deg: dict
    magnitude_rel_error: dict
    steepest_mismatch: float
    undefined_cells: int
    simulator: str = "given"
    seconds: dict = field(default_factory=dict)
    reference: str = "direct"
    noise_floor_v: float = 0.0
    floor: str = "float64"
    margin: float = MARGIN
    resolved_cells: int = 0
    unresolved: dict = field(default_factory=dict)
    circuit: dict = field(default_factory=dict)
    depth: dict = field(default_factory=dict)
    labels: np.ndarray = field(default=None, repr=False)
    phi_circuit: np.ndarray = field(default=None, repr=False)
    phi_direct: np.ndarray = field(default=None, repr=False)
    phi_relaxed: np.ndarray = field(default=None, repr=False)
    angle: np.ndarray = field(default=None, repr=False)
    unknown: np.ndarray = field(default=None, repr=False)
    resolved: np.ndarray = field(default=None, repr=False)
    log10_u: np.ndarray = field(default=None, repr=False)

    @property
    def resolved_fraction(self) -> float:
        """Resolved cells over compared cells."""
        return self.resolved_cells / self.n_cells if self.n_cells else 0.0

    def to_dict(self) -> dict:
        """The numbers as plain JSON-ready types (no arrays)."""
        return {
            "shape": [int(n) for n in self.shape],
            "bc": self.bc,
            "wall": self.wall,
            "simulator": self.simulator,
            "n_cells": int(self.n_cells),
            "max_abs_dv": float(self.max_abs_dv),
            "rms_dv": float(self.rms_dv),
            "relaxation_method": self.method,
            "relaxation_iterations": int(self.relaxation_iterations),
            "relaxation_residual": float(self.relaxation_residual),
            "relaxation_max_abs_dv": float(self.relaxation_max_abs_dv),
            "reference": self.reference,
            "noise_floor_v": float(self.noise_floor_v),
            "floor": self.floor,
            "margin": float(self.margin),
            "resolved_cells": int(self.resolved_cells),
            "resolved_fraction": float(self.resolved_fraction),
            "angle_deg": dict(self.angle_deg),
            "magnitude_rel_error": dict(self.magnitude_rel_error),
            "steepest_mismatch": float(self.steepest_mismatch),
            "undefined_cells": int(self.undefined_cells),
            "unresolved": dict(self.unresolved),
            "circuit": dict(self.circuit),
            "depth": {k: [dict(r) for r in v] for k, v in self.depth.items()},
            "seconds": {k: float(v) for k, v in self.seconds.items()},
        }

    def plot(self, ax=None):
        """Angle-error map and its histogram; returns the two Axes.

        ``ax`` may be a pair of Axes to draw into, or one Axes for the map
        alone (then that Axes is returned).
        """
        from ..plotting._spice import plot_comparison

        return plot_comparison(self, ax=ax)

    def plot_depth(self, ax=None, *, label: str | None = None, which: str = "relaxation",
                   **kwargs):
        """How deep the agreement reaches: the fraction of cells per decade
        of ``u`` that point the right way; returns the Axes."""
        from ..plotting._spice import plot_depth

        check_choice("which", which, ("relaxation", "circuit"))
        if label is None:
            label = (f"{self.method}, K={self.relaxation_iterations}" if which == "relaxation"
                     else self.circuit.get("label", "circuit"))
        return plot_depth({label: self.depth[which]}, ax=ax, **kwargs)


def _circuit_phi(circuit, net: Network) -> np.ndarray:
    if isinstance(circuit, OperatingPoint):
        return voltages_to_grid(circuit.voltages, net)
    if isinstance(circuit, Mapping):
        return voltages_to_grid(circuit, net)
    phi = np.asarray(circuit, dtype=np.float64)
    if phi.shape != net.shape:
        raise ParameterError(
            f"circuit must be node voltages (a mapping or OperatingPoint) or an array of the "
            f"grid's shape {net.shape}; got an array of shape {phi.shape}"
        )
    return phi


def _relax(grid, nominal, *, bc, wall, high, low, method, iterations, tol):
    """The digital relaxation: ``iterations`` sweeps, or to ``tol``, or (both
    None) to :data:`CONVERGED_TOL` or its float64 fixed point."""
    quiet = iterations is not None or tol is None
    if tol is None:
        tol = 1e-300 if iterations is not None else CONVERGED_TOL
    with warnings.catch_warnings():
        if quiet:
            warnings.simplefilter("ignore", ConvergenceWarning)
        return solve(grid, bc=bc, wall=wall, high=high, low=low, method=method, tol=tol,
                     maxiter=iterations, network=nominal)


def _readout_dict(readout: Readout | None, floor_v: float) -> dict | None:
    if readout is None:
        return None
    return {"bits": readout.bits, "noise_v": readout.noise,
            "thermal_noise_v": readout.thermal_noise, "noise_floor_v": float(floor_v)}


def _floor(floor, readout, net) -> tuple[float, str]:
    if floor is not None:
        return check_nonnegative("floor", floor), "given"
    if readout is not None:
        return readout.noise_floor(net.low, net.high), "readout"
    return float64_floor(net), "float64"


def _check_options(grid, bc, wall, method, reference, iterations, readout, margin):
    check_grid("grid", grid)
    check_choice("bc", bc, BCS)
    check_choice("wall", wall, WALLS)
    check_choice("method", method, RELAXATIONS)
    check_choice("reference", reference, REFERENCES)
    if readout is not None and not isinstance(readout, Readout):
        raise ParameterError(f"readout must be a resistgrid.nonideal.Readout or None; "
                             f"got {type(readout).__name__}")
    return (None if iterations is None else check_integer("iterations", iterations, minimum=1),
            check_positive("margin", margin))


def compare_circuit(
    grid: Grid,
    circuit,
    *,
    bc: str = "dirichlet",
    wall: str = "fixed",
    iterations: int | None = None,
    method: str = "gauss-seidel",
    tol: float | None = None,
    high: float = 1.0,
    low: float = 0.0,
    conductances=None,
    simulator: str = "given",
    seconds: dict | None = None,
    reference: str = "direct",
    readout: Readout | None = None,
    floor: float | None = None,
    margin: float = MARGIN,
    depth_edges_u: np.ndarray | None = None,
    rng=None,
) -> ComparisonReport:
    """Compare circuit node voltages with the direct solve and a relaxation.

    Parameters
    ----------
    grid : Grid
    circuit : mapping, OperatingPoint or ndarray
        The circuit's node voltages: ``{node name: volts}`` (as ngspice or
        :meth:`NetlistNetwork.solve` give them) or a full-grid array.
    bc, wall, high, low : keyword-only
        How the grid is wired, as in :func:`resistgrid.solve`.
    iterations : int, optional, keyword-only
        Stop the relaxation after this many sweeps (its
        :class:`ConvergenceWarning` is suppressed: stopping early is the
        point).  ``None``: relax to ``tol``, or without ``tol`` to
        convergence (:data:`CONVERGED_TOL`, or the method's float64 fixed
        point where it stalls above it).
    method : {"jacobi", "gauss-seidel", "sor"}, keyword-only
        The digital relaxation.
    tol : float, optional, keyword-only
        Relative residual at which the relaxation stops (with
        ``iterations``, exactly that many sweeps run unless ``tol`` is given).
    conductances : tuple of arrays, optional, keyword-only
        The circuit's per-edge conductances (a non-ideal grid); the direct
        solve and the reference use them too, the relaxation the nominal grid.
    simulator : str, keyword-only
        Where ``circuit`` came from, for the report.
    seconds : dict, optional, keyword-only
        Timings to record (``circuit``...).
    reference : {"direct", "exact"}, keyword-only
        Score the directions against the float64 direct solve (default) or
        the exact currents from the precision-robust ``ln u``
        (:func:`exact_current_vectors`).
    readout : Readout, optional, keyword-only
        Read the circuit's voltages through this read-out (noise, ADC)
        before scoring them; its :meth:`~resistgrid.nonideal.Readout.noise_floor`
        is then the floor of the comparison.
    floor : float, optional, keyword-only
        A voltage floor in volts instead (0: every cell with a reference
        current is resolved; with ``reference="exact"`` that is every
        goal-connected cell).
    margin : float, keyword-only
        A cell is resolved where the reference current exceeds the current
        floor this many times (:data:`MARGIN`).
    depth_edges_u : sequence of float, optional, keyword-only
        Bin edges of :math:`-\\log_{10} u` for the depth rows (default:
        every decade).
    rng : Generator or seed, keyword-only
        The read-out's noise.

    Returns
    -------
    ComparisonReport

    Notes
    -----
    Every current vector comes from one operator, :func:`current_vectors`
    (the reference's and the circuit's on the circuit's network, the
    relaxation's on the nominal one; each divided by the nominal
    :math:`G_a h_a`, so it is the central difference :math:`-\\nabla\\phi`),
    or its exact form from ``ln u``.

    *Resolved cells.*  The floor :math:`\\delta V` of a node voltage is
    :func:`float64_floor` (the rounding of any float64 solve), or the
    read-out's noise floor, or ``floor``; :func:`~resistgrid.nonideal.current_floor`
    turns it into a current floor :math:`F_i` at every cell (voltages off
    by :math:`\\delta V` move a branch current by at most
    :math:`2G\\,\\delta V`).  A compared cell is resolved where the
    reference current exceeds :math:`M F_i` (``margin``): there neither
    side's rounding turns a direction by more than :math:`\\arcsin(1/M)`,
    so the angle, magnitude and steepest-neighbour statistics, taken over
    the resolved cells only, report real disagreement.  The set depends on
    the reference alone, never on what is compared, so a relaxation
    stopped early is judged on the cells the circuit resolves and its
    errors show.  A steepest neighbour agrees when the reference's drop to
    it is within :math:`2\\delta V / h` (and a relative ``1e-9``) of the
    reference's steepest drop.

    *Depth.*  The exact ``u`` of the robust solve bins the compared cells
    by decades; each row counts its cells, its resolved cells, their angle
    and steepest mismatch, and the cells that point the right way.

    Examples
    --------
    >>> import resistgrid as rg
    >>> grid = rg.gallery.room(8)
    >>> exact = rg.solve(grid, method="direct").phi
    >>> r = rg.spice.compare_circuit(grid, exact, iterations=5)
    >>> r.max_abs_dv, r.relaxation_iterations, r.angle_deg["max"] > 1
    (0.0, 5, True)
    >>> r = rg.spice.compare_circuit(grid, exact)          # relaxed to convergence
    >>> r.resolved_fraction, r.angle_deg["p95"] < 1e-3, r.steepest_mismatch
    (1.0, True, 0.0)
    """
    iterations, margin = _check_options(grid, bc, wall, method, reference, iterations,
                                        readout, margin)
    nominal = build_network(grid, bc=bc, wall=wall, high=high, low=low)
    net = nominal if conductances is None else build_network(
        grid, bc=bc, wall=wall, high=high, low=low, conductances=conductances, warn_flat=False)
    phi_c = _circuit_phi(circuit, net)
    times = dict(seconds or {})

    t0 = time.perf_counter()
    direct = solve(grid, bc=bc, wall=wall, high=high, low=low, method="direct",
                   network=net if conductances is not None else None)
    times["direct"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        log_u = solve_robust(grid, bc=bc, wall=wall, high=high, low=low, network=net).log_u
    times["exact"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    relaxed = _relax(grid, nominal, bc=bc, wall=wall, high=high, low=low, method=method,
                     iterations=iterations, tol=tol)
    times["relaxation"] = time.perf_counter() - t0

    unk = net.unknown
    h = np.asarray(grid.spacing, dtype=np.float64)
    scale = np.array([grid.conductance_scale * grid.axis_scale(a) for a in range(grid.ndim)]) * h
    floor_v, floor_source = _floor(floor, readout, net)
    make_ref = direct_reference if reference == "direct" else exact_reference
    ref = make_ref(net, direct.phi if reference == "direct" else log_u, scale=scale, spacing=h,
                   floor_v=floor_v, margin=margin, compared=unk)
    relax_agree = agreement(ref, current_vectors(nominal, relaxed.phi, scale=scale),
                            steepest_direction(relaxed.phi, nominal, spacing=h), unk)
    measured = phi_c if readout is None else readout.measure(phi_c, rng=rng, low=low, high=high)
    circuit_agree = agreement(ref, current_vectors(net, measured, scale=scale),
                              steepest_direction(measured, net, spacing=h), unk)

    log10_u = log_u / np.log(10.0)
    edges = (depth_edges(log10_u, unk) if depth_edges_u is None
             else np.asarray(depth_edges_u, dtype=np.float64))
    summary = relax_agree.summary()
    dv = (phi_c - direct.phi)[unk]
    n = int(unk.sum())
    history = relaxed.residual_history
    label = simulator if readout is None else f"{simulator} through the read-out"
    return ComparisonReport(
        shape=tuple(grid.shape),
        bc=bc,
        wall=wall,
        method=method,
        relaxation_iterations=int(relaxed.iterations),
        relaxation_residual=float(history[-1]) if history else 0.0,
        n_cells=n,
        max_abs_dv=float(np.abs(dv).max()) if n else 0.0,
        rms_dv=float(np.sqrt(np.mean(dv**2))) if n else 0.0,
        relaxation_max_abs_dv=float(np.abs(relaxed.phi - phi_c)[unk].max()) if n else 0.0,
        angle_deg=summary["angle_deg"],
        magnitude_rel_error=summary["magnitude_rel_error"],
        steepest_mismatch=summary["steepest_mismatch"],
        undefined_cells=summary["undefined_cells"],
        simulator=simulator,
        seconds=times,
        reference=reference,
        noise_floor_v=floor_v,
        floor=floor_source,
        margin=margin,
        resolved_cells=int(ref.resolved.sum()),
        unresolved={"cells": int((unk & ~ref.resolved).sum()),
                    "angle_deg": stats(relax_agree.angle[unk & ~ref.resolved])},
        circuit={**circuit_agree.summary(), "label": label,
                 "readout": _readout_dict(readout, floor_v)},
        depth={"relaxation": relax_agree.depth(log10_u, edges),
               "circuit": circuit_agree.depth(log10_u, edges)},
        labels=np.asarray(grid.labels),
        phi_circuit=phi_c,
        phi_direct=direct.phi,
        phi_relaxed=relaxed.phi,
        angle=relax_agree.angle,
        unknown=unk,
        resolved=ref.resolved,
        log10_u=log10_u,
    )


def check(
    grid: Grid,
    *,
    bc: str = "dirichlet",
    wall: str = "fixed",
    iterations: int | None = None,
    method: str = "gauss-seidel",
    tol: float | None = None,
    high: float = 1.0,
    low: float = 0.0,
    conductances=None,
    simulator: NgSpice | None = None,
    netlist=None,
    **options,
) -> ComparisonReport:
    """Write the grid's netlist, run ngspice on it and :func:`compare_circuit`.

    Parameters
    ----------
    grid : Grid
    bc, wall, iterations, method, tol, high, low, conductances : keyword-only
        As in :func:`compare_circuit`.
    simulator : NgSpice, optional, keyword-only
        The simulator (default ``NgSpice()``: ``ngspice`` on the PATH).
    netlist : str or Path, optional, keyword-only
        Keep the netlist at this path (default: a temporary file).
    **options
        ``reference``, ``readout``, ``floor``, ``margin``, ``depth_edges_u``,
        ``rng``: as in :func:`compare_circuit`.

    Returns
    -------
    ComparisonReport

    Raises
    ------
    SimulatorNotFoundError
        If ngspice is not installed.
    SimulatorError
        If ngspice fails or runs past its timeout (it slows sharply beyond
        about 128^2 nodes; see :class:`NgSpice`).
    """
    sim = NgSpice() if simulator is None else simulator
    sim.path  # noqa: B018 - fail early, before any work, if ngspice is missing
    kw = dict(bc=bc, wall=wall, high=high, low=low, conductances=conductances)
    with tempfile.TemporaryDirectory(prefix="resistgrid-check-") as tmp:
        path = Path(netlist) if netlist is not None else Path(tmp) / "grid.cir"
        write_netlist(grid, path, **kw)
        op = sim.run(path)
    version = sim.version()
    return compare_circuit(grid, op, iterations=iterations, method=method, tol=tol,
                           simulator=f"ngspice {version}", seconds={"circuit": op.seconds},
                           **kw, **options)
