"""Monte Carlo studies of analogue grids against the ideal computation.

A study runs seeded trials of a non-ideal planner (:mod:`resistgrid.nonideal`)
over maps and a grid of parameters, and scores every trial against the ideal
computation of the same map::

    map -> reference (ideal fields, exact steepest-descent walks; once per map and k)
        -> trial: tolerance -> offsets -> solve -> digital precision -> read-out
                  -> comparator decisions -> walks from the starts
        -> metrics -> StudyResults (a tidy table) -> CSV, plots, findings

Trials are independent, reproducible from ``(seed, map name, trial index)``
alone, and share their random draws across parameter points (common random
numbers: trial 3 at 1 % and at 5 % tolerance scales the same deviates), so
curves against a parameter are smooth and a sweep gives the same numbers
whatever order, machine or worker runs it.  Run serially by default, on a
Dask cluster when given a ``dask.distributed`` client or scheduler address;
a results file makes a sweep resumable.

Run ``python -m resistgrid.study`` to regenerate the findings table.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import math
import sys
import threading
import time
import warnings
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import cdist, directed_hausdorff

from . import nonideal as ni
from ._atomic import atomic_write
from ._validation import check_choice
from .exceptions import FlatFieldWarning, GridError
from .field import node_gradient
from .grid import FREE, GOAL, Grid
from .network import build_network, pair_indices

__all__ = [
    "DEFAULTS",
    "FOLLOWERS",
    "METRICS",
    "Findings",
    "MapReference",
    "StudyResults",
    "SweepInterrupted",
    "Trial",
    "findings",
    "choose_starts",
    "first_below",
    "is_deterministic",
    "least_passing",
    "monte_carlo",
    "parameter_points",
    "prepare_map",
    "reference",
    "run_trial",
]

#: The parameters of a trial and their ideal values.  ``k``: weight of the
#: Dirichlet circuit (1 Dirichlet, 0 Neumann, between: the blend);
#: ``tolerance`` (% sigma), ``distribution``, ``correlation`` (cells):
#: :class:`~resistgrid.nonideal.Tolerance`; ``rail_offset``, ``source_offset``
#: (V rms): :class:`~resistgrid.nonideal.Offsets`; ``noise`` (V rms),
#: ``adc_bits`` (0: no ADC), ``comparator_offset`` (V rms):
#: :class:`~resistgrid.nonideal.Readout`; ``method``, ``iterations`` (0: run
#: to convergence) and ``precision`` ("float64", "float32", "robust"): the
#: digital side.
DEFAULTS: dict[str, object] = {
    "k": 1.0,
    "tolerance": 0.0,
    "distribution": "gaussian",
    "correlation": 0.0,
    "rail_offset": 0.0,
    "source_offset": 0.0,
    "noise": 0.0,
    "adc_bits": 0,
    "comparator_offset": 0.0,
    "method": "direct",
    "iterations": 0,
    "precision": "float64",
}

#: Per-trial metrics (see :class:`StudyResults`).
METRICS = (
    "potential_rmse",
    "potential_max_error",
    "direction_error_mean",
    "direction_error_p95",
    "descent_fraction",
    "decision_agreement",
    "success_rate",
    "length_ratio",
    "hausdorff_mean",
    "hausdorff_max",
    "iterations_used",
)

#: How a trial turns its measured potential into paths: comparator steps to
#: the lowest neighbour (:func:`resistgrid.nonideal.steepest_neighbour`), the
#: largest branch current (:func:`resistgrid.current_path`) or the continuous
#: streamline (:func:`resistgrid.streamline`).
FOLLOWERS = ("steepest", "current", "streamline")

_METHODS = ("direct", "jacobi", "gauss-seidel", "sor", "amg")
_STR_PARAMS = ("distribution", "method", "precision")
_INT_PARAMS = ("adc_bits", "iterations")


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C; the finished trials are kept.

    ``results`` holds the trials finished so far; they are also in the
    results file, if one was given, so running the same sweep again resumes.
    """

    def __init__(self, message: str, results: StudyResults):
        super().__init__(message)
        self.results = results


# -- maps ----------------------------------------------------------------------

def _passable(grid: Grid) -> np.ndarray:
    return (grid.labels == FREE) | (grid.labels == GOAL)


def _components(grid: Grid) -> np.ndarray:
    """Component label of every cell in the graph of passable cells (-1: blocked)."""
    ok = _passable(grid).ravel()
    rows, cols = [], []
    for a in range(grid.ndim):
        lo, hi = pair_indices(grid.shape, a, grid.periodic[a])
        lo, hi = lo.ravel(), hi.ravel()
        keep = ok[lo] & ok[hi]
        rows.append(lo[keep])
        cols.append(hi[keep])
    i, j = np.concatenate(rows), np.concatenate(cols)
    adj = sp.coo_matrix((np.ones(i.size, dtype=np.int8), (i, j)), shape=(grid.size,) * 2)
    _, comp = connected_components(adj, directed=False)
    return np.where(ok, comp, -1).reshape(grid.shape)


def _goal_connected(grid: Grid) -> np.ndarray:
    """Free cells joined to a goal through free cells."""
    from .paths import goal_connected

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlatFieldWarning)
        return goal_connected(build_network(grid, bc="neumann"))


def prepare_map(grid: Grid, *, goal=None) -> Grid:
    """A grid ready for a study: with a goal, placed if the map has none.

    Parameters
    ----------
    grid : Grid
    goal : cell, optional, keyword-only
        Where to put the goal.  Default: keep the grid's goals, or else use
        the free cell of the largest connected free region nearest to that
        region's centroid (deterministic).

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> rg.study.prepare_map(rg.Grid(np.zeros((3, 5), int))).labels.tolist()[1]
    [0, 0, 2, 0, 0]
    """
    if goal is not None:
        return grid.with_goals([goal])
    if (grid.labels == GOAL).any():
        return grid
    comp = _components(grid)
    if (comp < 0).all():
        raise GridError("the map has no free cell to put a goal in")
    big = np.argmax(np.bincount(comp[comp >= 0]))
    cells = np.argwhere(comp == big)
    centre = cells.mean(axis=0)
    pick = cells[np.argmin(((cells - centre) ** 2).sum(axis=1))]
    return grid.with_goals([tuple(int(c) for c in pick)])


def _map_key(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


def choose_starts(grid: Grid, n: int, *, seed: int = 0, name: str = "map") -> np.ndarray:
    """The seeded start cells a sweep uses on a map: ``n`` goal-connected free cells.

    They depend only on ``(seed, name)`` and the map, so a single trial can
    be rerun (:func:`reference`, :func:`run_trial`) on the starts of a sweep.

    >>> import resistgrid as rg
    >>> rg.study.choose_starts(rg.gallery.room(6), 3, seed=0, name="room").shape
    (3, 2)
    """
    cells = np.argwhere(_goal_connected(grid))
    if len(cells) == 0:
        raise GridError(f"map {name!r}: no free cell is connected to a goal")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_map_key(name), 0)))
    pick = rng.choice(len(cells), size=min(int(n), len(cells)), replace=False)
    return cells[np.sort(pick)]


