"""Where a pair-list rebuild's time goes on a run directory's checkpoint: the whole
rebuild (``PairPolicy.build``, lsmshock/contact.py) beside its two largest parts timed
alone, the serial counting sort of the candidates into cells (kernels/pairs.py
``bin_cells``) and the parallel search of the 3 x 3 cell blocks (``_search_all``).

    python scripts/studies/rebuild_split.py RUN_DIR [--threads 2] [--rounds 3]

Prints one JSON line per round (ms) with the candidate count and the largest partner
count (above ``TABLE_WIDE`` the search runs twice).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np

from lsmshock.kernels import pairs as kp
from lsmshock.workflows.run import simulation_at_checkpoint


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = simulation_at_checkpoint(args.run_dir)
    net, p, policy = sim.net, sim.state.particles, sim.stepper.pair_policy
    pairs = policy.build(net, p, sim.state.acc.copy())  # compiles; the list the parts see
    cand = pairs.cand
    xy, speed = kp.candidate_state(net.reference_m, p.u, p.v, cand)
    skin = np.clip(speed * policy.skin_time_s, policy.skin_min_m, policy.skin_max_m)
    slow = np.setdiff1d(np.arange(len(cand)), pairs.fast)
    reach = net.spacing_m + skin[slow]
    for r in range(args.rounds):
        t0 = time.perf_counter()
        policy.build(net, p, sim.state.acc.copy())
        t1 = time.perf_counter()
        _, _, _, ny_, cell, start, order = kp.bin_cells(xy, slow, reach.max(), net.width_m)
        t2 = time.perf_counter()
        nx = (len(start) - 1) // ny_
        table = np.empty((len(slow), kp.TABLE_WIDE), np.int32)
        xs, ys = xy[slow[order], 0].copy(), xy[slow[order], 1].copy()
        rs, js = reach[order].copy(), slow[order].copy()
        t3 = time.perf_counter()
        count = kp._search_all(
            xy, slow, reach, cell, start, nx, ny_, xs, ys, rs, js, net.width_m, cand,
            net.neighbour, table,
        )  # fmt: skip
        t4 = time.perf_counter()
        rec = {"round": r + 1, "threads": args.threads, "candidates": len(cand)}
        rec |= {"whole_ms": 1e3 * (t1 - t0), "bin_cells_ms": 1e3 * (t2 - t1)}
        rec |= {"search_ms": 1e3 * (t4 - t3), "max_partners": int(count.max())}
        print(json.dumps(rec))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
