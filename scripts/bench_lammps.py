"""Measure LAMMPS bond-updates per second on a 2-D triangular lattice.

The command line of ``lsmshock.lammps_bench``, which holds the set-up (lattice, bond
styles, the LAMMPS venv) and says what is measured.

Usage::

    python scripts/bench_lammps.py --cols 1000 --rows 1000 --steps 1000 --ranks 1 2 \\
        --style bpm/spring bpm/rotational

prints one JSON object per configuration on stdout (progress on stderr).  From Python,
``from lsmshock.lammps_bench import lammps_rate`` (scripts/bench_solver.py still imports
it from here, ``from bench_lammps import lammps_rate``, with scripts/ on sys.path)::

    lammps_rate(1000, 1000, steps=1000, ranks=2)
    lammps_rate(1000, 1000, steps=1000, ranks=2, bond_style="bpm/rotational")
"""

from __future__ import annotations

import argparse
import json
import sys

from lsmshock.lammps_bench import BOND_STYLES, lammps_rate

__all__ = ["lammps_rate", "main"]


def _log(msg: str) -> None:
    print(f"[bench_lammps] {msg}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cols", type=int, default=1000, help="sites per row (along x)")
    ap.add_argument("--rows", type=int, default=1000, help="number of rows (even)")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps")
    ap.add_argument("--warmup", type=int, default=100, help="untimed steps before")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1], help="MPI rank counts")
    ap.add_argument(
        "--style", nargs="+", default=["bpm/spring"], choices=BOND_STYLES, help="bond styles"
    )
    ap.add_argument("--timeout", type=float, default=None, help="seconds per LAMMPS run")
    args = ap.parse_args(argv)
    for style in args.style:
        for ranks in args.ranks:
            _log(
                f"{style}, {ranks} rank(s), {args.cols} x {args.rows}, "
                f"{args.warmup} + {args.steps} steps ..."
            )
            r = lammps_rate(
                args.cols, args.rows, args.steps, args.warmup, ranks, style, args.timeout
            )
            _log(
                f"  {r['n_particles']} particles, {r['n_bonds']} bonds, loop "
                f"{r['loop_time_s']:.3f} s -> {r['bond_updates_per_s']:.3e} bond-updates/s"
            )
            print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
