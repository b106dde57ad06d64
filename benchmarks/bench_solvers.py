"""Time and memory of every solver, side by side, in one run.

Usage::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_solvers.py [--quick] [--out FILE.md]

Every (problem, method) pair runs in its own subprocess, so that its peak
memory is its own: the worker builds the network, then resets the kernel's
resident-set high-water mark and measures the solve alone.  Ratios against
scipy's ``spsolve`` and pyamg's Ruge-Stuben CG come from the same run (the
machine may be busy; the ratios are what to compare).  The memory bandwidth
is measured at the start with a large numpy copy; the multigrid's fraction
of the bandwidth limit is the bytes its fine-level kernels must stream
(a count per cell per iteration, see ``STREAMS``) over the time it took.

The valid-cell columns are measured on the returned potential: ``lower`` is
the fraction of goal-connected free cells with a strictly lower neighbour,
``descent`` the fraction from which steepest descent reaches the goal (the
stricter one: rounding noise gives cells a lower neighbour by chance but
leads the descent into a local minimum).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
import warnings
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C
import numpy as np

import resistgrid as rg

RELAXATIONS = ("jacobi", "gauss-seidel", "sor")
#: 3-D direct solves are timed up to this many unknowns (a 32^3 box problem).
DIRECT_3D_LIMIT = 40_000
ALL_METHODS = ("spsolve", "direct", "jacobi", "gauss-seidel", "sor", "amg", "multigrid",
               "multigrid-1t")

#: Doubles (8 B) per cell a multigrid-CG iteration must stream on the finest
#: level, by dimension: the fused forward sweep with residual and restriction
#: (reads x, b, w, d, the d conductances and the int32 aggregate map, writes
#: x), the fused prolongation and backward sweep (the same less d), the
#: operator (p, d, conductances -> q) and the two vector updates (x, r, p, q
#: -> x, r; z, p -> p).  The coarse levels are not counted.
STREAMS = {2: 28.0, 3: 31.0}


# -- the worker: one (problem, method) in a fresh process ------------------------------
def _status_mb(field: str) -> float:
    text = Path("/proc/self/status").read_text()
    return int(re.search(rf"{field}:\s+(\d+)", text).group(1)) / 1024.0


def _reset_peak() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def make_problem(spec: dict) -> rg.Grid:
    if spec["kind"] == "boxes":
        grid = rg.gallery.boxes(tuple(spec["shape"]), seed=spec.get("seed", 0))
        if spec.get("periodic"):
            grid = grid.replace(periodic=True)
        if spec.get("source"):
            lab = grid.labels.copy()
            lab.reshape(-1)[np.flatnonzero(lab.reshape(-1) == rg.FREE)[-1]] = rg.SOURCE
            grid = grid.replace(labels=lab)
        return grid
    if spec["kind"] == "map":
        return C.map_problem(spec["name"])
    raise ValueError(spec["kind"])


def _edited(grid: rg.Grid, fraction: float = 0.01) -> rg.Grid:
    """New obstacles on about ``fraction`` of the cells: a square contact patch
    a quarter of the way from the goal towards the far corner."""
    lab = grid.labels.copy()
    goal = np.argwhere(lab == rg.GOAL)[0]
    side = round((fraction * lab.size) ** (1.0 / lab.ndim))
    corner = [min(int(g + (n - g) // 4), n - side) for g, n in zip(goal, lab.shape)]
    sl = tuple(slice(c, c + side) for c in corner)
    patch = lab[sl]
    patch[patch == rg.FREE] = rg.OBSTACLE
    return grid.replace(labels=lab)


def _relax_budget(net, method, tol, budget):
    """maxiter that fits ``budget`` seconds, from a short timed probe."""
    from resistgrid.solvers._relaxation import relax

    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        relax(net, method=method, tol=tol, maxiter=5, x0=None)
    per = (time.perf_counter() - t) / 5
    return max(5, int(budget / per))


def _warm_up(job: dict, grid: rg.Grid, method: str, bc: str) -> None:
    """Solve a small problem of the same kind (dimension, boundary condition,
    periodic axes) with the same method first, outside the timing: numba
    loads each compiled kernel from its cache on first use in a process
    (about 0.1 s in all for the multigrid), pyamg and SuperLU have first-call
    costs too; the table times every solve after the first."""
    from resistgrid.solvers import solve_network

    use = {"spsolve": "direct", "resolve": "multigrid"}.get(method, method)
    # the multigrid's threaded kernels serve levels of 32,768 cells and more
    side = {2: 192, 3: 34} if use == "multigrid" else {2: 48, 3: 12}
    small = rg.gallery.boxes((side.get(grid.ndim, 12),) * grid.ndim)
    if any(grid.periodic):
        small = small.replace(periodic=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        solve_network(rg.build_network(small, bc=bc), method=use, tol=job["tol"], maxiter=20,
                      workers=job.get("workers"))


def worker(job: dict) -> dict:
    import scipy.sparse.linalg as spla

    from resistgrid.solvers import solve_network

    warnings.simplefilter("ignore", rg.exceptions.FlatFieldWarning)
    grid = make_problem(job["problem"])
    method, tol, bc = job["method"], job["tol"], job["problem"].get("bc", "dirichlet")
    _warm_up(job, grid, method, bc)
    t0 = time.perf_counter()
    net = rg.build_network(grid, bc=bc)
    _ = net.unknown  # connectivity, part of the network build
    t_net = time.perf_counter() - t0
    out = {"n_unknowns": net.n_unknowns, "cells": net.size, "t_network": t_net}
    if method in ("spsolve", "direct"):
        est = rg.solvers.direct_memory_estimate(net.n_unknowns, net.ndim)
        if est > job["direct_limit"]:
            return {**out, "skipped": f"factor would need ~{est / 2**30:.0f} GB"}
        if net.ndim >= 3 and net.n_unknowns > DIRECT_3D_LIMIT:
            # SuperLU on 3-D grids: ~90 s at 100k unknowns here, growing ~n^2
            return {**out, "skipped": f"estimated > {90 * (net.n_unknowns / 1e5) ** 2:.0f} s"}
    if method in RELAXATIONS:
        job["maxiter"] = _relax_budget(net, method, tol, job["budget"])
    base = _status_mb("VmRSS")
    exact = _reset_peak()
    import tracemalloc

    if not exact:
        tracemalloc.start()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.exceptions.ConvergenceWarning)
        if method == "spsolve":
            A, b = net.reduced_system()
            phi = net.lift(spla.spsolve(A.tocsc(), b))
            info = {"iterations": 0}
        elif method == "resolve":
            phi, _, info = solve_network(net, method="multigrid", tol=tol)
            before = rg.Field(phi=phi, grid=grid, network=net, bc=bc, method="multigrid")
            edited = _edited(grid)
            mg = dict(bc=bc, method="multigrid", tol=tol)
            t_cold, cold = C.best_of(lambda: rg.solve(edited, **mg))
            t_warm, warm = C.best_of(lambda: rg.solve(edited, x0=phi, **mg))
            t_up, up = C.best_of(lambda: rg.resolve(before, edited, method="multigrid", tol=tol))
            t_enet, _ = C.best_of(lambda: rg.build_network(edited, bc=bc).unknown)
            A, b = up.network.reduced_system()
            res = float(np.linalg.norm(b - A @ up.network.restrict(up.phi)) / np.linalg.norm(b))
            conn_e = C.goal_connected(edited)
            out.update(t_cold=t_cold, t_warm=t_warm, t_resolve=t_up, t_edit_network=t_enet,
                       it_cold=cold.iterations, it_warm=warm.iterations,
                       it_resolve=up.iterations, window=up.info.get("window_solves", 0),
                       resolve_residual=res,
                       edited=float((edited.labels != grid.labels).mean()),
                       agree_resolve=float(np.abs(cold.phi - up.phi).max()),
                       descent_cold=C.descent_fraction(edited, cold.phi, conn_e),
                       descent_resolve=C.descent_fraction(edited, up.phi, conn_e))
        else:
            phi, _, info = solve_network(net, method=method, tol=tol,
                                         maxiter=job.get("maxiter"), workers=job.get("workers"))
    elapsed = time.perf_counter() - t0
    if exact:
        peak = _status_mb("VmHWM") - base
    else:
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    A, b = net.reduced_system()
    x = phi[net.unknown]
    rel = float(np.linalg.norm(b - A @ x) / (np.linalg.norm(b) or 1.0))
    conn = C.goal_connected(grid)
    out.update(
        seconds=elapsed,
        peak_mb=max(peak, 0.0),
        iterations=int(info.get("iterations", 0)),
        residual=rel,
        lower=C.valid_fraction(grid, phi, conn),
        descent=C.descent_fraction(grid, phi, conn),
    )
    return out


def run_job(job: dict, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--worker", json.dumps(job)]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                             env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired:
        return {"skipped": f"over {timeout:.0f} s"}
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
    if res.returncode != 0 or not lines:
        tail = (res.stderr.strip().splitlines() or ["?"])[-1]
        return {"skipped": f"failed: {tail[:80]}"}
    return json.loads(lines[-1])


# -- the table ------------------------------------------------------------------------
def _label(spec: dict) -> str:
    if spec["kind"] == "map":
        return f"map {spec['name']}"
    shape = "x".join(str(s) for s in spec["shape"])
    extra = [spec.get("bc", "dirichlet")]
    if spec.get("periodic"):
        extra.append("periodic")
    return f"{len(spec['shape'])}-D {shape} boxes, {', '.join(extra)}"


def problems(quick: bool) -> tuple[list, list]:
    """(main problems every method runs on, extra problems for the fast methods)."""
    have_maps = (C.MAPS / "movingai").is_dir()
    if quick:
        main = [dict(kind="boxes", shape=[256, 256]), dict(kind="boxes", shape=[512, 512]),
                dict(kind="boxes", shape=[32, 32, 32])]
        extra = [dict(kind="boxes", shape=[512, 512], bc="neumann")]
        if have_maps:
            extra.append(dict(kind="map", name="maze512-4-0"))
        return main, extra
    main = [dict(kind="boxes", shape=[n, n]) for n in (256, 512, 1024)]
    main += [dict(kind="boxes", shape=[n, n, n]) for n in (32, 64, 96, 128)]
    extra = [dict(kind="boxes", shape=[1024, 1024], bc="neumann"),
             dict(kind="boxes", shape=[1023, 1025], periodic=True),
             dict(kind="boxes", shape=[128, 128, 128], bc="neumann"),
             dict(kind="boxes", shape=[128, 128, 128], periodic=True),
             dict(kind="boxes", shape=[95, 97, 96], periodic=True, bc="neumann", source=True)]
    if have_maps:
        extra += [dict(kind="map", name=m) for m in
                  ("maze512-4-0", "8room_000", "random512-10-0", "AR0011SR", "Boston_0_256")]
    return main, extra


def _fmt(v, spec=".3g"):
    return "-" if v is None else format(v, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only (~2 minutes)")
    ap.add_argument("--out", help="also write the markdown table to this file")
    ap.add_argument("--tol", type=float, default=1e-10, help="relative residual (1e-10)")
    ap.add_argument("--only", help="run only these methods (comma-separated, e.g. resolve); "
                    "the ratios to spsolve and pyamg then need those in the list too")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(json.loads(args.worker))))
        return 0
    quick = args.quick
    budget = 1.0 if quick else 6.0
    timeout = 120.0 if quick else 300.0
    direct_limit = 3e9
    t_start = time.perf_counter()
    bw = C.bandwidth(128 * 2**20 if quick else 512 * 2**20)
    main_probs, extra_probs = problems(quick)
    rows = []
    jobs = [(p, m) for p in main_probs for m in ALL_METHODS]
    jobs += [(p, m) for p in extra_probs
             for m in ("spsolve", "amg", "multigrid", "multigrid-1t")]
    jobs += [(p, "multigrid-1e-14") for p in (main_probs if quick else main_probs + extra_probs)]
    big2d = [p for p in main_probs if len(p["shape"]) == 2][-1]
    big3d = [p for p in main_probs if len(p["shape"]) == 3][-1]
    jobs += [(big2d, "resolve")] + ([] if quick else [(big3d, "resolve")])
    jobs += [(p, "resolve") for p in extra_probs if p["kind"] == "map"]
    if args.only:
        keep = set(args.only.split(","))
        jobs = [(p, m) for p, m in jobs if m in keep]
    for spec, method in jobs:
        ndim = 2 if spec["kind"] == "map" else len(spec["shape"])
        tol = 1e-14 if method == "multigrid-1e-14" else args.tol
        job = dict(problem=spec, method=method.replace("-1e-14", "").replace("-1t", ""),
                   tol=tol, ndim=ndim, budget=budget, direct_limit=direct_limit,
                   workers=1 if method.endswith("-1t") else None)
        res = run_job(job, timeout)
        res.update(problem=_label(spec), method=method, ndim=ndim)
        rows.append(res)
        print(f"  {res['problem']:40s} {method:16s} "
              f"{res.get('skipped') or format(res.get('seconds', 0), '.3f') + ' s'}",
              file=sys.stderr, flush=True)
    table = render(rows, bw, args.tol)
    print(table)
    print(f"\n(total {time.perf_counter() - t_start:.0f} s)")
    if args.out:
        Path(args.out).write_text(table + "\n")
    return 0


def render(rows: list, bw: float, tol: float) -> str:
    ref = {}
    for r in rows:
        if "seconds" in r and r["method"] in ("spsolve", "amg"):
            ref[(r["problem"], r["method"])] = r["seconds"]
    out = [f"Memory bandwidth (numpy copy, read + write): {bw / 1e9:.1f} GB/s. "
           f"Tolerance {tol:g} unless the method says 1e-14.", "",
           "| problem | method | seconds | peak MB | doubles/cell | x spsolve | x pyamg | "
           "iterations | rel. residual | lower | descent | bandwidth |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    resolve = []
    for r in rows:
        if r["method"] == "resolve":
            resolve.append(r)
            continue
        if "seconds" not in r:
            out.append(f"| {r['problem']} | {r['method']} | {r.get('skipped', '-')} "
                       "| | | | | | | | | |")
            continue
        t = r["seconds"]
        sp = ref.get((r["problem"], "spsolve"))
        am = ref.get((r["problem"], "amg"))
        frac = None
        if r["method"].startswith("multigrid") and r["ndim"] in STREAMS and r["iterations"]:
            frac = r["iterations"] * r["cells"] * 8 * STREAMS[r["ndim"]] / bw / t
        out.append(
            f"| {r['problem']} | {r['method']} | {t:.3f} | {r['peak_mb']:.0f} | "
            f"{r['peak_mb'] * 2**20 / 8 / r['cells']:.1f} | "
            f"{_fmt(sp / t if sp else None, '.1f')} | {_fmt(am / t if am else None, '.1f')} | "
            f"{r['iterations']} | {r['residual']:.1e} | {r['lower']:.4f} | "
            f"{r['descent']:.4f} | {_fmt(frac, '.2f')} |")
    if resolve:
        out += ["", "Re-solve after new obstacles on ~1 % of the cells (multigrid, best of 3):",
                "", "| problem | edited | cold `rg.solve` s | it. | `rg.solve(x0=)` s | it. | "
                "x cold | `rg.resolve` s | it. | window | x cold | rel. residual | max diff | "
                "descent cold | descent `rg.resolve` | network build s |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in resolve:
            if "t_cold" not in r:
                out.append(f"| {r['problem']} | {r.get('skipped', '-')} |" + " |" * 14)
                continue
            out.append(
                f"| {r['problem']} | {100 * r['edited']:.2f} % | {r['t_cold']:.4f} | "
                f"{r['it_cold']} | {r['t_warm']:.4f} | {r['it_warm']} | "
                f"{r['t_cold'] / r['t_warm']:.1f} | {r['t_resolve']:.4f} | {r['it_resolve']} | "
                f"{'yes' if r['window'] else 'no'} | {r['t_cold'] / r['t_resolve']:.1f} | "
                f"{r['resolve_residual']:.1e} | {r['agree_resolve']:.1e} | "
                f"{r['descent_cold']:.4f} | {r['descent_resolve']:.4f} | "
                f"{r['t_edit_network']:.4f} |")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