def _normalise_maps(maps) -> dict[str, Grid]:
    """``{name: Grid}`` from a Grid, a path, or a sequence / mapping of them."""
    def load(item, name):
        if isinstance(item, Grid):
            return item
        if isinstance(item, (str, PathLike)):
            from .io import load_map

            return load_map(item)
        raise GridError(f"map {name!r} must be a Grid or a map file path; "
                        f"got {type(item).__name__}")

    if isinstance(maps, (Grid, str, PathLike)):
        maps = [maps]
    if isinstance(maps, Mapping):
        items = [(str(k), v) for k, v in maps.items()]
    else:
        items = []
        for i, m in enumerate(maps):
            name = Path(m).stem if isinstance(m, (str, PathLike)) else f"map{i}"
            items.append((name, m))
    if not items:
        raise GridError("maps must name at least one map; got none")
    names = [n for n, _ in items]
    for name in names:
        if names.count(name) > 1:
            raise GridError(f"two maps share the name {name!r}; pass a mapping of names")
    return {name: prepare_map(load(m, name)) for name, m in items}


# -- the reference of a map ------------------------------------------------------

def _log_direction(logu: np.ndarray, spacing, periodic) -> np.ndarray:
    """Direction of the central-difference gradient of phi = 1 - u, from log u.

    Notes
    -----
    :math:`(u_{i+1} - u_{i-1}) / 2h = u_i (e^{l_{i+1} - l_i} - e^{l_{i-1} - l_i}) / 2h`
    with :math:`l = \\log u`; the positive factor :math:`u_i / 2` is dropped,
    which keeps the direction exactly without ever forming :math:`u`.  The
    ends of non-periodic axes use one-sided differences, as
    :func:`~resistgrid.field.node_gradient` does.
    """
    out = np.zeros((logu.ndim,) + logu.shape)
    with np.errstate(invalid="ignore", over="ignore"):
        for a in range(logu.ndim):
            n = logu.shape[a]
            if n == 1:
                continue
            h = float(spacing[a])
            if periodic[a]:
                up = np.exp(np.roll(logu, -1, axis=a) - logu)
                dn = np.exp(np.roll(logu, 1, axis=a) - logu)
                out[a] = -(up - dn) / (2 * h)
                continue
            up = np.exp(ni._shift(logu, a, 1, False, -np.inf) - logu)
            dn = np.exp(ni._shift(logu, a, -1, False, -np.inf) - logu)
            d = -(up - dn) / (2 * h)
            first = [slice(None)] * logu.ndim
            last = [slice(None)] * logu.ndim
            first[a], last[a] = 0, n - 1
            d[tuple(first)] = -(up[tuple(first)] - 1.0) / h
            d[tuple(last)] = -(1.0 - dn[tuple(last)]) / h
            out[a] = d
    return np.where(np.isfinite(out), out, 0.0)


def _robust_field(grid: Grid, network):
    """The precision-robust field of a Dirichlet network: log u with every digit."""
    from .precision import solve_robust

    return solve_robust(grid, network=network)


def _robust_available() -> bool:
    try:
        from . import precision  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(eq=False)
class MapReference:
    """What every trial on one map (and one ``k``) is compared with.

    Attributes
    ----------
    name, grid, k, starts
    mask : bool array
        Goal-connected free cells, where the metrics are taken.
    phi : float array
        The ideal potential (float64, direct solve), in volts.
    networks : dict
        The ideal networks by boundary condition (their factorisations are
        cached and reused by trials that change only voltages).
    phi_bc : dict
        The ideal potential of each circuit.
    log_u : float array or None
        log u of the Dirichlet circuit when ``k == 1`` and the robust
        potential is available: the exact ordering of the ideal potential.
    s_max : float
        Largest ``-log u`` over the mask (the range of the robust read-out).
    direction : (ndim, *shape) array
        Direction of the ideal potential's node gradient.
    field : Field
        The ideal field the reference paths follow (the robust field when
        ``log_u`` is set).
    follower : str
    next_cell, walks
        The ideal comparator decisions and the ideal paths from ``starts``.
    """

    name: str
    grid: Grid
    k: float
    starts: np.ndarray
    mask: np.ndarray
    phi: np.ndarray
    networks: dict
    phi_bc: dict
    log_u: np.ndarray | None
    s_max: float
    direction: np.ndarray
    field: object
    follower: str
    next_cell: np.ndarray
    walks: ni.Walks


def _bcs(k: float) -> tuple[str, ...]:
    if k == 1.0:
        return ("dirichlet",)
    if k == 0.0:
        return ("neumann",)
    return ("dirichlet", "neumann")


def _blend(parts: dict, k: float) -> np.ndarray:
    if len(parts) == 1:
        return next(iter(parts.values()))
    return k * parts["dirichlet"] + (1.0 - k) * parts["neumann"]


def _follow(follower: str, fld, next_cell: np.ndarray, grid: Grid, starts: np.ndarray
            ) -> ni.Walks:
    """Paths from every start by one of the :data:`FOLLOWERS`, as :class:`Walks`."""
    if follower == "steepest":
        return ni.walk(next_cell, grid, starts)
    from .paths import current_path, streamline

    fn = current_path if follower == "current" else streamline
    paths = [fn(fld, tuple(int(c) for c in s0), robust=False) for s0 in starts]
    status = np.array([p.status for p in paths], dtype=str)
    cells = [np.asarray(p.points if follower == "streamline" else p.cells, dtype=np.float64)
             for p in paths]
    length = np.array([p.length_world for p in paths], dtype=np.float64)
    return ni.Walks(starts=starts, status=status, cells=cells, length=length, grid=grid)


