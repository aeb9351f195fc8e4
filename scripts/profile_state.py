"""Where a step's time goes in a real run's state: each kernel timed alone on the state of
a run directory's checkpoint (usually its last), beside the whole step.

    python scripts/profile_state.py RUN_DIR [--steps 100] [--threads 2] [--json F]

The whole step is ``Simulation.advance`` over ``--steps`` steps (best of ``--repeat``,
pair-list rebuilds counted and their time included); the kernels are timed as
``scripts/bench_solver.py`` times them (best of 20 calls on copies of the arrays). The
rebuild share is rebuilds per step x one whole rebuild (``build_pairs_s``); what neither
accounts for (the serial bookkeeping of ``run_steps``, the dashpot, the candidate drift
check's branch, Python between rebuilds) is the remainder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numba

from lsmshock.workflows.run import simulation_at_checkpoint

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_solver import kernel_split, log, measure_sim  # noqa: E402


def profile(run_dir: Path, steps: int, threads: int, repeat: int) -> dict:
    numba.set_num_threads(threads)
    sim = simulation_at_checkpoint(run_dir)
    t_s = sim.time_s
    wall, rebuilds = measure_sim(sim, steps, warmup=10, repeat=repeat)
    rec = kernel_split(sim, str(run_dir), threads, wall / steps)
    rec |= {"time_s": t_s, "n_particles": sim.net.n, "n_bonds": sim.net.n_bonds}
    rec |= {"broken_bonds": sim.broken_counts()[0], "contact_candidates": len(sim.state.pairs.cand)}
    rec |= {"pairs": len(sim.state.pairs.partners), "rebuilds_per_step": rebuilds / steps}
    share = rec["rebuilds_per_step"] * rec.get("build_pairs_s", 0.0)
    rec["rebuild_frac"] = share / rec["step_s"]
    rec["remainder_frac"] = 1 - (rec["sum_per_step_s"] + share) / rec["step_s"]
    rec["bond_updates_per_s"] = sim.net.n_bonds / rec["step_s"]
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, help="also write the record here")
    args = ap.parse_args(argv)
    rec = profile(args.run_dir, args.steps, args.threads, args.repeat)
    for k, v in rec.items():
        if k.endswith(("_frac", "_s")) or k in ("rebuilds_per_step", "bond_updates_per_s"):
            log(f"{k:>28}: {v:.4g}")
    print(json.dumps(rec))
    if args.json:
        args.json.write_text(json.dumps(rec, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
