"""``resistgrid netlist`` and ``resistgrid check``: the grid as a circuit."""

from __future__ import annotations

import argparse

from ..io import load_map
from ._common import (
    add_bc_option,
    add_input_options,
    add_wall_option,
    finite_positive_float,
    positive_int,
    print_json,
)

__all__ = ["register"]

_RELAXATIONS = ("jacobi", "gauss-seidel", "sor")


def _tran_times(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"must be TSTEP,TSTOP in seconds; got {text!r}")
    return tuple(finite_positive_float(x) for x in parts)


def _grid_options(p: argparse.ArgumentParser) -> None:
    add_input_options(p)
    add_bc_option(p)
    add_wall_option(p)
    p.add_argument("--high", type=float, default=1.0, help="high rail voltage (default: 1)")
    p.add_argument("--low", type=float, default=0.0, help="low rail voltage (default: 0)")


def register(sub) -> None:
    p = sub.add_parser(
        "netlist",
        help="write the grid's resistor network as a SPICE netlist",
        description=(
            "Write the resistor network of INPUT as a netlist that ngspice -b runs unmodified: "
            "one resistor per conducting edge, the rails as voltage sources, .op. Free cell "
            "(row, col) is node n<row>_<col>; goals are ground 0, obstacles, sources and the "
            "wall are node rail_high."
        ),
    )
    _grid_options(p)
    p.add_argument("--title", help="the netlist's title line")
    p.add_argument("--capacitance", type=finite_positive_float, default=None, metavar="F",
                   help="one capacitor of F farads from every free node to ground")
    p.add_argument("--tran", type=_tran_times, default=None, metavar="TSTEP,TSTOP",
                   help="a transient analysis (.tran TSTEP TSTOP uic, from discharged "
                        "capacitors) instead of .op; needs --capacitance")
    p.add_argument("--out", required=True, metavar="GRID.cir", help="where to write the netlist")
    p.set_defaults(func=run_netlist)

    c = sub.add_parser(
        "check",
        help="run the grid through ngspice and compare with resistgrid",
        description=(
            "Write the netlist of INPUT, run ngspice on it, and compare: (1) ngspice's node "
            "voltages with resistgrid's direct solve (max and RMS |dV|); (2) the current "
            "directions of a digital relaxation (run to convergence, or stopped after K "
            "sweeps) and of the circuit itself (read through an ADC, with noise, if asked) "
            "with the reference circuit's (the direct solve, or the exact currents from the "
            "precision-robust log u): angle median/p95/max, magnitude error and "
            "steepest-neighbour mismatch, over the cells whose reference current stands above "
            "the noise floor (float64 rounding, or the read-out's) by the margin; the other "
            "cells are counted apart, and rows by decades of u say how deep the agreement "
            "reaches. ngspice slows sharply with size: keep grids near 128x128 or below."
        ),
    )
    _grid_options(c)
    c.add_argument("--iterations", type=positive_int, metavar="K",
                   help="stop the relaxation after K sweeps (default: relax to convergence)")
    c.add_argument("--relaxation", choices=_RELAXATIONS, default="gauss-seidel",
                   help="the digital relaxation compared (default: gauss-seidel)")
    c.add_argument("--tol", type=finite_positive_float, default=None,
                   help="relative residual at which the relaxation stops (default: 1e-16, "
                        "or the method's float64 fixed point, without --iterations)")
    c.add_argument("--reference", choices=("direct", "exact"), default="direct",
                   help="score directions against the float64 direct solve or the exact "
                        "currents from log u (default: direct)")
    c.add_argument("--margin", type=finite_positive_float, default=None, metavar="M",
                   help="a cell is resolved where its reference current exceeds the noise "
                        "floor M times (default: 100)")
    c.add_argument("--adc-bits", type=positive_int, default=None, metavar="B",
                   help="read the circuit through a B-bit ADC over the rails; its noise floor "
                        "decides the resolved cells")
    c.add_argument("--noise", type=finite_positive_float, default=None, metavar="V",
                   help="additive read-out noise, V rms")
    c.add_argument("--resistance", type=finite_positive_float, default=None, metavar="OHM",
                   help="resistor value for their thermal noise sqrt(4kTRB) (with --bandwidth)")
    c.add_argument("--bandwidth", type=finite_positive_float, default=None, metavar="HZ",
                   help="read-out bandwidth for the thermal noise")
    c.add_argument("--temperature", type=finite_positive_float, default=300.0, metavar="K",
                   help="temperature for the thermal noise (default: 300)")
    c.add_argument("--seed", type=int, default=0, help="seed of the read-out noise (default: 0)")
    c.add_argument("--depth", action="store_true",
                   help="also print the rows by decades of u")
    c.add_argument("--ngspice", metavar="PATH", help="the ngspice executable (default: on PATH)")
    c.add_argument("--timeout", type=finite_positive_float, default=600.0, metavar="S",
                   help="seconds ngspice may run (default: 600)")
    c.add_argument("--netlist", metavar="GRID.cir", help="keep the netlist here")
    c.add_argument("--plot", metavar="PNG", help="draw the angle-error map and histogram here "
                   "(with --tran: the largest voltage difference against time)")
    c.add_argument("--json", action="store_true", help="print the comparison as JSON")
    t = c.add_argument_group(
        "transient (--tran)",
        "Compare the grid's RC network in time instead: one capacitor per free node to ground, "
        "ngspice's .tran (reltol 1e-4) against resistgrid's transient at ngspice's own time "
        "points, from every free node at the low rail at t = 0. Passes when the largest voltage "
        "difference is at most 50 x reltol x the rail gap (5e-3 V on 1 V rails); exit status 1 "
        "when it is not.")
    t.add_argument("--tran", action="store_true", help="compare transients, not the settled "
                   "potential")
    t.add_argument("--capacitance", type=finite_positive_float, default=1e-13, metavar="F",
                   help="capacitance of every node to ground (default: 1e-13)")
    t.add_argument("--t-end", type=finite_positive_float, default=None, metavar="S",
                   help="end of the transient (default: 5 slowest time constants)")
    c.set_defaults(func=run_check)