def reference(grid: Grid, starts, *, k: float = 1.0, name: str = "map",
              follower: str = "steepest") -> MapReference:
    """The ideal computation of ``grid`` that a study's trials are scored against.

    Parameters
    ----------
    grid : Grid
        A map with a goal (:func:`prepare_map`).
    starts : (n, ndim) array of cells
        Start cells of the walks (:func:`choose_starts`).
    k : float in [0, 1], keyword-only
        Weight of the Dirichlet circuit.
    name : str, keyword-only
        The map's name: it seeds the trials.
    follower : {"steepest", "current", "streamline"}, keyword-only

    Returns
    -------
    MapReference

    Notes
    -----
    The ideal potential is the float64 direct solve of the nominal circuit.
    For ``k == 1`` the exact ordering and gradient directions come from the
    precision-robust :math:`\\log u` (:func:`resistgrid.solve_robust`), so the
    reference walks reach the goal even where the float64 potential is flat;
    for blends they come from the float64 blend.

    Examples
    --------
    >>> import resistgrid as rg
    >>> ref = rg.study.reference(rg.gallery.room(8), [(7, 7), (0, 6)])
    >>> ref.walks.status.tolist()
    ['reached', 'reached']
    """
    from .field import Field
    from .solvers import solve_network
    from .superposition import blend

    check_choice("follower", follower, FOLLOWERS)
    k = float(k)
    networks, phi_bc, fields = {}, {}, {}
    for bc in _bcs(k):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FlatFieldWarning)
            net = build_network(grid, bc=bc)
        phi_bc[bc], _, _ = solve_network(net, method="direct")
        networks[bc] = net
        fields[bc] = Field(phi=phi_bc[bc], grid=grid, network=net, bc=bc, method="direct")
    phi = _blend(phi_bc, k)
    fld = fields[_bcs(k)[0]] if len(fields) == 1 else blend(fields["dirichlet"],
                                                            fields["neumann"], k)
    mask = _goal_connected(grid)
    log_u = None
    if k == 1.0 and _robust_available():
        fld = _robust_field(grid, networks["dirichlet"])
        log_u = fld.log_u
    if log_u is not None:
        s = -log_u
        s_max = float(s[mask].max()) if mask.any() else 1.0
        rank = s
        direction = _log_direction(log_u, grid.spacing, grid.periodic)
    else:
        s_max = float("nan")
        rank = phi
        direction = node_gradient(phi, spacing=grid.spacing, periodic=grid.periodic)
    nxt = ni.steepest_neighbour(np.where(np.isfinite(rank), rank, np.inf), grid)
    starts = np.asarray(starts, dtype=np.int64).reshape(-1, grid.ndim)
    walks = _follow(follower, fld, nxt, grid, starts)
    return MapReference(name=name, grid=grid, k=k, starts=starts, mask=mask, phi=phi,
                        networks=networks, phi_bc=phi_bc, log_u=log_u, s_max=s_max,
                        direction=direction, field=fld, follower=follower, next_cell=nxt,
                        walks=walks)


# -- one trial -------------------------------------------------------------------

def _check_point(point: Mapping) -> dict:
    """A full, validated parameter point (defaults filled in)."""
    unknown = sorted(set(point) - set(DEFAULTS))
    if unknown:
        valid = ", ".join(DEFAULTS)
        raise GridError(f"unknown study parameter(s) {', '.join(map(repr, unknown))}; "
                        f"valid names are {valid}")
    p = dict(DEFAULTS)
    p.update(point)
    for name in _STR_PARAMS:
        if not isinstance(p[name], str):
            raise GridError(f"{name} must be a string; got {p[name]!r}")
    for name in _INT_PARAMS:
        v = p[name]
        if isinstance(v, bool) or not float(v).is_integer() or v < 0:
            raise GridError(f"{name} must be an integer >= 0; got {v!r}")
        p[name] = int(v)
    for name in set(DEFAULTS) - set(_STR_PARAMS) - set(_INT_PARAMS):
        try:
            p[name] = float(p[name])
        except (TypeError, ValueError):
            raise GridError(f"{name} must be a number; got {p[name]!r}") from None
    from .superposition import check_k

    p["k"] = check_k(p["k"])
    check_choice("method", p["method"], _METHODS)
    check_choice("precision", p["precision"], ni.PRECISIONS)
    # construct the models once to validate their values
    ni.Tolerance(p["tolerance"], p["distribution"], p["correlation"])
    ni.Offsets(p["rail_offset"], p["source_offset"])
    ni.Readout(p["adc_bits"] or None, p["noise"], p["comparator_offset"])
    if p["precision"] == "robust":
        if p["k"] != 1.0:
            raise GridError(f"precision='robust' is the log potential of the Dirichlet "
                            f"circuit and needs k=1; got k={p['k']}")
        if p["rail_offset"] or p["source_offset"] or p["iterations"] or p["method"] != "direct":
            raise GridError("precision='robust' is a digital computation: it takes no "
                            "rail_offset, source_offset, iterations or method")
    if p["method"] == "direct" and p["iterations"]:
        raise GridError(f"iterations={p['iterations']} needs an iterative method "
                        "('jacobi', 'gauss-seidel', 'sor'); got method='direct'")
    return p


@dataclass(eq=False)
class Trial:
    """Everything one trial computed, for maps of errors and single-trial plots.

    Attributes
    ----------
    params : dict
        The full parameter point.
    reference : MapReference
    values : array
        What the read-out measured: volts, or for ``precision="robust"`` the
        normalised log potential ``-log u / s_max``.
    potential_error : array
        ``values`` minus the ideal values, NaN off the goal-connected cells.
    direction_error : array
        Angle (degrees) between the measured and the ideal gradient, NaN
        where either is zero or off the mask.
    next_cell : int array
        The comparator decisions.
    walks : Walks
    iterations : int
    metrics : dict
    """

    params: dict
    reference: MapReference
    values: np.ndarray
    potential_error: np.ndarray
    direction_error: np.ndarray
    next_cell: np.ndarray
    walks: ni.Walks
    iterations: int
    metrics: dict = field(default_factory=dict)

    def plot(self, ax=None, *, what: str = "direction"):
        """Map of the direction error (or ``what="potential"``) with the walks."""
        from .plotting._study import plot_trial

        return plot_trial(self, ax=ax, what=what)


def _trial_streams(seed: int, name: str, trial: int) -> list[np.random.SeedSequence]:
    ss = np.random.SeedSequence(seed, spawn_key=(_map_key(name), 1, int(trial)))
    return ss.spawn(4)  # tolerance, offsets, noise, comparators


