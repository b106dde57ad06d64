"""The robotics half of Connolly & Grupen (1992), figures 1-19, end to end.

On the two-link arm of :mod:`resistgrid.arm`: Problem A's configuration
space and its streamlines for several superposition constants, several
goals, Problem B's no-path starts, velocity control with unexpected
obstacles (equipotential following) and the map update with its warm
re-solve.  :func:`build_demo` writes the figures as PNGs with
``summary.json``; ``resistgrid demo`` is its command line.
:func:`anytime_demo` adds the grid's time domain (anytime control: the arm
started before the grid has settled, and a map update in hardware); it
solves several transients, so it is not part of :func:`build_demo`.

Each family of figures has its own step, which draws its figures, saves
them and returns its part of the summary.  The figures are drawn inside
:func:`resistgrid.plotting.offscreen`, outside pyplot.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from .._atomic import atomic_write
from .._validation import check_integer, check_positive
from ..arm import angles_to_index, index_to_angles, problem_a, problem_b, problem_chair
from ..control import anytime_starts, map_update, simulate
from ..dynamics import transient
from ..grid import FREE
from ..paths import goal_connected, sample_gradient, streamline
from ..plotting import (
    offscreen,
    plot_arm_paths,
    plot_contact,
    plot_map_update,
    plot_trajectory,
    save_figure,
)
from ..solvers import solve

__all__ = ["anytime_demo", "build_demo"]

#: The fewest cells per joint the demonstration accepts (>= 96 keeps Problem
#: A's upper goal region connected to the rail, see :func:`resistgrid.arm.problem_a`).
MIN_RESOLUTION = 32

#: Resolution of the PNGs (dots per inch).
FIGURE_DPI = 100

#: The blend of the control runs and of the several-goal and Problem B figures.
CONTROL_K = 0.98

#: Length of the progress bar.
_STAGES = 22

#: Conductance (S) and capacitance (F) of every c-space node of the anytime
#: demonstration: R = 100 kOhm, C = 100 fF.
ANYTIME_CONDUCTANCE = 1e-5
ANYTIME_CAPACITANCE = 1e-13

#: Sample times (s) of the anytime demonstration's transients (the
#: controller's converter reads the last sample): switch-on, then 30 per
#: decade from 0.1 ns to 1 ms, past 745 slowest time constants of a 64^2
#: c-space (tau_1 = 0.8 us), where the voltages are the settled ones exactly.
ANYTIME_TIMES = np.concatenate([[0.0], np.geomspace(1e-10, 1e-3, 211)])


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


class _Figures:
    """Where the figures go: the folder, the names written so far, the progress bar."""

    def __init__(self, out: Path, bar: _Progress):
        self.out, self.bar, self.names = out, bar, []

    def save(self, axes, name: str) -> None:
        save_figure(axes[0], self.out / name, dpi=FIGURE_DPI)
        self.names.append(name)

    def step(self, what: str) -> None:
        self.bar.step(what)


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

    Raises
    ------
    ParameterError
        If ``resolution`` is not an integer >= 32 (before anything is written).
    """
    n = check_integer("resolution", resolution, minimum=MIN_RESOLUTION)
    return _render(out, _STAGES, progress, {"resolution": n},
                   lambda figs, summary: _draw(figs, n, summary))


