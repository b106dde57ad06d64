"""The grid's transient in ngspice against resistgrid's own.

:func:`run_transient` runs a ``.tran`` netlist and lifts its waveforms onto
the grid; :func:`compare_transient` writes the grid's RC network (one
capacitor per free node), runs it, and sets ngspice's waveforms against
:func:`resistgrid.transient` evaluated at ngspice's own time points.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._validation import check_choice, check_positive
from ..dynamics import METHODS, jacobi_time_steps, transient
from ..dynamics._system import check_capacitance
from ..exceptions import ParameterError, SimulatorError
from ..grid import Grid, check_grid
from ..network import BCS, WALLS, Network, build_network
from ._ngspice import NgSpice, SpiceTransient
from ._writer import write_netlist

__all__ = [
    "TMAX_DIVISOR",
    "TOLERANCE_FACTOR",
    "TRAN_RELTOL",
    "TSTOP_TIME_CONSTANTS",
    "TransientComparison",
    "compare_transient",
    "run_transient",
]

#: ngspice's relative tolerance written into the compared netlist.  At its
#: default of 1e-3 the trapezoidal step control leaves up to 5.8e-3 V between
#: ngspice and the exact waveforms on a 64x64 room with 1 V rails (5.4e-3 V at
#: 32x32, 8.2e-3 V with a large first step); 3e-4 leaves 2.7e-3 V, and 1e-4
#: 1.5e-3 - 2.2e-3 V (room, U-trap Dirichlet and Neumann, boxes, 32x32 and
#: 64x64) for about 15 % more time points.
TRAN_RELTOL = 1e-4

#: The comparison passes when max ``|dV|`` <= this many times ``reltol`` times the
#: rail gap: 5e-3 V at ``reltol = 1e-4`` on 1 V rails, about three times the
#: largest difference measured there.  (The error of a second-order step
#: control grows about as ``reltol**(2/3)``, so the bound is looser at
#: larger ``reltol``: 5e-2 V against the 5.8e-3 V measured at 1e-3.)
TOLERANCE_FACTOR = 50.0

#: Default end time: this many slowest time constants of the RC network
#: (``exp(-5)``: under 1 % of the start's distance from the settled field left).
TSTOP_TIME_CONSTANTS = 5.0

#: ngspice's largest step is ``tstop / TMAX_DIVISOR`` (written as ``tmax``),
#: ngspice's own cap when ``tstep`` is no shorter; a short ``tstep`` then only
#: shortens the first step (about ``tstep / 100``) without forcing
#: ``tstop / tstep`` time points (at 64x64 and reltol 1e-3: 213 points and
#: 9.7 s with ``tstep = tstop / 200`` and no ``tmax``, 72 points and 3.5 s so).
TMAX_DIVISOR = 50


def run_transient(netlist, *, network: Network | None = None, simulator: NgSpice | None = None,
                  rawfile=None) -> SpiceTransient:
    """Run a ``.tran`` netlist through ngspice, unmodified, and read its waveforms.

    Parameters
    ----------
    netlist : str or Path
        A netlist with a ``.tran`` analysis, e.g. from :func:`write_netlist`
        with ``capacitance`` and ``tran``.
    network : Network, optional, keyword-only
        The grid's network the netlist was written from: the result's
        ``phi`` then holds the waveforms on the grid, shape
        ``(T, *grid.shape)``.
    simulator : NgSpice, optional, keyword-only
        Default ``NgSpice()``.
    rawfile : str or Path, optional, keyword-only
        Keep ngspice's rawfile here.

    Returns
    -------
    SpiceTransient

    Raises
    ------
    SimulatorNotFoundError
        If ngspice is not installed.
    SimulatorError
        If ngspice fails, or its rawfile has no transient analysis.
    NetlistError
        If ``network`` has a free node the netlist does not.

    Examples
    --------
    >>> import os, tempfile, resistgrid as rg
    >>> grid = rg.gallery.chain(5)
    >>> path = os.path.join(tempfile.mkdtemp(), "rc.cir")
    >>> _ = rg.spice.write_netlist(grid, path, capacitance=1e-12, tran=(1e-13, 1e-10))
    >>> sim = rg.spice.NgSpice()                  # where ngspice is installed:
    >>> res = (rg.spice.run_transient(path, network=rg.build_network(grid), simulator=sim)
    ...        if sim.is_available() else None)
    >>> res is None or bool(res.phi.shape[1:] == (5,) and abs(res.phi[-1, 2] - 0.5) < 1e-6)
    True
    """
    sim = NgSpice() if simulator is None else simulator
    result = sim.run_transient(netlist, rawfile=rawfile)
    return result if network is None else result.on_grid(network)


@dataclass(eq=False)
class TransientComparison:
    """ngspice's transient of a grid's RC network against :func:`resistgrid.transient`.

    Attributes
    ----------
    shape : tuple of int
    bc, wall : str
    high, low : float
        Rail voltages (V).
    capacitance : ndarray, the grid's shape
        Capacitance of every node to ground (F).
    tstep, tstop, tmax : float
        The ``.tran`` written (s).
    reltol : float
        ngspice's relative tolerance written.
    times : ndarray, shape (T,)
        ngspice's time points (s), where both sides are compared.
    max_abs_dv, rms_dv : float
        Over every free node and time point (V).
    dv_per_time : ndarray, shape (T,)
        Largest ``|dV|`` over the free nodes at each time point (V).
    worst_time : float
    worst_cell : tuple of int
        Where ``max_abs_dv`` is.
    tolerance : float
        The bound the comparison is judged against (V).
    passed : bool
        ``max_abs_dv <= tolerance``.
    slowest_time_constant : float
        :math:`\\tau_1` of the network (s).
    method : str
        The method of :func:`resistgrid.transient`.
    simulator : str
    seconds : dict
        ``"ngspice"`` (the process) and ``"resistgrid"`` (the transient).
    n_cells : int
        Free nodes compared.
    phi_spice, phi_resistgrid : ndarray, shape ``(T, *shape)``
        Both sides' node voltages.
    """

    shape: tuple
    bc: str
    wall: str
    high: float
    low: float
    capacitance: np.ndarray = field(repr=False)
    tstep: float
    tstop: float
    tmax: float
    reltol: float
    times: np.ndarray = field(repr=False)
    max_abs_dv: float
    rms_dv: float
    dv_per_time: np.ndarray = field(repr=False)
    worst_time: float
    worst_cell: tuple
    tolerance: float
    passed: bool
    slowest_time_constant: float
    method: str
    simulator: str
    seconds: dict
    n_cells: int
    phi_spice: np.ndarray = field(repr=False)
    phi_resistgrid: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        """The scalars as JSON-ready Python values (no arrays)."""
        cap = self.capacitance
        return {
            "shape": list(self.shape), "bc": self.bc, "wall": self.wall,
            "high": float(self.high), "low": float(self.low),
            "capacitance_f": {"min": float(cap.min()), "max": float(cap.max())},
            "tstep": float(self.tstep), "tstop": float(self.tstop), "tmax": float(self.tmax),
            "reltol": float(self.reltol), "n_points": int(self.times.size),
            "first_time": float(self.times[0]), "last_time": float(self.times[-1]),
            "max_abs_dv": float(self.max_abs_dv), "rms_dv": float(self.rms_dv),
            "worst_time": float(self.worst_time), "worst_cell": [int(i) for i in self.worst_cell],
            "tolerance": float(self.tolerance), "passed": bool(self.passed),
            "slowest_time_constant": float(self.slowest_time_constant),
            "method": self.method, "simulator": self.simulator, "n_cells": int(self.n_cells),
            "seconds": {k: float(v) for k, v in self.seconds.items()},
        }

    def plot(self, ax=None):
        """Largest ``|dV|`` over the nodes against time, with the tolerance;
        returns the Axes."""
        from ..plotting._spice import plot_transient_agreement

        title = (f"{self.simulator} .tran vs resistgrid ({self.method}), "
                 f"{'x'.join(map(str, self.shape))} grid, bc={self.bc}")
        return plot_transient_agreement(self.times, self.dv_per_time, self.tolerance, ax=ax,
                                        title=title)


def _check(grid, bc, wall, method, tstop, tstep, tolerance, reltol):
    check_grid("grid", grid)
    check_choice("bc", bc, BCS)
    check_choice("wall", wall, WALLS)
    check_choice("method", method, METHODS)
    tstop = None if tstop is None else check_positive("tstop", tstop)
    tstep = None if tstep is None else check_positive("tstep", tstep)
    if tstep is not None and tstop is not None and tstep > tstop:
        raise ParameterError(f"tstep must be <= tstop; got tstep={tstep!r} > tstop={tstop!r}")
    tolerance = None if tolerance is None else check_positive("tolerance", tolerance)
    return tstop, tstep, tolerance, check_positive("reltol", reltol)


def _increasing(times: np.ndarray) -> np.ndarray:
    """Which of ngspice's time points to compare: from t >= 0, each later
    than the one before (a repeated breakpoint is kept once)."""
    keep = times >= 0
    keep[1:] &= np.diff(times) > 0
    return keep


def compare_transient(
    grid: Grid,
    *,
    capacitance=1e-13,
    tstop: float | None = None,
    tstep: float | None = None,
    bc: str = "dirichlet",
    wall: str = "fixed",
    high: float = 1.0,
    low: float = 0.0,
    reltol: float = TRAN_RELTOL,
    tolerance: float | None = None,
    method: str = "auto",
    atol: float = 1e-9,
    simulator: NgSpice | None = None,
    netlist=None,
) -> TransientComparison:
    """Run the grid's RC network through ngspice's ``.tran`` and compare it
    with :func:`resistgrid.transient`.

    Parameters
    ----------
    grid : Grid
    capacitance : float or array of the grid's shape, keyword-only
        Capacitance of every node to ground (F).
    tstop : float, optional, keyword-only
        End of the transient (s); default :data:`TSTOP_TIME_CONSTANTS` slowest
        time constants.
    tstep : float, optional, keyword-only
        ngspice's ``tstep`` (s), which sets its first step (about
        ``tstep / 100``); default the shortest per-node time constant
        ``min C_i / sum_j G_ij`` (:func:`resistgrid.dynamics.jacobi_time_steps`),
        at most ``tstop / TMAX_DIVISOR``.
    bc, wall, high, low : keyword-only
        How the grid is wired, as in :func:`resistgrid.transient`.
    reltol : float, keyword-only
        ngspice's relative tolerance, written as ``.options reltol``
        (default :data:`TRAN_RELTOL`).
    tolerance : float, optional, keyword-only
        The bound on max ``|dV|`` (V); default ``TOLERANCE_FACTOR * reltol *
        |high - low|``.
    method, atol : keyword-only
        Of :func:`resistgrid.transient`.
    simulator : NgSpice, optional, keyword-only
        Default ``NgSpice()``.
    netlist : str or Path, optional, keyword-only
        Keep the netlist at this path (default: a temporary file).

    Returns
    -------
    TransientComparison

    Raises
    ------
    ParameterError
        On a capacitance that is not finite and > 0 or not of the grid's
        shape, times that are not finite and > 0 or ``tstep > tstop``, or an
        unknown option.
    SimulatorNotFoundError
        If ngspice is not installed.
    SimulatorError
        If ngspice fails or runs past its timeout.

    Notes
    -----
    Both sides solve :math:`C\\,\\dot V = b - A V` from every free node at the
    low rail at :math:`t = 0`: ngspice with its trapezoidal rule under local
    truncation-error control (``.tran tstep tstop 0 tmax uic``, ``tmax =
    tstop / TMAX_DIVISOR``), resistgrid by the network's eigenmodes or a
    Krylov propagator, accurate to ``atol``.  ngspice chooses its own time
    points; resistgrid's transient is *evaluated at those points* (no
    interpolation of either side), so the difference at each point is the
    simulator's error plus ``atol``.

    Examples
    --------
    >>> import resistgrid as rg
    >>> sim = rg.spice.NgSpice()                  # where ngspice is installed:
    >>> c = (rg.spice.compare_transient(rg.gallery.room(16), capacitance=1e-12, simulator=sim)
    ...      if sim.is_available() else None)
    >>> c is None or bool(c.passed and c.max_abs_dv < 5e-3 and c.times[0] > 0)
    True
    """
    tstop, tstep, tolerance, reltol = _check(grid, bc, wall, method, tstop, tstep, tolerance,
                                             reltol)
    cap = np.array(check_capacitance(capacitance, tuple(grid.shape)))
    sim = NgSpice() if simulator is None else simulator
    sim.path  # noqa: B018 - fail early, before any work, if ngspice is missing
    wiring = dict(bc=bc, wall=wall, high=high, low=low)
    net = build_network(grid, **wiring)
    if tstop is None:
        probe = transient(grid, capacitance=cap, times=[0.0], method="implicit", **wiring)
        tstop = TSTOP_TIME_CONSTANTS * probe.slowest_time_constant()
    tmax = tstop / TMAX_DIVISOR
    if tstep is None:
        steps = jacobi_time_steps(net, cap)
        tstep = min(float(steps.min()), tmax) if steps.size else tmax
    with tempfile.TemporaryDirectory(prefix="resistgrid-tran-") as tmp:
        path = Path(netlist) if netlist is not None else Path(tmp) / "grid.cir"
        write_netlist(net, path, capacitance=cap, tran=(tstep, tstop, tmax), reltol=reltol)
        spice = sim.run_transient(path).on_grid(net)
    keep = _increasing(spice.times)
    if not keep.any():
        raise SimulatorError("ngspice's transient has no time point at t >= 0")
    times, phi_spice = spice.times[keep], spice.phi[keep]
    t0 = time.perf_counter()
    ours = transient(grid, capacitance=cap, times=times, method=method, atol=atol, **wiring)
    seconds = {"ngspice": spice.seconds, "resistgrid": time.perf_counter() - t0}
    return _report(grid, net, ours, phi_spice, cap, wiring, (tstep, tstop, tmax), reltol,
                   tolerance, f"ngspice {sim.version()}", seconds)


def _report(grid, net, ours, phi_spice, cap, wiring, tran, reltol, tolerance, simulator,
            seconds) -> TransientComparison:
    unk = net.unknown
    dv = np.abs(phi_spice - ours.phi)[:, unk]
    n = int(unk.sum())
    per_time = dv.max(axis=1) if n else np.zeros(len(ours.times))
    k, j = np.unravel_index(int(dv.argmax()), dv.shape) if n else (0, 0)
    worst = tuple(int(i) for i in np.argwhere(unk)[j]) if n else ()
    max_dv = float(per_time.max())
    if tolerance is None:
        tolerance = TOLERANCE_FACTOR * reltol * abs(wiring["high"] - wiring["low"])
    return TransientComparison(
        shape=tuple(grid.shape), bc=wiring["bc"], wall=wiring["wall"],
        high=float(wiring["high"]), low=float(wiring["low"]), capacitance=cap,
        tstep=tran[0], tstop=tran[1], tmax=tran[2], reltol=reltol, times=ours.times,
        max_abs_dv=max_dv, rms_dv=float(np.sqrt(np.mean(dv**2))) if n else 0.0,
        dv_per_time=per_time, worst_time=float(ours.times[k]), worst_cell=worst,
        tolerance=float(tolerance), passed=bool(max_dv <= tolerance),
        slowest_time_constant=ours.slowest_time_constant() if n else float("inf"),
        method=ours.method, simulator=simulator, seconds=seconds, n_cells=n,
        phi_spice=phi_spice, phi_resistgrid=ours.phi,
    )