def _angles(measured: np.ndarray, ideal: np.ndarray, mask: np.ndarray) -> np.ndarray:
    nm = np.sqrt((measured ** 2).sum(axis=0))
    nr = np.sqrt((ideal ** 2).sum(axis=0))
    ok = mask & (nm > 0) & (nr > 0) & np.isfinite(nm) & np.isfinite(nr)
    cos = np.where(ok, (measured * ideal).sum(axis=0) / np.where(ok, nm * nr, 1.0), 0.0)
    return np.where(ok, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), np.nan)


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Hausdorff distance between two point sets (array coordinates)."""
    if a.shape == b.shape and np.array_equal(a, b):
        return 0.0
    if len(a) * len(b) <= 1_000_000:
        d = cdist(a, b)
        return float(max(d.min(axis=1).max(), d.min(axis=0).max()))
    return float(max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]))


def _path_metrics(walks: ni.Walks, ref: ni.Walks) -> dict:
    both = walks.reached & ref.reached & (ref.length > 0)
    ratio = (float(np.mean(walks.length[both] / ref.length[both]))
             if both.any() else float("nan"))
    d = np.array([_hausdorff(walks.cells[k], ref.cells[k])
                  for k in np.flatnonzero(ref.reached)])
    return {
        "success_rate": walks.success_rate,
        "length_ratio": ratio,
        "hausdorff_mean": float(d.mean()) if d.size else float("nan"),
        "hausdorff_max": float(d.max()) if d.size else float("nan"),
    }


def _measured_robust(grid: Grid, net, log_u: np.ndarray):
    """A robust field holding measured log values (for the path followers)."""
    from .precision import RobustField

    with np.errstate(under="ignore"):
        phi = np.where(net.fixed, net.v_fixed, net.high - (net.high - net.low) * np.exp(log_u))
    return RobustField(phi=phi, grid=grid, network=net, bc="dirichlet", method="robust",
                       log_u=np.where(np.isfinite(log_u), log_u, -np.inf))


def run_trial(ref: MapReference, params: Mapping | None = None, *, trial: int = 0,
              seed: int = 0) -> Trial:
    """Run one seeded trial of a non-ideal planner on a map.

    Parameters
    ----------
    ref : MapReference
        The map's ideal computation (:func:`reference`), with the same ``k``.
    params : mapping, optional
        Parameter values (see :data:`DEFAULTS`); missing ones are ideal.
    trial, seed : int, keyword-only
        The trial's random draws come from ``(seed, ref.name, trial)`` only.

    Returns
    -------
    Trial

    Notes
    -----
    The steps, each drawing from its own stream: conductance factors
    (:class:`~resistgrid.nonideal.Tolerance`, shared by the Dirichlet and
    Neumann circuits: the same resistors); source offsets; the solve
    (direct, or relaxation from the ideal solution as a warm start, or from
    the low rail when stopped after ``iterations`` sweeps); the blend
    :math:`k\\phi_D + (1-k)\\phi_N`; the digital precision; noise and ADC;
    comparators with offsets; walks.  A trial that changes only voltages
    reuses the reference networks and their LU factorisation.

    Examples
    --------
    >>> import resistgrid as rg
    >>> grid = rg.gallery.room(12)
    >>> ref = rg.study.reference(grid, [(11, 11), (0, 11)])
    >>> t = rg.study.run_trial(ref, {"tolerance": 5.0}, trial=0, seed=1)
    >>> t.metrics["success_rate"], t.metrics["potential_max_error"] > 0
    (1.0, True)
    """
    p = _check_point(params or {})
    if p["k"] != ref.k:
        raise GridError(f"the reference was built for k={ref.k}; the trial asks k={p['k']}")
    grid = ref.grid
    s_tol, s_off, s_noise, s_cmp = _trial_streams(seed, ref.name, trial)
    tol = ni.Tolerance(p["tolerance"], p["distribution"], p["correlation"])
    offsets = ni.Offsets(p["rail_offset"], p["source_offset"])
    readout = ni.Readout(p["adc_bits"] or None, p["noise"], p["comparator_offset"])
    iterations = 0
    if p["precision"] == "robust":
        if ref.log_u is None:
            raise GridError("precision='robust' needs the robust potential "
                            "(resistgrid.precision) and a reference with k=1")
        if tol.sigma > 0:
            factors = tol.sample(grid, rng=np.random.default_rng(s_tol))
            net = ni.nonideal_network(grid, bc="dirichlet", factors=factors)
            log_u = _robust_field(grid, net).log_u
        else:
            net, log_u = ref.networks["dirichlet"], ref.log_u
        s = -log_u / ref.s_max
        exact = -ref.log_u / ref.s_max
        measured = readout.measure(s, rng=np.random.default_rng(s_noise), low=0.0, high=1.0)
        measured = np.where(np.isfinite(s), measured, np.inf)
        ideal_values = exact
        direction = _log_direction(-measured * ref.s_max, grid.spacing, grid.periodic)
        measured_field = _measured_robust(grid, net, -measured * ref.s_max)
    else:
        factors = tol.sample(grid, rng=np.random.default_rng(s_tol)) if tol.sigma > 0 else None
        parts, nets = {}, {}
        for bc in _bcs(p["k"]):
            net = (ref.networks[bc] if factors is None
                   else ni.nonideal_network(grid, bc=bc, factors=factors))
            net = offsets.apply(net, rng=np.random.default_rng(s_off))
            nets[bc] = net
            x0 = ref.phi_bc[bc] if (p["method"] != "direct" and not p["iterations"]) else None
            parts[bc], info = ni.digital_values(net, method=p["method"],
                                                iterations=p["iterations"] or None, x0=x0)
            iterations += info["iterations"]
        phi = _blend(parts, p["k"])
        if p["precision"] == "float32":
            phi = phi.astype(np.float32).astype(np.float64)
        measured = readout.measure(phi, rng=np.random.default_rng(s_noise), low=0.0, high=1.0)
        ideal_values = ref.phi
        direction = node_gradient(measured, spacing=grid.spacing, periodic=grid.periodic)
        measured_field = None
        if ref.follower != "steepest":
            from .field import Field

            # the descent network: a blend's obstacle faces are those of its Neumann circuit
            bc = "neumann" if "neumann" in nets else "dirichlet"
            measured_field = Field(phi=measured, grid=grid, network=nets[bc], bc=bc,
                                   method=p["method"])
    mask = ref.mask
    with np.errstate(invalid="ignore"):  # inf - inf off the goal-connected cells
        err = np.where(mask, measured - ideal_values, np.nan)
    ang = _angles(direction, ref.direction, mask)
    nxt = ni.steepest_neighbour(measured, grid, comparator_offset=readout.comparator_offset,
                                rng=np.random.default_rng(s_cmp))
    walks = _follow(ref.follower, measured_field, nxt, grid, ref.starts)
    flat_idx = np.arange(grid.size).reshape(grid.shape)
    e = err[mask]
    a = ang[mask & np.isfinite(ang)]
    metrics = {
        "potential_rmse": float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan"),
        "potential_max_error": float(np.abs(e).max()) if e.size else float("nan"),
        "direction_error_mean": float(a.mean()) if a.size else float("nan"),
        "direction_error_p95": float(np.percentile(a, 95)) if a.size else float("nan"),
        "descent_fraction": float((nxt[mask] != flat_idx[mask]).mean()) if mask.any()
        else float("nan"),
        "decision_agreement": float((nxt[mask] == ref.next_cell[mask]).mean()) if mask.any()
        else float("nan"),
        **_path_metrics(walks, ref.walks),
        "iterations_used": float(iterations),
    }
    return Trial(params=p, reference=ref, values=measured, potential_error=err,
                 direction_error=ang, next_cell=nxt, walks=walks, iterations=iterations,
                 metrics=metrics)


# -- the tidy table ------------------------------------------------------------------

@dataclass(eq=False)
class StudyResults:
    """One row per trial: the map, the trial, every parameter and every metric.

    Columns are numpy arrays of equal length.  Parameters are as in
    :data:`DEFAULTS`.  Metrics, over the goal-connected free cells:

    - ``potential_rmse``, ``potential_max_error``: measured minus ideal
      values (volts for a 1 V rail span; the normalised log potential for
      ``precision="robust"``).
    - ``direction_error_mean``, ``direction_error_p95``: angle in degrees
      between the measured and the ideal node gradient, where both are
      non-zero.
    - ``descent_fraction``: cells whose read-out finds a lower neighbour.
    - ``decision_agreement``: cells whose read-out picks the same neighbour
      as the ideal one.
    - ``success_rate``: walks from the starts that reach a goal.
    - ``length_ratio``: mean length of a walk over the ideal walk's, where
      both reach the goal.
    - ``hausdorff_mean``, ``hausdorff_max``: Hausdorff distance in cells
      between each walk and the ideal walk from the same start (starts whose
      ideal walk reaches the goal).
    - ``iterations_used``: sweeps of an iterative solver.

    Examples
    --------
    >>> import resistgrid as rg
    >>> res = rg.study.monte_carlo(rg.gallery.room(10), {"tolerance": [0.0, 10.0]},
    ...                            trials=2, starts=5, progress=False)
    >>> len(res), res.tolerance.tolist(), res.success_rate.tolist()
    (4, [0.0, 0.0, 10.0, 10.0], [1.0, 1.0, 1.0, 1.0])
    """

    map: np.ndarray
    trial: np.ndarray
    seed: np.ndarray
    follower: np.ndarray
    n_starts: np.ndarray
    k: np.ndarray
    tolerance: np.ndarray
    distribution: np.ndarray
    correlation: np.ndarray
    rail_offset: np.ndarray
    source_offset: np.ndarray
    noise: np.ndarray
    adc_bits: np.ndarray
    comparator_offset: np.ndarray
    method: np.ndarray
    iterations: np.ndarray
    precision: np.ndarray
    potential_rmse: np.ndarray
    potential_max_error: np.ndarray
    direction_error_mean: np.ndarray
    direction_error_p95: np.ndarray
    descent_fraction: np.ndarray
    decision_agreement: np.ndarray
    success_rate: np.ndarray
    length_ratio: np.ndarray
    hausdorff_mean: np.ndarray
    hausdorff_max: np.ndarray
    iterations_used: np.ndarray

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def _dtype(cls, name: str):
        if name in ("map", "follower") or name in _STR_PARAMS:
            return str
        if name in ("trial", "seed", "n_starts") or name in _INT_PARAMS:
            return np.int64
        return np.float64

    @classmethod
    def from_rows(cls, rows: Sequence[Mapping]) -> StudyResults:
        return cls(**{name: np.array([r[name] for r in rows], dtype=cls._dtype(name))
                      for name in cls.columns()})

    def __len__(self) -> int:
        return len(self.trial)

    def __repr__(self) -> str:
        maps = ", ".join(dict.fromkeys(self.map.tolist()))
        return f"StudyResults({len(self)} trials; maps: {maps or '-'})"

    def rows(self) -> list[dict]:
        """The table as a list of row dicts (plain Python values)."""
        names = self.columns()
        cols = [getattr(self, n).tolist() for n in names]
        return [dict(zip(names, vals)) for vals in zip(*cols)]

    def select(self, **conditions) -> StudyResults:
        """The rows whose columns equal the given values.

        >>> import resistgrid as rg
        >>> res = rg.study.monte_carlo(rg.gallery.room(8), {"tolerance": [0.0, 1.0]},
        ...                            trials=1, starts=3, progress=False)
        >>> len(res.select(tolerance=1.0))
        1
        """
        keep = np.ones(len(self), dtype=bool)
        for name, value in conditions.items():
            if name not in self.columns():
                raise GridError(f"no column {name!r}; columns are {', '.join(self.columns())}")
            keep &= getattr(self, name) == value
        return self._take(keep)

    def _take(self, index) -> StudyResults:
        return StudyResults(**{n: getattr(self, n)[index] for n in self.columns()})

    def summary(self, by: str | Sequence[str], metric: str = "success_rate") -> dict:
        """Mean, standard deviation, count and a 95 % interval of ``metric`` per group.

        Returns a dict of arrays: one per ``by`` column (the group keys, in
        sorted order) and ``mean``, ``std``, ``n``, ``lo``, ``hi``
        (mean -+ 1.96 standard errors).  NaN values are left out.
        """
        by = (by,) if isinstance(by, str) else tuple(by)
        for name in (*by, metric):
            if name not in self.columns():
                raise GridError(f"no column {name!r}; columns are {', '.join(self.columns())}")
        keys = list(zip(*(getattr(self, b).tolist() for b in by)))
        vals = getattr(self, metric).astype(np.float64)
        groups: dict[tuple, list[float]] = {}
        for key, v in zip(keys, vals.tolist()):
            groups.setdefault(key, [])
            if not math.isnan(v):
                groups[key].append(v)
        order = sorted(groups)
        out = {b: np.array([key[i] for key in order]) for i, b in enumerate(by)}
        means, stds, ns = [], [], []
        for key in order:
            x = np.asarray(groups[key])
            ns.append(x.size)
            means.append(float(x.mean()) if x.size else float("nan"))
            stds.append(float(x.std(ddof=1)) if x.size > 1 else 0.0)
        out["mean"], out["std"], out["n"] = np.array(means), np.array(stds), np.array(ns)
        half = 1.96 * out["std"] / np.sqrt(np.maximum(out["n"], 1))
        out["lo"], out["hi"] = out["mean"] - half, out["mean"] + half
        return out

    def to_csv(self, path) -> None:
        """Write the table as CSV, atomically (floats round-trip exactly)."""
        with atomic_write(path, "w", newline="") as fh:
            fh.write(self.to_csv_text())

    def to_csv_text(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        names = self.columns()
        w.writerow(names)
        for row in self.rows():
            w.writerow([repr(row[n]) if isinstance(row[n], float) else row[n] for n in names])
        return buf.getvalue()

    @classmethod
    def read_csv(cls, path) -> StudyResults:
        """Read a table written by :meth:`to_csv`.

        Raises
        ------
        GridError
            If the file is not such a table (the message names the file and line).
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise GridError(f"{path}: cannot read the results file ({exc})") from None
        reader = csv.reader(io.StringIO(text))
        try:
            header = next(reader)
        except StopIteration:
            raise GridError(f"{path}:1: empty results file; expected a header") from None
        names = cls.columns()
        if tuple(header) != names:
            raise GridError(f"{path}:1: not a resistgrid study table (columns differ); "
                            "use a new results file for a new study")
        rows = []
        for lineno, rec in enumerate(reader, start=2):
            if len(rec) != len(names):
                raise GridError(f"{path}:{lineno}: expected {len(names)} fields; got {len(rec)}")
            row = {}
            for n, v in zip(names, rec):
                dt = cls._dtype(n)
                try:
                    row[n] = v if dt is str else (int(v) if dt is np.int64 else float(v))
                except ValueError:
                    raise GridError(f"{path}:{lineno}: column {n!r} must be a number; "
                                    f"got {v!r}") from None
            rows.append(row)
        return cls.from_rows(rows)

    def plot(self, x: str = "tolerance", y: str = "success_rate", *, by: str = "map",
             ax=None, **kwargs):
        """``y`` (mean and 95 % interval) against parameter ``x``, a line per ``by``."""
        from .plotting._study import plot_sweep

        return plot_sweep(self, x=x, y=y, by=by, ax=ax, **kwargs)


