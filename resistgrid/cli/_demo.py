"""``resistgrid demo``: the built-in main job, no input files needed.

It reproduces the robotics half of Connolly & Grupen (1992), figures 1-19,
on the two-link arm of :mod:`resistgrid.arm`: Problem A's configuration
space and its streamlines for several superposition constants, several
goals, Problem B's no-path starts, velocity control with unexpected
obstacles (equipotential following) and the map update with its warm
re-solve.  Figures go to ``--out`` as PNGs, with ``summary.json``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["build_demo", "register", "run"]


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="reproduce the paper's two-link arm figures (1-19) and print a summary",
        description=(
            "Run Problem A of Connolly & Grupen (1992) end to end on the two-link arm: "
            "configuration space, Dirichlet/Neumann/blended solves, streamlines, several "
            "goals, Problem B's no-path starts, velocity control with unexpected obstacles "
            "and the map update with a warm-started re-solve.  Writes PNG figures and "
            "summary.json into DIR."
        ),
    )
    p.add_argument("--out", default="resistgrid-demo", metavar="DIR",
                   help="folder for the figures (default: ./resistgrid-demo/)")
    p.add_argument("--resolution", type=int, default=128, metavar="N",
                   help="cells per joint axis of the configuration space (default: 128)")
    p.set_defaults(func=run)


def _tip_length(arm, q: np.ndarray) -> float:
    tip = arm.tip(q)
    return float(np.linalg.norm(np.diff(tip, axis=0), axis=1).sum()) if len(q) > 1 else 0.0


def _clearance(arm, q: np.ndarray, obstacles) -> float:
    """Smallest distance between a link and an obstacle along a path (m)."""
    if not len(q):
        return float("nan")
    return float(arm.link_distances(q, obstacles).min())


def _which_goal(arm, q_end, goals) -> int | None:
    tip = arm.tip(q_end)
    for i, (x0, y0, x1, y1) in enumerate(goals):
        if x0 <= tip[0] <= x1 and y0 <= tip[1] <= y1:
            return i
    return None


class _Progress:
    """A tqdm bar on a terminal, silent otherwise."""

    def __init__(self, total: int, enabled: bool):
        from tqdm.auto import tqdm

        self.bar = tqdm(total=total, desc="resistgrid demo", unit="step", leave=False,
                        disable=not enabled, file=sys.stderr)

    def step(self, what: str) -> None:
        self.bar.set_postfix_str(what, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


_STAGES = 22


def build_demo(out, *, resolution: int = 128, progress: bool | None = None) -> dict:
    """Run the demonstration, write its figures into ``out``; returns the summary.

    Parameters
    ----------
    out : path
        Folder for the PNGs and ``summary.json`` (created if missing).
    resolution : int, keyword-only
        Cells per joint of the configuration space (>= 96 keeps Problem A's
        upper goal region connected to the rail, see
        :func:`resistgrid.arm.problem_a`).
    progress : bool, optional, keyword-only
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    dict
        Times (s), path lengths, statuses, and the map update's warm and
        cold iterations, all JSON-serialisable.
    """
    from .. import solve, streamline
    from .._atomic import atomic_write
    from ..arm import angles_to_index, index_to_angles, problem_a, problem_b, problem_chair
    from ..control import map_update, simulate
    from ..exceptions import GridError
    from ..paths import goal_connected, sample_gradient
    from ..plotting import save_figure
    from ..plotting._arm import (
        plot_arm_paths,
        plot_contact,
        plot_map_update,
        plot_trajectory,
    )

    if isinstance(resolution, bool) or int(resolution) != resolution or resolution < 32:
        raise GridError(f"resolution must be an integer >= 32; got {resolution!r}")
    n = int(resolution)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if progress is None:
        progress = sys.stderr.isatty()
    bar = _Progress(_STAGES, progress)
    t_start = time.perf_counter()
    summary: dict = {"resolution": n, "figures": []}

    def save(axes, name):
        save_figure(axes[0], out / name, dpi=100)
        summary["figures"].append(name)

    def trace(field, starts):
        """Streamlines from configurations; (paths in radians, Path objects)."""
        res = [streamline(field, angles_to_index(s, field.grid.shape)) for s in starts]
        return [index_to_angles(p.points, field.grid.shape) for p in res], res

    try:
        # -- Problem A: configuration space and solves -------------------------------
        pa = problem_a()
        t0 = time.perf_counter()
        grid = pa.cspace(n)
        t_cspace = time.perf_counter() - t0
        summary["cspace"] = {"seconds": round(t_cspace, 4), **grid.counts()}
        bar.step("c-space")
        t0 = time.perf_counter()
        fields = {k: solve(grid, k=k, method="direct") for k in (1.0, 0.0, 0.5)}
        t_solve = time.perf_counter() - t0
        summary["solve_seconds"] = round(t_solve, 4)
        bar.step("solves")
        control_field = solve(grid, k=0.98, method="direct")

        save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                            starts=[pa.starts[0]],
                            title="Figure 1: Problem A, workspace and configuration space"),
             "fig01_problem_a_spaces.png")
        save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                            field=control_field, potential=True, starts=[],
                            title="Problem A: the k = 0.98 potential over the configuration "
                                  "space"),
             "fig01b_problem_a_potential.png")
        bar.step("figure 1")

        # -- figures 2-4: streamlines for k = 1, 0, 0.5 ---------------------------------
        names = {1.0: ("02", "Dirichlet (k = 1)"), 0.0: ("03", "Neumann (k = 0)"),
                 0.5: ("04", "superposition k = 0.5")}
        summary["streamlines"] = {}
        for k, (num, what) in names.items():
            qs, res = trace(fields[k], pa.starts)
            summary["streamlines"][f"k={k:g}"] = {
                "statuses": [p.status for p in res],
                "mean_length_rad": round(float(np.mean([p.length_world for p in res])), 3),
                "mean_tip_length_m": round(float(np.mean([_tip_length(pa.arm, q)
                                                           for q in qs])), 3),
                "min_clearance_m": round(min(_clearance(pa.arm, q, pa.obstacles)
                                             for q in qs), 3),
            }
            save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                                paths=qs, labels=[f"S{i + 1}" for i in range(len(qs))],
                                title=f"Figure {int(num)}: streamlines of Problem A, {what}"),
                 f"fig{num}_streamlines_k{k:g}.png")
            bar.step(f"figure {int(num)}")

        # -- figures 5-7: one start, k = 0.99, 0.5, 0.01 -------------------------------
        single = pa.starts[2]
        summary["single_start"] = {"start": list(single)}
        for num, k in (("05", 0.99), ("06", 0.5), ("07", 0.01)):
            f = solve(grid, k=k, method="direct")
            qs, res = trace(f, [single])
            clear = _clearance(pa.arm, qs[0], pa.obstacles)
            summary["single_start"][f"k={k:g}"] = {
                "status": res[0].status, "length_rad": round(res[0].length_world, 3),
                "tip_length_m": round(_tip_length(pa.arm, qs[0]), 3),
                "min_clearance_m": round(clear, 3)}
            save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                                paths=qs, labels=[f"k = {k:g}"],
                                annotation=f"k = {k:g}\nclosest link-obstacle approach "
                                           f"{clear:.3f} m",
                                title=f"Figure {int(num)}: path from S with k = {k:g}"),
                 f"fig{num}_single_start_k{k:g}.png")
            bar.step(f"figure {int(num)}")

        # -- figures 8-10: two goals -----------------------------------------------------
        p2 = problem_a(two_goals=True)
        g2 = p2.cspace(n)
        f2 = solve(g2, k=0.98, method="direct")
        starts2 = p2.starts
        qs, res = trace(f2, starts2)
        summary["two_goals"] = []
        for i, (q, pth) in enumerate(zip(qs, res)):
            gi = _which_goal(p2.arm, q[-1], p2.goals) if pth.status == "reached" else None
            summary["two_goals"].append({"start": list(starts2[i]), "status": pth.status,
                                         "goal": gi, "length_rad": round(pth.length_world, 3)})
            save(plot_arm_paths(p2.arm, g2, obstacles=p2.obstacles, goals=p2.goals,
                                paths=[q], labels=[f"to goal {gi + 1 if gi is not None else '-'}"],
                                title=f"Figure {8 + i}: two-goal problem, path {i + 1}"),
                 f"fig{8 + i:02d}_two_goals_path{i + 1}.png")
            bar.step(f"figure {8 + i}")

        # -- figures 11-13: Problem B, no-path detection ---------------------------------
        pb = problem_b()
        gb = pb.cspace(n)
        fb = solve(gb, k=0.98, method="direct")
        isolated = (gb.labels == 0) & ~goal_connected(fb.network)
        summary["problem_b"] = []
        cases = [(pb.starts[0], "11", "a path is found")] + [
            (s, f"{12 + i}", "no path") for i, s in enumerate(pb.no_path_starts)]
        for s, num, what in cases:
            qs, res = trace(fb, [s])
            pth = res[0]
            g_here = sample_gradient(fb, angles_to_index(s, gb.shape))
            c = tuple(int(v) for v in np.floor(angles_to_index(s, gb.shape) + 0.5) % n)
            entry = {"start": [float(v) for v in s], "status": pth.status,
                     "phi": float(fb.phi[c]), "grad_norm": float(np.linalg.norm(g_here))}
            summary["problem_b"].append(entry)
            if pth.status == "no_path":
                note = (f"no path: phi = {fb.phi[c]:.6f} V at S\n"
                        "(the high rail), no goal-connected cell")
            else:
                note = f"{pth.status}, {pth.length_world:.2f} rad"
            save(plot_arm_paths(pb.arm, gb, obstacles=pb.obstacles, goals=pb.goals,
                                paths=[qs[0]] if pth.status == "reached" else [],
                                labels=["path"], starts=[s], annotation=note,
                                highlight=isolated if pth.status == "no_path" else None,
                                highlight_label="cut off from every goal",
                                title=f"Figure {int(num)}: Problem B, {what}"),
                 f"fig{num}_problem_b_{'path' if pth.status == 'reached' else 'no_path'}"
                 f"{'' if num == '11' else '_' + str(int(num) - 11)}.png")
            bar.step(f"figure {int(num)}")

        # -- figures 14-16: velocity control, unexpected obstacle -------------------------
        runs = {}
        t0 = time.perf_counter()
        runs["A_free"] = simulate(pa.arm, control_field, pa.control_start,
                                  obstacles=pa.obstacles, goals=pa.goals)
        runs["A_unexpected"] = simulate(pa.arm, control_field, pa.control_start,
                                        obstacles=pa.obstacles, unexpected=pa.unexpected,
                                        goals=pa.goals)
        t_control = time.perf_counter() - t0
        bar.step("control runs")
        hit = runs["A_unexpected"]
        if hit.contacts:
            ev = hit.contacts[len(hit.contacts) // 2]
            g_ev = sample_gradient(control_field, angles_to_index(ev.q, grid.shape))
            rect = (pa.obstacles + pa.unexpected)[ev.obstacle]
            save(plot_contact(ev, g_ev, arm=pa.arm, obstacle=rect,
                              title="Figure 14: forces and velocities at a contact"),
                 "fig14_contact_forces.png")
        save(plot_trajectory(runs["A_free"], field=control_field,
                             title="Figure 15: Problem A, velocity control to the goal"),
             "fig15_control_free.png")
        save(plot_trajectory(hit, field=control_field,
                             title="Figure 16: an unexpected obstacle, no field recomputation"),
             "fig16_control_unexpected.png")
        bar.step("figures 14-16")

        # -- figures 17-18: the chair problem, the link is deflected --------------------
        pc = problem_chair()
        gc = pc.cspace(n)
        fc = solve(gc, k=0.98, method="direct")
        t0 = time.perf_counter()
        runs["chair_free"] = simulate(pc.arm, fc, pc.control_start, obstacles=pc.obstacles,
                                      goals=pc.goals)
        runs["chair_unexpected"] = simulate(pc.arm, fc, pc.control_start,
                                            obstacles=pc.obstacles, unexpected=pc.unexpected,
                                            goals=pc.goals)
        t_control += time.perf_counter() - t0
        save(plot_trajectory(runs["chair_free"], field=fc,
                             title="Figure 17: a chair-like obstacle, free motion"),
             "fig17_chair_free.png")
        save(plot_trajectory(runs["chair_unexpected"], field=fc,
                             title="Figure 18: an unexpected box deflects link 2"),
             "fig18_chair_unexpected.png")
        bar.step("figures 17-18")
        summary["control_seconds"] = round(t_control, 3)
        summary["control"] = {
            name: {"status": r.status, "duration_s": round(r.duration, 2),
                   "length_rad": round(r.length, 3), "tip_length_m": round(r.tip_length, 3),
                   "contact_steps": len(r.contacts),
                   "links_touched": sorted({int(c.link) + 1 for c in r.contacts})}
            for name, r in runs.items()}

        # -- figure 19: map update from the persistent contacts, warm re-solve ----------
        up = map_update(control_field, hit, method="amg")
        again = simulate(pa.arm, up.field, pa.control_start, obstacles=pa.obstacles,
                         unexpected=pa.unexpected, goals=pa.goals)
        summary["map_update"] = {
            "new_cells": len(up.new_cells), "method": up.method,
            "warm_iterations": up.warm_iterations, "cold_iterations": up.cold_iterations,
            "warm_seconds": round(up.warm_time, 4), "cold_seconds": round(up.cold_time, 4),
            "max_difference": up.max_difference,
            "rerun": {"status": again.status, "contact_steps": len(again.contacts),
                      "length_rad": round(again.length, 3)}}
        save(plot_map_update(up, arm=pa.arm, obstacles=pa.obstacles, unexpected=pa.unexpected,
                             goals=pa.goals, trajectory=hit, rerun=again,
                             title="Figure 19: contacts become c-space obstacles; warm "
                                   "re-solve"),
             "fig19_map_update.png")
        bar.step("figure 19")
    finally:
        bar.close()
    summary["total_seconds"] = round(time.perf_counter() - t_start, 2)
    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def _print_summary(s: dict, out: Path) -> None:
    c = s["cspace"]
    n = s["resolution"]
    print(f"Problem A c-space {n}x{n}: {c['obstacle']} obstacle, {c['goal']} goal, "
          f"{c['source']} virtual-obstacle cells ({c['seconds'] * 1e3:.0f} ms); "
          f"solves k = 1, 0, 0.5 in {s['solve_seconds']:.2f} s")
    for k, v in s["streamlines"].items():
        ok = sum(st == "reached" for st in v["statuses"])
        print(f"  streamlines {k:6s}: {ok}/{len(v['statuses'])} reached, mean length "
              f"{v['mean_length_rad']:.2f} rad (tip {v['mean_tip_length_m']:.2f} m), "
              f"closest approach {v['min_clearance_m']:.3f} m")
    ss = s["single_start"]
    print("  one start: " + ", ".join(
        f"{k} {v['status']} {v['length_rad']:.2f} rad, clearance {v['min_clearance_m']:.3f} m"
        for k, v in ss.items() if k.startswith("k=")))
    print("  two goals: " + ", ".join(
        f"start {i + 1} -> " + (f"goal {e['goal'] + 1}" if e["goal"] is not None else e["status"])
        for i, e in enumerate(s["two_goals"])))
    print("  Problem B: " + ", ".join(e["status"] for e in s["problem_b"]))
    print(f"control runs ({s['control_seconds']:.2f} s):")
    for name, r in s["control"].items():
        links = "/".join(str(v) for v in r["links_touched"]) or "-"
        print(f"  {name:17s} {r['status']:8s} {r['duration_s']:6.2f} s, {r['length_rad']:.2f} "
              f"rad, {r['contact_steps']} contact steps (links {links})")
    m = s["map_update"]
    print(f"map update: {m['new_cells']} new obstacle cells; {m['method']} re-solve warm "
          f"{m['warm_iterations']} it / {m['warm_seconds'] * 1e3:.0f} ms vs cold "
          f"{m['cold_iterations']} it / {m['cold_seconds'] * 1e3:.0f} ms, max |diff| "
          f"{m['max_difference']:.1e} V; rerun {m['rerun']['status']} with "
          f"{m['rerun']['contact_steps']} contact steps")
    print(f"{len(s['figures'])} figures and summary.json in {out}/ "
          f"(total {s['total_seconds']:.1f} s)")


def run(args) -> int:
    out = Path(args.out)
    summary = build_demo(out, resolution=args.resolution)
    _print_summary(summary, out)
    return 0
