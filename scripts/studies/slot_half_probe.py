"""What would computing each broken bond's contact once (at the end whose slot k < 3
holds it) instead of at both ends save? The contacts of broken bonds
(kernels/contact.py ``slot_contacts``) timed on a run directory's checkpoint over all
six slots and over slots 0-2 only (``intact0`` masked to them: half the pairs, the same
per-particle pass and serial power sum).

    python scripts/studies/slot_half_probe.py RUN_DIR [--threads 2] [--rounds 2]

Prints one JSON line per round: the best of 20 calls of each (ms). The difference is the
most a once-per-pair kernel could save before the gather pass it needs.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np

from lsmshock.kernels import contact as kc
from lsmshock.workflows.run import simulation_at_checkpoint


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = simulation_at_checkpoint(args.run_dir)
    state = sim.state.copy()
    p, law, bonds = state.particles, sim.stepper.law, sim.net.record
    low_half = bonds._replace(intact0=bonds.intact0 & np.uint8(0b000111))

    def best_ms(b) -> float:
        times = []
        for _ in range(20):
            t0 = time.perf_counter()
            kc.slot_contacts(p, b, law, state.slots, np.zeros((1, 3)), False, sim.dt_s, False)
            times.append(time.perf_counter() - t0)
        return 1e3 * min(times)

    for r in range(args.rounds):
        rec = {"round": r + 1, "threads": args.threads, "all_slots_ms": best_ms(bonds)}
        rec["slots_0_2_ms"] = best_ms(low_half)
        print(json.dumps(rec))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