def _concat(parts: Sequence[StudyResults]) -> StudyResults:
    rows = [r for p in parts for r in p.rows()]
    return StudyResults.from_rows(rows)


# -- the sweep -------------------------------------------------------------------

def parameter_points(params) -> list[dict]:
    """Parameter points of a sweep, each a full validated dict.

    ``params`` is None (the ideal planner alone), a mapping of name to a
    value or a list of values (every combination), or a sequence of such
    mappings (their union, in order; duplicates dropped).

    Examples
    --------
    >>> import resistgrid as rg
    >>> pts = rg.study.parameter_points({"tolerance": [1, 2], "adc_bits": [8, 12]})
    >>> [(p["tolerance"], p["adc_bits"]) for p in pts]
    [(1.0, 8), (1.0, 12), (2.0, 8), (2.0, 12)]
    """
    if params is None:
        specs = [{}]
    elif isinstance(params, Mapping):
        specs = [params]
    else:
        specs = list(params)
    points, seen = [], set()
    for spec in specs:
        if not isinstance(spec, Mapping):
            raise GridError(f"params must be a mapping or a list of mappings; got "
                            f"{type(spec).__name__}")
        names = list(spec)
        values = [v if isinstance(v, (list, tuple, np.ndarray)) else [v] for v in spec.values()]
        for combo in itertools.product(*values):
            vals = [v.item() if isinstance(v, np.generic) else v for v in combo]
            p = _check_point(dict(zip(names, vals)))
            key = tuple(p[n] for n in DEFAULTS)
            if key not in seen:
                seen.add(key)
                points.append(p)
    return points


