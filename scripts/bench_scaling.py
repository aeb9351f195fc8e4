"""Scaling of a step's cost: against particle count, against step count, and the contact
cost against the damaged fraction.

Three measurements, each on a fresh ``Simulation`` after an untimed warm-up advance (which
compiles), best of ``--repeat`` timed ``sim.advance`` calls, ``--threads`` Numba threads:

1. **Particles** (``--sizes``, default 1e4 ... 2e6): the dense piston lattice of
   scripts/bench_solver.py (one crystal, 10 m/s, elastic, so no contact work), ``--steps``
   steps. Reported: s per step, ns per bond-update, and that cost over the cost at the
   smallest size (``ns_per_bond_update / first``; 1 is perfectly linear in n). Peak RSS
   (the process's high-water mark, sizes ascending) is recorded after each size.
2. **Steps** (``--steps-series``, at ``--steps-n`` particles): wall time of one advance of
   S steps; a least-squares line wall = a + b S, its intercept a (per-advance overhead:
   pair list, Python) and the largest relative residual (0 is perfectly linear in S).
3. **Damage** (``--damage``, fractions of the bonds, at ``--steps-n`` particles): random
   bonds of the dense lattice broken before the run (both slots cleared, as the kernel
   breaks them), so the particles that miss a bond, the contact candidates, grow with the
   fraction. Reported: candidates, pair-list length, s per step and its excess over the
   undamaged lattice, which is the cost of contact (search, pair forces, rebuilds).

Writes one JSON line per record to stdout, ``--csv`` (one row per record) and ``--png``
(three panels: plots.scaling_figure).

    python scripts/bench_scaling.py --csv runs/bench/scaling.csv --png runs/bench/scaling.png
    python scripts/bench_scaling.py --quick      # a smoke test, seconds
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from lsmshock.sample.build import build_sample
from lsmshock.solver import Simulation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_solver import scene_config  # noqa: E402

RECORDS: list[dict] = []


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def emit(rec: dict) -> None:
    rec["loadavg_1min"] = os.getloadavg()[0]  # this process adds ~threads
    RECORDS.append(rec)
    print(json.dumps(rec), flush=True)


def timed_advance(sim: Simulation, steps: int, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` advances of ``steps`` steps."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.advance(steps)
        best = min(best, time.perf_counter() - t0)
    return best


def break_bonds(sim: Simulation, fraction: float, seed: int = 0) -> int:
    """Break ``fraction`` of the intact bonds at random, both slots of each (i's slot k and
    j's slot k + 3), as bonds.py's kernel does. Returns the count broken."""
    nbr = sim.net.neighbour
    i, k = np.nonzero(nbr[:, :3] >= 0)  # each bond once: slots 0-2 of its first end
    rng = np.random.default_rng(seed)
    pick = rng.random(len(i)) < fraction
    i, k = i[pick], k[pick]
    j = nbr[i, k]
    np.bitwise_and.at(sim.intact, i, (~(1 << k) & 0xFF).astype(np.uint8))
    np.bitwise_and.at(sim.intact, j, (~(1 << ((k + 3) % 6)) & 0xFF).astype(np.uint8))
    return len(i)


def dense(n: float):
    cfg = scene_config("dense", n)
    sample, _ = build_sample(cfg)
    return sample, cfg


def by_particles(args) -> None:
    first = None
    for n in sorted(args.sizes):
        log(f"particles ~ {n:.0e}: building ...")
        sample, cfg = dense(n)
        sim = Simulation(sample, cfg)
        sim.advance(args.warmup)
        wall = timed_advance(sim, args.steps, args.repeat)
        per_update = wall / (sim.net.n_bonds * args.steps) * 1e9
        first = first or per_update
        rec = {"part": "particles", "n_particles": sim.net.n, "n_bonds": sim.net.n_bonds}
        rec |= {"steps": args.steps, "threads": args.threads, "s_per_step": wall / args.steps}
        rec |= {"ns_per_bond_update": per_update, "relative_to_smallest": per_update / first}
        rec["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
        log(f"  {wall / args.steps * 1e3:.3f} ms/step, {per_update:.3f} ns/bond-update")
        emit(rec)
        del sim, sample


def by_steps(args) -> None:
    sample, cfg = dense(args.steps_n)
    sim = Simulation(sample, cfg)
    sim.advance(args.warmup)
    series = sorted(args.steps_series)
    walls = [timed_advance(sim, s, args.repeat) for s in series]
    b, a = np.polyfit(series, walls, 1)
    resid = max(abs(w - (a + b * s)) / w for s, w in zip(series, walls, strict=True))
    for s, w in zip(series, walls, strict=True):
        rec = {"part": "steps", "n_particles": sim.net.n, "steps": s, "wall_s": w}
        emit(rec | {"threads": args.threads, "fit_s_per_step": b, "fit_intercept_s": a})
    emit(
        {
            "part": "steps_fit",
            "n_particles": sim.net.n,
            "s_per_step": b,
            "intercept_s": a,
            "max_relative_residual": resid,
        }
    )
    log(f"steps: wall = {a * 1e3:.2f} ms + {b * 1e3:.3f} ms x S, worst residual {resid:.1%}")


def by_damage(args) -> None:
    sample, cfg = dense(args.steps_n)
    base = None
    for frac in sorted(args.damage):
        sim = Simulation(sample, cfg)
        broken = break_bonds(sim, frac)
        sim.advance(args.warmup)  # rebuilds the pair list for the broken bonds
        wall = timed_advance(sim, args.steps, args.repeat) / args.steps
        base = wall if base is None else base
        rec = {"part": "damage", "n_particles": sim.net.n, "damaged_fraction": frac}
        rec |= {"broken_bonds": broken, "contact_candidates": len(sim.cand)}
        rec |= {"pairs": len(sim.partners), "s_per_step": wall, "threads": args.threads}
        rec |= {"contact_s_per_step": wall - base, "relative_to_undamaged": wall / base}
        rec["healthy"] = sim.healthy()[0]
        log(f"  broken {frac:.1%}: {len(sim.cand)} candidates, {wall * 1e3:.3f} ms/step")
        emit(rec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e4, 3e4, 1e5, 3e5, 1e6, 2e6])
    ap.add_argument("--steps", type=int, default=200, help="timed steps per advance")
    ap.add_argument("--steps-n", type=float, default=1e5, help="particles, parts 2 and 3")
    ap.add_argument("--steps-series", type=int, nargs="+", default=[50, 100, 200, 400, 800])
    ap.add_argument("--damage", type=float, nargs="+", default=[0, 0.001, 0.01, 0.03, 0.1, 0.3])
    ap.add_argument("--warmup", type=int, default=20, help="untimed steps first")
    ap.add_argument("--repeat", type=int, default=3, help="timed advances, best taken")
    ap.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    ap.add_argument("--quick", action="store_true", help="smoke test: tiny sizes, few steps")
    ap.add_argument("--csv", type=Path)
    ap.add_argument("--png", type=Path)
    args = ap.parse_args(argv)
    if args.quick:
        args.sizes, args.steps, args.steps_n = [3e3, 1e4], 20, 3e3
        args.steps_series, args.damage, args.repeat = [10, 20, 40], [0, 0.05, 0.2], 1
    if 0 not in args.damage:
        args.damage = [0.0, *args.damage]  # the excess needs the undamaged lattice
    numba.set_num_threads(args.threads)
    log(f"numba {numba.__version__}, {args.threads} thread(s)")
    by_particles(args)
    by_steps(args)
    by_damage(args)
    table = pd.DataFrame(RECORDS)
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.csv, index=False, float_format="%.6g")
    if args.png:
        from lsmshock import plots

        args.png.parent.mkdir(parents=True, exist_ok=True)
        plots.save(plots.scaling_figure(table), args.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
