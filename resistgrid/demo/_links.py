"""The demonstration for an arm of three links: Problem C end to end.

Problem C (:func:`resistgrid.arm.problem_c`) is Problem A's box for a
three-link arm, so its configuration space is a 3-torus.  The steps are the
two-link demonstration's: the c-space and its Dirichlet and Neumann solves;
the spaces with a streamline; streamlines for k = 1, 0.5 and 0 from the
problem's starts and from sampled free cells; velocity control, free and
with the unexpected post (equipotential following); and, where that run
gets stuck, the map update and a rerun on the re-solved field.  The
figures show the workspace and the c-space projected onto ``(theta1,
theta2)`` with slices at angles of ``theta3``
(:func:`resistgrid.plotting.plot_arm_slices`).
"""

from __future__ import annotations

import time

import numpy as np

from .._validation import check_integer, check_integer_choice
from ..arm import angles_to_index, index_to_angles, problem_c
from ..control import map_update, simulate
from ..grid import FREE, OBSTACLE
from ..paths import goal_connected, streamline
from ..plotting import plot_arm_slices, plot_trajectory_slices
from ..solvers import solve
from ..superposition import blend
from ._paper import CONTROL_K, _clearance, _Figures, _render, _run_summary, _tip_length
from ._paper import build_demo as _build_two_link_demo

__all__ = ["DEMO_LINKS", "LINKS_RESOLUTION", "MIN_LINKS_RESOLUTION", "build_demo_links"]

#: The arms the demonstration has a problem for (number of links).
DEMO_LINKS = (2, 3)

#: Cells per joint of the three-link demonstration.  The whole of it took
#: 17 s at 64^3 (262,144 cells; 1.1 GB peak) and 13 s at 48^3 on one shared
#: core (load 3.9 on two cores); at both the run past the unexpected post
#: gets stuck and one map update gets it to the goal.
LINKS_RESOLUTION = 64

#: The fewest cells per joint the three-link demonstration accepts.  At 24^3
#: and 28^3 the map update's cells are too coarse to get the control run to
#: the goal (it ends "no_path" or stuck); from 32^3 to 64^3 it gets there.
#: At 32^3 and below, the Neumann solves warn of a free cell in a pocket of
#: obstacles (FlatFieldWarning); at 36^3, 48^3 and 64^3 they do not.
MIN_LINKS_RESOLUTION = 24

#: The solver of the 3-D c-space: pyamg's Ruge-Stuben AMG with CG.  At 64^3
#: the Dirichlet and Neumann solves took 10 and 12 iterations, 4.8 s together
#: (48^3: 8 and 10, 1.6 s) on one shared core, where SuperLU took 18 s for the
#: Dirichlet solve of 32^3.
LINKS_METHOD = "amg"

#: Relative residual of the c-space solves: the Dirichlet potential's far
#: field sits 7e-5 below the high rail at 64^3 (1e-4 at 48^3), far above
#: float64's rounding, and its descent stays resolved to 1e-12 of that.
LINKS_TOL = 1e-12

#: Free cells whose streamlines are traced for each k, besides the problem's
#: starts (drawn without replacement, seeded).  64 of them took 0.02-0.05 s
#: per k at 64^3.
SAMPLED_STARTS = 512
SAMPLE_SEED = 1992

#: Map updates after a run that got stuck (each followed by a rerun); from
#: 32^3 to 64^3 the first rerun reached the goal.
MAX_MAP_UPDATES = 3

#: Slices of the c-space drawn (at equal steps of theta3, centred in each part).
SLICES = 3

#: The boundary conditions of the streamline figures, by k.
_KS = {1.0: ("02", "Dirichlet (k = 1)"), 0.5: ("03", "blend k = 0.5"),
       0.0: ("04", "Neumann (k = 0)")}

#: Progress-bar steps of the three-link demonstration.
_STAGES = 8