def _render(out, stages: int, progress, summary: dict, draw) -> dict:
    """Run ``draw(figs, summary)`` offscreen into the folder ``out`` (made if
    missing) under a progress bar of ``stages`` steps (on a terminal unless
    ``progress`` says), then write ``summary`` -- with the figures' names and
    the total time added -- to ``out/summary.json`` atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if progress is None:
        progress = sys.stderr.isatty()
    figs = _Figures(out, _Progress(stages, progress))
    summary["figures"] = figs.names
    t_start = time.perf_counter()
    try:
        with offscreen():
            draw(figs, summary)
    finally:
        figs.bar.close()
    summary["total_seconds"] = round(time.perf_counter() - t_start, 2)
    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(summary, fh, indent=2)
    return summary


def _draw(figs: _Figures, n: int, summary: dict) -> None:
    """Every family of figures in turn, their summaries entered in ``summary``."""
    pa = problem_a()
    part, grid, fields, control_field = _problem_a_spaces(figs, pa, n)
    summary.update(part)
    summary["streamlines"] = _streamlines(figs, pa, grid, fields)
    summary["single_start"] = _single_start(figs, pa, grid)
    summary["two_goals"] = _two_goals(figs, n)
    summary["problem_b"] = _problem_b(figs, n)
    runs, hit, t_a = _control_problem_a(figs, pa, grid, control_field)
    t_c = _control_chair(figs, n, runs)
    summary["control_seconds"] = round(t_a + t_c, 3)
    summary["control"] = {name: _run_summary(r) for name, r in runs.items()}
    summary["map_update"] = _map_update(figs, pa, control_field, hit)


# -- measures of a path ---------------------------------------------------------------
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


def _trace(field, starts):
    """Streamlines from configurations; (paths in radians, Path objects)."""
    res = [streamline(field, angles_to_index(s, field.grid.shape)) for s in starts]
    return [index_to_angles(p.points, field.grid.shape) for p in res], res


def _run_summary(r) -> dict:
    return {"status": r.status, "duration_s": round(r.duration, 2),
            "length_rad": round(r.length, 3), "tip_length_m": round(r.tip_length, 3),
            "contact_steps": len(r.contacts),
            "links_touched": sorted({int(c.link) + 1 for c in r.contacts})}


# -- the families of figures --------------------------------------------------------------
def _problem_a_spaces(figs: _Figures, pa, n: int):
    """Figure 1: Problem A's spaces and the control field's potential.

    Returns ``(summary part, grid, {k: field} for k = 1, 0, 0.5, control field)``.
    """
    t0 = time.perf_counter()
    grid = pa.cspace(n)
    t_cspace = time.perf_counter() - t0
    part = {"cspace": {"seconds": round(t_cspace, 4), **grid.counts()}}
    figs.step("c-space")
    t0 = time.perf_counter()
    fields = {k: solve(grid, k=k, method="direct") for k in (1.0, 0.0, 0.5)}
    part["solve_seconds"] = round(time.perf_counter() - t0, 4)
    figs.step("solves")
    control_field = solve(grid, k=CONTROL_K, method="direct")
    figs.save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                             starts=[pa.starts[0]],
                             title="Figure 1: Problem A, workspace and configuration space"),
              "fig01_problem_a_spaces.png")
    figs.save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                             field=control_field, potential=True, starts=[],
                             title="Problem A: the k = 0.98 potential over the configuration "
                                   "space"),
              "fig01b_problem_a_potential.png")
    figs.step("figure 1")
    return part, grid, fields, control_field


def _streamlines(figs: _Figures, pa, grid, fields) -> dict:
    """Figures 2-4: Problem A's streamlines for k = 1, 0, 0.5."""
    names = {1.0: ("02", "Dirichlet (k = 1)"), 0.0: ("03", "Neumann (k = 0)"),
             0.5: ("04", "superposition k = 0.5")}
    part = {}
    for k, (num, what) in names.items():
        qs, res = _trace(fields[k], pa.starts)
        part[f"k={k:g}"] = {
            "statuses": [p.status for p in res],
            "mean_length_rad": round(float(np.mean([p.length_world for p in res])), 3),
            "mean_tip_length_m": round(float(np.mean([_tip_length(pa.arm, q) for q in qs])), 3),
            "min_clearance_m": round(min(_clearance(pa.arm, q, pa.obstacles) for q in qs), 3),
        }
        figs.save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                                 paths=qs, labels=[f"S{i + 1}" for i in range(len(qs))],
                                 title=f"Figure {int(num)}: streamlines of Problem A, {what}"),
                  f"fig{num}_streamlines_k{k:g}.png")
        figs.step(f"figure {int(num)}")
    return part


def _single_start(figs: _Figures, pa, grid) -> dict:
    """Figures 5-7: one start, k = 0.99, 0.5, 0.01."""
    single = pa.starts[2]
    part = {"start": list(single)}
    for num, k in (("05", 0.99), ("06", 0.5), ("07", 0.01)):
        f = solve(grid, k=k, method="direct")
        qs, res = _trace(f, [single])
        clear = _clearance(pa.arm, qs[0], pa.obstacles)
        part[f"k={k:g}"] = {
            "status": res[0].status, "length_rad": round(res[0].length_world, 3),
            "tip_length_m": round(_tip_length(pa.arm, qs[0]), 3),
            "min_clearance_m": round(clear, 3)}
        figs.save(plot_arm_paths(pa.arm, grid, obstacles=pa.obstacles, goals=pa.goals,
                                 paths=qs, labels=[f"k = {k:g}"],
                                 annotation=f"k = {k:g}\nclosest link-obstacle approach "
                                            f"{clear:.3f} m",
                                 title=f"Figure {int(num)}: path from S with k = {k:g}"),
                  f"fig{num}_single_start_k{k:g}.png")
        figs.step(f"figure {int(num)}")
    return part


