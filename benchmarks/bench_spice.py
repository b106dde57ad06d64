"""Netlist write speed, and resistgrid against ngspice on the same circuits.

Run from the repository root::

    python benchmarks/bench_spice.py                 # 1024^2 write; 32, 64, 96 side by side
    python benchmarks/bench_spice.py --sizes 32 64 128 --write-size 512

Prints two tables:

1. writing the netlist of an n x n room (about 2 n^2 resistors), with uniform
   resistors and with every resistor different (a +-5 % tolerance grid, where
   each value is formatted on its own); the target is >= 1e6 resistors/s at
   1024^2 for both
2. for U-trap grids of each size, the same netlist run through ngspice
   (``ngspice -b -r``, wall time of the process: parse + solve + rawfile),
   read back by resistgrid's own netlist reader and solved by nodal analysis,
   and resistgrid's direct solve of the grid; with the ratios and the
   largest voltage difference.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import tempfile
from pathlib import Path

import numpy as np
from _common import best_of

import resistgrid as rg


def bench_write(n: int, folder: Path, repeat: int) -> None:
    grid = rg.gallery.room(n)
    rng = np.random.default_rng(0)
    tol = tuple(rng.uniform(0.95, 1.05, size=grid.pair_shape(a)) for a in range(2))
    print(f"\nnetlist write, {n}x{n} room (best of {repeat})")
    print(f"{'resistors':>14} {'values':>10} {'seconds':>9} {'resistors/s':>13} {'MB':>7}")
    for label, cond in (("uniform", None), ("all differ", tol)):
        net = rg.build_network(grid, conductances=cond)
        path = folder / f"write_{n}.cir"
        dt, s = best_of(lambda net=net, path=path: rg.spice.write_netlist(net, path), repeat)
        mb = path.stat().st_size / 1e6
        print(f"{s.n_resistors:>14,d} {label:>10} {dt:>9.3f} {s.n_resistors / dt:>13,.0f} "
              f"{mb:>7.1f}")


def bench_side_by_side(sizes, folder: Path, repeat: int) -> None:
    sim = rg.spice.NgSpice(timeout=600)
    have = sim.is_available()
    print("\nsame circuit: ngspice vs resistgrid (U-trap, Dirichlet; seconds, best of "
          f"{repeat}){'' if have else ' -- ngspice not installed, its column left empty'}")
    print(f"{'grid':>8} {'nodes':>7} {'ngspice':>9} {'rg read+MNA':>12} {'rg direct':>10} "
          f"{'ngspice/direct':>15} {'ngspice/MNA':>12} {'max|dV|':>9}")
    for n in sizes:
        grid = rg.gallery.u_trap(n)
        path = folder / f"utrap_{n}.cir"
        summary = rg.spice.write_netlist(grid, path)

        def direct(grid=grid):
            return rg.solve(grid, method="direct")

        def mna(path=path):
            return rg.spice.read_netlist(path).solve()

        t_direct, field = best_of(direct, repeat)
        t_mna, _ = best_of(mna, repeat)
        if have:
            t_sp, op = best_of(lambda path=path: sim.run(path), repeat)
            net = rg.build_network(grid)
            dv = np.abs(rg.spice.voltages_to_grid(op.voltages, net) - field.phi).max()
            sp_txt = f"{t_sp:>9.3f}"
            r1, r2, dv_txt = f"{t_sp / t_direct:>15.1f}", f"{t_sp / t_mna:>12.1f}", f"{dv:>9.1e}"
        else:
            sp_txt, r1, r2, dv_txt = f"{'-':>9}", f"{'-':>15}", f"{'-':>12}", f"{'-':>9}"
        print(f"{f'{n}x{n}':>8} {summary.n_nodes:>7d} {sp_txt} {t_mna:>12.3f} {t_direct:>10.4f} "
              f"{r1} {r2} {dv_txt}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write-size", type=int, default=1024, help="grid side for the write test")
    p.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 96],
                   help="grid sides for ngspice vs resistgrid (ngspice: ~10 s at 128)")
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    print(f"resistgrid {rg.__version__}; ngspice "
          f"{rg.spice.NgSpice().version() if rg.spice.NgSpice().is_available() else 'absent'}")
    with tempfile.TemporaryDirectory(prefix="bench-spice-") as tmp:
        bench_write(args.write_size, Path(tmp), args.repeat)
        bench_side_by_side(args.sizes, Path(tmp), args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