def build_demo_links(out, *, links: int = 3, resolution: int | None = None,
                     progress: bool | None = None) -> dict:
    """Run the demonstration for an arm of ``links`` links into ``out``; returns the summary.

    With ``links=3``, Problem C (:func:`resistgrid.arm.problem_c`) on a
    ``resolution^3`` configuration space: its spaces, streamlines for
    k = 1, 0.5 and 0, and velocity control past an unexpected post, with the
    map update where the run gets stuck.  With ``links=2``,
    :func:`build_demo` (Problem A and the paper's figures 1-19).

    Parameters
    ----------
    out : path
        Folder for the PNGs and ``summary.json`` (created if missing).
    links : {2, 3}, keyword-only
        Links of the arm.
    resolution : int, optional, keyword-only
        Cells per joint: default :data:`LINKS_RESOLUTION` (64) for three
        links, at least :data:`MIN_LINKS_RESOLUTION`; 128 for two links
        (see :func:`build_demo`).
    progress : bool, optional, keyword-only
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    dict
        For three links: the c-space (shape, label counts, build time,
        goal connectivity), the solves (times, iterations, the Dirichlet
        potential's smallest gap below the high rail), the streamlines of
        each k (statuses, which potential they descended, how many of the
        sampled cells reached the goal), the control runs, the map updates
        with their reruns, ``control_status`` (the last run's), the
        figures and the total time; JSON-serialisable.

    Raises
    ------
    ParameterError
        If ``links`` is not 2 or 3, or ``resolution`` is not an integer of
        at least the minimum (before anything is written).

    Notes
    -----
    The Dirichlet and Neumann potentials are solved once each; the blends
    :math:`k \\phi_D + (1 - k) \\phi_N` for k = 0.5 and for the control runs
    (k = 0.98, as in the paper) are superposed from them.  A streamline
    descends the plain Dirichlet potential unless float64 has rounded it to
    the high rail at some goal-connected cell; then it descends the
    precision-robust potential (:func:`resistgrid.streamline`'s
    ``robust="auto"``), and ``representation`` says which.  A map update
    turns the cells just beyond the run's contacts into obstacles and
    re-solves warm (:func:`resistgrid.control.map_update`); it is repeated,
    with a rerun each time, while the rerun still gets stuck, at most
    :data:`MAX_MAP_UPDATES` times.

    Examples
    --------
    >>> from resistgrid.demo import build_demo_links
    >>> build_demo_links("never-written", links=4)
    Traceback (most recent call last):
    ...
    resistgrid.exceptions.ParameterError: links must be one of 2, 3; got 4
    """
    links = check_integer_choice("links", links, DEMO_LINKS)
    if links == 2:
        opts = {} if resolution is None else {"resolution": resolution}
        return _build_two_link_demo(out, progress=progress, **opts)
    n = check_integer("resolution", LINKS_RESOLUTION if resolution is None else resolution,
                      minimum=MIN_LINKS_RESOLUTION)
    problem = problem_c()
    summary = {"links": links, "problem": problem.name,
               "arm_lengths": list(problem.arm.lengths), "resolution": n}
    return _render(out, _STAGES, progress, summary,
                   lambda figs, summary: _draw(figs, problem, n, summary))


def _draw(figs: _Figures, p, n: int, summary: dict) -> None:
    """Every step in turn, their summaries entered in ``summary``."""
    grid, fields, control_field, part = _spaces(p, n)
    summary.update(part)
    figs.step("c-space and solves")
    summary["spaces_streamline"] = _spaces_figure(figs, p, grid, control_field)
    summary["streamlines"] = _streamlines(figs, p, grid, fields)
    summary.update(_control(figs, p, control_field))


def _cell(q, shape) -> tuple[int, ...]:
    """The c-space cell holding configuration ``q``."""
    return tuple(int(v) for v in np.floor(angles_to_index(q, shape) + 0.5) % np.asarray(shape))


def _spaces(p, n: int):
    """The c-space, its Dirichlet and Neumann solves, their blends; the summary part."""
    t0 = time.perf_counter()
    grid = p.cspace(n)
    t_cspace = time.perf_counter() - t0
    solves, fields = {}, {}
    for bc in ("dirichlet", "neumann"):
        t0 = time.perf_counter()
        fields[bc] = solve(grid, bc=bc, method=LINKS_METHOD, tol=LINKS_TOL)
        solves[bc] = {"seconds": round(time.perf_counter() - t0, 3),
                      "iterations": int(fields[bc].iterations)}
    f_d, f_n = fields["dirichlet"], fields["neumann"]
    conn = goal_connected(f_d.network) & (grid.labels == FREE)
    gap = f_d.high - f_d.phi[conn]
    part = {
        "cspace": {"shape": list(grid.shape), "cells": int(grid.size),
                   "seconds": round(t_cspace, 4), **grid.counts(),
                   "goal_connected_free": int(conn.sum()),
                   "starts_connected": [bool(conn[_cell(s, grid.shape)]) for s in p.starts]},
        "solve": {"method": LINKS_METHOD, "tol": LINKS_TOL, **solves,
                  "dirichlet_min_gap": float(gap.min()) if gap.size else None},
        "solve_seconds": round(sum(v["seconds"] for v in solves.values()), 3),
    }
    by_k = {1.0: f_d, 0.5: blend(f_d, f_n, 0.5), 0.0: f_n}
    return grid, by_k, blend(f_d, f_n, CONTROL_K), part


def _trace(field, starts):
    """Streamlines from configurations; (paths in radians, Path objects)."""
    shape = field.grid.shape
    res = [streamline(field, angles_to_index(s, shape)) for s in starts]
    return [index_to_angles(r.points, shape) for r in res], res