def _two_goals(figs: _Figures, n: int) -> list:
    """Figures 8-10: Problem A with two goals, one figure per start."""
    p2 = problem_a(two_goals=True)
    g2 = p2.cspace(n)
    f2 = solve(g2, k=CONTROL_K, method="direct")
    qs, res = _trace(f2, p2.starts)
    part = []
    for i, (q, pth) in enumerate(zip(qs, res)):
        gi = _which_goal(p2.arm, q[-1], p2.goals) if pth.status == "reached" else None
        part.append({"start": list(p2.starts[i]), "status": pth.status, "goal": gi,
                     "length_rad": round(pth.length_world, 3)})
        figs.save(plot_arm_paths(p2.arm, g2, obstacles=p2.obstacles, goals=p2.goals,
                                 paths=[q],
                                 labels=[f"to goal {gi + 1 if gi is not None else '-'}"],
                                 title=f"Figure {8 + i}: two-goal problem, path {i + 1}"),
                  f"fig{8 + i:02d}_two_goals_path{i + 1}.png")
        figs.step(f"figure {8 + i}")
    return part


def _problem_b(figs: _Figures, n: int) -> list:
    """Figures 11-13: Problem B, a start with a path and two with none."""
    pb = problem_b()
    gb = pb.cspace(n)
    fb = solve(gb, k=CONTROL_K, method="direct")
    isolated = (gb.labels == FREE) & ~goal_connected(fb.network)
    part = []
    cases = [(pb.starts[0], "11", "a path is found")] + [
        (s, f"{12 + i}", "no path") for i, s in enumerate(pb.no_path_starts)]
    for s, num, what in cases:
        qs, res = _trace(fb, [s])
        pth = res[0]
        g_here = sample_gradient(fb, angles_to_index(s, gb.shape))
        c = tuple(int(v) for v in np.floor(angles_to_index(s, gb.shape) + 0.5) % n)
        part.append({"start": [float(v) for v in s], "status": pth.status,
                     "phi": float(fb.phi[c]), "grad_norm": float(np.linalg.norm(g_here))})
        if pth.status == "no_path":
            note = (f"no path: phi = {fb.phi[c]:.6f} V at S\n"
                    "(the high rail), no goal-connected cell")
        else:
            note = f"{pth.status}, {pth.length_world:.2f} rad"
        reached = pth.status == "reached"
        figs.save(plot_arm_paths(pb.arm, gb, obstacles=pb.obstacles, goals=pb.goals,
                                 paths=[qs[0]] if reached else [], labels=["path"],
                                 starts=[s], annotation=note,
                                 highlight=isolated if pth.status == "no_path" else None,
                                 highlight_label="cut off from every goal",
                                 title=f"Figure {int(num)}: Problem B, {what}"),
                  f"fig{num}_problem_b_{'path' if reached else 'no_path'}"
                  f"{'' if num == '11' else '_' + str(int(num) - 11)}.png")
        figs.step(f"figure {int(num)}")
    return part


