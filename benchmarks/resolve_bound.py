"""How fast can any re-solve after an edit be?  A lower bound, measured.

After new obstacles on a patch of the grid, the previous potential leaves a
residual only next to the patch.  A re-solve that works on the cells within
``R`` of the patch alone can at best leave the residual of the least-squares
correction supported there, ``min_c ||r0 - A[:, D] c||``; this script
computes that minimum exactly (normal equations, sparse LU) for several
``R``.  Whatever is left has to be taken to the tolerance by iterations over
the whole grid, at the multigrid's measured rate per iteration; counting
those iterations at the cold solve's cost per iteration (its setup, the
network and the hierarchy, left out), with the window's work and every
setup of the re-solve free, bounds the speed-up of any re-solve that uses
the same global iteration.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/resolve_bound.py [--size 1024]``
(about a minute at 1024^2).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C
from bench_solvers import _edited

import resistgrid as rg
from resistgrid.solvers import build_hierarchy, solve_network


def least_squares_residual(A, r0, inside: np.ndarray) -> float:
    """``min_c ||r0 - A[:, inside] c||`` (2-norm)."""
    cols = np.flatnonzero(inside)
    AD = A[:, cols].tocsc()
    rows = np.unique(AD.indices)
    ADr = AD[rows]
    c = spla.spsolve((ADr.T @ ADr).tocsc(), ADr.T @ r0[rows])
    r = r0.copy()
    r[rows] -= ADr @ c
    return float(np.linalg.norm(r))


def bound(grid: rg.Grid, *, tol: float, radii) -> list[str]:
    edited = _edited(grid)
    net0, net1 = rg.build_network(grid), rg.build_network(edited)
    phi0, _, _ = solve_network(net0, method="multigrid", tol=1e-13)
    solve_network(net1, method="multigrid", tol=tol)  # first call: compilation, caches
    t_setup = t_cold = np.inf
    for _ in range(3):  # best of three, setup and whole solve
        t = time.perf_counter()
        fresh = rg.build_network(edited)
        build_hierarchy(fresh)
        t_setup = min(t_setup, time.perf_counter() - t)
        _, _, cold = solve_network(fresh, method="multigrid", tol=tol)
        t_cold = min(t_cold, time.perf_counter() - t)
    _, _, warm = solve_network(net1, method="multigrid", tol=tol, x0=phi0)
    A, b = net1.reduced_system()
    A = A.tocsc()
    nb = float(np.linalg.norm(b))
    x0 = net1.restrict(np.where(net1.fixed, net1.v_fixed, phi0))
    r0 = b - A @ x0
    rate = (warm["history"][-1] / warm["history"][0]) ** (1 / max(warm["iterations"], 1))
    t_it = (t_cold - t_setup) / cold["iterations"]  # an iteration alone, no setup
    patch = np.argwhere(edited.labels != grid.labels)
    lo, hi = patch.min(axis=0), patch.max(axis=0)
    idx = np.indices(grid.shape)
    dist = np.zeros(grid.shape, dtype=np.int64)
    for a in range(grid.ndim):
        dist = np.maximum(dist, np.maximum(lo[a] - idx[a], idx[a] - hi[a]).clip(0))
    dist = dist[net1.unknown]
    share = np.mean(edited.labels != grid.labels)
    lines = [f"{grid.ndim}-D {'x'.join(map(str, grid.shape))}, patch "
             f"{'x'.join(str(int(v)) for v in hi - lo + 1)} ({share:.2%} of the cells): "
             f"cold solve {t_cold:.3f} s ({t_setup:.3f} s network and hierarchy), "
             f"{cold['iterations']} iterations; "
             f"warm start {warm['iterations']} iterations from {np.linalg.norm(r0) / nb:.1e}, "
             f"{rate:.2f} per iteration.", "",
             "| cells within R of the patch | share of the unknowns | least residual "
             "(relative) | iterations still needed | speed-up at most |",
             "|---|---|---|---|---|"]
    for R in radii:
        inside = dist < R
        res = least_squares_residual(A, r0, inside) / nb
        need = max(0, math.ceil(math.log(tol / res) / math.log(rate))) if res > tol else 0
        best = f"{t_cold / (need * t_it):.1f}x" if need else "none (the window can finish)"
        lines.append(f"| R = {R} | {inside.mean():.3f} | {res:.2e} | {need} | {best} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=1024, help="side of the 2-D box world (1024)")
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--map", action="append", default=[],
                    help="also a MovingAI map by name (e.g. AR0011SR); repeatable")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
    radii = (16, 32, 64, 128)
    out = bound(rg.gallery.boxes((args.size, args.size), seed=0), tol=args.tol, radii=radii)
    for name in args.map:
        out += [""] + bound(C.map_problem(name), tol=args.tol, radii=radii)
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