def is_deterministic(point: Mapping) -> bool:
    """Whether a parameter point draws no random numbers (its trials are all equal).

    >>> import resistgrid as rg
    >>> rg.study.is_deterministic({"adc_bits": 8}), rg.study.is_deterministic({"noise": 1e-3})
    (True, False)
    """
    return all(float(point.get(n, 0.0)) == 0.0 for n in _RANDOM_PARAMS)


_RANDOM_PARAMS = ("tolerance", "rail_offset", "source_offset", "noise", "comparator_offset")


def _row_key(row: Mapping) -> tuple:
    return (row["map"], int(row["trial"]), int(row["seed"]), row["follower"],
            int(row["n_starts"]), *(row[n] for n in DEFAULTS))


_LOCAL = threading.local()


def _cached_reference(name: str, grid: Grid, starts: np.ndarray, k: float,
                      follower: str) -> MapReference:
    """The map's reference, computed once per thread and process."""
    cache = getattr(_LOCAL, "refs", None)
    if cache is None:
        cache = _LOCAL.refs = {}
    key = (name, grid.labels.tobytes(), grid.shape, starts.tobytes(), k, follower)
    if key not in cache:
        if len(cache) > 16:
            cache.clear()
        cache[key] = reference(grid, starts, k=k, name=name, follower=follower)
    return cache[key]


def _iter_chunk(name: str, grid: Grid, starts: np.ndarray, point: dict, trials: Sequence[int],
                seed: int, follower: str):
    """Rows of the trials of one map at one parameter point, one at a time."""
    ref = _cached_reference(name, grid, starts, point["k"], follower)
    metrics = None
    for t in trials:
        # a point without random draws gives the same trial for every index
        if metrics is None or not is_deterministic(point):
            metrics = run_trial(ref, point, trial=t, seed=seed).metrics
        yield {"map": name, "trial": int(t), "seed": int(seed), "follower": follower,
               "n_starts": len(starts), **point, **metrics}


def _run_chunk(*args) -> list[dict]:
    """The unit of work of a sweep on a cluster: one map at one parameter point."""
    return list(_iter_chunk(*args))


def _client(client):
    if client is None:
        return None, False
    if isinstance(client, str):
        try:
            from dask.distributed import Client
        except ImportError:
            raise ImportError("running a sweep on a Dask cluster needs dask.distributed: "
                              "pip install 'resistgrid[dask]'") from None
        return Client(client), True
    if not hasattr(client, "submit"):
        raise GridError(f"client must be a dask.distributed Client or a scheduler address; "
                        f"got {type(client).__name__}")
    return client, False


