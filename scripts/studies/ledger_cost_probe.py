"""What booking the friction at the full-step velocity costs a step of a real state.

    python scripts/studies/ledger_cost_probe.py RUN_DIR [--steps 100] [--rounds 4]
                                                [--threads 2] [--json F]

From RUN_DIR's checkpoint, ``--steps`` steps of ``kernels.integrate.run_steps`` (pair-list
rebuilds done between calls and not timed), alternating in one process: with the
friction scratch kept (``State.stepping``: the contact kernels add each particle's
friction force and moment, ``friction_full_step`` books the full-step work), as every run
steps, and without it (``State.particles``: the kernels skip the scratch and the pass
returns at once, so the friction is booked at the half step, as before 2026-12-24). The
same trajectory either way; one JSON line per run (ms a step), then the medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numba

from lsmshock.kernels import integrate as ki
from lsmshock.workflows.run import simulation_at_checkpoint


def stepping_ms(sim, start, keep: bool, steps: int) -> tuple[float, str]:
    """ms a step of ``steps`` steps from a copy of ``start``; the final state's hash."""
    st, stp, net = start.copy(), sim.stepper, sim.net
    done, seconds = 0, 0.0
    while done < steps:
        p = st.stepping if keep else st.particles
        t0 = time.perf_counter()
        k, reason = ki.run_steps(
            steps - done, stp.control, p, net.record, net.spring_law, stp.law, st.pairs,
            st.slots, stp.drive.record(), st.acc,
        )  # fmt: skip
        seconds += time.perf_counter() - t0
        done += k
        if reason == ki.STOP_REBUILD:
            st.pairs = stp.pair_policy.build(net, st.particles, st.acc)
    sim.state = st
    return 1e3 * seconds / steps, sim.state_sha256()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = simulation_at_checkpoint(args.run_dir)
    start = sim.state.copy()
    for keep in (True, False):
        stepping_ms(sim, start, keep, 3)  # compile both
    lines, ms = [], {True: [], False: []}
    for r in range(args.rounds):
        for keep in (True, False) if r % 2 == 0 else (False, True):
            t, sha = stepping_ms(sim, start, keep, args.steps)
            ms[keep].append(t)
            rec = {"round": r + 1, "full_step_booking": keep, "ms_per_step": t, "sha": sha[:16]}
            lines.append(json.dumps(rec))
            print(lines[-1], flush=True)
    summary = {
        "run_dir": args.run_dir.name, "threads": args.threads, "steps": args.steps,
        "median_ms_full_step": statistics.median(ms[True]),
        "median_ms_half_step": statistics.median(ms[False]),
    }  # fmt: skip
    summary["ratio"] = summary["median_ms_full_step"] / summary["median_ms_half_step"]
    lines.append(json.dumps(summary))
    print(lines[-1])
    if args.json:
        args.json.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
