"""What do the scene's ends as contact candidates cost the dense 1e6 lattice? In one
process, two simulations of the same sample (scripts/bench_solver.py's dense scene), one
stepped under the old candidate rule (``intact != intact0``, on a dense lattice the same
set as the old ``intact != lattice_bits``: no candidate) and one under the current rule
(``intact != ALL_SLOTS``: the two end faces), alternating, best of 3 advances of 100
steps each (bench_solver.py's ``measure_sim``). One process: the two share the machine's
state of the moment, which separate processes (scripts/bench_ab.py) do not.

    python scripts/studies/candidate_rule_cost.py [--threads 2] [--rounds 6]

Prints one JSON line per round: ms per step of each, candidates, and the rate ratio
current / old.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numba

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import bench_solver as bs  # noqa: E402

from lsmshock import contact  # noqa: E402
from lsmshock.sample import build_sample  # noqa: E402
from lsmshock.scenes import dense_config  # noqa: E402
from lsmshock.solver import Simulation  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    cfg = dense_config(1e6, "model.law=seed")
    sample = build_sample(cfg)[0]
    sims = {"old": Simulation(sample, cfg), "current": Simulation(sample, cfg)}
    rules = {"old": sims["old"].net.intact0, "current": contact.ALL_SLOTS}
    try:
        for name, sim in sims.items():
            contact.ALL_SLOTS = rules[name]
            sim.advance(20)  # compiles, and builds each one's pair list under its rule
        for r in range(args.rounds):
            rec: dict = {"round": r + 1, "threads": args.threads}
            for name in list(sims) if r % 2 == 0 else list(reversed(sims)):
                contact.ALL_SLOTS = rules[name]
                wall, _ = bs.measure_sim(sims[name], 100, 0, 3)
                rec[f"{name}_ms_per_step"] = 1e3 * wall / 100
                rec[f"{name}_candidates"] = len(sims[name].state.pairs.cand)
            rec["current_over_old_rate"] = rec["old_ms_per_step"] / rec["current_ms_per_step"]
            print(json.dumps(rec), flush=True)
    finally:
        contact.ALL_SLOTS = rules["current"]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