def monte_carlo(
    maps: Grid | str | PathLike | Sequence | Mapping,
    params: Mapping | Sequence[Mapping] | None = None,
    *,
    trials: int = 10,
    seed: int = 0,
    starts: int | Mapping[str, np.ndarray] = 50,
    follower: str = "steepest",
    results: str | PathLike | None = None,
    client=None,
    progress: bool | None = None,
    checkpoint: float = 10.0,
) -> StudyResults:
    """Seeded Monte Carlo trials of non-ideal planners over maps and parameters.

    Parameters
    ----------
    maps : Grid, path, or a sequence or mapping of them
        The maps.  A map without a goal gets one (:func:`prepare_map`).
        Names are the mapping's keys, a path's stem, or ``map0, map1, ...``.
    params : mapping or sequence of mappings, optional
        The parameter points (:func:`parameter_points`): e.g.
        ``{"tolerance": [0.1, 1, 10], "k": [1.0, 0.5]}``.  Names and their
        ideal values are in :data:`DEFAULTS`.
    trials : int, keyword-only
        Trials per map and parameter point.
    seed : int, keyword-only
        The sweep's seed.  Trial ``t`` on map ``m`` draws from
        ``(seed, m, t)`` only, at every parameter point.
    starts : int or mapping, keyword-only
        Number of start cells per map (drawn from the goal-connected free
        cells with the seed), or ``{name: (n, ndim) array}``.
    follower : {"steepest", "current", "streamline"}, keyword-only
        How the measured potential becomes a path (:data:`FOLLOWERS`); the
        ideal paths use the same follower on the ideal field.
    results : path, optional, keyword-only
        A CSV file of the sweep.  Trials already in it are skipped (the
        sweep resumes); new trials are added to it atomically every
        ``checkpoint`` seconds and at the end.
    client : dask.distributed.Client or str, optional, keyword-only
        Run the trials on this Dask cluster (or on the scheduler at this
        address); serial in this process otherwise.
    progress : bool, optional, keyword-only
        Show a progress bar (default: only when stderr is a terminal).
    checkpoint : float, keyword-only
        Seconds between writes of the results file.

    Returns
    -------
    StudyResults
        The trials asked for (finished earlier or now), ordered by map,
        parameter point and trial.

    Raises
    ------
    GridError
        For an unknown parameter or a bad value (named), a map without a
        goal-connected free cell, or a results file of another kind.
    SweepInterrupted
        On Ctrl-C (a :class:`KeyboardInterrupt`); the finished trials are in
        its ``results`` and in the results file.

    Notes
    -----
    Work shared between trials: a parameter point without random draws
    (:func:`is_deterministic`) is computed once and its row repeated for
    every trial index; one reference per map and ``k`` (the ideal
    fields, their LU factorisations, the ideal walks), reused by every trial;
    trials that change only voltages (offsets, noise, ADC, comparators)
    reuse the ideal factorisation; relaxations run to convergence start from
    the ideal solution.  On a cluster the unit of work is one map at one
    parameter point, so each worker computes a reference once per map.

    Examples
    --------
    >>> import resistgrid as rg
    >>> res = rg.study.monte_carlo({"room": rg.gallery.room(12)},
    ...                            {"adc_bits": [4, 12]}, trials=1, starts=10,
    ...                            progress=False)
    >>> res.adc_bits.tolist(), [round(s, 1) for s in res.success_rate.tolist()]
    ([4, 12], [0.3, 1.0])
    """
    from tqdm import tqdm

    check_choice("follower", follower, FOLLOWERS)
    if isinstance(trials, bool) or int(trials) != trials or int(trials) < 1:
        raise GridError(f"trials must be a positive integer; got {trials!r}")
    trials, seed = int(trials), int(seed)
    grids = _normalise_maps(maps)
    points = parameter_points(params)
    start_cells = {}
    for name, g in grids.items():
        if isinstance(starts, Mapping):
            if name not in starts:
                raise GridError(f"starts has no entry for map {name!r}")
            cells = np.asarray(starts[name], dtype=np.int64).reshape(-1, g.ndim)
        else:
            cells = choose_starts(g, starts, seed=seed, name=name)
        start_cells[name] = cells

    done: dict[tuple, dict] = {}
    if results is not None and Path(results).exists():
        for row in StudyResults.read_csv(results).rows():
            done[_row_key(row)] = row

    # the work: one chunk per map and point, holding the trials not yet done
    wanted: list[tuple] = []
    chunks = []
    for name in grids:
        for point in points:
            todo = []
            for t in range(trials):
                key = _row_key({"map": name, "trial": t, "seed": seed, "follower": follower,
                                "n_starts": len(start_cells[name]), **point})
                wanted.append(key)
                if key not in done:
                    todo.append(t)
            if todo:
                chunks.append((name, point, todo))
    total = sum(len(c[2]) for c in chunks)
    new_rows: dict[tuple, dict] = {}
    last_save = time.monotonic()

    def save():
        if results is None:
            return
        rows = {**done, **new_rows}
        ordered = [rows[k] for k in wanted if k in rows]
        ordered += [r for k, r in done.items() if k not in set(wanted)]
        StudyResults.from_rows(ordered).to_csv(results)

    def collect(rows):
        nonlocal last_save
        for r in rows:
            new_rows[_row_key(r)] = r
        bar.update(len(rows))
        if results is not None and time.monotonic() - last_save >= checkpoint:
            save()
            last_save = time.monotonic()

    dask_client, own = _client(client)
    disable = (not sys.stderr.isatty()) if progress is None else not progress
    bar = tqdm(total=total, desc="trials", unit="trial", disable=disable,
               initial=0, leave=False)
    futures = []
    try:
        if dask_client is None:
            for name, point, todo in chunks:
                for row in _iter_chunk(name, grids[name], start_cells[name], point, todo, seed,
                                       follower):
                    collect([row])
        elif chunks:
            from dask.distributed import as_completed

            futures = [dask_client.submit(_run_chunk, name, grids[name], start_cells[name],
                                          point, todo, seed, follower, pure=False)
                       for name, point, todo in chunks]
            for fut in as_completed(futures):
                collect(fut.result())
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()
        bar.close()
        save()
        have = {**done, **new_rows}
        partial = StudyResults.from_rows([have[k] for k in wanted if k in have])
        where = f"; they are saved in {results}, run again to resume" if results else ""
        raise SweepInterrupted(
            f"sweep interrupted: {len(new_rows)} of {total} new trials finished "
            f"({len(partial)} of {len(wanted)} in all){where}", partial) from None
    finally:
        bar.close()
        if own:
            dask_client.close()
    save()
    rows = {**done, **new_rows}
    return StudyResults.from_rows([rows[k] for k in wanted])


# -- findings ----------------------------------------------------------------------

#: A mean within this of the level counts as at the level (a mean of equal
#: rates is not always bitwise that rate).
_ROUNDING = 1e-9


def first_below(res: StudyResults, x: str, *, metric: str = "success_rate",
                level: float = 0.99, by: str = "map") -> dict:
    """Per group, the smallest ``x`` at which the mean ``metric`` is below ``level``.

    Parameters
    ----------
    res : StudyResults
    x : str
        The swept parameter (e.g. ``"tolerance"``).
    metric, level, by : keyword-only
        The metric, the level it must keep and the grouping column.

    Returns
    -------
    dict
        ``{group: value}``; ``inf`` where the mean never drops below.

    Examples
    --------
    >>> import resistgrid as rg
    >>> res = rg.study.monte_carlo({"room": rg.gallery.room(10)},
    ...                            {"adc_bits": [2, 4, 8]}, trials=1, starts=10)
    >>> rg.study.first_below(res, "adc_bits"), rg.study.least_passing(res, "adc_bits")
    ({'room': 2.0}, {'room': 8.0})
    """
    s = res.summary((by, x), metric)
    out = {}
    for g in dict.fromkeys(s[by].tolist()):
        sel = s[by] == g
        xs, m = s[x][sel].astype(float), s["mean"][sel]
        below = xs[m < level - _ROUNDING]
        out[g] = float(below.min()) if below.size else math.inf
    return out


def least_passing(res: StudyResults, x: str, *, metric: str = "success_rate",
                  level: float = 0.99, by: str = "map") -> dict:
    """Per group, the smallest ``x`` from which the mean ``metric`` stays >= ``level``.

    The arguments are those of :func:`first_below`.  Returns ``{group: value}``;
    ``inf`` where even the largest ``x`` fails.
    """
    s = res.summary((by, x), metric)
    out = {}
    for g in dict.fromkeys(s[by].tolist()):
        sel = s[by] == g
        xs, m = s[x][sel].astype(float), s["mean"][sel]
        order = np.argsort(xs)
        xs, m = xs[order], m[order]
        fails = np.flatnonzero(m < level - _ROUNDING)
        if fails.size == 0:
            out[g] = float(xs[0])
        elif fails[-1] == xs.size - 1:
            out[g] = math.inf
        else:
            out[g] = float(xs[fails[-1] + 1])
    return out


