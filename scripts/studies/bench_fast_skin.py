"""Steps of a damaged state with and without per-candidate contact skins.

Loads a run directory's checkpoint (e.g. the full pzt_9p3 run at 800 ns: 320 000 contact
candidates, flyer debris at up to 2 km/s) and times ``Simulation.advance(steps)`` with
``contact.fast_skin`` values given, alternating in one process (so the machine's load
hits all alike), counting the pair-list rebuilds.

    NUMBA_NUM_THREADS=1 python scripts/studies/bench_fast_skin.py runs/pzt_9p3 0.3 1.0 0.3 1.0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from lsmshock.config import load_config
from lsmshock.io.checkpoint import load_checkpoint
from lsmshock.io.sample_h5 import read_sample
from lsmshock.solver import Simulation


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run_dir", type=Path)
    p.add_argument("fast_skins", type=float, nargs="+", help="contact.fast_skin values (x l)")
    p.add_argument("--steps", type=int, default=200)
    args = p.parse_args()
    sample = read_sample(args.run_dir / "sample.h5")
    state, _ = load_checkpoint(args.run_dir / "checkpoint.npz")
    for fast in args.fast_skins:
        cfg = load_config(args.run_dir / "config.toml", [f"contact.fast_skin={fast}"])
        sim = Simulation(sample, cfg)
        sim.restore(state.copy())
        sim.advance(20)  # compile, settle
        before = sim.stepper.rebuilds
        t0 = time.perf_counter()
        sim.advance(args.steps)
        dt = time.perf_counter() - t0
        builds = sim.stepper.rebuilds - before
        print(
            f"fast_skin {fast}: {dt / args.steps * 1e3:.1f} ms/step, {builds} pair-list "
            f"builds in {args.steps} steps, {len(sim.state.pairs.partners)} pairs, "
            f"{len(sim.state.pairs.cand)} candidates",
            flush=True,
        )


if __name__ == "__main__":
    main()
