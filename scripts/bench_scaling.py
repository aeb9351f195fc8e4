"""Scaling of a step's cost: against particle count, against step count, and the contact
cost against the damaged fraction.

Every timing is the best of ``--repeat`` rounds of ``sim.advance`` after an untimed
warm-up advance (which compiles), on ``--threads`` Numba threads; within a part all the
simulations are built first and each round visits them in turn, so a busy spell of this
shared machine hits them alike.

1. **Particles** (``--sizes``, default 1e4 ... 2e6): the dense piston lattice of
   scripts/bench_solver.py (one crystal, 10 m/s, elastic, so no contact work), ``--steps``
   steps. Reported: s per step, ns per bond-update, and that cost over the cost at the
   smallest size (``relative_to_smallest``; 1 is linear in n), and the peak RSS with
   every size held at once.
2. **Steps** (``--steps-series``, at ``--steps-n`` particles): wall time of one advance of
   S steps; a least-squares line wall = a + b S, its intercept a (per-advance overhead:
   pair list, Python) and the largest relative residual (0 is perfectly linear in S).
3. **Random damage** (``--damage``, fractions of the bonds, at ``--steps-n`` particles):
   random bonds of the dense lattice broken before the run (both slots cleared, as the
   kernel breaks them), so the particles that miss a bond, the contact candidates, grow
   with the fraction. The lattice only creeps (the 10 m/s piston, elastic), so no
   non-neighbour comes within reach: this is the cost of the candidates' bookkeeping and
   of the broken bonds' contacts, not of pair contacts.
4. **Run states** (``--states RUN_DIR ...``): each run's checkpoint (a real damaged state:
   comminuted, moving fragments) against the same scene at t = 0 (which has the void
   rims' candidates already), ``--state-steps`` steps: the excess per bond-update is what
   the damage costs. Broken fractions are taken at the checkpoint, of the whole scene's
   bonds and of the sample's own (an intact trap dilutes the first).

Writes one JSON line per record to stdout, ``--csv`` (one row per record) and ``--png``
(three panels: plots.scaling_figure).

    python scripts/bench_scaling.py --states runs/cal2/p0.005 runs/cal2/p0.12 \
        --csv runs/bench/scaling.csv --png runs/bench/scaling.png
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

from lsmshock.config import load_config
from lsmshock.io.checkpoint import load_checkpoint
from lsmshock.io.sample_h5 import read_sample
from lsmshock.sample.build import build_sample
from lsmshock.scenes import break_bonds, broken_fractions, dense_config
from lsmshock.solver import Simulation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

RECORDS: list[dict] = []


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def emit(rec: dict) -> None:
    rec["loadavg_1min"] = os.getloadavg()[0]  # this process adds ~threads
    RECORDS.append(rec)
    print(json.dumps(rec), flush=True)


def best_of_rounds(sims: list[Simulation], steps: list[int], rounds: int) -> list[float]:
    """Best wall time (s) of ``sim.advance(steps[k])`` for each sim, over ``rounds``
    rounds that visit every sim in turn (so a busy spell of the machine hits all alike)."""
    best = [float("inf")] * len(sims)
    for _ in range(rounds):
        for k, (sim, n) in enumerate(zip(sims, steps, strict=True)):
            t0 = time.perf_counter()
            sim.advance(n)
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def dense(n: float):
    cfg = dense_config(n)
    sample, _ = build_sample(cfg)
    return sample, cfg


def by_particles(args) -> None:
    sims = []
    for n in sorted(args.sizes):
        log(f"particles ~ {n:.0e}: building ...")
        sample, cfg = dense(n)
        sims.append(Simulation(sample, cfg))
        sims[-1].advance(args.warmup)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2  # all sizes held
    walls = best_of_rounds(sims, [args.steps] * len(sims), args.repeat)
    first = None
    for sim, wall in zip(sims, walls, strict=True):
        per_update = wall / (sim.net.n_bonds * args.steps) * 1e9
        first = first or per_update
        rec = {"part": "particles", "n_particles": sim.net.n, "n_bonds": sim.net.n_bonds}
        rec |= {"steps": args.steps, "threads": args.threads, "s_per_step": wall / args.steps}
        rec |= {"ns_per_bond_update": per_update, "relative_to_smallest": per_update / first}
        rec["peak_rss_gib_all_sizes"] = peak
        log(
            f"  {sim.net.n:>9,}: {wall / args.steps * 1e3:.3f} ms/step, "
            f"{per_update:.3f} ns/bond-update"
        )
        emit(rec)


def by_steps(args) -> None:
    sample, cfg = dense(args.steps_n)
    sim = Simulation(sample, cfg)
    sim.advance(args.warmup)
    series = sorted(args.steps_series)
    walls = best_of_rounds([sim] * len(series), series, args.repeat)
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
    """Random broken bonds: the candidates' bookkeeping and the broken-bond (slot)
    contacts; in the creeping lattice no non-neighbour comes within reach, so the pair
    list stays empty."""
    sample, cfg = dense(args.steps_n)
    fracs = sorted(args.damage)
    sims, broken = [], []
    for frac in fracs:
        sims.append(Simulation(sample, cfg))
        broken.append(break_bonds(sims[-1].state.intact, sims[-1].net.neighbour, frac))
        sims[-1].advance(args.warmup)  # rebuilds the pair list for the broken bonds
    walls = best_of_rounds(sims, [args.steps] * len(sims), args.repeat)
    base = walls[0] / args.steps
    for frac, sim, nb, wall in zip(fracs, sims, broken, walls, strict=True):
        wall /= args.steps
        rec = {"part": "damage", "n_particles": sim.net.n, "damaged_fraction": frac}
        rec |= {"broken_bonds": nb, "contact_candidates": len(sim.state.pairs.cand)}
        rec |= {"pairs": len(sim.state.pairs.partners), "s_per_step": wall, "threads": args.threads}
        rec |= {"contact_s_per_step": wall - base, "relative_to_undamaged": wall / base}
        rec["healthy"] = sim.healthy()[0]
        log(
            f"  broken {frac:.1%}: {len(sim.state.pairs.cand)} candidates, {wall * 1e3:.3f} ms/step"
        )
        emit(rec)


def by_states(args) -> None:
    """Damaged states of real runs (each run directory's checkpoint) against the same
    scene at t = 0: the excess per bond-update is what the damage costs (contacts of
    broken bonds, pair contacts of displaced fragments, pair-list rebuilds)."""
    for run_dir in args.states:
        sample = read_sample(run_dir / "sample.h5")
        cfg = load_config(run_dir / "config.toml")
        state, _ = load_checkpoint(run_dir / "checkpoint.npz")
        fresh, damaged = Simulation(sample, cfg), Simulation(sample, cfg)
        damaged.restore(state.copy())
        whole, own = broken_fractions(
            damaged.state.intact, damaged.net.neighbour, sample.region == 0
        )
        t_s = damaged.time_s
        for sim in (fresh, damaged):
            sim.advance(args.warmup)
        walls = best_of_rounds([fresh, damaged], [args.state_steps] * 2, args.repeat)
        per = [w / (sim.net.n_bonds * args.state_steps) * 1e9 for w in walls]
        rec = {"part": "states", "run": str(run_dir), "n_particles": damaged.net.n}
        rec |= {"time_s": t_s, "broken_fraction": whole, "sample_broken_fraction": own}
        rec |= {
            "contact_candidates": len(damaged.state.pairs.cand),
            "pairs": len(damaged.state.pairs.partners),
        }
        rec |= {"ns_per_bond_update_fresh": per[0], "ns_per_bond_update": per[1]}
        rec |= {"relative_to_fresh": per[1] / per[0], "threads": args.threads}
        log(
            f"  {run_dir}: broken {whole:.1%} (sample {own:.1%}), "
            f"{per[1]:.2f} against {per[0]:.2f} ns/bond-update"
        )
        emit(rec)
        del fresh, damaged


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e4, 3e4, 1e5, 3e5, 1e6, 2e6])
    ap.add_argument("--steps", type=int, default=200, help="timed steps per advance")
    ap.add_argument("--steps-n", type=float, default=3e5, help="particles, parts 2 and 3")
    ap.add_argument("--steps-series", type=int, nargs="+", default=[100, 200, 400, 800, 1600])
    ap.add_argument("--damage", type=float, nargs="+", default=[0, 0.001, 0.01, 0.03, 0.1, 0.3])
    ap.add_argument("--states", type=Path, nargs="*", default=[], help="run dirs (part 4)")
    ap.add_argument("--state-steps", type=int, default=100, help="timed steps, part 4")
    ap.add_argument("--warmup", type=int, default=20, help="untimed steps first")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of timed advances, best taken")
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
    by_states(args)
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
