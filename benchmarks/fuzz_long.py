"""The long fuzz run of every file reader: mutated real files and generated garbage.

Usage (from the repository root)::

    OPENBLAS_NUM_THREADS=1 python benchmarks/fuzz_long.py --cases 20000 --seed 1

runs 20000 cases per reader (MovingAI .map and .scen, PGM and PNG images, ROS
yaml + image, .npy label arrays, SPICE netlists) with the strategies and the
per-case contract of ``tests/_fuzz.py`` (the CI-sized suite,
``tests/test_fuzz_*.py``, runs the same with 500 cases each).  Every tenth case
also goes through ``resistgrid solve`` on the command line.  Nothing stops at
the first broken case: each is written to ``--failures DIR`` (default
``fuzz-failures/``) as ``<reader>-<n><suffix>`` with a ``.txt`` explaining it,
and a table of cases, results, failures and per-case times is printed
(``--keep-slowest`` also keeps each reader's slowest case there).
Exit status 1 if any case broke the contract.

The shared maps are read from ``../shared/maps`` (or ``$RESISTGRID_MAPS``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

import warnings  # noqa: E402

import _fuzz as fz  # noqa: E402
from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def seeds_for(name: str, maps: Path) -> list[bytes]:
    return {
        "movingai": lambda: fz.movingai_seeds(maps),
        "scen": lambda: fz.scen_seeds(maps),
        "pgm": lambda: fz.image_seeds(maps, "PPM"),
        "png": lambda: fz.image_seeds(maps, "PNG"),
        "ros": lambda: fz.ros_seeds(maps),
        "npy": lambda: fz.npy_seeds(maps),
        "netlist": lambda: fz.netlist_seeds(ROOT),
    }[name]()


def fuzz_target(name: str, cases: int, seed_value: int, maps: Path, failures: Path,
                cli_every: int) -> fz.Stats:
    target = fz.TARGETS[name]
    seeds = seeds_for(name, maps)
    stats = fz.Stats(name)
    try:
        from tqdm import tqdm

        bar = tqdm(total=cases, desc=name, disable=not sys.stderr.isatty(), leave=False)
    except ImportError:  # pragma: no cover
        bar = None
    with tempfile.TemporaryDirectory(prefix=f"fuzz-{name}-") as tmp:
        work = Path(tmp)
        if name == "ros":
            fz.prepare_ros_folder(work)

        @settings(max_examples=cases, derandomize=False, database=None, deadline=None,
                  phases=[Phase.generate], suppress_health_check=list(HealthCheck))
        @seed(seed_value)
        @given(k=st.integers(0, len(seeds) - 1), ops=fz.mutations(),
               cli=st.integers(0, max(cli_every, 1) - 1))
        def one(k, ops, cli):
            data = fz.mutate(seeds[k], ops)
            o = fz.run_case(target, data, work, cli=cli_every > 0 and cli == 0)
            stats.add(o)
            if bar is not None:
                bar.update()
            if o.failure:
                n = len(stats.failures)
                failures.mkdir(parents=True, exist_ok=True)
                stem = failures / f"{name}-{n:04d}"
                data_out = target.post(data) if target.post else data
                Path(f"{stem}{target.suffix}").write_bytes(data_out)
                Path(f"{stem}.txt").write_text(f"seed file {k}, mutations {ops!r}\n\n"
                                               f"{o.failure}\n")

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            one()
    if bar is not None:
        bar.close()
    return stats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=20000, help="cases per reader")
    ap.add_argument("--seed", type=int, default=1, help="seed of the case generator")
    ap.add_argument("--readers", default=",".join(fz.TARGETS),
                    help=f"comma-separated subset of {', '.join(fz.TARGETS)}")
    ap.add_argument("--cli-every", type=int, default=10,
                    help="run every N-th case through the CLI too (0: never)")
    ap.add_argument("--failures", type=Path, default=Path("fuzz-failures"),
                    help="folder for the cases that broke the contract")
    ap.add_argument("--keep-slowest", action="store_true",
                    help="also write each reader's slowest case into the --failures folder")
    args = ap.parse_args(argv)
    maps = Path(os.environ.get("RESISTGRID_MAPS", ROOT.parent / "shared" / "maps"))
    if not maps.is_dir():
        print(f"shared maps not found at {maps} (set RESISTGRID_MAPS)", file=sys.stderr)
        return 2
    total_failures = 0
    t0 = time.perf_counter()
    for name in args.readers.split(","):
        t = time.perf_counter()
        s = fuzz_target(name, args.cases, args.seed, maps, args.failures, args.cli_every)
        print(f"{s.line()}  {time.perf_counter() - t:6.1f} s", flush=True)
        print(f"    slowest case {s.slowest[0] * 1e3:.1f} ms: {s.slowest[1][:200]}")
        if args.keep_slowest:
            args.failures.mkdir(parents=True, exist_ok=True)
            (args.failures / f"slowest-{name}{fz.TARGETS[name].suffix}").write_bytes(
                s.slowest[2])
        seen = set()
        for f in s.failures:
            head = f.split(": ", 2)[-1][:160]
            if head not in seen:
                seen.add(head)
                print(f"    FAIL {head}")
        total_failures += len(s.failures)
    print(f"total {time.perf_counter() - t0:.1f} s, {total_failures} failing cases"
          + (f" (written to {args.failures}/)" if total_failures else ""))
    return 1 if total_failures else 0


if __name__ == "__main__":
    sys.exit(main())