#: The potentials compared in the findings: (label, parameter overrides).
FINDINGS_VARIANTS = (
    ("Dirichlet (k=1)", {"k": 1.0}),
    ("blend k=0.5", {"k": 0.5}),
    ("robust log u", {"k": 1.0, "precision": "robust"}),
)
#: Resistor tolerances (% sigma) of the findings' tolerance sweep.
FINDINGS_TOLERANCES = (0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
#: ADC resolutions of the findings' read-out sweep.
FINDINGS_BITS = (4, 6, 8, 10, 12, 14, 16, 20, 24)


@dataclass(eq=False)
class Findings:
    """The findings table: per map and potential, where success falls below a level.

    Attributes
    ----------
    rows : list of dict
        ``map``, ``variant``, ``ideal`` (success rate with nominal resistors
        and a float64 read-out), ``tolerance`` (smallest tolerance at which
        the mean success rate is below ``level``; 0 if the ideal already is;
        inf if never), ``length_ratio`` and ``hausdorff`` (means at the
        largest tolerance), ``bits`` (fewest ADC bits from which the success
        rate stays >= ``level``; inf if none).
    level : float
    command : str
        The command that regenerates the table.
    protocol : str
        The sweep settings, for the caption.
    results : StudyResults
        Every trial behind the table.
    """

    rows: list
    level: float
    command: str
    protocol: str = ""
    results: StudyResults | None = None

    def to_markdown(self) -> str:
        """The table as Markdown, with its protocol and the regenerating command."""
        pct = f"{100 * self.level:g} %"

        def tol(r):
            v = r["tolerance"]
            if math.isinf(v):
                return f"> {FINDINGS_TOLERANCES[-1]:g} % (never)"
            if v == 0:
                return "already at 0 %"
            return f"{v:g} %"

        def bits(v):
            return f"> {FINDINGS_BITS[-1]}" if math.isinf(v) else f"{int(v)}"

        lines = [
            f"| map | potential | success, nominal circuit | tolerance where success < {pct} "
            f"| at {FINDINGS_TOLERANCES[-1]:g} %: length ratio, Hausdorff (cells) "
            f"| ADC bits for success >= {pct} |",
            "|---|---|---|---|---|---|",
        ]
        for r in self.rows:
            lines.append(
                f"| {r['map']} | {r['variant']} | {r['ideal']:.3f} | {tol(r)} | "
                f"{r['length_ratio']:.3f}, {r['hausdorff']:.2f} | {bits(r['bits'])} |")
        lines += ["", self.protocol, "", f"Regenerate with `{self.command}`."]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_markdown()


def findings(maps, *, trials: int = 5, seed: int = 0, starts: int = 100,
             level: float = 0.99, results=None, client=None,
             progress: bool | None = None, command: str | None = None) -> Findings:
    """Run the standard sweeps and tabulate the findings.

    For each map and each potential of :data:`FINDINGS_VARIANTS`, a sweep of
    the resistor tolerance (:data:`FINDINGS_TOLERANCES`, Gaussian, float64
    read-out) and one of the ADC resolution (:data:`FINDINGS_BITS`, nominal
    resistors); paths are comparator walks to the lowest neighbour.  For the
    robust potential the "ADC" is an n-bit fixed-point log read-out
    (``-log u`` over its range on the map).

    Parameters
    ----------
    maps, trials, seed, starts, results, client, progress
        As for :func:`monte_carlo`.
    level : float, keyword-only
        The success rate that counts as working.
    command : str, optional, keyword-only
        The command to print under the table.

    Returns
    -------
    Findings
    """
    variants = [(label, over) for label, over in FINDINGS_VARIANTS
                if over.get("precision") != "robust" or _robust_available()]
    specs = []
    for _, over in variants:
        specs.append({**over, "tolerance": [0.0, *FINDINGS_TOLERANCES]})
        specs.append({**over, "adc_bits": list(FINDINGS_BITS)})
    res = monte_carlo(maps, specs, trials=trials, seed=seed, starts=starts, results=results,
                      client=client, progress=progress)
    top = FINDINGS_TOLERANCES[-1]
    rows = []
    for name in dict.fromkeys(res.map.tolist()):
        for label, over in variants:
            sel = res.select(map=name, k=over["k"],
                             precision=over.get("precision", "float64"))
            tol = sel.select(adc_bits=0)
            ideal = tol.select(tolerance=0.0)
            worst = tol.select(tolerance=top)
            bits = sel.select(tolerance=0.0)
            bits = bits._take(bits.adc_bits > 0)
            rows.append({
                "map": name, "variant": label,
                "ideal": float(np.mean(ideal.success_rate)),
                "tolerance": first_below(tol, "tolerance", level=level)[name],
                "length_ratio": float(np.nanmean(worst.length_ratio)),
                "hausdorff": float(np.nanmean(worst.hausdorff_mean)),
                "bits": least_passing(bits, "adc_bits", level=level)[name],
            })
    if command is None:
        names = [str(m) for m in maps] if isinstance(maps, (list, tuple)) and all(
            isinstance(m, (str, PathLike)) for m in maps) else None
        command = ("python -m resistgrid.study " + " ".join(names) if names
                   else "resistgrid.study.findings(...)")
    protocol = (f"{int(res.n_starts.max()) if len(res) else starts} starts per map (seeded), "
                f"{trials} trials per point, seed {seed}; paths: comparator walks to the "
                "lowest neighbour; tolerance sweep: Gaussian resistors, float64 read-out; "
                "ADC sweep: nominal resistors (for the robust potential an n-bit "
                "fixed-point read-out of -log u).")
    return Findings(rows=rows, level=level, command=command, protocol=protocol, results=res)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m resistgrid.study MAP...``: print the findings table."""
    import argparse

    p = argparse.ArgumentParser(
        prog="python -m resistgrid.study",
        description="Regenerate the hardware-vs-software findings table on the given maps.")
    p.add_argument("maps", nargs="+", metavar="MAP", help="map files")
    p.add_argument("--trials", type=int, default=5, help="trials per point (default: 5)")
    p.add_argument("--starts", type=int, default=100, help="starts per map (default: 100)")
    p.add_argument("--seed", type=int, default=0, help="sweep seed (default: 0)")
    p.add_argument("--results", metavar="CSV", help="results file (resumable)")
    args = p.parse_args(argv)
    command = " ".join(["python -m resistgrid.study", *(argv if argv is not None
                                                        else sys.argv[1:])])
    try:
        f = findings(args.maps, trials=args.trials, seed=args.seed, starts=args.starts,
                     results=args.results, command=command)
    except SweepInterrupted as exc:
        print(exc, file=sys.stderr)
        return 130
    print(f.to_markdown())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
