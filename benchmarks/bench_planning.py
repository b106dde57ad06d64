"""Planning on real maps: precision of the three potential forms, MovingAI
scenarios against Dijkstra, clearance against k, surface-normal accuracy,
streamline speed, and 3-D worlds and a three-link arm's c-space (``--parts
worlds``).

Run ``python benchmarks/bench_planning.py`` (a few minutes on one core); it
prints markdown tables.  ``--quick`` runs the small maps only, ``--big`` adds
the 1006x1674 nav2 warehouse map, ``--queries`` sets the scenario sample.

Fair comparison with the MovingAI optimal lengths: those are shortest
8-connected paths (diagonal steps cost sqrt 2, no corner cutting).  A
streamline is a continuous curve, so its Euclidean length may be *shorter*
than the octile optimum (any-angle paths beat octile ones by up to ~8 %); the
ratio streamline/octile is reported as it is.  The resistor network itself is
4-connected, so the discrete current read-out is also compared with the
4-connected shortest path (Dijkstra on the network's graph), where a ratio of
1 is the best possible.  Dijkstra runs in the same process on the same
graphs (scipy.sparse.csgraph, single source, all distances) and its 8-connected
lengths are checked against the .scen file.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

import resistgrid as rg
from resistgrid.paths import Planner, goal_connected, valid_cells
from resistgrid.paths._faces import descent_faces
from resistgrid.paths._walk import run_walk

ROOT = Path(__file__).resolve().parents[1]
MAPS = Path(os.environ.get("RESISTGRID_MAPS", ROOT.parent / "shared" / "maps"))
MOVINGAI = ["maze-32-32-2", "room-32-32-4", "random-32-32-10", "room-64-64-8", "arena",
            "den312d", "warehouse-10-20-10-2-1", "den011d", "Boston_0_256", "Berlin_1_256",
            "8room_000", "AR0011SR", "maze512-4-0", "random512-10-0"]
ROS = ["lse_arena/lse_arena.yaml", "turtlebot3_world/map.yaml",
       "turtlebot3_house/turtlebot3_house.yaml", "nav2_depot/depot.yaml",
       "willow_garage/willow-full.yaml"]
SCEN = {"arena": "arena.map.scen", "den312d": "den312d.map.scen",
        "den011d": "den011d.map.scen", "Boston_0_256": "Boston_0_256.map.scen",
        "8room_000": "8room_000.map.scen", "AR0011SR": "AR0011SR.map.scen",
        "maze512-4-0": "maze512-4-0.map.scen", "random512-10-0": "random512-10-0.map.scen",
        "random-32-32-10": "random-32-32-10-random-1.scen"}


def progress(it, **kw):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return it
    return tqdm(it, disable=not sys.stderr.isatty(), leave=False, **kw)


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def goal_near_centre(grid):
    """The free cell of the largest 4-connected free region nearest the centre."""
    lab, _ = ndimage.label(grid.free)
    big = np.bincount(lab[lab > 0]).argmax()
    cells = np.argwhere(lab == big)
    centre = (np.array(grid.shape) - 1) / 2
    return tuple(int(v) for v in cells[np.argmin(((cells - centre) ** 2).sum(axis=1))])


def timed(fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    return out, time.perf_counter() - t0


# ---------------------------------------------------------------------------
# A. the valid-cell fraction of the three forms
# ---------------------------------------------------------------------------
def precision_row(name, grid, *, sample, rng):
    grid = grid.with_goals([goal_near_centre(grid)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        # the plain and the robust solve interleaved, the best of three each
        t_auto = t_r = np.inf
        for _ in range(3):
            f_auto, t = timed(rg.solve, grid)
            t_auto = min(t_auto, t)
            r, t = timed(rg.solve_robust, grid)
            t_r = min(t_r, t)
        direct = rg.solvers.choose_method(f_auto.network.n_unknowns, grid.ndim) == "direct"
        f, t_phi = (f_auto, t_auto) if direct else timed(rg.solve, grid, method="direct")
        u, t_u = timed(rg.solve, grid, method="direct", high=0.0, low=1.0)
    _, t_slu = timed(rg.solve_robust, grid, factorization="superlu")
    conn = np.argwhere(goal_connected(r.network))
    starts = conn if len(conn) <= sample else conn[rng.choice(len(conn), sample, replace=False)]
    vals = []
    for fld in (f, u, r):
        vals.append(float(valid_cells(fld, starts, robust=False).mean()))
    fin = np.isfinite(r.log_u) & (r.grid.labels == rg.FREE)
    return [name, "x".join(map(str, grid.shape)), len(conn),
            "all" if len(conn) <= sample else len(starts),
            f"{vals[0]:.3f}", f"{vals[1]:.3f}", f"{vals[2]:.3f}",
            f"{r.log10_u[fin].min():.0f}", r.levels,
            f"{t_auto:.2f} ({f_auto.method})", f"{t_phi:.2f}", f"{t_u:.2f}",
            f"{t_r:.2f} ({_FACTOR[r.info['factorization']]})", f"{t_slu:.2f}",
            f"{t_r / t_auto:.1f}"]


_FACTOR = {"nested-dissection": "nd", "superlu": "SuperLU",
           "nested-dissection+superlu": "nd, SuperLU", "multigrid": "mg",
           "multigrid+superlu": "mg, SuperLU", "ldl": "LDL", "none": "-"}


def _warm_up():
    """First calls outside the timing: scipy's SuperLU, numba loading its
    cached kernels (about 0.1 s per process; the multigrid's threaded ones
    serve levels of 32,768 cells and more) and the robust solve."""
    g = rg.gallery.boxes((192, 192))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for method in ("direct", "multigrid", "auto"):
            rg.solve(g, method=method)
        rg.solve_robust(g)


def part_precision(args, rng):
    _warm_up()
    rows = []
    names = MOVINGAI[:4] if args.quick else MOVINGAI
    for name in progress(names, desc="precision"):
        grid = rg.load_map(MAPS / "movingai" / f"{name}.map")
        rows.append(precision_row(name, grid, sample=args.sample, rng=rng))
        print("  ", rows[-1], file=sys.stderr, flush=True)
    ros = [] if args.quick else list(ROS)
    if args.big:
        ros.append("nav2_warehouse/warehouse.yaml")
    for rel in ros:
        grid = rg.load_map(MAPS / "ros" / rel)
        rows.append(precision_row("ros/" + rel.split("/")[0], grid, sample=args.sample, rng=rng))
        print("  ", rows[-1], file=sys.stderr, flush=True)
    for cells in ([40] if args.quick else [80, 160]):
        g = rg.gallery.maze(cells, seed=0)
        rows.append(precision_row(f"gallery maze({cells}), 1-cell corridors", g,
                                  sample=args.sample, rng=rng))
        print("  ", rows[-1], file=sys.stderr, flush=True)
    print("\n### Valid-cell fraction (non-zero descent and the streamline reaches the goal)\n")
    print("Goal: the free cell of the largest region nearest the map centre. phi: the plain "
          "Dirichlet potential (float64, sparse direct solve); u: the complementary form "
          "solved directly (goal 1 V, obstacles 0 V); robust: ln u (`rg.solve_robust`; "
          "nd: its nested dissection, SuperLU: SuperLU's factors, 'nd, SuperLU': the nested "
          "dissection's solve fell below float64's range and the extended substitutions "
          "took over; 'mg, SuperLU': one multigrid level, then SuperLU on the cells left; LDL: "
          "an LDL^T factorisation in the order farthest from the goal first, for mazes). "
          "Times in seconds; 'plain' is `rg.solve` with method='auto'; the plain and the "
          "robust solve are the best of three, interleaved; 'robust, SuperLU' is "
          "`factorization='superlu'`.\n")
    print(table(["map", "shape", "connected cells", "starts", "phi", "u", "robust",
                 "min log10 u", "levels", "plain solve", "phi direct", "u direct",
                 "robust solve", "robust, SuperLU",
                 "robust/plain"], rows))


# ---------------------------------------------------------------------------
# B. MovingAI scenarios against Dijkstra
# ---------------------------------------------------------------------------
def grid_graph(free, *, diagonal):
    """4- or 8-connected graph of the free cells (8: sqrt 2 diagonals, no corner cutting)."""
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []

    def add(a, b, m, cost):
        rows.append(a[m])
        cols.append(b[m])
        vals.append(np.full(int(m.sum()), cost))

    add(idx[:, :-1], idx[:, 1:], free[:, :-1] & free[:, 1:], 1.0)
    add(idx[:-1, :], idx[1:, :], free[:-1, :] & free[1:, :], 1.0)
    if diagonal:
        ok = free[:-1, :-1] & free[1:, 1:] & free[:-1, 1:] & free[1:, :-1]
        add(idx[:-1, :-1], idx[1:, 1:], ok, np.sqrt(2))
        add(idx[:-1, 1:], idx[1:, :-1], ok, np.sqrt(2))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    v = np.concatenate(vals)
    return sp.coo_matrix((v, (r, c)), shape=(h * w, h * w)).tocsr()


def part_scenarios(args, rng):
    rows = []
    names = [n for n in MOVINGAI if n in SCEN]
    if args.quick:
        names = [n for n in names if n in ("random-32-32-10", "arena", "den312d")]
    for name in progress(names, desc="scenarios"):
        grid = rg.load_map(MAPS / "movingai" / f"{name}.map")
        scen = rg.load_scenarios(MAPS / "movingai" / SCEN[name])
        nq = args.queries if grid.size <= 100_000 else args.big_queries
        pick = np.unique(np.linspace(0, len(scen) - 1, nq).round().astype(int))
        queries = [scen[i] for i in pick]
        g8 = grid_graph(grid.free, diagonal=True)
        g4 = grid_graph(grid.free, diagonal=False)
        t0 = time.perf_counter()
        d8_ok, d4 = 0, []
        for q in queries:
            s = np.ravel_multi_index(q.start, grid.shape)
            g = np.ravel_multi_index(q.goal, grid.shape)
            dist8 = dijkstra(g8, directed=False, indices=s)
            # the files print 2-6 decimals: agree to their rounding
            d8_ok += abs(dist8[g] - q.optimal_length) <= max(5e-3, 1e-5 * q.optimal_length)
            d4.append(dijkstra(g4, directed=False, indices=s)[g])
        t_dij = (time.perf_counter() - t0) / (2 * len(queries))
        row_base = [name, "x".join(map(str, grid.shape)), len(queries)]
        rows.append(row_base + ["Dijkstra (csgraph, 8-conn.)", f"{d8_ok}/{len(queries)}",
                                "1.000 (octile)", "-", "-", f"{t_dij * 1e3:.1f}"])
        for label, kw in (("Dirichlet (robust)", {"bc": "dirichlet"}),
                          ("Neumann (start as source)", {"bc": "neumann"}),
                          ("k = 0.5", {"k": 0.5})):
            planner, t_init = timed(Planner, grid, **kw)
            ok, ratio, ratio4, times = 0, [], [], []
            for q, opt4 in zip(queries, d4):
                t0 = time.perf_counter()
                p = planner.plan(q.start, [q.goal])
                times.append(time.perf_counter() - t0)
                if p.reached:
                    ok += 1
                    ratio.append(p.length / q.optimal_length)
                    c = planner.plan(q.start, [q.goal], method="current")
                    if c.reached and opt4 > 0:
                        ratio4.append(c.length / opt4)
            rows.append(row_base + [label, f"{ok}/{len(queries)}",
                                    f"{np.mean(ratio):.3f}" if ratio else "-",
                                    f"{np.mean(ratio4):.3f}" if ratio4 else "-",
                                    f"{t_init:.2f}", f"{np.mean(times) * 1e3:.0f}"])
            print("  ", rows[-1], file=sys.stderr, flush=True)
    print("\n### MovingAI scenarios: harmonic planning beside Dijkstra\n")
    print("Queries spread evenly over each .scen file (all buckets). 'streamline/octile': "
          "mean Euclidean streamline length over the .scen optimal (8-connected, sqrt 2 "
          "diagonals, no corner cutting); below 1 is possible for a continuous path. "
          "'current/4-conn.': the discrete largest-current read-out over the 4-connected "
          "shortest path (the network's own graph; >= 1). 'init' is the one-off "
          "factorisation of the map's circuit (s); 'per query' includes driving the goal "
          "(and start), the level scheme where needed and the streamline (ms). Dijkstra: "
          "single-source all-distances per query; 'success' counts its 8-connected lengths "
          "that agree with the .scen file to the file's rounding.\n")
    print(table(["map", "shape", "queries", "method", "success", "streamline/octile",
                 "current/4-conn.", "init (s)", "per query (ms)"], rows))


# ---------------------------------------------------------------------------
# C. clearance against k;  D. surface normals;  E. streamline speed
# ---------------------------------------------------------------------------
def clearance(points, obstacles, shape):
    d = np.abs(points[:, None, :] - obstacles[None, :, :]) - 0.5
    d = np.sqrt((np.maximum(d, 0.0) ** 2).sum(-1)).min(axis=1)
    for a, n in enumerate(shape):
        d = np.minimum(d, np.minimum(points[:, a] + 0.5, n - 0.5 - points[:, a]))
    return d


def part_clearance(args, rng):
    cases = [("u_trap(48)", rg.gallery.u_trap(48))]
    room = rg.load_map(MAPS / "movingai" / "room-64-64-8.map")
    cases.append(("room-64-64-8", room.with_goals([goal_near_centre(room)])))
    rows = []
    for name, grid in cases:
        obst = np.argwhere(grid.obstacles).astype(float)
        conn = np.argwhere(goal_connected(rg.build_network(grid, bc="neumann",
                                                           warn_flat=False)))
        starts = [tuple(c) for c in conn[:: max(1, len(conn) // 25)]]
        for k in (0.0, 0.25, 0.5, 0.75, 1.0):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", rg.FlatFieldWarning)
                f = rg.solve(grid, k=k, method="direct")
            mins, means, ok = [], [], 0
            for s in starts:
                p = rg.streamline(f, s)
                if not p.reached:
                    continue
                ok += 1
                d = clearance(p.points, obst, grid.shape)
                mins.append(d.min())
                means.append(d.mean())
            rows.append([name, k, f"{ok}/{len(starts)}", f"{np.mean(mins):.2f}",
                         f"{np.mean(means):.2f}"])
    print("\n### Obstacle clearance of streamlines against k\n")
    print("phi = k phi_D + (1 - k) phi_N, both with the wall at the high rail (a "
          "start-independent field). Clearance: distance (cells) from a path point to the "
          "nearest obstacle cell or the wall; 'min' is each path's closest approach, "
          "averaged over the starts.\n")
    print(table(["map", "k", "reached", "mean of min clearance", "mean clearance"], rows))


def part_normals(args, rng):
    rows = []
    for nd, radii in ((2, (4, 8, 16, 32, 64)), (3, (3, 5, 7))):
        for R in radii:
            n = int(2 * R + 3)
            c = (n - 1) / 2
            grids = np.indices((n,) * nd)
            obst = sum((g - c) ** 2 for g in grids) <= R * R
            row = ["disc" if nd == 2 else "sphere", R]
            for radius in (1.0, 3.0, float(np.sqrt(2 * R))):
                sn, dt = timed(rg.surface_normals, rg.Grid(obst.astype(int)), radius=radius,
                               margin=None if nd == 2 else 6)
                ex = sn.cells - c
                ex /= np.linalg.norm(ex, axis=1)[:, None]
                ang = np.degrees(np.arccos(np.clip((sn.normals * ex).sum(1), -1, 1)))
                row.append(f"{ang.mean():.2f} / {ang.max():.1f}")
            row.append(f"{dt:.2f}")
            rows.append(row)
    print("\n### Surface normals against the analytic normals (mean / max angular error, "
          "degrees)\n")
    print(table(["shape", "R (cells)", "radius 1", "radius 3 (default)", "radius sqrt(2R)",
                 "time (s)"], rows))


def part_speed(args, rng):
    g = rg.gallery.maze(80, seed=0)
    r = rg.solve_robust(g)
    far = np.unravel_index(np.argmin(np.where(np.isfinite(r.log_u), r.log_u, 0.0)), g.shape)
    rg.streamline(r, far)  # compile / load the kernel
    rows = []
    for sub in (1, 4):
        p, dt = timed(rg.streamline, r, far, substeps=sub)
        rows.append(["streamline", sub, len(p.cells), f"{dt * 1e3:.2f}",
                     f"{dt / len(p.cells) * 1e9:.0f}"])
    p, dt = timed(rg.current_path, r, far)
    rows.append(["current_path", "-", len(p.cells), f"{dt * 1e3:.2f}",
                 f"{dt / len(p.cells) * 1e9:.0f}"])
    print("\n### Path-following speed (161x161 maze, farthest cell, robust field)\n")
    print(table(["follower", "substeps", "cells crossed", "time (ms)", "ns per cell"], rows))
    rows = []
    worlds = [("2-D boxes 512^2", rg.gallery.boxes((512, 512))),
              ("2-D maze 321^2", rg.gallery.maze(160, seed=0)),
              ("3-D rooms 96^3", rg.gallery.rooms((96,) * 3, room=16))]
    per_cell = {}
    for name, grid in worlds:
        r = rg.solve_robust(grid)
        conn = np.argwhere(goal_connected(r.network))
        starts = [tuple(int(v) for v in s) for s in conn[rng.choice(len(conn), 200, replace=False)]]
        _, t_first = timed(rg.streamline, r, starts[0])  # builds the face data
        fc = descent_faces(r)
        points = [np.asarray(s, dtype=np.float64) for s in starts]
        calls = kernel = np.inf
        for _ in range(3):  # interleaved, the best of three each
            paths, dt = timed(lambda r=r, starts=starts: [rg.streamline(r, s) for s in starts])
            calls = min(calls, dt)
            _, dt = timed(lambda fc=fc, points=points: [run_walk(fc, x, 10**9, 4)
                                                        for x in points])
            kernel = min(kernel, dt)
        cells = sum(len(p.cells) for p in paths)
        per_cell[name] = calls / cells
        rows.append([name, f"{t_first * 1e3:.0f}", f"{sum(p.reached for p in paths)}/200",
                     f"{cells / 200:.0f}", f"{calls * 1e3:.1f}", f"{calls / cells * 1e9:.0f}",
                     f"{kernel / cells * 1e9:.0f}"])
    base = min(per_cell["2-D boxes 512^2"], per_cell["2-D maze 321^2"])
    for row, name in zip(rows, per_cell):
        row.append(f"{per_cell[name] / base:.2f}")
    print("\n### Streamlines from 200 sampled goal-connected starts (robust field)\n")
    print("First call: the face data built once per field. Per cell: the 200 calls' time "
          "over the cells they cross (best of three, interleaved), with Python's work per "
          "call (some 15 us, which weighs on the short paths of the 3-D world), and the "
          "walk alone. Ratio: per "
          "cell against the faster 2-D world of this run (a 3-D cell has six faces, a "
          "2-D cell four).\n")
    print(table(["world", "first call (ms)", "reached", "cells a path", "200 calls (ms)",
                 "ns per cell", "walk alone (ns per cell)", "per cell / 2-D"], rows))


# ---------------------------------------------------------------------------
# F. beyond 2-D: 3-D worlds and a three-link arm's configuration space
# ---------------------------------------------------------------------------
def worlds(quick):
    """The 3-D problems of the table: (name, grid)."""
    from resistgrid.arm import problem_c
    out = [("rooms 48^3, 8-cell rooms", lambda: rg.gallery.rooms((48,) * 3, room=8)),
           ("3-D maze 21^3, 1-cell corridors", lambda: rg.gallery.maze(10, ndim=3)),
           ("3-link c-space 64^3 (Problem C)", lambda: problem_c().cspace(64))]
    if not quick:
        out[1:1] = [("rooms 64^3, 8-cell rooms", lambda: rg.gallery.rooms((64,) * 3, room=8)),
                    ("rooms 96^3, 16-cell rooms", lambda: rg.gallery.rooms((96,) * 3, room=16)),
                    ("rooms 128^3, 32-cell rooms",
                     lambda: rg.gallery.rooms((128,) * 3, room=32))]
        out.insert(5, ("3-D maze 41^3, 1-cell corridors", lambda: rg.gallery.maze(20, ndim=3)))
        out.append(("3-link c-space 128^3 (Problem C)", lambda: problem_c().cspace(128)))
    return out


def world_row(name, grid, *, sample, rng, every=False):
    import resource

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rg.FlatFieldWarning)
        rg.solve(grid)  # the kernels loaded, outside the timing
        t_plain = t_loose = t_r = np.inf
        for _ in range(2):  # interleaved, the best of two each: a busy moment hits all
            f, t = timed(rg.solve, grid)
            t_plain = min(t_plain, t)
            _, t = timed(rg.solve, grid, method="multigrid")  # tol 1e-10, no floor
            t_loose = min(t_loose, t)
            r, t = timed(rg.solve_robust, grid)
            t_r = min(t_r, t)
    conn = np.argwhere(goal_connected(r.network))
    pick = conn[rng.choice(len(conn), min(sample, len(conn)), replace=False)]
    v_plain = float(valid_cells(f, pick, robust=False).mean())
    v_rob = float(valid_cells(r, pick, robust=False).mean())
    every_cell = "-"
    if every:  # every goal-connected cell, not a sample
        v_all, t_all = timed(valid_cells, r, robust=False, progress=False)
        every_cell = f"{int(v_all.sum())}/{v_all.size} in {t_all:.1f} s"
    starts = pick[:40]
    rg.streamline(r, tuple(starts[0]))
    paths, t_sl = timed(lambda: [rg.streamline(r, tuple(s)) for s in starts])
    fin = np.isfinite(r.log_u) & (r.grid.labels == rg.FREE)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return [name, len(conn), f"{t_plain:.2f} ({f.method}, {f.info.get('iterations', '-')})",
            f"{v_plain:.3f}",
            f"{t_loose:.2f}",
            f"{t_r:.2f} ({r.info['factorization']}, {r.levels})", f"{t_r / t_plain:.1f}",
            f"{t_r / t_loose:.1f}",
            f"{v_rob:.3f}", every_cell, f"{r.log10_u[fin].min():.0f}",
            f"{sum(p.reached for p in paths)}/{len(paths)}", f"{t_sl:.2f}", f"{rss:.1f}"]


def part_worlds(args, rng):
    rg.solve_robust(rg.gallery.rooms((12,) * 3, room=4))  # numba's kernels loaded
    rows = []
    for name, make in progress(worlds(args.quick), desc="3-D worlds"):
        rows.append(world_row(name, make(), sample=min(args.sample, 400), rng=rng,
                              every=args.every_cell))
        print("  ", rows[-1], file=sys.stderr, flush=True)
    print("\n### Beyond 2-D: the plain multigrid solve against the robust potential\n")
    print("plain: `rg.solve` of the Dirichlet potential, its defaults (its method and "
          "iterations; the multigrid drives the residual to 1e-14 there); 'plain at "
          "1e-10': `method='multigrid'`, its tolerance 1e-10 and no further; robust: "
          "`rg.solve_robust` (its route and levels: multigrid levels, or for the trees of "
          "corridors the extended substitutions through L D L^T in the corridor order); "
          "valid: the share of sampled goal-connected starts with a descent whose "
          "streamline reaches the goal (with --every-cell, also of every goal-connected "
          "cell, and the time of that check); reach: "
          "40 streamlines of the robust field and their time; peak memory of the process "
          "so far (GiB). The three solves are timed twice, interleaved, and the better of "
          "each kept.\n")
    print(table(["world", "connected cells", "plain (s)", "plain valid", "plain at 1e-10 (s)",
                 "robust (s)", "robust/plain", "robust / plain at 1e-10", "robust valid",
                 "every connected cell valid", "min log10 u", "reach", "40 streamlines (s)",
                 "peak GiB"], rows))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small maps only")
    ap.add_argument("--big", action="store_true", help="also the 1006x1674 nav2 warehouse")
    ap.add_argument("--queries", type=int, default=50, help="scenarios per small map")
    ap.add_argument("--big-queries", type=int, default=20,
                    help="scenarios per map of more than 100k cells")
    ap.add_argument("--sample", type=int, default=2000,
                    help="starts per map for the valid-cell fraction (all if fewer cells)")
    ap.add_argument("--every-cell", action="store_true",
                    help="worlds: check every goal-connected cell of the robust field too")
    ap.add_argument("--parts", default="speed,precision,scenarios,clearance,normals,worlds")
    args = ap.parse_args(argv)
    if not MAPS.is_dir():
        sys.exit(f"shared maps not found at {MAPS} (set RESISTGRID_MAPS)")
    rng = np.random.default_rng(20261213)
    t0 = time.perf_counter()
    parts = {"speed": part_speed, "precision": part_precision, "scenarios": part_scenarios,
             "clearance": part_clearance, "normals": part_normals, "worlds": part_worlds}
    for name in args.parts.split(","):
        parts[name.strip()](args, rng)
    print(f"\n(total {time.perf_counter() - t0:.0f} s, resistgrid {rg.__version__})")


if __name__ == "__main__":
    main()