def _grid(args):
    grid = load_map(args.input)
    if args.goal:
        grid = grid.with_goals(args.goal)
    return grid


def run_netlist(args) -> int:
    from ..spice import write_netlist

    grid = _grid(args)
    s = write_netlist(grid, args.out, bc=args.bc, wall=args.wall, high=args.high, low=args.low,
                      title=args.title, capacitance=args.capacitance, tran=args.tran)
    extra = f", {s.n_floating} floating cells left out" if s.n_floating else ""
    caps = f", {s.n_capacitors} capacitors" if s.n_capacitors else ""
    print(f"wrote {s.path}: {grid.shape} grid, {s.n_nodes} nodes, {s.n_resistors} resistors"
          f"{caps}, {s.n_sources} source(s), {s.analysis}{extra}")
    return 0


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def _readout(args):
    from ..nonideal import Readout

    if args.adc_bits is None and args.noise is None and args.bandwidth is None:
        return None
    return Readout(bits=args.adc_bits, noise=args.noise or 0.0,
                   resistance=args.resistance or 0.0, bandwidth=args.bandwidth or 0.0,
                   temperature=args.temperature)


def _agreement_line(name: str, d: dict) -> str:
    a, m = d["angle_deg"], d["magnitude_rel_error"]
    return (f"  {name}: angle median {_fmt(a['median'])} deg, p95 {_fmt(a['p95'])} deg, "
            f"max {_fmt(a['max'])} deg; magnitude error median {_fmt(m['median'])}; "
            f"steepest-descent neighbour differs in {100 * d['steepest_mismatch']:.2f}%")


def _print_depth(rows) -> None:
    print("  depth (-log10 u)  cells  resolved  agree  p95 angle  steepest mismatch")
    for r in rows:
        lo, hi = r["u_decades"]
        where = "u = 0" if lo == float("inf") else f"{lo:g}-{hi:g}"
        mm = "n/a" if r["steepest_mismatch"] is None else f"{100 * r['steepest_mismatch']:.1f}%"
        print(f"  {where:>16}  {r['cells']:5d}  {r['resolved']:8d}  {r['agree']:5d}  "
              f"{_fmt(r['angle_p95']):>9}  {mm:>17}")


#: Options of the settled comparison, with their defaults: refused with --tran.
_NOT_WITH_TRAN = {"iterations": None, "relaxation": "gauss-seidel", "tol": None,
                  "reference": "direct", "margin": None, "adc_bits": None, "noise": None,
                  "resistance": None, "bandwidth": None, "depth": False}
#: Options of the transient comparison, with their defaults: refused without --tran.
_TRAN_ONLY = {"capacitance": 1e-13, "t_end": None}


