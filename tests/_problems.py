"""Seeded test problems shared by the solver-agreement tests and the PETSc
worker script (which runs under ``mpiexec`` without pytest)."""

from __future__ import annotations

import numpy as np

import resistgrid as rg

__all__ = ["conductances", "island", "labels"]


def labels(shape, seed, *, fraction=0.15, source=False):
    """Random obstacles over ``fraction`` of the cells, a goal and (optionally) a source.

    ``seed`` may be a ``numpy.random.Generator``, which goes on drawing
    from where this leaves it."""
    rng = np.random.default_rng(seed)  # a Generator is returned as it is
    lab = np.where(rng.random(shape) < fraction, rg.OBSTACLE, rg.FREE).astype(np.int8)
    flat = lab.reshape(-1)
    cells = rng.choice(flat.size, size=2, replace=False)
    flat[cells[0]] = rg.GOAL
    if source:
        flat[cells[1]] = rg.SOURCE
    return lab


def conductances(shape, periodic, seed):
    """Log-normal pair conductances for every axis (the pair shapes of ``Grid``)."""
    rng = np.random.default_rng(seed)
    out = []
    for a, n in enumerate(shape):
        ps = list(shape)
        ps[a] = n if periodic[a] else n - 1
        out.append(rng.lognormal(0.0, 0.5, size=ps))
    return out


def island():
    """A 10x11 grid with a sealed free pocket inside an obstacle (it floats under Neumann)."""
    lab = np.zeros((10, 11), dtype=np.int8)
    lab[2:7, 2:7] = rg.OBSTACLE
    lab[3:6, 3:6] = rg.FREE
    lab[8, 9] = rg.GOAL
    lab[0, 0] = rg.SOURCE
    return lab