def _control_problem_a(figs: _Figures, pa, grid, control_field):
    """Figures 14-16: velocity control of Problem A, free and with an unexpected post.

    Returns ``(runs, the run with contacts, seconds of simulation)``.
    """
    runs = {}
    t0 = time.perf_counter()
    runs["A_free"] = simulate(pa.arm, control_field, pa.control_start,
                              obstacles=pa.obstacles, goals=pa.goals)
    runs["A_unexpected"] = simulate(pa.arm, control_field, pa.control_start,
                                    obstacles=pa.obstacles, unexpected=pa.unexpected,
                                    goals=pa.goals)
    t_control = time.perf_counter() - t0
    figs.step("control runs")
    hit = runs["A_unexpected"]
    if hit.contacts:
        ev = hit.contacts[len(hit.contacts) // 2]
        g_ev = sample_gradient(control_field, angles_to_index(ev.q, grid.shape))
        rect = (pa.obstacles + pa.unexpected)[ev.obstacle]
        figs.save(plot_contact(ev, g_ev, arm=pa.arm, obstacle=rect,
                               title="Figure 14: forces and velocities at a contact"),
                  "fig14_contact_forces.png")
    figs.save(plot_trajectory(runs["A_free"], field=control_field,
                              title="Figure 15: Problem A, velocity control to the goal"),
              "fig15_control_free.png")
    figs.save(plot_trajectory(hit, field=control_field,
                              title="Figure 16: an unexpected obstacle, no field recomputation"),
              "fig16_control_unexpected.png")
    figs.step("figures 14-16")
    return runs, hit, t_control


def _control_chair(figs: _Figures, n: int, runs: dict) -> float:
    """Figures 17-18: the chair problem, link 2 deflected by an unexpected box.

    Adds its two runs to ``runs``; returns the seconds of simulation.
    """
    pc = problem_chair()
    gc = pc.cspace(n)
    fc = solve(gc, k=CONTROL_K, method="direct")
    t0 = time.perf_counter()
    runs["chair_free"] = simulate(pc.arm, fc, pc.control_start, obstacles=pc.obstacles,
                                  goals=pc.goals)
    runs["chair_unexpected"] = simulate(pc.arm, fc, pc.control_start,
                                        obstacles=pc.obstacles, unexpected=pc.unexpected,
                                        goals=pc.goals)
    t_control = time.perf_counter() - t0
    figs.save(plot_trajectory(runs["chair_free"], field=fc,
                              title="Figure 17: a chair-like obstacle, free motion"),
              "fig17_chair_free.png")
    figs.save(plot_trajectory(runs["chair_unexpected"], field=fc,
                              title="Figure 18: an unexpected box deflects link 2"),
              "fig18_chair_unexpected.png")
    figs.step("figures 17-18")
    return t_control


def _map_update(figs: _Figures, pa, control_field, hit) -> dict:
    """Figure 19: the contacts become c-space obstacles; the warm re-solve and a rerun."""
    up = map_update(control_field, hit, method="amg")
    again = simulate(pa.arm, up.field, pa.control_start, obstacles=pa.obstacles,
                     unexpected=pa.unexpected, goals=pa.goals)
    part = {
        "new_cells": len(up.new_cells), "method": up.method,
        "warm_iterations": up.warm_iterations, "cold_iterations": up.cold_iterations,
        "warm_seconds": round(up.warm_time, 4), "cold_seconds": round(up.cold_time, 4),
        "max_difference": up.max_difference,
        "rerun": {"status": again.status, "contact_steps": len(again.contacts),
                  "length_rad": round(again.length, 3)}}
    figs.save(plot_map_update(up, arm=pa.arm, obstacles=pa.obstacles, unexpected=pa.unexpected,
                              goals=pa.goals, trajectory=hit, rerun=again,
                              title="Figure 19: contacts become c-space obstacles; warm "
                                    "re-solve"),
              "fig19_map_update.png")
    figs.step("figure 19")
    return part


def anytime_demo(out, *, resolution: int = 64, settle_seconds: float = 40.0) -> dict:
    """Anytime control of Problem A on the grid as it settles; two figures.

    The Problem A c-space (Dirichlet, R = 100 kOhm and C = 100 fF per node)
    settles after its rails switch on (:func:`resistgrid.transient`).  In
    slow motion, the grid taking ``settle_seconds`` of arm time to settle
    (1e-3 of the rail gap), the arm starts when the grid has settled 10 %,
    50 %, 90 % and 100 % (:func:`resistgrid.control.anytime_starts`); then,
    on the settled grid, meets the unexpected post, each contact switching a
    c-space cell to the rail while the grid re-settles and the arm moves.

    Parameters
    ----------
    out : path
        Folder for ``anytime_starts.png`` and ``hardware_map_update.png``.
    resolution : int, keyword-only
        Cells per joint (>= 32).
    settle_seconds : float, keyword-only
        Arm seconds in which the grid settles (the slow-motion scale).

    Returns
    -------
    dict
        The table of the starts (fraction, start time, status, length,
        steps), the map update's switches and the run, JSON-serialisable.
    """
    n = check_integer("resolution", resolution, minimum=MIN_RESOLUTION)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pa = problem_a()
    grid = pa.cspace(n).replace(conductance=ANYTIME_CONDUCTANCE)
    tr = transient(grid, capacitance=ANYTIME_CAPACITANCE, times=ANYTIME_TIMES)
    t_settle = tr.settling_time()
    scale = t_settle / check_positive("settle_seconds", settle_seconds)
    study = anytime_starts(pa.arm, tr, pa.control_start, obstacles=pa.obstacles,
                           goals=pa.goals, grid_scale=scale)
    opts = dict(obstacles=pa.obstacles, unexpected=pa.unexpected, goals=pa.goals)
    plain = simulate(pa.arm, tr.final, pa.control_start, **opts)
    hw = simulate(pa.arm, tr, pa.control_start, grid_start=float(tr.times[-1]),
                  grid_scale=scale, rewire=True, **opts)
    with offscreen():
        save_figure(study.plot(title=f"Anytime control: Problem A started as the grid "
                                     f"settles ({n}x{n}, R C = 10 ns)")[0],
                    out / "anytime_starts.png", dpi=FIGURE_DPI)
        save_figure(hw.plot(reference=plain,
                            title="A map update in hardware: contact cells switched to "
                                  "the rail mid-run")[0],
                    out / "hardware_map_update.png", dpi=FIGURE_DPI)
    return {
        "resolution": n, "settling_time_s": t_settle, "grid_scale": scale,
        "slowest_time_constant_s": tr.slowest_time_constant(),
        "starts": [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                    for k, v in row.items()} for row in study.table()],
        "hardware_map_update": {
            **_run_summary(hw),
            "switches": [{"time_s": round(r.time, 3), "circuit_time_s": r.circuit_time,
                          "cells": r.cells.tolist(),
                          "resettling_time_s": r.transient.settling_time()}
                         for r in hw.rewires],
            "without_update": _run_summary(plain)},
        "figures": ["anytime_starts.png", "hardware_map_update.png"],
    }