def _spaces_figure(figs: _Figures, p, grid, control_field) -> dict:
    """Figure 1: the spaces, the control field's streamline from the control start."""
    qs, res = _trace(control_field, [p.control_start])
    q = qs[0]
    n = grid.shape[0]
    figs.save(plot_arm_slices(p.arm, grid, obstacles=p.obstacles, goals=p.goals,
                              paths=[q], labels=[f"streamline, k = {CONTROL_K:g} "
                                                 f"({res[0].status})"],
                              poses=q[:: max(1, len(q) // 6)], slices=SLICES,
                              title=f"Problem C: a three-link arm, workspace and "
                                    f"configuration space ({n}^3)"),
              "arm3_fig01_spaces.png")
    figs.step("figure 1")
    return {"status": res[0].status, "length_rad": round(res[0].length_world, 3),
            "tip_length_m": round(_tip_length(p.arm, q), 3)}


def _sampled_cells(grid) -> np.ndarray:
    free = np.argwhere(grid.labels == FREE)
    rng = np.random.default_rng(SAMPLE_SEED)
    pick = rng.choice(len(free), size=min(SAMPLED_STARTS, len(free)), replace=False)
    return free[np.sort(pick)]


def _streamlines(figs: _Figures, p, grid, fields) -> dict:
    """Figures 2-4: streamlines for k = 1, 0.5, 0 from the starts; the sampled cells."""
    cells = _sampled_cells(grid)
    part = {}
    for k, (num, what) in _KS.items():
        qs, res = _trace(fields[k], p.starts)
        sampled = [streamline(fields[k], tuple(c)).status for c in cells]
        part[f"k={k:g}"] = {
            "statuses": [r.status for r in res],
            "representations": sorted({r.representation for r in res}),
            "reached": sum(r.status == "reached" for r in res),
            "mean_length_rad": round(float(np.mean([r.length_world for r in res])), 3),
            "mean_tip_length_m": round(float(np.mean([_tip_length(p.arm, q) for q in qs])), 3),
            "min_clearance_m": round(min(_clearance(p.arm, q, p.obstacles) for q in qs), 3),
            "sampled": {"cells": len(cells), "reached": sampled.count("reached")},
        }
        figs.save(plot_arm_slices(p.arm, grid, obstacles=p.obstacles, goals=p.goals, paths=qs,
                                  labels=[f"S{i + 1}" for i in range(len(qs))], slices=SLICES,
                                  title=f"Problem C: streamlines, {what}"),
                  f"arm3_fig{num}_streamlines_k{k:g}.png")
        figs.step(f"figure {int(num)}")
    return part


def _control(figs: _Figures, p, control_field) -> dict:
    """Figures 5-7: velocity control, free, with the unexpected post, after map updates."""
    opts = dict(obstacles=p.obstacles, goals=p.goals)
    t0 = time.perf_counter()
    free = simulate(p.arm, control_field, p.control_start, **opts)
    hit = simulate(p.arm, control_field, p.control_start, unexpected=p.unexpected, **opts)
    t_control = time.perf_counter() - t0
    figs.step("control runs")
    figs.save(plot_trajectory_slices(free, slices=SLICES,
                                     title="Problem C: velocity control to the goal"),
              "arm3_fig05_control_free.png")
    figs.save(plot_trajectory_slices(hit, slices=SLICES,
                                     title="Problem C: an unexpected post, equipotential "
                                           "following"),
              "arm3_fig06_control_unexpected.png")
    figs.step("figures 5-6")
    updates, last, t_update = _map_updates(p, control_field, hit)
    if updates:
        cells = np.concatenate([u.new_cells for u, _ in updates])
        figs.save(plot_trajectory_slices(hit, rerun=last, grid=updates[-1][0].grid,
                                         new_cells=cells, slices=SLICES,
                                         title="Problem C: contacts become c-space obstacles; "
                                               "the rerun on the re-solved field"),
                  "arm3_fig07_map_update.png")
    figs.step("figure 7")
    return {
        "control_seconds": round(t_control + t_update, 3),
        "control": {"free": _run_summary(free), "unexpected": _run_summary(hit)},
        "map_updates": [_update_summary(u, again) for u, again in updates],
        "control_status": last.status,
    }


def _map_updates(p, field, run):
    """Map updates and reruns while the run gets stuck: ``([(update, rerun)], last run, s)``.

    Stops early where an update maps the start's own cell as an obstacle
    (the rerun could not start there).
    """
    updates = []
    t0 = time.perf_counter()
    while run.status == "stuck" and len(updates) < MAX_MAP_UPDATES:
        up = map_update(field, run, method=LINKS_METHOD)
        if up.grid.labels[_cell(p.control_start, up.grid.shape)] == OBSTACLE:
            break
        run = simulate(p.arm, up.field, p.control_start, obstacles=p.obstacles,
                       unexpected=p.unexpected, goals=p.goals)
        updates.append((up, run))
        field = up.field
    return updates, run, time.perf_counter() - t0


def _update_summary(up, again) -> dict:
    return {"new_cells": len(up.new_cells), "method": up.method,
            "warm_iterations": up.warm_iterations, "cold_iterations": up.cold_iterations,
            "warm_seconds": round(up.warm_time, 4), "cold_seconds": round(up.cold_time, 4),
            "max_difference": up.max_difference, "rerun": _run_summary(again)}