def _refuse_given(args, options: dict, why: str) -> None:
    from ..exceptions import ParameterError

    given = [k for k, default in options.items() if getattr(args, k) != default]
    if given:
        raise ParameterError(f"--{given[0].replace('_', '-')} {why}")


def _check_tran_args(args) -> None:
    if args.tran:
        _refuse_given(args, _NOT_WITH_TRAN, "does not apply with --tran (it belongs to the "
                                            "comparison of the settled potential)")
    else:
        _refuse_given(args, _TRAN_ONLY, "needs --tran")


def run_tran_check(args, grid, sim) -> int:
    from ..spice import compare_transient
    from ..spice._transient import TOLERANCE_FACTOR

    c = compare_transient(grid, capacitance=args.capacitance, tstop=args.t_end, bc=args.bc,
                          wall=args.wall, high=args.high, low=args.low, simulator=sim,
                          netlist=args.netlist)
    if args.plot:
        from ..plotting import save_figure

        save_figure(c.plot(), args.plot)
    d = c.to_dict()
    if args.json:
        print_json(d)
        return 0 if c.passed else 1
    print(f"{d['simulator']} .tran vs resistgrid transient ({d['method']}), {grid.shape} grid, "
          f"bc={args.bc}, {d['n_cells']} free cells, C = {args.capacitance:g} F")
    print(f"  0 to {d['tstop']:.3g} s ({d['tstop'] / d['slowest_time_constant']:.3g} x the "
          f"slowest time constant {d['slowest_time_constant']:.3g} s), tstep {d['tstep']:.3g} s, "
          f"tmax {d['tmax']:.3g} s, reltol {d['reltol']:g}: {d['n_points']} ngspice time points")
    verdict = "pass" if c.passed else "FAIL"
    print(f"  max |dV| {d['max_abs_dv']:.3g} V at t = {d['worst_time']:.3g} s, cell "
          f"{tuple(d['worst_cell'])}; RMS {d['rms_dv']:.3g} V; tolerance {d['tolerance']:.3g} V "
          f"({TOLERANCE_FACTOR:g} x reltol x rail gap): {verdict}")
    t = d["seconds"]
    print(f"  times: ngspice {t['ngspice']:.3f} s, resistgrid {t['resistgrid']:.3f} s")
    return 0 if c.passed else 1


def run_check(args) -> int:
    from ..spice import NgSpice, check

    _check_tran_args(args)
    grid = _grid(args)
    sim = NgSpice(args.ngspice, timeout=args.timeout)
    if args.tran:
        return run_tran_check(args, grid, sim)
    options = {"reference": args.reference, "readout": _readout(args), "rng": args.seed}
    if args.margin is not None:
        options["margin"] = args.margin
    report = check(grid, bc=args.bc, wall=args.wall, high=args.high, low=args.low,
                   iterations=args.iterations, method=args.relaxation, tol=args.tol,
                   simulator=sim, netlist=args.netlist, **options)
    if args.plot:
        from ..plotting import save_figure

        save_figure(report.plot()[0], args.plot)
    d = report.to_dict()
    if args.json:
        print_json(d)
        return 0
    t = d["seconds"]
    print(f"{d['simulator']} vs resistgrid direct solve, {grid.shape} grid, bc={args.bc}, "
          f"{d['n_cells']} free cells")
    print(f"  node voltages: max |dV| {d['max_abs_dv']:.3g} V, RMS {d['rms_dv']:.3g} V")
    print(f"  {d['relaxation_method']} after {d['relaxation_iterations']} sweeps (relative "
          f"residual {d['relaxation_residual']:.3g}): max |dV| {d['relaxation_max_abs_dv']:.3g} V")
    print(f"  directions against the {d['reference']} reference on the "
          f"{d['resolved_cells']} resolved cells ({100 * d['resolved_fraction']:.1f}%: current "
          f"above {d['margin']:g} x the {d['floor']} noise floor of {d['noise_floor_v']:.3g} V"
          f"); {d['unresolved']['cells']} unresolved cells counted apart")
    print(_agreement_line(d["relaxation_method"], d))
    print(_agreement_line(d["circuit"]["label"], d["circuit"]))
    if args.depth:
        _print_depth(d["depth"]["relaxation"])
    print(f"  times: ngspice {t['circuit']:.3f} s, direct {t['direct']:.3f} s, exact "
          f"{t['exact']:.3f} s, relaxation {t['relaxation']:.3f} s")
    return 0
