"""Helpers shared by the benchmarks: problems, the valid-cell measure, bandwidth, memory."""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from scipy import ndimage

import resistgrid as rg

MAPS = Path(os.environ.get("RESISTGRID_MAPS",
                           Path(__file__).resolve().parents[2] / "shared" / "maps"))


def goal_connected(grid: rg.Grid) -> np.ndarray:
    """Free cells joined to a goal through free cells (axis neighbours, wrapping
    on periodic axes)."""
    passable = (grid.labels == rg.FREE) | (grid.labels == rg.GOAL)
    structure = ndimage.generate_binary_structure(grid.ndim, 1)
    lab, _ = ndimage.label(passable, structure=structure)
    for a in range(grid.ndim):  # merge labels across periodic seams
        if not grid.periodic[a] or grid.shape[a] < 2:
            continue
        while True:
            first = np.take(lab, 0, axis=a)
            last = np.take(lab, -1, axis=a)
            both = (first > 0) & (last > 0) & (first != last)
            if not both.any():
                break
            lo = np.minimum(first[both], last[both])
            hi = np.maximum(first[both], last[both])
            remap = np.arange(lab.max() + 1)
            remap[hi] = lo
            lab = remap[lab]
    goal_labels = np.unique(lab[grid.labels == rg.GOAL])
    return np.isin(lab, goal_labels[goal_labels > 0]) & (grid.labels == rg.FREE)


def valid_fraction(grid: rg.Grid, phi: np.ndarray, connected: np.ndarray | None = None) -> float:
    """Fraction of goal-connected free cells with a strictly lower axis neighbour.

    Such a cell has a descent step; a cell without one (equal to all its
    neighbours in float64, typically at the high rail) leaves a path stuck.
    """
    if connected is None:
        connected = goal_connected(grid)
    lower = np.zeros(phi.shape, dtype=bool)
    for a in range(phi.ndim):
        n = phi.shape[a]
        if n < 2:
            continue
        if grid.periodic[a]:
            lower |= np.roll(phi, 1, axis=a) < phi
            lower |= np.roll(phi, -1, axis=a) < phi
        else:
            sl = [slice(None)] * phi.ndim
            sr = [slice(None)] * phi.ndim
            sl[a], sr[a] = slice(0, -1), slice(1, None)
            sl, sr = tuple(sl), tuple(sr)
            lower[sl] |= phi[sr] < phi[sl]
            lower[sr] |= phi[sl] < phi[sr]
    total = int(connected.sum())
    return float((lower & connected).sum()) / total if total else 1.0


def map_problem(name: str) -> rg.Grid:
    """A MovingAI map with a goal at the free cell of its largest free region
    nearest that region's centre."""
    path = MAPS / "movingai" / f"{name}.map"
    grid = rg.io.load_map(path)
    free = grid.labels == rg.FREE
    lab, _n = ndimage.label(free, structure=ndimage.generate_binary_structure(2, 1))
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    cells = np.argwhere(lab == int(np.argmax(sizes)))
    centre = cells.mean(axis=0)
    goal = cells[np.argmin(((cells - centre) ** 2).sum(axis=1))]
    return grid.with_goals([tuple(int(v) for v in goal)])


def best_of(fn, repeat: int = 3) -> tuple[float, object]:
    """(best seconds of ``repeat`` calls of ``fn``, the last call's result)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bandwidth(nbytes: int = 256 * 2**20, repeat: int = 5) -> float:
    """Sustained copy bandwidth in bytes/s (read + write counted), best of ``repeat``."""
    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    np.copyto(b, a)
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, in MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def descent_fraction(grid: rg.Grid, phi: np.ndarray, connected: np.ndarray | None = None) -> float:
    """Fraction of goal-connected free cells from which steepest descent over
    axis neighbours (always to the lowest strictly lower one) reaches a goal.

    Stricter than :func:`valid_fraction`: rounding noise gives a cell a lower
    neighbour by chance but leads the descent into a local minimum.
    """
    if connected is None:
        connected = goal_connected(grid)
    n = phi.size
    flat = phi.ravel()
    idx = np.arange(n).reshape(phi.shape)
    best = flat.copy()
    ptr = np.arange(n)
    passable = ((grid.labels == rg.FREE) | (grid.labels == rg.GOAL)).ravel()
    for a in range(phi.ndim):
        if phi.shape[a] < 2:
            continue
        for shift in (1, -1):
            if grid.periodic[a]:
                nb = np.roll(idx, shift, axis=a).ravel()
            else:
                nb = np.roll(idx, shift, axis=a)
                edge = [slice(None)] * phi.ndim
                edge[a] = 0 if shift == 1 else -1
                nb[tuple(edge)] = np.take(idx, 0 if shift == 1 else -1, axis=a)
                nb = nb.ravel()
            v = np.where(passable[nb], flat[nb], np.inf)
            better = v < best
            best = np.where(better, v, best)
            ptr = np.where(better, nb, ptr)
    goal = (grid.labels == rg.GOAL).ravel()
    ptr[goal] = np.flatnonzero(goal)
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        ptr = ptr[ptr]
    reach = goal[ptr].reshape(phi.shape)
    total = int(connected.sum())
    return float((reach & connected).sum()) / total if total else 1.0
