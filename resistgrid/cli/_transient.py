"""``resistgrid transient``: how the grid of a map settles after the rails switch on."""

from __future__ import annotations

import math
import time

import numpy as np

from ..grid import GOAL
from ..io import load_map
from ._common import (
    add_bc_option,
    add_input_options,
    add_map_options,
    add_wall_option,
    finite_positive_float,
    format_xy,
    place_cells,
    positive_int,
    print_json,
)

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser(
        "transient",
        help="how the analogue grid settles: waveforms, time constant, settling times",
        description=(
            "Switch the rails of INPUT's resistor grid on at t = 0 with every free node "
            "discharged to the low rail, each node holding CAPACITANCE to ground, and "
            "follow the node voltages to T-END: the slowest time constant, the time until "
            "every voltage is within TOL of its settled value and, with --adc-bits, until "
            "every cell that read-out resolves points the settled way."
        ),
    )
    add_input_options(p)
    add_bc_option(p)
    add_wall_option(p)
    add_map_options(p)
    p.add_argument("--capacitance", type=finite_positive_float, required=True, metavar="F",
                   help="capacitance of every node to ground, farads (e.g. 1e-13)")
    p.add_argument("--resistance", type=finite_positive_float, default=None, metavar="OHM",
                   help="value of every grid resistor (default: the grid's own, 1 ohm)")
    p.add_argument("--t-end", type=finite_positive_float, required=True, metavar="T",
                   help="last sample time, seconds")
    p.add_argument("--samples", type=positive_int, default=100, metavar="N",
                   help="sample times, log-spaced over four decades up to T-END, "
                        "after t = 0 (default: 100)")
    p.add_argument("--method", choices=("auto", "exact", "krylov", "implicit"), default="auto",
                   help="time-domain method (default: auto, exact up to 2,000 unknowns)")
    p.add_argument("--tol", type=finite_positive_float, default=None, metavar="V",
                   help="voltage settling tolerance (default: 1e-3 of the rail gap)")
    p.add_argument("--adc-bits", type=positive_int, default=None, metavar="B",
                   help="also the read-out settling time through a B-bit ADC over the rails")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", metavar="PNG",
                   help="draw snapshots and waveforms at a spread of cells into this PNG")
    p.set_defaults(func=run)


def sample_times(t_end: float, n: int) -> np.ndarray:
    """``t = 0`` and ``n`` times log-spaced over the four decades up to ``t_end``."""
    return np.concatenate([[0.0], np.geomspace(t_end * 1e-4, t_end, n)])


def _seconds(x: float) -> float | None:
    return None if not math.isfinite(x) else x


def run(args) -> int:
    from ..dynamics import transient
    from ..nonideal import Readout

    grid = load_map(args.input, unknown=args.unknown)
    if args.goal:
        grid = place_cells(grid, args.goal, label=GOAL, flag="--goal")
    if args.resistance is not None:
        grid = grid.replace(conductance=1.0 / args.resistance)
    times = sample_times(args.t_end, args.samples)
    t0 = time.perf_counter()
    tr = transient(grid, bc=args.bc, wall=args.wall, capacitance=args.capacitance,
                   times=times, method=args.method)
    elapsed = time.perf_counter() - t0
    gap = abs(tr.network.high - tr.network.low)
    tol = 1e-3 * gap if args.tol is None else args.tol
    summary = {
        "input": str(args.input),
        "shape": list(grid.shape),
        "goals": [format_xy(c) for c in np.argwhere(grid.labels == GOAL)[:8]],
        "unknowns": int(tr.network.n_unknowns),
        "capacitance_F": args.capacitance,
        "resistance_ohm": (1.0 / grid.conductance if isinstance(grid.conductance, float)
                           else None),
        "method": tr.method,
        "compute_s": elapsed,
        "tau1_s": tr.slowest_time_constant() if tr.network.n_unknowns else None,
        "tol_V": tol,
        "settling_s": _seconds(tr.settling_time(tol=tol)),
        "final_error_V": float(tr.error()[-1]),
    }
    if args.adc_bits is not None:
        floor = Readout(bits=args.adc_bits).noise_floor(tr.network.low, tr.network.high)
        summary["adc_bits"] = args.adc_bits
        summary["readout_floor_V"] = floor
        summary["readout_settling_s"] = _seconds(tr.settling_time(floor=floor))
    if args.plot:
        from ..plotting import save_figure

        save_figure(tr.plot(), args.plot)
    if args.json:
        print_json(summary)
        return 0
    r = summary["resistance_ohm"]
    r_text = "per-edge resistors" if r is None else f"R = {r:.4g} ohm"
    print(f"{tr.method} transient of the {grid.shape} grid ({summary['unknowns']} unknowns), "
          f"{r_text}, C = {args.capacitance:.4g} F, "
          f"to {args.t_end:.4g} s in {elapsed:.2f} s")
    if summary["tau1_s"] is not None:
        print(f"  slowest time constant tau_1 = {summary['tau1_s']:.4g} s")
    print(f"  settled within {tol:.3g} V: {_when(summary['settling_s'], args.t_end)}; "
          f"error at {args.t_end:.4g} s: {summary['final_error_V']:.3g} V")
    if summary["settling_s"] is not None and summary["settling_s"] <= times[1]:
        print(f"  (settled by the first sample after t = 0: a --t-end nearer "
              f"{10 * (summary['tau1_s'] or 0):.3g} s, ten time constants, resolves it)")
    if args.adc_bits is not None:
        floor = summary["readout_floor_V"]
        print(f"  read-out final ({args.adc_bits}-bit ADC, floor {floor:.3g} V): "
              f"{_when(summary['readout_settling_s'], args.t_end)}")
    return 0


def _when(t: float | None, t_end: float) -> str:
    return f"not by {t_end:.4g} s" if t is None else f"at {t:.4g} s"
